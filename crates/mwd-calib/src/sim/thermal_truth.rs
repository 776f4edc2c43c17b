//! A sensor-error truth that drifts with temperature, and multi-plateau stand runs
//! simulated from it (`mwd-calib simulate --temps 0,50,100,150`).
//!
//! The file is a plain truth (see [`crate::sim::truth`]) whose `[accelerometer]` and
//! `[magnetometer]` tables give each parameter's value at the middle of the range
//! (τ = 0), plus a `[drift]` table: the range and, per triad, the coefficients of
//! τ, τ², τ³ (`τ = (T − T_mid) / T_half`, DESIGN.md "Temperature"). Every drift key
//! is optional (no drift):
//!
//! ```toml
//! [drift]
//! min_c = 0.0
//! max_c = 150.0
//!
//! [drift.accelerometer]
//! # per axis x, y, z: [a1, a2(, a3)] of c_k(τ) = c_k + a1·τ + a2·τ² + a3·τ³
//! c0 = [[0.0005, 0.0010], [-0.0008, 0.0006], [0.0004, -0.0007]]   # g
//! c1 = [[0.0003, 0.0002], [-0.0002, 0.0004], [0.0004, -0.0001]]   # g
//! # each a list [a1, a2(, a3)]
//! w_xy = [0.0001, -0.00005]
//! alpha_deg = [0.04, 0.03]
//!
//! [drift.magnetometer]
//! c0 = [[150.0, 100.0], [-120.0, 80.0], [100.0, -90.0]]          # nT
//! ```
//!
//! Keys per triad: `c0`…`c3` (three lists, x y z), `w_xy`, `w_xz`, `w_yz`,
//! `alpha_deg`, `beta_deg`, `gamma_deg`; each list has at most three numbers.

use crate::read::input::Location;
use crate::sim::drift::{self, DriftTable, TriadDrift};
use crate::sim::stand_run::{DesignedPosition, Noise, NoiseKind, SimulateError};
use crate::sim::truth::{Truth, TruthError, TruthField};
use mwd_core::blob::Sensor;
use mwd_core::thermal::{ThermalProbeModel, ThermalTriadModel, MAX_DRIFT_DEGREE};
use mwd_core::{
    ideal_vectors, EarthField, ModelField, Orientation, ProbeCorrection, RangeError,
    TemperatureRange, TriadModel, Vec3,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::Deserialize;
use std::fmt::Write as _;
use std::path::Path;

/// Why a drifting truth cannot be used; every variant says where.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ThermalTruthError {
    /// What a plain truth can get wrong (reading, syntax, base model, field).
    #[error(transparent)]
    Truth(#[from] TruthError),
    /// The `[drift]` range is unusable.
    #[error("{at}: drift: min_c, max_c: {source}")]
    Range {
        /// The file.
        at: Location,
        /// Why.
        source: RangeError,
    },
    /// A drift list has more than three terms (τ, τ², τ³).
    #[error("{at}: drift.{sensor}.{key}: at most {MAX_DRIFT_DEGREE} coefficients (τ, τ², τ³), got {len}")]
    TooManyTerms {
        /// The file.
        at: Location,
        /// The triad.
        sensor: Sensor,
        /// The key (`c0.y`, `alpha_deg`, …).
        key: String,
        /// How many were given.
        len: usize,
    },
    /// The model is unusable somewhere in the range.
    #[error("{at}: {sensor}: invalid {field} at {temp_c} °C")]
    InvalidModel {
        /// The file.
        at: Location,
        /// The triad.
        sensor: Sensor,
        /// The offending field.
        field: ModelField,
        /// Where, °C.
        temp_c: f64,
    },
}

/// The file as written: a plain truth plus `[drift]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct ThermalTruthFile {
    #[serde(default)]
    probe_id: Option<String>,
    field: TruthField,
    accelerometer: TriadModel<f64>,
    magnetometer: TriadModel<f64>,
    #[serde(default)]
    drift: Option<DriftTable>,
}

/// A sensor-error truth whose parameters drift with temperature.
#[derive(Debug, Clone, PartialEq)]
pub struct ThermalTruth {
    /// Probe id written into the stand file.
    pub probe_id: Option<String>,
    /// The field.
    pub field: TruthField,
    /// The errors as their ideal correction, over temperature.
    pub model: ThermalProbeModel<f64>,
    /// Whether the file had a `[drift]` table (a plain truth has none and is
    /// constant over a nominal range).
    pub drifts: bool,
}

/// `base` drifting as `drift` says, the error placed in the file and triad.
fn drifting(
    base: &TriadModel<f64>,
    drift: &TriadDrift,
    at: &Path,
    sensor: Sensor,
) -> Result<ThermalTriadModel<f64>, ThermalTruthError> {
    drift::drifting(base, drift).map_err(|e| ThermalTruthError::TooManyTerms {
        at: Location::file(at),
        sensor,
        key: e.key,
        len: e.len,
    })
}

impl ThermalTruth {
    /// The nominal range a truth without `[drift]` gets (it is constant anyway).
    pub const NOMINAL_RANGE_C: (f64, f64) = (0.0, 150.0);

    /// Reads a (possibly drifting) truth from a TOML or JSON file, checking it over
    /// its whole range.
    pub fn read(path: &Path) -> Result<Self, ThermalTruthError> {
        let text = crate::sim::truth::read_bounded(path)?;
        let file: ThermalTruthFile = crate::sim::truth::parse(path, &text)?;
        Self::from_file(file, path)
    }

    fn from_file(file: ThermalTruthFile, path: &Path) -> Result<Self, ThermalTruthError> {
        let f = file.field;
        if !(f.gravity > 0.0 && f.b_total_nt > 0.0 && (-90.0..=90.0).contains(&f.dip_deg)) {
            return Err(TruthError::InvalidField {
                at: Location::file(path),
            }
            .into());
        }
        let (lo, hi) = file
            .drift
            .as_ref()
            .map_or(Self::NOMINAL_RANGE_C, |d| (d.min_c, d.max_c));
        let range = TemperatureRange::new(lo, hi).map_err(|source| ThermalTruthError::Range {
            at: Location::file(path),
            source,
        })?;
        let none = TriadDrift::default();
        let (da, dm) = file
            .drift
            .as_ref()
            .map_or((&none, &none), |d| (&d.accelerometer, &d.magnetometer));
        let model = ThermalProbeModel {
            range,
            accelerometer: drifting(&file.accelerometer, da, path, Sensor::Accelerometer)?,
            magnetometer: drifting(&file.magnetometer, dm, path, Sensor::Magnetometer)?,
        };
        if let Some(fault) = model.invalid_field() {
            return Err(ThermalTruthError::InvalidModel {
                at: Location::file(path),
                sensor: fault.sensor,
                field: fault.field,
                temp_c: fault.temp,
            });
        }
        Ok(Self {
            probe_id: file.probe_id,
            field: file.field,
            model,
            drifts: file.drift.is_some(),
        })
    }

    /// The sensor's errors at `temp_c`, its polynomials evaluated without clamping:
    /// the truth describes a physical sensor, whose drift does not stop at the
    /// range's ends (a jittered sample of the coldest plateau may lie just below
    /// it). Clamping is for a fitted model, which must not extrapolate.
    pub fn physical_at(&self, temp_c: f64) -> mwd_core::ProbeModel<f64> {
        let tau = self.model.range.tau_unclamped(temp_c);
        mwd_core::ProbeModel {
            accelerometer: self.model.accelerometer.at_tau(tau),
            magnetometer: self.model.magnetometer.at_tau(tau),
        }
    }

    /// The plain truth at `temp_c` (clamped to the range).
    pub fn at(&self, temp_c: f64) -> Truth {
        let (m, _) = self.model.at(temp_c);
        Truth {
            probe_id: self.probe_id.clone(),
            field: self.field,
            accelerometer: m.accelerometer,
            magnetometer: m.magnetometer,
        }
    }
}

/// Why a multi-plateau run cannot be simulated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ThermalSimulateError {
    /// What a single-temperature simulation can get wrong.
    #[error(transparent)]
    Simulate(#[from] SimulateError),
    /// No plateau temperature given.
    #[error("no plateau temperatures given")]
    NoTemperatures,
    /// A plateau outside the truth's range (the truth would be clamped there).
    #[error("plateau {temp_c} °C is outside the truth's drift range {min_c}…{max_c} °C")]
    OutsideRange {
        /// The plateau, °C.
        temp_c: f64,
        /// The range, °C.
        min_c: f64,
        /// The range, °C.
        max_c: f64,
    },
    /// The jitter is negative or not finite.
    #[error("the temperature jitter must be a finite number ≥ 0 °C, got {0}")]
    Jitter(f64),
}

/// One simulated position of a multi-plateau run.
#[derive(Debug, Clone)]
pub struct ThermalSimulatedPosition {
    /// The design, its id suffixed by the plateau (`P01@50C`).
    pub position: DesignedPosition,
    /// The plateau's nominal temperature, °C.
    pub plateau_c: f64,
    /// Where the probe really was.
    pub actual: Orientation<f64>,
    /// Raw `(G, B)` samples and the probe's temperature reading at each, °C.
    pub samples: Vec<(Vec3<f64>, Vec3<f64>, f64)>,
}

fn normal(kind: NoiseKind, value: f64) -> Result<Normal<f64>, SimulateError> {
    Normal::new(0.0, value)
        .ok()
        .filter(|_| value.is_finite() && value >= 0.0)
        .ok_or(SimulateError::Noise { kind, value })
}

/// The design tumbled once per plateau: each sample's temperature is the plateau's
/// plus Gaussian `jitter_c` (1σ), and its raw reading is the truth evaluated at that
/// temperature ([`ThermalTruth::physical_at`], not clamped). Same seed, same run.
pub fn simulate_plateaus(
    truth: &ThermalTruth,
    design: &[DesignedPosition],
    noise: Noise,
    samples: usize,
    temps_c: &[f64],
    jitter_c: f64,
    seed: u64,
) -> Result<Vec<ThermalSimulatedPosition>, ThermalSimulateError> {
    let accel = normal(NoiseKind::Accelerometer, noise.accel_g)?;
    let mag = normal(NoiseKind::Magnetometer, noise.mag_nt)?;
    let dial = normal(NoiseKind::Dial, noise.dial_deg)?;
    let jitter = Normal::new(0.0, jitter_c)
        .ok()
        .filter(|_| jitter_c.is_finite() && jitter_c >= 0.0)
        .ok_or(ThermalSimulateError::Jitter(jitter_c))?;
    if samples == 0 {
        return Err(SimulateError::NoSamples.into());
    }
    if temps_c.is_empty() {
        return Err(ThermalSimulateError::NoTemperatures);
    }
    let range = truth.model.range;
    if let Some(t) = temps_c
        .iter()
        .find(|t| !(range.min()..=range.max()).contains(*t))
    {
        return Err(ThermalSimulateError::OutsideRange {
            temp_c: *t,
            min_c: range.min(),
            max_c: range.max(),
        });
    }
    let field = EarthField {
        gravity: truth.field.gravity,
        b_total: truth.field.b_total_nt,
        dip: truth.field.dip_deg,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(design.len() * temps_c.len());
    for &plateau in temps_c {
        for p in design {
            let mut inc = p.inc + dial.sample(&mut rng);
            let mut hs = p.hs + dial.sample(&mut rng);
            let azi = p.azi + dial.sample(&mut rng);
            if inc < 0.0 {
                inc = -inc;
                hs += 180.0;
            } else if inc > 180.0 {
                inc = 360.0 - inc;
                hs += 180.0;
            }
            let actual = Orientation {
                inclination: inc,
                azimuth: azi,
                toolface: hs,
            };
            let (g, b) = ideal_vectors(actual, field);
            let mut s = Vec::with_capacity(samples);
            for _ in 0..samples {
                let temp = plateau + jitter.sample(&mut rng);
                let probe = ProbeCorrection::new(&truth.physical_at(temp));
                let gn = g + Vec3::new(
                    accel.sample(&mut rng),
                    accel.sample(&mut rng),
                    accel.sample(&mut rng),
                );
                let bn = b + Vec3::new(
                    mag.sample(&mut rng),
                    mag.sample(&mut rng),
                    mag.sample(&mut rng),
                );
                let (gr, br) = probe
                    .sense(gn, bn)
                    .ok_or_else(|| SimulateError::NoReading {
                        position: p.id.clone(),
                    })?;
                s.push((gr, br, temp));
            }
            let mut position = p.clone();
            position.id = format!("{}@{plateau}C", p.id);
            out.push(ThermalSimulatedPosition {
                position,
                plateau_c: plateau,
                actual,
                samples: s,
            });
        }
    }
    Ok(out)
}

/// The simulated run as a stand CSV with a `temp` column, metadata first.
pub fn to_thermal_stand_csv(
    truth: &ThermalTruth,
    sim: &[ThermalSimulatedPosition],
    header_notes: &[String],
) -> String {
    let mut s = crate::sim::stand_run::stand_csv_head(
        header_notes,
        truth.probe_id.as_deref(),
        &truth.field,
    );
    let _ = writeln!(s, "pos,inc,azi,hs,gx,gy,gz,bx,by,bz,temp");
    for p in sim {
        for (g, b, t) in &p.samples {
            let d = &p.position;
            let _ = writeln!(
                s,
                "{},{},{},{},{:e},{:e},{:e},{:e},{:e},{:e},{:.3}",
                d.id, d.inc, d.azi, d.hs, g.x, g.y, g.z, b.x, b.y, b.z, t
            );
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    const TRUTH: &str = r#"
probe_id = "HOT-1"
[field]
b_total_nt = 50000.0
dip_deg = 60.0

[accelerometer]
axes = [
  { full_scale = 1.0, coefficients = [0.01, 1.0, 0.0, 0.0] },
  { full_scale = 1.0, coefficients = [0.0, 1.0, 0.0, 0.0] },
  { full_scale = 1.0, coefficients = [0.0, 1.0, 0.0, 0.0] },
]
non_orthogonality = { w_xy = 0.0, w_xz = 0.0, w_yz = 0.0 }
misalignment = { alpha_deg = 0.5, beta_deg = 0.0, gamma_deg = 0.0 }

[magnetometer]
axes = [
  { full_scale = 1.0, coefficients = [0.0, 1.0, 0.0, 0.0] },
  { full_scale = 1.0, coefficients = [0.0, 1.0, 0.0, 0.0] },
  { full_scale = 1.0, coefficients = [0.0, 1.0, 0.0, 0.0] },
]
non_orthogonality = { w_xy = 0.0, w_xz = 0.0, w_yz = 0.0 }
misalignment = { alpha_deg = 0.0, beta_deg = 0.0, gamma_deg = 0.0 }

[drift]
min_c = 0.0
max_c = 100.0

[drift.accelerometer]
c0 = [[0.002, -0.001], [], []]
alpha_deg = [0.1]
"#;

    fn write(text: &str) -> (tempdir::Dir, std::path::PathBuf) {
        let d = tempdir::Dir::new();
        let p = d.0.join("truth.toml");
        std::fs::write(&p, text).unwrap();
        (d, p)
    }

    /// A throwaway directory (no tempfile dependency in this crate).
    mod tempdir {
        pub struct Dir(pub std::path::PathBuf);
        impl Dir {
            pub fn new() -> Self {
                use std::sync::atomic::{AtomicU32, Ordering};
                static N: AtomicU32 = AtomicU32::new(0);
                let p = std::env::temp_dir().join(format!(
                    "mwd-thermal-truth-{}-{}",
                    std::process::id(),
                    N.fetch_add(1, Ordering::Relaxed)
                ));
                std::fs::create_dir_all(&p).unwrap();
                Self(p)
            }
        }
        impl Drop for Dir {
            fn drop(&mut self) {
                let _ = std::fs::remove_dir_all(&self.0);
            }
        }
    }

    #[test]
    fn drift_terms_add_to_the_base_values() {
        let (_d, p) = write(TRUTH);
        let t = ThermalTruth::read(&p).unwrap();
        assert!(t.drifts);
        // 75 °C of 0…100: τ = 0.5, x bias 0.01 + 0.002·0.5 − 0.001·0.25.
        let at = t.at(75.0);
        let bias = at.accelerometer.axes[0].coefficients[0];
        assert!((bias - (0.01 + 0.001 - 0.000_25)).abs() < 1e-15, "{bias}");
        assert!((at.accelerometer.misalignment.alpha - 0.55).abs() < 1e-15);
        assert_eq!(at.magnetometer, t.at(0.0).magnetometer);
    }

    #[test]
    fn bad_drift_is_refused_with_its_key() {
        let (_d, p) = write(&TRUTH.replace("alpha_deg = [0.1]", "alpha_deg = [0.1, 0, 0, 0]"));
        let e = ThermalTruth::read(&p).unwrap_err();
        assert!(
            matches!(&e, ThermalTruthError::TooManyTerms { key, len: 4, .. } if key == "alpha_deg"),
            "{e}"
        );
        let (_d, p) = write(&TRUTH.replace("max_c = 100.0", "max_c = -1.0"));
        assert!(matches!(
            ThermalTruth::read(&p),
            Err(ThermalTruthError::Range {
                source: RangeError::Empty,
                ..
            })
        ));
        // The x scale 1 − 2·τ² goes flat inside the range.
        let (_d, p) = write(&TRUTH.replace(
            "c0 = [[0.002, -0.001], [], []]",
            "c1 = [[0.0, -2.0], [], []]",
        ));
        let e = ThermalTruth::read(&p).unwrap_err();
        assert!(
            matches!(
                e,
                ThermalTruthError::InvalidModel {
                    sensor: Sensor::Accelerometer,
                    ..
                }
            ),
            "{e}"
        );
        let (_d, p) = write(&TRUTH.replace("alpha_deg = [0.1]", "alfa = [0.1]"));
        assert!(ThermalTruth::read(&p)
            .unwrap_err()
            .to_string()
            .contains("alfa"));
    }

    #[test]
    fn plateaus_carry_their_temperature() {
        let (_d, p) = write(TRUTH);
        let t = ThermalTruth::read(&p).unwrap();
        let design = crate::sim::stand_run::named_design("table1").unwrap();
        let noise = Noise {
            accel_g: 0.0,
            mag_nt: 0.0,
            dial_deg: 0.0,
        };
        let sim = simulate_plateaus(&t, &design, noise, 3, &[0.0, 100.0], 0.2, 7).unwrap();
        assert_eq!(sim.len(), 16);
        assert_eq!(sim[8].position.id, "T1@100C");
        for pos in &sim {
            for (g, _, temp) in &pos.samples {
                assert!((temp - pos.plateau_c).abs() < 1.5, "{temp}");
                // Noiseless: the truth at the sample's temperature corrects it exactly.
                let c = ProbeCorrection::new(&t.physical_at(*temp));
                let (want, _) = ideal_vectors(
                    pos.actual,
                    EarthField {
                        gravity: 1.0,
                        b_total: 50_000.0,
                        dip: 60.0,
                    },
                );
                assert!((c.accelerometer.correct(*g) - want).norm() < 1e-12);
            }
        }
        assert!(matches!(
            simulate_plateaus(&t, &design, noise, 3, &[150.0], 0.2, 7),
            Err(ThermalSimulateError::OutsideRange { .. })
        ));
        let csv = to_thermal_stand_csv(&t, &sim, &[]);
        assert!(csv.contains("pos,inc,azi,hs,gx,gy,gz,bx,by,bz,temp\n"));
    }
}
