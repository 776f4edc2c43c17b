//! Shared by the CLI tests: the bundled fixtures and the binary under test.
#![allow(dead_code, clippy::unwrap_used)]

use assert_cmd::Command;
use std::path::{Path, PathBuf};

/// A file in the repository's `fixtures/`.
pub fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures")
        .join(name)
}

/// The `mwd-calib` binary.
pub fn tool() -> Command {
    Command::cargo_bin("mwd-calib").unwrap()
}
