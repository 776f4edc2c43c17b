//! `mwd-probe-sim` refuses, at start-up and with a message, what it cannot
//! emulate faithfully: a sampling rate whose FIR does not fit the probe's taps
//! (it used to run a pass-through filter and report 111 taps), and a truth its
//! front end cannot sense (it used to send physical vectors as counts).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use mwd_acceptance::{binary, fixtures};
use std::process::Command;

fn refused(args: &[&str]) -> String {
    let out = Command::new(binary("mwd-probe-sim"))
        .args(args)
        .args(["--max-seconds", "2"])
        .output()
        .unwrap();
    assert!(!out.status.success(), "mwd-probe-sim {args:?} ran");
    assert!(
        out.stdout.is_empty(),
        "it opened a port: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8(out.stderr).unwrap()
}

#[test]
fn a_rate_whose_fir_does_not_fit_is_refused() {
    let err = refused(&["--rate", "40"]);
    assert!(
        err.contains(
            "--rate 40: the FIR design needs 221 taps, but the probe's FIR capacity is 111"
        ),
        "{err}"
    );
}

#[test]
fn a_truth_that_cannot_be_sensed_is_refused() {
    // The Table 1 truth with an accelerometer that cannot reach 1 g: monotonic
    // over its ±0.5 g full scale, peaking at 0.43 g.
    let text = std::fs::read_to_string(fixtures().join("table1-truth.toml")).unwrap();
    let (head, rest) = text.split_once("[accelerometer]").unwrap();
    let (_, tail) = rest.split_once("[magnetometer]").unwrap();
    let axis = "  { full_scale = 0.5, coefficients = [0.0, 0.5, 0.0, -0.1] },\n";
    let truth = format!(
        "{head}[accelerometer]\naxes = [\n{axis}{axis}{axis}]\n\
         non_orthogonality = {{ w_xy = 0.0, w_xz = 0.0, w_yz = 0.0 }}\n\
         misalignment = {{ alpha_deg = 0.0, beta_deg = 0.0, gamma_deg = 0.0 }}\n\n\
         [magnetometer]{tail}"
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("short-range.toml");
    std::fs::write(&path, truth).unwrap();
    let err = refused(&["--truth", path.to_str().unwrap()]);
    assert!(
        err.contains("short-range.toml: the sensor-error truth cannot produce a reading at inc"),
        "{err}"
    );
    // Not monotonic over its full scale: refused as unusable (by the truth reader,
    // before the front end would).
    let text = std::fs::read_to_string(&path).unwrap().replacen(
        "[0.0, 0.5, 0.0, -0.1]",
        "[0.0, 0.5, 0.0, -0.5]",
        1,
    );
    std::fs::write(&path, text).unwrap();
    let err = refused(&["--truth", path.to_str().unwrap()]);
    assert!(
        err.contains("accelerometer") && err.contains("axes.x (linearization not monotonic"),
        "{err}"
    );
}

/// Bounded speed and sane noise: `--speed 1e9` made the sample period round to zero,
/// and the emulator never advanced its clock nor exited; NaN noise made every sample
/// fail. (Run under `timeout`, so the old hang fails the test instead of hanging it.)
#[test]
fn absurd_speed_and_noise_are_refused_at_start() {
    for (args, says) in [
        (
            ["--speed", "1e9"],
            "--speed 1000000000: at most 1000 times real time",
        ),
        (["--speed", "-2"], "--rate and --speed must be positive"),
        (
            ["--accel-noise", "NaN"],
            "--accel-noise NaN: must be a finite number ≥ 0",
        ),
        (
            ["--mag-noise", "-1"],
            "--mag-noise -1: must be a finite number ≥ 0",
        ),
    ] {
        let out = Command::new("timeout")
            .arg("20")
            .arg(binary("mwd-probe-sim"))
            .args(args)
            .args(["--max-seconds", "2"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(out.stdout.is_empty(), "{args:?} opened a port");
    }
}

/// The fastest allowed speed still keeps wall-clock time and exits on time.
#[test]
fn the_fastest_speed_still_exits_on_time() {
    let start = std::time::Instant::now();
    let out = Command::new("timeout")
        .arg("20")
        .arg(binary("mwd-probe-sim"))
        .args(["--speed", "1000", "--max-seconds", "1"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    assert!(start.elapsed() < std::time::Duration::from_secs(15));
}
