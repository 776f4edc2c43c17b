//! `msa::run` called as a library on a simulated well's station file: the
//! corrected azimuths come as close to the simulation's true azimuths as the true
//! magnetometer model gets them, far closer than the raw readings; a bad cell is
//! refused with its file, line and column.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_calib::msa::{self, MsaMethod, MsaParams, MsaRequest, MsaRunError};
use mwd_calib::read::input::Column;
use mwd_calib::sim::well::{simulate, WellSpec};
use mwd_core::{angle_difference, Survey};

/// Below this inclination azimuth is undefined to within the noise.
const MIN_INC: f64 = 5.0;

fn request(field_total: f64, dip: f64) -> MsaRequest {
    MsaRequest {
        field_total: Some(field_total),
        dip: Some(dip),
        declination: None,
        params: MsaParams::All,
        method: MsaMethod::Msa,
        sigma_b: 50.0,
        sigma_dip: 0.1,
    }
}

#[test]
fn run_corrects_a_station_file_towards_the_true_azimuths() {
    let w = simulate(&WellSpec::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("well.csv");
    std::fs::write(&path, w.to_csv()).unwrap();

    let report = msa::run(&path, &request(w.field.b_total, w.field.dip)).unwrap();
    assert_eq!(report.method, "msa");
    assert_eq!(report.stations.len(), w.stations.len());
    assert!(report.fit.is_some());

    let (mut raw, mut corrected, mut true_model) = (0.0_f64, 0.0_f64, 0.0_f64);
    for (r, s) in report.stations.iter().zip(&w.stations) {
        assert_eq!(r.id, format!("S{}", s.id));
        if s.inclination < MIN_INC {
            continue;
        }
        raw = raw.max(angle_difference(r.before.az.unwrap(), s.azimuth).abs());
        corrected = corrected.max(angle_difference(r.after.az.unwrap(), s.azimuth).abs());
        // The simulation's own magnetometer truth applied to the same readings:
        // the best any correction can do on them.
        let t = Survey::from_vectors(s.g, w.truth.apply(s.b)).unwrap();
        true_model = true_model.max(angle_difference(t.azimuth.unwrap(), s.azimuth).abs());
    }
    println!("max |ΔAZ|: raw {raw:.3}°, msa::run {corrected:.3}°, true model {true_model:.3}°");
    assert!(
        corrected <= 1.5 * true_model.max(0.05),
        "corrected {corrected:.3}° vs true model {true_model:.3}°"
    );
    assert!(
        corrected < raw / 3.0,
        "corrected {corrected:.3}° vs raw {raw:.3}°"
    );
}

#[test]
fn run_names_the_file_line_and_column_of_a_bad_cell() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.csv");
    std::fs::write(
        &path,
        "id,gx,gy,gz,bx,by,bz\nA,0,0,1,20000,0,40000\nB,0,zero,1,20000,0,40000\n",
    )
    .unwrap();
    match msa::run(&path, &request(50_000.0, 60.0)) {
        Err(MsaRunError::Csv(e)) => {
            assert_eq!(e.location.file, path);
            assert_eq!(e.location.line, Some(3));
            assert_eq!(e.location.column, Some(Column::Named("gy".into())));
        }
        other => panic!("expected a located CSV error, got {other:?}"),
    }
}

#[test]
fn run_refuses_a_bad_request_before_reading() {
    // The file does not exist: the request is refused first, by its flag.
    let e = msa::run(
        std::path::Path::new("/nonexistent/stations.csv"),
        &MsaRequest {
            sigma_b: -1.0,
            ..request(50_000.0, 60.0)
        },
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "--sigma-b must be a positive finite number, got -1"
    );
}
