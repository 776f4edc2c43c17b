//! Puts the board's memory map on the linker path as memory.x and turns the drifting truth (the fixture
//! `fixtures/thermal-truth.toml`) into Rust constants for the firmware's simulated
//! front end, and into a temperature-model blob for its measurements; the probe's
//! serial and its oven's temperature at boot come from the build environment.

use std::path::PathBuf;

#[derive(serde::Deserialize)]
struct Field {
    gravity: f64,
    b_total_nt: f64,
    dip_deg: f64,
}

/// The truth file's `[drift]` table and the drifting model it makes: the file
/// `mwd-calib` reads the same fixture with.
#[path = "../mwd-calib/src/sim/drift.rs"]
#[allow(dead_code)]
mod drift;
use drift::DriftTable as Drift;

/// The fixture's layout (`mwd-calib simulate --truth`): the field, the two triads
/// at mid-range as `mwd_core` reads them, and their drift.
#[derive(serde::Deserialize)]
#[allow(dead_code)]
struct Truth {
    probe_id: Option<String>,
    field: Field,
    accelerometer: mwd_core::TriadModel<f64>,
    magnetometer: mwd_core::TriadModel<f64>,
    drift: Drift,
}

fn drifting(
    base: &mwd_core::TriadModel<f64>,
    d: &drift::TriadDrift,
) -> mwd_core::ThermalTriadModel<f64> {
    drift::drifting(base, d)
        .unwrap_or_else(|e| panic!("drift.{}: at most τ, τ², τ³ (got {})", e.key, e.len))
}

fn main() {
    let out = PathBuf::from(std::env::var("OUT_DIR").unwrap_or_default());
    // The board's memory map (one per board feature) as the linker's memory.x.
    let memory = if std::env::var_os("CARGO_FEATURE_STM32F4_FAMILY").is_some() {
        "memory-stm32f405.x"
    } else {
        "memory-mps2-an386.x"
    };
    std::fs::copy(memory, out.join("memory.x")).unwrap_or_else(|e| panic!("{memory}: {e}"));
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed={memory}");
    let path = "../../fixtures/thermal-truth.toml";
    println!("cargo:rerun-if-changed={path}");
    println!("cargo:rerun-if-changed=../mwd-calib/src/sim/drift.rs");
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let t: Truth = toml::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"));
    let range = mwd_core::TemperatureRange::new(t.drift.min_c, t.drift.max_c)
        .unwrap_or_else(|e| panic!("{path}: drift: {e}"));
    let model = mwd_core::ThermalProbeModel {
        range,
        accelerometer: drifting(&t.accelerometer, &t.drift.accelerometer),
        magnetometer: drifting(&t.magnetometer, &t.drift.magnetometer),
    };
    if let Some(f) = model.invalid_field() {
        panic!("{path}: {f}");
    }
    // The probe's identity and its oven at boot, from the build environment.
    println!("cargo:rerun-if-env-changed=MWD_PROBE_SERIAL");
    println!("cargo:rerun-if-env-changed=MWD_PROBE_TEMP_C");
    println!("cargo:rerun-if-env-changed=MWD_PROBE_TRUSTED_KEY");
    let trusted_key = std::env::var("MWD_PROBE_TRUSTED_KEY")
        .ok()
        .filter(|v| !v.is_empty())
        .map(|v| {
            let key = trusted_key(&v);
            (key, mwd_core::blob::signature::key_id(&key))
        });
    let serial = std::env::var("MWD_PROBE_SERIAL").unwrap_or_else(|_| "QEMU-1".into());
    assert!(serial.len() <= 32, "MWD_PROBE_SERIAL: at most 32 bytes");
    let temp: f64 = std::env::var("MWD_PROBE_TEMP_C")
        .unwrap_or_else(|_| "25".into())
        .parse()
        .unwrap_or_else(|e| panic!("MWD_PROBE_TEMP_C: {e}"));
    mwd_probe::sim::TemperatureProfile::constant(temp)
        .unwrap_or_else(|e| panic!("MWD_PROBE_TEMP_C: {e}"));
    // The model's derived `Debug` is a Rust expression of each triad (f64 `Debug`
    // round-trips exactly); the range goes through its `const` constructor.
    let src = format!(
        "/// The drifting truth (fixtures/thermal-truth.toml).\n\
         pub static TRUTH: ThermalProbeModel<f64> = ThermalProbeModel {{ range: match TemperatureRange::<f64>::new_const({:?}, {:?}) {{ Some(r) => r, None => panic!(\"the truth's range\") }}, accelerometer: {:?}, magnetometer: {:?} }};\n\
         /// Its field.\npub const FIELD: EarthField<f64> = EarthField {{ gravity: {:?}, b_total: {:?}, dip: {:?} }};\n\
         /// The probe's serial (MWD_PROBE_SERIAL at build time).\npub const SERIAL: &str = {serial:?};\n\
         /// The oven's temperature at boot, °C (MWD_PROBE_TEMP_C at build time).\npub const BOOT_TEMPERATURE_C: f64 = {temp:?};\n\
         /// The shop's public key the probe trusts and its key id (MWD_PROBE_TRUSTED_KEY at build time, checked there; None: unkeyed).\npub const TRUSTED_KEY: Option<([u8; 32], [u8; 8])> = {trusted_key:?};\n",
        range.min(),
        range.max(),
        model.accelerometer,
        model.magnetometer,
        t.field.gravity,
        t.field.b_total_nt,
        t.field.dip_deg
    );
    std::fs::write(out.join("truth.rs"), src).unwrap_or_default();
    // The truth as the probe's own temperature-model blob (for raw readings in the
    // simulated front end's counts), made here on the host so the image needs no
    // blob encoder.
    let mut counts = model;
    for a in &mut counts.accelerometer.axes {
        a.full_scale *= mwd_probe::sim::COUNTS_PER_G;
    }
    for a in &mut counts.magnetometer.axes {
        a.full_scale *= mwd_probe::sim::COUNTS_PER_NT;
    }
    let blob = mwd_core::blob::Calibration::thermal(&serial, 0, &counts)
        .and_then(|c| c.to_bytes())
        .unwrap_or_else(|e| panic!("{path}: {e}"));
    std::fs::write(out.join("truth.blob"), &blob).unwrap_or_default();
    // The same truth frozen at the boot temperature (a single-temperature blob),
    // for the harness's comparison of a sample without temperature compensation.
    let (at_boot, _) = counts.at(temp);
    let constant = mwd_core::blob::Calibration::new(&serial, 0, at_boot)
        .and_then(|c| c.to_bytes())
        .unwrap_or_else(|e| panic!("{path}: {e}"));
    std::fs::write(out.join("truth-constant.blob"), &constant).unwrap_or_default();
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

/// The trusted key from MWD_PROBE_TRUSTED_KEY: 64 hex digits, or the path of a
/// SubjectPublicKeyInfo PEM Ed25519 public key (`mwd-calib key generate --public`),
/// relative to this crate. Checked as the host checks a key (a curve point, not of
/// small order); a bad value stops the build naming it.
fn trusted_key(value: &str) -> [u8; 32] {
    let fail = |why: &str| -> ! { panic!("MWD_PROBE_TRUSTED_KEY={value}: {why}") };
    let bytes: Vec<u8> = if value.len() == 64 && value.bytes().all(|b| b.is_ascii_hexdigit()) {
        (0..32)
            .map(|i| {
                u8::from_str_radix(&value[2 * i..2 * i + 2], 16).unwrap_or_else(|_| fail("not hex"))
            })
            .collect()
    } else {
        println!("cargo:rerun-if-changed={value}");
        let text = std::fs::read_to_string(value).unwrap_or_else(|e| {
            fail(&format!(
                "neither 64 hex digits nor a readable PEM file: {e}"
            ))
        });
        if !text.contains("-----BEGIN PUBLIC KEY-----") {
            fail("not a public key PEM (BEGIN PUBLIC KEY)");
        }
        let body: String = text
            .lines()
            .filter(|l| !l.starts_with("-----"))
            .collect::<String>()
            .chars()
            .filter(|c| !c.is_whitespace())
            .collect();
        let der = base64(&body).unwrap_or_else(|| fail("the PEM body is not base64"));
        // SubjectPublicKeyInfo of an Ed25519 key (RFC 8410): a fixed 12-byte
        // prefix, then the 32 key bytes.
        const PREFIX: [u8; 12] = [
            0x30, 0x2a, 0x30, 0x05, 0x06, 0x03, 0x2b, 0x65, 0x70, 0x03, 0x21, 0x00,
        ];
        if der.len() != 44 || der[..12] != PREFIX {
            fail("not an Ed25519 public key (SubjectPublicKeyInfo, RFC 8410)");
        }
        der[12..].to_vec()
    };
    let key: [u8; 32] = bytes.try_into().unwrap_or_else(|_| fail("not 32 bytes"));
    mwd_core::blob::signature::PublicKey::from_bytes(&key).unwrap_or_else(|e| fail(&e.to_string()));
    key
}

/// Standard base64 (with `=` padding), or None.
fn base64(text: &str) -> Option<Vec<u8>> {
    let value = |c: u8| match c {
        b'A'..=b'Z' => Some(c - b'A'),
        b'a'..=b'z' => Some(c - b'a' + 26),
        b'0'..=b'9' => Some(c - b'0' + 52),
        b'+' => Some(62),
        b'/' => Some(63),
        _ => None,
    };
    let t = text.trim_end_matches('=').as_bytes();
    let mut out = Vec::new();
    let (mut acc, mut bits) = (0u32, 0);
    for &c in t {
        acc = (acc << 6) | u32::from(value(c)?);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
        }
    }
    Some(out)
}

/// The ADC's data rate: 50 conversions per 20 Hz sample (an ADS131M06 at OSR
/// 4096 on an 8.192 MHz clock).
const ADC_RATE_HZ: f64 = 1000.0;

/// The probe's sampling rate (one sample per 50 ms).
const SAMPLE_RATE_HZ: f64 = 20.0;
