//! Puts memory.x on the linker path and turns the Table 1 truth (the fixture) into
//! Rust constants for the firmware's simulated front end, and into a coefficient
//! blob for its measurements.

use std::path::PathBuf;

#[derive(serde::Deserialize)]
struct Field {
    gravity: f64,
    b_total_nt: f64,
    dip_deg: f64,
}

/// The fixture's layout (`mwd-calib simulate --truth`): the field and the two
/// triads as `mwd_core` reads them.
#[derive(serde::Deserialize)]
#[allow(dead_code)]
struct Truth {
    probe_id: Option<String>,
    field: Field,
    accelerometer: mwd_core::TriadModel<f64>,
    magnetometer: mwd_core::TriadModel<f64>,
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
    let model = mwd_core::ProbeModel {
        accelerometer: t.accelerometer,
        magnetometer: t.magnetometer,
    };
    // The model's derived `Debug` is a Rust expression of the model (f64 `Debug`
    // round-trips exactly).
    let src = format!(
        "/// The Table 1 truth (fixtures/table1-truth.toml).\npub const TRUTH: ProbeModel<f64> = {model:?};\n/// Its field.\npub const FIELD: EarthField<f64> = EarthField {{ gravity: {:?}, b_total: {:?}, dip: {:?} }};\n",
        t.field.gravity, t.field.b_total_nt, t.field.dip_deg
    );
    std::fs::write(out.join("truth.rs"), src).unwrap_or_default();
    // The truth as a blob, made here on the host so the firmware image needs no
    // blob encoder (which would cost flash and link postcard's encoder).
    let blob = mwd_core::blob::Calibration::new("table1-truth", 0, model)
        .and_then(|c| c.to_bytes())
        .unwrap_or_else(|e| panic!("{path}: {e}"));
    std::fs::write(out.join("truth.blob"), &blob).unwrap_or_default();
    // The probe's FIR, designed here with mwd-core's designer (the image carries
    // no designer): the paper's design at the probe's rate, as f32 taps (f32
    // `Debug` round-trips exactly, so these are the bits a runtime design gives).
    let plan = mwd_core::filter::FirSpec::paper_example(SAMPLE_RATE_HZ)
        .plan()
        .unwrap_or_else(|e| panic!("FIR design: {e}"));
    let mut taps = vec![0.0_f32; plan.taps];
    let taps = plan
        .taps_into(&mut taps)
        .unwrap_or_else(|e| panic!("FIR design: {e}"));
    let src = format!(
        "/// The probe's sample rate, Hz.\npub const SAMPLE_RATE_HZ: f64 = {SAMPLE_RATE_HZ:?};\n/// The paper's FIR at that rate, designed by build.rs ({} taps).\npub const FIR_TAPS: [f32; {}] = {taps:?};\n",
        taps.len(),
        taps.len()
    );
    std::fs::write(out.join("fir.rs"), src).unwrap_or_default();
    // The anti-alias decimator from the ADC's rate to the probe's, designed the
    // same way (mwd-core's Kaiser designer), as f32 taps per stage.
    let plan = mwd_core::filter::DecimatorSpec::probe(ADC_RATE_HZ)
        .plan()
        .unwrap_or_else(|e| panic!("decimator design: {e}"));
    let coefficients: mwd_core::filter::DecimatorCoefficients<f32, 2048> = plan
        .coefficients()
        .unwrap_or_else(|e| panic!("decimator design: {e}"));
    let mut src = format!(
        "/// The ADC's data rate, SPS (DRDY pulses per second).\npub const ADC_RATE_HZ: f64 = {ADC_RATE_HZ:?};\n/// Polyphase slots of all decimator stages.\npub const DECIMATOR_TAPS: usize = {};\n/// Partial sums per channel.\npub const DECIMATOR_ACCUMULATORS: usize = {};\n",
        coefficients.slots(),
        coefficients.accumulators()
    );
    let mut stages = String::new();
    for i in 0..coefficients.stages() {
        let Some((m, n)) = coefficients.stage(i) else {
            continue;
        };
        let taps: Vec<f32> = (0..n).filter_map(|k| coefficients.tap(i, k)).collect();
        src += &format!(
            "/// Decimator stage {i}: {n} taps, decimating by {m}.\npub const DECIMATOR_STAGE_{i}: [f32; {n}] = {taps:?};\n"
        );
        stages += &format!("({m}, &DECIMATOR_STAGE_{i}), ");
    }
    src += &format!(
        "/// The decimator's stages, ADC side first: (factor, taps).\npub const DECIMATOR_STAGES: [(usize, &[f32]); {}] = [{stages}];\n",
        coefficients.stages()
    );
    std::fs::write(out.join("decimator.rs"), src).unwrap_or_default();
}

/// The ADC's data rate: 50 conversions per 20 Hz sample (an ADS131M06 at OSR
/// 4096 on an 8.192 MHz clock).
const ADC_RATE_HZ: f64 = 1000.0;

/// The probe's sampling rate (one sample per 50 ms).
const SAMPLE_RATE_HZ: f64 = 20.0;
