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
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../crates/mwd-probe-fw");
        let ok = Command::new(env!("CARGO"))
            .args(["build", "-q", "--release", "--target-dir", "target/keyed"])
            .current_dir(&dir)
            .env_remove("RUSTFLAGS")
            .env_remove("CARGO_TARGET_DIR")
            .env("MWD_PROBE_TRUSTED_KEY", "../../fixtures/test-shop.pub")
            .status()
            .map(|s| s.success())
            .unwrap_or(false);
        assert!(ok, "building the firmware failed");
        dir.join("target/keyed/thumbv7em-none-eabihf/release/mwd-probe-fw")
    }

    /// A booted firmware, killed on drop: its UART's pty and its semihosting lines.
    pub struct Booted {
        child: Child,
        /// The pseudo-terminal UART0 is on.
        pub pty: String,
        /// Every semihosting line printed so far.
        pub log: Arc<Mutex<Vec<String>>>,
    }

    impl Drop for Booted {
        fn drop(&mut self) {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }

    /// Builds and boots the serving image with UART0 on a pty.
    pub fn boot() -> Booted {
        let elf = firmware();
        let mut child = Command::new(binary())
            .args([
                "-machine",
                "mps2-an386",
                "-display",
                "none",
                "-monitor",
                "none",
            ])
            .args(["-semihosting-config", "enable=on,target=native"])
            .args(["-serial", "pty", "-kernel"])
            .arg(&elf)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("cannot start qemu-system-arm");
        let mut stdout = BufReader::new(child.stdout.take().expect("piped stdout"));
        // QEMU names the pty on standard output, then the firmware's semihosting follows.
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
