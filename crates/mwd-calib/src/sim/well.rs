//! A simulated downhole well for MSA: a build-and-turn path, a random toolface per
//! station, a magnetometer truth (bias, scale, drill-string axial interference)
//! and sensor noise. The true orientations are kept so tests can score azimuths
//! against the truth, not against the code.

use crate::msa::{Correction, MsaField, Station};
use mwd_core::{ideal_vectors, EarthField, Orientation, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::Serialize;
use std::fmt::Write as _;

/// What the well looks like and how the probe errs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WellSpec {
    /// Stations along the path.
    pub stations: usize,
    /// Measured depth between stations, m.
    pub spacing_m: f64,
    /// Inclination at the first and last station, degrees.
    pub inclination: (f64, f64),
    /// Azimuth at the first and last station, degrees.
    pub azimuth: (f64, f64),
    /// The Earth field.
    pub field: EarthField<f64>,
    /// Cross-axial magnetometer biases, nT.
    pub bias_xy: (f64, f64),
    /// Magnetometer z bias before interference, nT.
    pub bias_z: f64,
    /// Drill-string axial interference is drawn uniformly from this range, nT.
    pub axial_interference: (f64, f64),
    /// Magnetometer scale-factor errors.
    pub scale: Vec3<f64>,
    /// Accelerometer noise, g (1σ).
    pub accel_noise_g: f64,
    /// Magnetometer noise, nT (1σ).
    pub mag_noise_nt: f64,
    /// Random seed: the same seed gives the same well.
    pub seed: u64,
}

impl Default for WellSpec {
    fn default() -> Self {
        Self {
            stations: 60,
            spacing_m: 30.0,
            inclination: (0.0, 90.0),
            azimuth: (20.0, 110.0),
            field: EarthField::DAGANG,
            bias_xy: (100.0, -90.0),
            bias_z: 40.0,
            axial_interference: (300.0, 600.0),
            scale: Vec3::new(0.0015, -0.001, 0.002),
            accel_noise_g: 1e-4,
            mag_noise_nt: 20.0,
            seed: 1,
        }
    }
}

/// One simulated station with its truth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WellStation {
    /// Station number, from 1.
    pub id: usize,
    /// Measured depth, m.
    pub md: f64,
    /// True inclination, degrees.
    pub inclination: f64,
    /// True magnetic azimuth, degrees.
    pub azimuth: f64,
    /// True toolface, degrees.
    pub toolface: f64,
    /// Reading: gravity, g.
    pub g: Vec3<f64>,
    /// Reading: magnetometer, nT.
    pub b: Vec3<f64>,
}

/// A simulated well: stations and the magnetometer truth.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Well {
    /// The stations, in depth order.
    pub stations: Vec<WellStation>,
    /// The true correction (bias includes the axial interference).
    pub truth: Correction,
    /// The axial interference drawn, nT.
    pub axial_interference_nt: f64,
    /// The reference field.
    pub field: MsaField,
}

/// Why a well cannot be simulated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("well simulation: {0}")]
pub struct WellError(String);

/// Simulates the well described by `spec`.
pub fn simulate(spec: &WellSpec) -> Result<Well, WellError> {
    if spec.stations == 0 || spec.stations > 1_000_000 {
        return Err(WellError(format!(
            "stations must be within 1…1000000, got {}",
            spec.stations
        )));
    }
    let noise = |s: f64| Normal::new(0.0, s).map_err(|e| WellError(format!("noise {s}: {e}")));
    let (na, nm) = (noise(spec.accel_noise_g)?, noise(spec.mag_noise_nt)?);
    let (lo, hi) = spec.axial_interference;
    if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
        return Err(WellError(format!("axial interference range {lo}…{hi}")));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let axial = if hi > lo {
        rng.random_range(lo..hi)
    } else {
        lo
    };
    let truth = Correction {
        bias: Vec3::new(spec.bias_xy.0, spec.bias_xy.1, spec.bias_z + axial),
        scale: spec.scale,
    };
    let n = spec.stations;
    let mut stations = Vec::with_capacity(n);
    for k in 0..n {
        let u = if n > 1 {
            k as f64 / (n - 1) as f64
        } else {
            0.0
        };
        let o = Orientation {
            inclination: spec.inclination.0 + u * (spec.inclination.1 - spec.inclination.0),
            azimuth: spec.azimuth.0 + u * (spec.azimuth.1 - spec.azimuth.0),
            toolface: rng.random_range(0.0..360.0),
        };
        let (g, b) = ideal_vectors(o, spec.field);
        let mut v = || -> f64 { nm.sample(&mut rng) };
        let bn = Vec3::new(v(), v(), v());
        let meas = Vec3::new(
            b.x * (1.0 + truth.scale.x) + truth.bias.x,
            b.y * (1.0 + truth.scale.y) + truth.bias.y,
            b.z * (1.0 + truth.scale.z) + truth.bias.z,
        ) + bn;
        let mut w = || -> f64 { na.sample(&mut rng) };
        let gn = Vec3::new(w(), w(), w());
        stations.push(WellStation {
            id: k + 1,
            md: k as f64 * spec.spacing_m,
            inclination: o.inclination,
            azimuth: o.azimuth,
            toolface: o.toolface,
            g: g + gn,
            b: meas,
        });
    }
    Ok(Well {
        stations,
        truth,
        axial_interference_nt: axial,
        field: MsaField {
            b_total: spec.field.b_total,
            dip: spec.field.dip,
        },
    })
}

impl Well {
    /// The readings as MSA stations.
    pub fn readings(&self) -> Vec<Station> {
        self.stations
            .iter()
            .map(|s| Station { g: s.g, b: s.b })
            .collect()
    }

    /// The survey CSV (`id,md,gx,gy,gz,bx,by,bz`, g and nT) that `mwd-calib msa`
    /// and `mwd-calib survey` read.
    pub fn to_csv(&self) -> String {
        let mut out = String::from("id,md,gx,gy,gz,bx,by,bz\n");
        for s in &self.stations {
            let _ = writeln!(
                out,
                "S{},{:.2},{:.7},{:.7},{:.7},{:.2},{:.2},{:.2}",
                s.id, s.md, s.g.x, s.g.y, s.g.z, s.b.x, s.b.y, s.b.z
            );
        }
        out
    }
}
