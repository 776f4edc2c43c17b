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
