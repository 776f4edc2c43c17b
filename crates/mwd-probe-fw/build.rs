//! Puts memory.x on the linker path and turns the Table 1 truth (the fixture) into
//! Rust constants for the firmware's simulated front end.

use std::fmt::Write as _;
use std::path::PathBuf;

#[derive(serde::Deserialize)]
struct Axis {
    full_scale: f64,
    coefficients: [f64; 4],
}
#[derive(serde::Deserialize)]
struct NonOrth {
    w_xy: f64,
    w_xz: f64,
    w_yz: f64,
}
#[derive(serde::Deserialize)]
struct Mis {
    alpha_deg: f64,
    beta_deg: f64,
    gamma_deg: f64,
}
#[derive(serde::Deserialize)]
struct Triad {
    axes: [Axis; 3],
    non_orthogonality: NonOrth,
    misalignment: Mis,
}
#[derive(serde::Deserialize)]
struct Field {
    gravity: f64,
    b_total_nt: f64,
    dip_deg: f64,
}
#[derive(serde::Deserialize)]
#[allow(dead_code)]
struct Truth {
    probe_id: Option<String>,
    field: Field,
    accelerometer: Triad,
    magnetometer: Triad,
}

fn triad(t: &Triad) -> String {
    let mut s = String::from("TriadModel { axes: [");
    for a in &t.axes {
        let [c0, c1, c2, c3] = a.coefficients;
        let _ = write!(s, "AxisPolynomial {{ full_scale: {:?}, coefficients: [{c0:?}, {c1:?}, {c2:?}, {c3:?}] }},", a.full_scale);
    }
    let n = &t.non_orthogonality;
    let m = &t.misalignment;
    let _ = write!(
        s,
        "], non_orthogonality: NonOrthogonality {{ w_xy: {:?}, w_xz: {:?}, w_yz: {:?} }}, misalignment: Misalignment {{ alpha: {:?}, beta: {:?}, gamma: {:?} }} }}",
        n.w_xy, n.w_xz, n.w_yz, m.alpha_deg, m.beta_deg, m.gamma_deg
    );
    s
}

fn main() {
    let out = PathBuf::from(std::env::var("OUT_DIR").unwrap_or_default());
    std::fs::copy("memory.x", out.join("memory.x")).unwrap_or_default();
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    let path = "../../fixtures/table1-truth.toml";
    println!("cargo:rerun-if-changed={path}");
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let t: Truth = toml::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"));
    let src = format!(
        "/// The Table 1 truth (fixtures/table1-truth.toml).\npub const TRUTH: ProbeModel<f64> = ProbeModel {{ accelerometer: {}, magnetometer: {} }};\n/// Its field.\npub const FIELD: EarthField<f64> = EarthField {{ gravity: {:?}, b_total: {:?}, dip: {:?} }};\n",
        triad(&t.accelerometer),
        triad(&t.magnetometer),
        t.field.gravity,
        t.field.b_total_nt,
        t.field.dip_deg
    );
    std::fs::write(out.join("truth.rs"), src).unwrap_or_default();

    // The truth as a coefficient blob, made here on the host so the firmware image
    // needs no blob encoder (which would cost flash and link postcard's encoder).
    #[derive(serde::Deserialize)]
    struct Models {
        accelerometer: mwd_core::TriadModel<f64>,
        magnetometer: mwd_core::TriadModel<f64>,
    }
    let m: Models = toml::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"));
    let model = mwd_core::ProbeModel {
        accelerometer: m.accelerometer,
        magnetometer: m.magnetometer,
    };
    let blob = mwd_core::blob::Calibration::new("table1-truth", 0, model)
        .and_then(|c| c.to_bytes())
        .unwrap_or_else(|e| panic!("{path}: {e}"));
    std::fs::write(out.join("truth.blob"), &blob).unwrap_or_default();
}
