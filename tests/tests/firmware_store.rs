//! The probe firmware keeps its calibration in flash.
//!
//! - On the STM32F4 board's build in QEMU (`netduinoplus2`), the store is flash
//!   sectors 1 and 2 (0x0800_4000, `crates/mwd-probe-fw/memory-stm32f405.x`). A
//!   flash image holding a committed calibration (made on the host by
//!   `mwd_probe::store::image`, for the same sectors) is preloaded with
//!   `-device loader`, as a probe programmed in the shop: the probe boots
//!   calibrated with no upload (`Info`: source Flash; `Audit`: the store gave
//!   generation 1) and its surveys are calibrated and carry the digest
//!   `sha256sum` gives for the blob. QEMU's STM32 flash is read-only and its
//!   flash controller not modelled: an upload is taken and in force, and its
//!   commit fails as the flash driver reads the write back (`Audit`: a flash
//!   fault); after a system reset the preloaded calibration is back.
//! - On `mps2-an386`, whose store is a region of the code SSRAM driven with NOR
//!   rules (0x20_0000, four 16 KiB sectors) that nothing QEMU loads touches,
//!   uploads survive a system reset (QEMU's monitor `system_reset`: the machine
//!   restarts, RAM keeps what it held, QEMU copies the image in again): after an
//!   upload and a reset the uploaded calibration is in force, from flash, one
//!   generation on; after a second upload and reset, the second. It boots with
//!   no loader, on the blank region (QEMU's RAM reads zero; the firmware takes
//!   it for the factory's erased flash).
//!
//! The blobs are fixtures/probe.cal's coefficients for this probe's serial
//! (QEMU-1), packed and signed with the published test key by `mwd-calib`, which
//! the test firmware trusts.
//!
//! Skipped with a notice without `qemu-system-arm` (`MWD_QEMU` names another
//! binary); `MWD_REQUIRE_QEMU=1` makes a missing QEMU a failure.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_acceptance::qemu::Board;
use mwd_acceptance::{binary, fixtures};
use mwd_calib_cli::probe::link::HostLink;
use mwd_hal::link::{
    AuditInfo, CalibrationSource, ProbeInfo, Request, ResetReason, Response, StoreFault,
    StoreStatus, StreamKind,
};
use mwd_probe::store::{image, STORE_SECTOR_SIZE};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn calib(args: &[&str]) {
    let out = Command::new(binary("mwd-calib"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "mwd-calib {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// fixtures/probe.cal's coefficients for QEMU-1, fitted at `fit_time`, packed
/// and signed with the test shop's key: the signed blob and the digest surveys
/// carry (the first 8 bytes of the unsigned blob's SHA-256, by coreutils).
fn blob_for_this_probe(dir: &Path, fit_time: &str) -> (Vec<u8>, [u8; 8]) {
    let json = Command::new(binary("mwd-calib"))
        .args(["inspect", "--json"])
        .arg(fixtures().join("probe.cal"))
        .output()
        .unwrap();
    assert!(json.status.success());
    let mut cal: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    cal["probe_id"] = "QEMU-1".into();
    cal["fit_time"] = fit_time.into();
    let stem = dir.join(fit_time.replace(':', "-"));
    let (json_path, unsigned, signed) = (
        stem.with_extension("json"),
        stem.with_extension("cal"),
        stem.with_extension("signed.cal"),
    );
    std::fs::write(&json_path, serde_json::to_vec(&cal).unwrap()).unwrap();
    calib(&[
        "pack",
        json_path.to_str().unwrap(),
        "-o",
        unsigned.to_str().unwrap(),
    ]);
    calib(&[
        "sign",
        unsigned.to_str().unwrap(),
        "--key",
        fixtures().join("test-shop.key").to_str().unwrap(),
        "-o",
        signed.to_str().unwrap(),
    ]);
    let sum = Command::new("sha256sum").arg(&unsigned).output().unwrap();
    let hex = String::from_utf8(sum.stdout).unwrap();
    let digest: Vec<u8> = (0..8)
        .map(|i| u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).unwrap())
        .collect();
    (std::fs::read(signed).unwrap(), digest.try_into().unwrap())
}

fn open(pty: &str) -> HostLink {
    HostLink::open(pty, 115_200, Duration::from_millis(2000), 5).unwrap()
}

fn info(link: &mut HostLink) -> ProbeInfo {
    match link.request(&Request::GetInfo).unwrap() {
        Response::Info(i) => i,
        r => panic!("{r:?}"),
    }
}

fn audit(link: &mut HostLink) -> AuditInfo {
    match link.request(&Request::GetAudit).unwrap() {
        Response::Audit(a) => a,
        r => panic!("{r:?}"),
    }
}

/// Resets the machine and waits for the probe to answer again.
fn reset_and_wait(fw: &mwd_acceptance::qemu::Booted, link: &mut HostLink) -> ProbeInfo {
    fw.system_reset();
    let until = Instant::now() + Duration::from_secs(20);
    while Instant::now() < until {
        if let Ok(Response::Info(i)) = link.request(&Request::GetInfo) {
            return i;
        }
    }
    panic!("the probe did not answer within 20 s of the reset");
}

/// Settled surveys: all calibrated, all with `digest`.
fn surveys_are_calibrated_with(link: &mut HostLink, digest: [u8; 8]) -> usize {
    link.expect_ack(&Request::StartStream {
        kind: StreamKind::Survey,
        decimation: 1,
    })
    .unwrap();
    let mut seen = 0;
    let until = Instant::now() + Duration::from_secs(4);
    while let Some(m) = link.receive(until).unwrap() {
        if let Response::Survey(s) = m {
            assert!(s.calibrated, "an uncalibrated survey: {s:?}");
            assert_eq!(s.digest(), Some(digest), "{s:?}");
            seen += 1;
        }
    }
    link.stop_streams().unwrap();
    seen
}

/// The firmware's store region on `board` as a file: one committed calibration,
/// made by the store's own image builder for the board's sectors.
fn flash_image(dir: &Path, board: Board, blob: &[u8]) -> PathBuf {
    let (_, sectors) = board.store();
    let mut region = vec![0u8; sectors * STORE_SECTOR_SIZE];
    let generation = image::<STORE_SECTOR_SIZE>(&mut region, blob, None).unwrap();
    assert_eq!(generation, 1);
    let path = dir.join("store.bin");
    std::fs::write(&path, region).unwrap();
    path
}

#[test]
fn firmware_boots_calibrated_from_a_preloaded_flash_image() {
    if !mwd_acceptance::qemu::available("firmware_boots_calibrated_from_a_preloaded_flash_image") {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let (blob, digest) = blob_for_this_probe(tmp.path(), "2026-12-01T08:30:00Z");
    let board = Board::Netduinoplus2;
    let image = flash_image(tmp.path(), board, &blob);
    let (base, _) = board.store();
    let loader = format!(
        "loader,file={},addr={base:#x},force-raw=on",
        image.display()
    );
    let fw = mwd_acceptance::qemu::boot_on(
        board,
        &mwd_acceptance::qemu::firmware(),
        &["-device".to_string(), loader],
    );
    let mut link = open(&fw.pty);
    let i = info(&mut link);
    let c = i
        .calibration
        .clone()
        .expect("calibrated at boot, no upload");
    assert_eq!(
        (c.source, c.probe_id.as_str(), i.reset_reason),
        (CalibrationSource::Flash, "QEMU-1", ResetReason::PowerOn),
        "{i:?}"
    );
    let a = audit(&mut link);
    assert_eq!(a.store, StoreStatus::Loaded { generation: 1 }, "{a:?}");
    let trail = a.calibration.expect("an audit trail");
    assert_eq!(
        (trail.generation, trail.source, a.uploads),
        (Some(1), CalibrationSource::Flash, 0),
        "{a:?}"
    );
    assert_eq!(&trail.sha256[..8], &digest, "{a:?}");
    let n = surveys_are_calibrated_with(&mut link, digest);
    assert!(n >= 40, "only {n} surveys in 4 s");
    assert_eq!(link.download_blob().unwrap(), blob, "the blob read back");

    // An upload is taken and in force; its commit to QEMU's read-only flash
    // fails (the driver reads the write back) and says so. After a reset the
    // preloaded calibration is back.
    let (second, second_digest) = blob_for_this_probe(tmp.path(), "2026-12-02T08:30:00Z");
    assert!(matches!(
        link.upload_blob(&second, false).unwrap(),
        Response::Ack(_)
    ));
    let a = audit(&mut link);
    let trail = a.calibration.unwrap();
    assert_eq!(
        (trail.source, trail.generation, a.commit_fault),
        (CalibrationSource::Upload, None, Some(StoreFault::Flash)),
        "{a:?}"
    );
    assert_eq!(&trail.sha256[..8], &second_digest, "{a:?}");
    let i = reset_and_wait(&fw, &mut link);
    assert_eq!(i.reset_reason, ResetReason::Unknown, "{i:?}");
    let a = audit(&mut link);
    assert_eq!(a.store, StoreStatus::Loaded { generation: 1 }, "{a:?}");
    assert_eq!(&a.calibration.unwrap().sha256[..8], &digest);
}

#[test]
fn an_uploaded_calibration_is_in_force_after_a_system_reset() {
    if !mwd_acceptance::qemu::available("an_uploaded_calibration_is_in_force_after_a_system_reset")
    {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let (first, first_digest) = blob_for_this_probe(tmp.path(), "2026-12-01T08:30:00Z");
    let (second, second_digest) = blob_for_this_probe(tmp.path(), "2026-12-02T08:30:00Z");
    assert_ne!(first_digest, second_digest);
    let fw = mwd_acceptance::qemu::boot_image(&mwd_acceptance::qemu::firmware_with(&[]), &[]);
    let mut link = open(&fw.pty);

    // The blank region: an empty store, uncalibrated.
    let i = info(&mut link);
    assert!(i.calibration.is_none(), "{i:?}");
    assert_eq!(audit(&mut link).store, StoreStatus::Empty);

    for (generation, (blob, digest)) in
        (0u32..).zip([(&first, first_digest), (&second, second_digest)])
    {
        assert!(
            matches!(link.upload_blob(blob, false).unwrap(), Response::Ack(_)),
            "the upload was refused"
        );
        let a = audit(&mut link);
        let trail = a.calibration.unwrap();
        assert_eq!(trail.source, CalibrationSource::Upload, "{a:?}");
        assert_eq!(trail.generation, Some(generation + 1), "{a:?}");
        assert_eq!(a.commit_fault, None, "{a:?}");

        let i = reset_and_wait(&fw, &mut link);
        // A reset nobody recorded a reason for (QEMU's, like the reset pin).
        assert_eq!(i.reset_reason, ResetReason::Unknown, "{i:?}");
        let c = i.calibration.clone().expect("calibrated after the reset");
        assert_eq!(c.source, CalibrationSource::Flash, "{i:?}");
        let a = audit(&mut link);
        assert_eq!(
            a.store,
            StoreStatus::Loaded {
                generation: generation + 1
            },
            "{a:?}"
        );
        let trail = a.calibration.unwrap();
        assert_eq!(
            (trail.generation, &trail.sha256[..8]),
            (Some(generation + 1), &digest[..]),
            "{a:?}"
        );
        let n = surveys_are_calibrated_with(&mut link, digest);
        assert!(n >= 40, "only {n} surveys in 4 s");
    }
}
