//! Shot sets from a sensor-error truth (`mwd-calib simulate-shots`), so the field
//! calibration can be tried and tested against a known answer: independent
//! pointing directions spread over the sphere, and roll runs at fixed pointing
//! directions, each shot one noisy reading. The true orientations are kept.

use super::Shot;
use crate::sim::stand_run::NoiseKind;
use crate::sim::truth::Truth;
use mwd_core::{ideal_vectors, wrap_degrees, EarthField, Orientation, ProbeCorrection, Vec3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::fmt::Write as _;

/// Most shots one simulation makes.
pub const MAX_SHOTS: usize = 1_000_000;

/// What shots to simulate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShotDesign {
    /// Independent pointing directions (one shot each).
    pub directions: usize,
    /// Roll runs.
    pub roll_runs: usize,
    /// Shots per roll run, evenly rolled through a full turn.
    pub shots_per_run: usize,
    /// Accelerometer noise per shot and axis, g (1σ).
    pub accel_noise_g: f64,
    /// Magnetometer noise per shot and axis, nT (1σ).
    pub mag_noise_nt: f64,
    /// Random seed: the same seed gives the same shots.
    pub seed: u64,
}

impl Default for ShotDesign {
    fn default() -> Self {
        Self {
            directions: 8,
            roll_runs: 2,
            shots_per_run: 8,
            accel_noise_g: 1e-4,
            mag_noise_nt: 20.0,
            seed: 1,
        }
    }
}

/// Why shots cannot be simulated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ShotSimError {
    /// A noise level is negative or not finite.
    #[error("{kind} must be a finite number ≥ 0, got {value}")]
    Noise {
        /// Which.
        kind: NoiseKind,
        /// The value.
        value: f64,
    },
    /// No shots, or more than [`MAX_SHOTS`].
    #[error("the design makes {0} shots: it must make 1…{MAX_SHOTS}")]
    Count(usize),
    /// Roll runs without shots.
    #[error("roll runs need at least 1 shot each")]
    EmptyRuns,
    /// The truth's sensor cannot produce a reading there.
    #[error("the truth's linearization cannot produce a reading at shot {0}")]
    NoReading(String),
}

/// A simulated shot and where the tool really pointed.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulatedShot {
    /// The shot as a file would hold it.
    pub shot: Shot,
    /// The true orientation.
    pub orientation: Orientation<f64>,
}

/// The design's orientations: `(id, run, orientation)`. Independent directions
/// are spread evenly in cos(inclination) (a Fibonacci sphere) with golden-angle
/// azimuths and toolfaces 101° apart; roll run `r` of `R` points at inclination
/// 70…110° and azimuth 40° + 110°·r, rolled in equal steps through a full turn.
pub fn orientations(d: &ShotDesign) -> Vec<(String, Option<String>, Orientation<f64>)> {
    let mut v = Vec::new();
    let n = d.directions as f64;
    for k in 0..d.directions {
        let kf = k as f64;
        let cos_i = 1.0 - (2.0 * kf + 1.0) / n;
        v.push((
            format!("S{:02}", k + 1),
            None,
            Orientation {
                inclination: cos_i.clamp(-1.0, 1.0).acos().to_degrees(),
                azimuth: wrap_degrees(15.0 + 137.507_764 * kf),
                toolface: wrap_degrees(40.0 + 101.0 * kf),
            },
        ));
    }
    for r in 0..d.roll_runs {
        let rf = r as f64;
        let inclination = if d.roll_runs > 1 {
            70.0 + 40.0 * rf / (d.roll_runs - 1) as f64
        } else {
            90.0
        };
        for j in 0..d.shots_per_run {
            v.push((
                format!("R{}-{:02}", r + 1, j + 1),
                Some(format!("R{}", r + 1)),
                Orientation {
                    inclination,
                    azimuth: wrap_degrees(40.0 + 110.0 * rf),
                    toolface: wrap_degrees(
                        20.0 + 7.0 * rf + 360.0 * j as f64 / d.shots_per_run as f64,
                    ),
                },
            ));
        }
    }
    v
}

/// Simulates the design's shots through `truth`; the same seed gives the same shots.
pub fn simulate(truth: &Truth, d: &ShotDesign) -> Result<Vec<SimulatedShot>, ShotSimError> {
    let normal = |kind: NoiseKind, value: f64| {
        Normal::new(0.0, value)
            .ok()
            .filter(|_| value.is_finite() && value >= 0.0)
            .ok_or(ShotSimError::Noise { kind, value })
    };
    let na = normal(NoiseKind::Accelerometer, d.accel_noise_g)?;
    let nm = normal(NoiseKind::Magnetometer, d.mag_noise_nt)?;
    if d.roll_runs > 0 && d.shots_per_run == 0 {
        return Err(ShotSimError::EmptyRuns);
    }
    let count = d
        .roll_runs
        .checked_mul(d.shots_per_run)
        .and_then(|r| r.checked_add(d.directions))
        .unwrap_or(usize::MAX);
    if count == 0 || count > MAX_SHOTS {
        return Err(ShotSimError::Count(count));
    }
    let probe = ProbeCorrection::new(&truth.model());
    let field = EarthField {
        gravity: truth.field.gravity,
        b_total: truth.field.b_total_nt,
        dip: truth.field.dip_deg,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(d.seed);
    let mut out = Vec::with_capacity(count);
    for (id, run, o) in orientations(d) {
        let (g, b) = ideal_vectors(o, field);
        let mut a = || na.sample(&mut rng);
        let g = g + Vec3::new(a(), a(), a());
        let mut m = || nm.sample(&mut rng);
        let b = b + Vec3::new(m(), m(), m());
        let (g_raw, b_raw) = probe
            .sense(g, b)
            .ok_or_else(|| ShotSimError::NoReading(id.clone()))?;
        out.push(SimulatedShot {
            shot: Shot {
                id: Some(id),
                run,
                g_raw,
                b_raw,
                temp: None,
                line: None,
            },
            orientation: o,
        });
    }
    Ok(out)
}

/// The shots CSV (`id,run,gx,gy,gz,bx,by,bz`), comment and metadata lines first;
/// `with_reference` writes the truth's field as `# field_total_nt` and `# dip_deg`.
pub fn to_csv(
    truth: &Truth,
    shots: &[SimulatedShot],
    notes: &[String],
    with_reference: bool,
) -> String {
    let mut s = if with_reference {
        crate::sim::stand_run::stand_csv_head(notes, truth.probe_id.as_deref(), &truth.field)
    } else {
        let mut s = String::new();
        for n in notes {
            let _ = writeln!(s, "# {n}");
        }
        if let Some(id) = &truth.probe_id {
            let _ = writeln!(s, "# probe = {id}");
        }
        s
    };
    s.push_str("id,run,gx,gy,gz,bx,by,bz\n");
    for x in shots {
        let (g, b) = (x.shot.g_raw, x.shot.b_raw);
        let _ = writeln!(
            s,
            "{},{},{:e},{:e},{:e},{:e},{:e},{:e}",
            x.shot.id.as_deref().unwrap_or(""),
            x.shot.run.as_deref().unwrap_or(""),
            g.x,
            g.y,
            g.z,
            b.x,
            b.y,
            b.z
        );
    }
    s
}
