//! Helpers for the acceptance tests in `tests/tests/`: fixtures, the workspace's
//! binaries, and a probe emulator that is stopped when the test ends.
// Test support: failing loudly is the point.
#![allow(clippy::panic, clippy::expect_used, clippy::unwrap_used)]

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::Once;

/// The repository's `fixtures/` directory.
pub fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../fixtures")
}

/// The path of a workspace binary (`mwd-calib`, `mwd-probe-sim`), built for the
/// profile this test runs in (cargo only builds a package's binaries for that
/// package's own tests, so this builds them once per test process).
pub fn binary(name: &str) -> PathBuf {
    static BUILD: Once = Once::new();
    let exe = std::env::current_exe().unwrap_or_default();
    // target/<profile>/deps/<test> → target/<profile>
    let profile_dir = exe
        .parent()
        .and_then(|d| d.parent())
        .map(PathBuf::from)
        .unwrap_or_default();
    BUILD.call_once(|| {
        let target_dir = profile_dir.parent().map(PathBuf::from).unwrap_or_default();
        let mut cmd = Command::new(env!("CARGO"));
        cmd.args([
            "build",
            "-q",
            "-p",
            "mwd-calib-cli",
            "--bins",
            "--target-dir",
        ])
        .arg(&target_dir);
        if profile_dir.ends_with("release") {
            cmd.arg("--release");
        }
        let ok = cmd.status().map(|s| s.success()).unwrap_or(false);
        assert!(ok, "cargo build of the mwd-calib-cli binaries failed");
    });
    profile_dir.join(name)
}

/// A running `mwd-probe-sim`, killed on drop.
pub struct Emulator {
    child: Child,
    /// The pseudo-terminal it serves.
    pub port: String,
}

impl Emulator {
    /// Starts the emulator with extra arguments; waits for its device path.
    pub fn start(args: &[&str]) -> Self {
        let mut child = Command::new(binary("mwd-probe-sim"))
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start mwd-probe-sim: {e}"));
        let stdout = child.stdout.take().unwrap_or_else(|| panic!("no stdout"));
        let mut line = String::new();
        BufReader::new(stdout)
            .read_line(&mut line)
            .unwrap_or_default();
        let port = line
            .trim()
            .rsplit(' ')
            .next()
            .unwrap_or_default()
            .to_string();
        assert!(port.starts_with("/dev/"), "mwd-probe-sim printed {line:?}");
        Self { child, port }
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The probe firmware in QEMU (`mps2-an386`), for the tests that boot it.
pub mod qemu {
    use std::io::{BufRead, BufReader, Write};
    use std::path::PathBuf;
    use std::process::{Child, Command, Stdio};
    use std::sync::{Arc, Mutex};

    /// The emulator binary: `qemu-system-arm` on the PATH, or `MWD_QEMU` when set.
    pub fn binary() -> std::ffi::OsString {
        std::env::var_os("MWD_QEMU").unwrap_or_else(|| "qemu-system-arm".into())
    }

    /// Whether `test` can run: QEMU present, or a skip notice on the terminal
    /// (straight to stderr: libtest captures `eprintln!` of a passing test); a
    /// failure when `MWD_REQUIRE_QEMU=1`.
    pub fn available(test: &str) -> bool {
        let present = Command::new(binary())
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success());
        let required = std::env::var("MWD_REQUIRE_QEMU").is_ok_and(|v| v == "1");
        assert!(
            present || !required,
            "MWD_REQUIRE_QEMU=1 but qemu-system-arm is not installed (apt-get install qemu-system-arm)"
        );
        if !present {
            let _ = writeln!(
                std::io::stderr(),
                "\nNOTICE: {test} SKIPPED: qemu-system-arm is not installed (apt-get install \
                 qemu-system-arm; MWD_REQUIRE_QEMU=1 makes this a failure)\n"
            );
        }
        present
    }

    /// Builds the serving firmware image (its own workspace) of a probe keyed with
    /// the published test key (`fixtures/test-shop.pub`: it loads only blobs that
    /// key signed) and returns its ELF. The same build as `measure.sh`'s (its own
    /// target dir, `target/keyed`).
    pub fn firmware() -> PathBuf {
        firmware_with(&[])
    }

    /// [`firmware`] built with the firmware crate's `features` (test images, e.g.
    /// `stall-on-ping`), each set in a target dir of its own so that no build
    /// undoes another's.
    pub fn firmware_with(features: &[&str]) -> PathBuf {
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../crates/mwd-probe-fw");
        let target = if features.is_empty() {
            "target/keyed".to_string()
        } else {
            format!("target/keyed-{}", features.join("-"))
        };
        let mut build = Command::new(env!("CARGO"));
        build.args(["build", "-q", "--release", "--target-dir", &target]);
        if !features.is_empty() {
            build.args(["--features", &features.join(",")]);
        }
        let ok = build
            .current_dir(&dir)
            .env_remove("RUSTFLAGS")
            .env_remove("CARGO_TARGET_DIR")
            .env("MWD_PROBE_TRUSTED_KEY", "../../fixtures/test-shop.pub")
            .status()
            .map(|s| s.success())
            .unwrap_or(false);
        assert!(ok, "building the firmware ({features:?}) failed");
        dir.join(target)
            .join("thumbv7em-none-eabihf/release/mwd-probe-fw")
    }

    /// A booted firmware, killed on drop: its UART's pty, QEMU's own output, and
    /// its monitor (for a system reset).
    pub struct Booted {
        child: Child,
        /// The pseudo-terminal UART0 is on.
        pub pty: String,
        /// Every line QEMU printed so far (the firmware itself prints nothing
        /// there: it has no semihosting).
        pub log: Arc<Mutex<Vec<String>>>,
        monitor: PathBuf,
        _dir: tempfile::TempDir,
    }

    impl Drop for Booted {
        fn drop(&mut self) {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }

    impl Booted {
        /// A system reset of the whole machine, from QEMU's monitor (as the reset
        /// button does: RAM keeps its contents, QEMU loads the image and every
        /// `-device loader` blob again).
        pub fn system_reset(&self) {
            let mut monitor = std::os::unix::net::UnixStream::connect(&self.monitor)
                .expect("QEMU's monitor socket");
            monitor
                .write_all(b"system_reset\n")
                .expect("writing to QEMU's monitor");
            // The monitor answers with its prompt once the command has run.
            monitor
                .set_read_timeout(Some(std::time::Duration::from_secs(5)))
                .expect("a read timeout");
            let mut seen = Vec::new();
            let mut buf = [0u8; 256];
            while let Ok(n) = std::io::Read::read(&mut monitor, &mut buf) {
                if n == 0 {
                    break;
                }
                seen.extend_from_slice(buf.get(..n).unwrap_or_default());
                // The prompt at connection, then the one after the command.
                if String::from_utf8_lossy(&seen).matches("(qemu)").count() >= 2 {
                    break;
                }
            }
        }
    }

    /// Builds and boots the serving image with UART0 on a pty.
    pub fn boot() -> Booted {
        boot_image(&firmware(), &[])
    }

    /// Boots `elf` with UART0 on a pty, no semihosting (as a probe with no
    /// debugger attached) and QEMU's `extra` arguments (e.g. a `-device loader`).
    pub fn boot_image(elf: &std::path::Path, extra: &[String]) -> Booted {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let monitor = dir.path().join("monitor.sock");
        let mut child = Command::new(binary())
            .args(["-machine", "mps2-an386", "-display", "none"])
            .arg("-monitor")
            .arg(format!("unix:{},server=on,wait=off", monitor.display()))
            .args(extra)
            .args(["-serial", "pty", "-kernel"])
            .arg(elf)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("cannot start qemu-system-arm");
        let mut stdout = BufReader::new(child.stdout.take().expect("piped stdout"));
        // QEMU names the pty on standard output.
        let mut pty = None;
        let mut line = String::new();
        for _ in 0..20 {
            line.clear();
            if stdout.read_line(&mut line).unwrap_or(0) == 0 {
                break;
            }
            if let Some(rest) = line.split("redirected to ").nth(1) {
                pty = rest.split(' ').next().map(String::from);
                break;
            }
        }
        let booted = Booted {
            child,
            pty: pty.unwrap_or_default(),
            log: Arc::new(Mutex::new(Vec::new())),
            monitor,
            _dir: dir,
        };
        assert!(!booted.pty.is_empty(), "QEMU did not report its serial pty");
        let sink = booted.log.clone();
        std::thread::spawn(move || {
            for line in stdout.lines().map_while(Result::ok) {
                if let Ok(mut l) = sink.lock() {
                    l.push(line);
                }
            }
        });
        booted
    }
}
