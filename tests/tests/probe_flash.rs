//! The emulator's calibration store (`--flash FILE`): an upload survives a
//! restart, and the restarted probe runs it from flash with no upload and says
//! so; a file that is not a store region is refused by name.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use mwd_acceptance::{binary, fixtures, Emulator};
use std::process::Command;

fn calib(port: &str, args: &[&str]) -> std::process::Output {
    Command::new(binary("mwd-calib"))
        .args(["probe", "--port", port])
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn an_upload_survives_an_emulator_restart() {
    let tmp = tempfile::tempdir().unwrap();
    let flash = tmp.path().join("probe-flash.bin");
    let flash_arg = flash.to_str().unwrap();
    let cal = fixtures().join("probe.cal");
    {
        let emu = Emulator::start(&["--flash", flash_arg, "--max-seconds", "60"]);
        let info = calib(&emu.port, &["info"]);
        let text = String::from_utf8_lossy(&info.stdout);
        assert!(text.contains("store         empty"), "{text}");
        assert!(text.contains("calibrated    no"), "{text}");
        let up = calib(&emu.port, &["upload", cal.to_str().unwrap()]);
        let out = String::from_utf8_lossy(&up.stdout);
        assert!(
            up.status.success(),
            "{out}{}",
            String::from_utf8_lossy(&up.stderr)
        );
        assert!(out.contains("stored        generation 1"), "{out}");
        // The probe's log frame, printed by mwd-calib on stderr.
        let err = String::from_utf8_lossy(&up.stderr);
        assert!(
            err.contains("probe: calibration stored as generation 1"),
            "{err}"
        );
    }
    assert_eq!(
        std::fs::metadata(&flash).unwrap().len(),
        mwd_probe::store::STORE_REGION_SIZE as u64
    );
    let emu = Emulator::start(&["--flash", flash_arg, "--max-seconds", "60"]);
    let info = calib(&emu.port, &["info"]);
    let text = String::from_utf8_lossy(&info.stdout);
    assert!(info.status.success(), "{text}");
    for line in [
        "store         generation 1 loaded at boot",
        "calibrated    yes",
        "probe id      FIXTURE-001",
        "source        the probe's calibration store, at boot",
        "stored        generation 1 (survives a reset)",
        "last reset    power-on",
    ] {
        assert!(text.contains(line), "{line:?} not in\n{text}");
    }
    // The blob read back is the one uploaded before the restart.
    let back = tmp.path().join("back.cal");
    let down = calib(&emu.port, &["download", "-o", back.to_str().unwrap()]);
    assert!(down.status.success());
    assert_eq!(std::fs::read(&back).unwrap(), std::fs::read(&cal).unwrap());
}

#[test]
fn a_flash_file_of_the_wrong_size_is_refused_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let flash = tmp.path().join("short.bin");
    std::fs::write(&flash, [0xFFu8; 1000]).unwrap();
    let out = Command::new(binary("mwd-probe-sim"))
        .args(["--flash", flash.to_str().unwrap(), "--max-seconds", "1"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("short.bin") && err.contains("1000 bytes"),
        "{err}"
    );
    // Left as it was.
    assert_eq!(std::fs::read(&flash).unwrap(), vec![0xFFu8; 1000]);
}

/// Runs the emulator on `args` until it exits (a refusal at start).
fn sim_refusal(args: &[&str]) -> String {
    let out = Command::new(binary("mwd-probe-sim"))
        .args(args)
        .args(["--max-seconds", "1"])
        .output()
        .unwrap();
    assert!(!out.status.success(), "{args:?} was not refused");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn a_second_emulator_on_the_same_flash_file_is_refused_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let flash = tmp.path().join("shared-flash.bin");
    let flash_arg = flash.to_str().unwrap();
    let _first = Emulator::start(&["--flash", flash_arg, "--max-seconds", "30"]);
    let err = sim_refusal(&["--flash", flash_arg]);
    assert!(
        err.contains("--flash")
            && err.contains("shared-flash.bin")
            && err.contains("another emulator"),
        "{err}"
    );
}

#[test]
fn a_flash_path_that_is_not_a_file_or_has_no_directory_is_refused_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    // A FIFO would block a read for ever.
    let fifo = tmp.path().join("flash.fifo");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success());
    let err = sim_refusal(&["--flash", fifo.to_str().unwrap()]);
    assert!(
        err.contains("--flash") && err.contains("flash.fifo") && err.contains("FIFO"),
        "{err}"
    );
    let dir = tmp.path().join("a-dir");
    std::fs::create_dir(&dir).unwrap();
    let err = sim_refusal(&["--flash", dir.to_str().unwrap()]);
    assert!(
        err.contains("--flash") && err.contains("a-dir") && err.contains("directory"),
        "{err}"
    );
    let missing = tmp.path().join("no-such-dir").join("flash.bin");
    let err = sim_refusal(&["--flash", missing.to_str().unwrap()]);
    assert!(
        err.contains("--flash") && err.contains("no-such-dir") && err.contains("does not exist"),
        "{err}"
    );
    let big = tmp.path().join("big.bin");
    std::fs::write(&big, vec![0xFFu8; mwd_probe::store::STORE_REGION_SIZE + 1]).unwrap();
    let err = sim_refusal(&["--flash", big.to_str().unwrap()]);
    assert!(err.contains("--flash") && err.contains("big.bin"), "{err}");
}

#[test]
fn a_stopped_emulator_says_it_stopped_and_keeps_the_flash_file() {
    use std::io::BufRead;
    let tmp = tempfile::tempdir().unwrap();
    let flash = tmp.path().join("kept-flash.bin");
    let mut child = Command::new(binary("mwd-probe-sim"))
        .args(["--flash", flash.to_str().unwrap(), "--max-seconds", "30"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    assert!(line.contains("listening on"), "{line}");
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(
        err.contains("mwd-probe-sim: stopped by a signal") && err.contains("kept-flash.bin"),
        "{err}"
    );
    assert!(
        !err.contains("mwd-calib:") && !err.contains("no output"),
        "{err}"
    );
}
