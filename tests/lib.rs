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

/// The probe firmware in QEMU, for the tests that boot it: the STM32F4 board's
/// build on `netduinoplus2` ([`qemu::Board::Netduinoplus2`], what most tests
/// boot) or the `mps2-an386` build ([`qemu::Board::Mps2An386`]: the tests of
/// the watchdog and of a store that is written, which netduinoplus2 cannot
/// carry: QEMU models neither its IWDG nor its flash controller).
pub mod qemu {
    use std::io::{BufRead, BufReader, Write};
    use std::path::PathBuf;
    use std::process::{Child, Command, Stdio};
    use std::sync::{Arc, Mutex};

    /// A QEMU machine the firmware has a board module for.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum Board {
        /// `mps2-an386` (the firmware built with no board feature).
        Mps2An386,
        /// `netduinoplus2` (STM32F405; the firmware's `netduinoplus2` feature).
        Netduinoplus2,
    }

    impl Board {
        /// QEMU's `-machine`.
        pub fn machine(self) -> &'static str {
            match self {
                Board::Mps2An386 => "mps2-an386",
                Board::Netduinoplus2 => "netduinoplus2",
            }
        }

        /// The firmware's cargo feature for it.
        pub fn feature(self) -> Option<&'static str> {
            match self {
                Board::Mps2An386 => None,
                Board::Netduinoplus2 => Some("netduinoplus2"),
            }
        }

        /// Where the calibration store is (a `-device loader` image goes
        /// there) and how many 16 KiB sectors it has (the firmware's memory
        /// maps, crates/mwd-probe-fw/memory-*.x).
        pub fn store(self) -> (u32, usize) {
            match self {
                Board::Mps2An386 => (0x0020_0000, 4),
                Board::Netduinoplus2 => (0x0800_4000, 2),
            }
        }
    }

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

    /// Builds the serving firmware image for netduinoplus2 of a probe keyed with
    /// the published test key (`fixtures/test-shop.pub`: it loads only blobs that
    /// key signed) and returns its ELF.
    pub fn firmware() -> PathBuf {
        firmware_on(Board::Netduinoplus2, &[])
    }

    /// [`firmware`] for `board`, built with the firmware crate's `features`
    /// (test images, e.g. `fault-on-ping`), each board and set in a target dir
    /// of its own so that no build undoes another's (the mps2-an386 build with
    /// no features is `target/keyed`, as `measure.sh`'s).
    pub fn firmware_on(board: Board, features: &[&str]) -> PathBuf {
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../crates/mwd-probe-fw");
        let all: Vec<&str> = board
            .feature()
            .into_iter()
            .chain(features.iter().copied())
            .collect();
        let target = if all.is_empty() {
            "target/keyed".to_string()
        } else {
            format!("target/keyed-{}", all.join("-"))
        };
        let mut build = Command::new(env!("CARGO"));
        build.args(["build", "-q", "--release", "--target-dir", &target]);
        if !all.is_empty() {
            build.args(["--features", &all.join(",")]);
        }
        let ok = build
            .current_dir(&dir)
            .env_remove("RUSTFLAGS")
            .env_remove("CARGO_TARGET_DIR")
            .env("MWD_PROBE_TRUSTED_KEY", "../../fixtures/test-shop.pub")
            .status()
            .map(|s| s.success())
            .unwrap_or(false);
        assert!(
            ok,
            "building the firmware for {board:?} ({features:?}) failed"
        );
        dir.join(target)
            .join("thumbv7em-none-eabihf/release/mwd-probe-fw")
    }

    /// The mps2-an386 image built with `features` (see [`firmware_on`]).
    pub fn firmware_with(features: &[&str]) -> PathBuf {
        firmware_on(Board::Mps2An386, features)
    }

    /// A booted firmware, killed on drop: its UART's pty, QEMU's own output, and
    /// its monitor (for a system reset).
    pub struct Booted {
        child: Child,
        /// The pseudo-terminal the link is on.
        pub pty: String,
        /// Every line QEMU printed so far (the firmware itself prints nothing
        /// there: it has no semihosting).
        pub log: Arc<Mutex<Vec<String>>>,
        monitor: PathBuf,
        _dir: tempfile::TempDir,
        /// Files QEMU loads (kept until it stops).
        _images: Option<tempfile::TempDir>,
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

    /// Builds the serving image for netduinoplus2 and boots it with USART1 on
    /// a pty and its store as a factory-fresh chip's flash (erased: `0xFF`).
    pub fn boot() -> Booted {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let (base, sectors) = Board::Netduinoplus2.store();
        let blank = dir.path().join("erased-store.bin");
        std::fs::write(&blank, vec![0xFF_u8; sectors * 16 * 1024]).expect("the erased store image");
        let loader = format!(
            "loader,file={},addr={base:#x},force-raw=on",
            blank.display()
        );
        let mut b = boot_on(
            Board::Netduinoplus2,
            &firmware(),
            &["-device".to_string(), loader],
        );
        b._images = Some(dir);
        b
    }

    /// Boots the mps2-an386 `elf` (see [`boot_on`]).
    pub fn boot_image(elf: &std::path::Path, extra: &[String]) -> Booted {
        boot_on(Board::Mps2An386, elf, extra)
    }

    /// Boots `elf` on `board` with its link (serial 0) on a pty, no semihosting
    /// (as a probe with no debugger attached) and QEMU's `extra` arguments
    /// (e.g. a `-device loader`).
    pub fn boot_on(board: Board, elf: &std::path::Path, extra: &[String]) -> Booted {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let monitor = dir.path().join("monitor.sock");
        let mut child = Command::new(binary())
            .args(["-machine", board.machine(), "-display", "none"])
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
            _images: None,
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
