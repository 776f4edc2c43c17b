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
