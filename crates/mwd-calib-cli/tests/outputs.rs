//! What `-o` may replace, and what a failed write reports. Device nodes are made
//! with `mknod` in a temporary folder (never the system's own `/dev/null` or
//! `/dev/full`); those cases need root and are skipped with a notice otherwise.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

mod common;

use common::{fixture, tool};
use std::fs;
use std::io::Write;
use std::os::unix::fs::{FileTypeExt, PermissionsExt};
use std::path::Path;
use std::process::Command;

/// A character device like `/dev/null` (1,3) or `/dev/full` (1,7) at `path`, or
/// `false` (with a notice on the terminal) where mknod is not allowed.
fn mknod(path: &Path, minor: u32) -> bool {
    let ok = Command::new("mknod")
        .arg(path)
        .args(["c", "1", &minor.to_string()])
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        let _ = writeln!(
            std::io::stderr(),
            "NOTICE: device-node case skipped: mknod not permitted (needs root)"
        );
    }
    ok
}

fn survey_to(out: &Path) -> assert_cmd::assert::Assert {
    tool()
        .arg("survey")
        .arg(fixture("published-vector.csv"))
        .args(["--gravity", "9.81", "-o"])
        .arg(out)
        .assert()
}

#[test]
fn a_device_node_is_refused_and_stays_a_device() {
    let d = tempfile::tempdir().unwrap();
    let null = d.path().join("null");
    if !mknod(&null, 3) {
        return;
    }
    survey_to(&null)
        .failure()
        .code(1)
        .stderr(predicates::str::contains("is a device node"));
    assert!(fs::symlink_metadata(&null)
        .unwrap()
        .file_type()
        .is_char_device());
    assert_eq!(
        fs::read_dir(d.path()).unwrap().count(),
        1,
        "no temporary left"
    );
}

#[test]
fn a_full_disk_on_standard_output_is_an_error() {
    let d = tempfile::tempdir().unwrap();
    let full = d.path().join("full");
    if !mknod(&full, 7) {
        return;
    }
    let out = std::process::Command::new(assert_cmd::cargo::cargo_bin("mwd-calib"))
        .arg("survey")
        .arg(fixture("published-vector.csv"))
        .args(["--gravity", "9.81"])
        .stdout(fs::OpenOptions::new().write(true).open(&full).unwrap())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cannot write to standard output"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn a_new_output_gets_the_umasks_mode() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("s.csv");
    let status = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "umask 027 && exec '{}' survey '{}' --gravity 9.81 -o '{}'",
            assert_cmd::cargo::cargo_bin("mwd-calib").display(),
            fixture("published-vector.csv").display(),
            out.display()
        ))
        .status()
        .unwrap();
    assert!(status.success());
    assert_eq!(
        fs::metadata(&out).unwrap().permissions().mode() & 0o777,
        0o640
    );
}

#[test]
fn a_directory_as_output_is_refused() {
    let d = tempfile::tempdir().unwrap();
    survey_to(d.path())
        .failure()
        .code(1)
        .stderr(predicates::str::contains("is a directory"));
    assert_eq!(fs::read_dir(d.path()).unwrap().count(), 0);
}

/// SIGINT while `survey` streams into its temporary: the temporary goes, the
/// target is never made, the exit status is 130. The input is a FIFO this test
/// holds open, so `survey` is mid-stream (the temporary exists, checked first)
/// when the signal comes.
#[test]
fn sigint_mid_survey_leaves_no_temporary() {
    use std::time::{Duration, Instant};
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("in.csv");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let out = dir.path().join("out.csv");
    let mut child = Command::new(assert_cmd::cargo::cargo_bin("mwd-calib"))
        .arg("survey")
        .arg(&fifo)
        .args(["--gravity", "9.81", "-o"])
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Opening the FIFO for writing blocks until `survey` opens it for reading.
    let mut writer = fs::OpenOptions::new().write(true).open(&fifo).unwrap();
    let row = "CHECK,-1.204548,1.204548,9.660964,-1502.169,-10590.069,48842.542\n";
    writer.write_all(b"id,gx,gy,gz,bx,by,bz\n").unwrap();
    for _ in 0..5 {
        writer.write_all(row.as_bytes()).unwrap();
    }
    writer.flush().unwrap();
    let names = || -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    let is_temp = |n: &String| n.starts_with(".out.csv.mwd-calib.") && n.ends_with(".tmp");
    let start = Instant::now();
    while !names().iter().any(is_temp) {
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "no temporary appeared: {:?}",
            names()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    // Give survey time to read the rows and block on the open FIFO.
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        child.try_wait().unwrap().is_none(),
        "survey ended early while its input was open"
    );
    assert!(Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap()
        .success());
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "survey ignored SIGINT"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    drop(writer);
    assert_eq!(status.code(), Some(130), "{status:?}");
    assert_eq!(names(), ["in.csv"], "only the FIFO may be left");
}
