//! Stand data from a sensor-error truth (`mwd-calib simulate`), so the tool can be
//! tried (and tested) without a stand; and the stand designs (named, or from a CSV
//! file) that both simulation and a real capture step through.

use crate::read::csv::{CsvError, Table};
use crate::read::input::Location;
use crate::sim::truth::Truth;
use mwd_core::{ideal_vectors, EarthField, Orientation, ProbeCorrection, Vec3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::fmt::Write as _;
use std::path::Path;

/// Why a stand design cannot be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DesignError {
    /// No design has this name.
    #[error("unknown stand design '{0}' (table1, standard-24, or a CSV file of inc,azi,hs)")]
    UnknownName(String),
    /// The design file is malformed.
    #[error(transparent)]
    Csv(#[from] CsvError),
    /// An inclination outside 0…180°.
    #[error("{at}: inclination {value} is outside 0…180°")]
    InclinationOutOfRange {
        /// The cell.
        at: Location,
        /// The value, degrees.
        value: f64,
    },
    /// A position name a stand CSV cannot carry as written (a comma, quote, line
    /// break or leading `#` would need quoting, which the stand file does not use).
    #[error("{at}: position name {name:?} holds a comma, quote, line break or leading '#'")]
    BadName {
        /// The cell.
        at: Location,
        /// The name.
        name: String,
    },
    /// Two design rows name the same position (an empty `pos` is named `P<row>`).
    #[error("{at}: position '{name}' is named twice (first on line {first})")]
    DuplicateName {
        /// The second row's cell.
        at: Location,
        /// The name.
        name: String,
        /// The first row's line.
        first: u64,
    },
}

/// A noise level of a simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoiseKind {
    /// [`Noise::accel_g`].
    Accelerometer,
    /// [`Noise::mag_nt`].
    Magnetometer,
    /// [`Noise::dial_deg`].
    Dial,
}

impl std::fmt::Display for NoiseKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            NoiseKind::Accelerometer => "accelerometer noise",
            NoiseKind::Magnetometer => "magnetometer noise",
            NoiseKind::Dial => "dial noise",
        })
    }
}

/// Why a stand run cannot be simulated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimulateError {
    /// A noise level is negative or not finite.
    #[error("{kind} must be a finite number ≥ 0, got {value}")]
    Noise {
        /// Which.
        kind: NoiseKind,
        /// The value given.
        value: f64,
    },
    /// Zero samples per position.
    #[error("samples per position must be at least 1")]
    NoSamples,
    /// The truth's sensor cannot produce a reading there (its linearization cannot
    /// be inverted at that input).
    #[error("the truth's linearization cannot produce a reading at position {position}")]
    NoReading {
        /// The position's id.
        position: String,
    },
}

/// A stand position as designed (reference angles, degrees).
#[derive(Debug, Clone, PartialEq)]
pub struct DesignedPosition {
    /// Position id.
    pub id: String,
    /// Inclination.
    pub inc: f64,
    /// Magnetic azimuth.
    pub azi: f64,
    /// High-side toolface.
    pub hs: f64,
}

/// The paper's Table 1 positions (high side, azimuth, inclination).
pub const TABLE1: [(f64, f64, f64); 8] = [
    (0.0, 0.0, 10.0),
    (90.0, 45.0, 20.0),
    (180.0, 90.0, 30.0),
    (270.0, 135.0, 40.0),
    (0.0, 180.0, 60.0),
    (90.0, 225.0, 90.0),
    (180.0, 270.0, 120.0),
    (270.0, 315.0, 140.0),
];

/// A named stand design.
pub fn named_design(name: &str) -> Result<Vec<DesignedPosition>, DesignError> {
    match name {
        "table1" => Ok(TABLE1
            .iter()
            .enumerate()
            .map(|(k, &(hs, azi, inc))| DesignedPosition {
                id: format!("T{}", k + 1),
                inc,
                azi,
                hs,
            })
            .collect()),
        // Eight inclinations 5…175° by three toolfaces 120° apart, azimuths spread
        // over the circle: every axis sees gravity and the field in both senses,
        // over nearly its whole range (so a cubic is not extrapolated).
        "standard-24" => Ok([5.0, 30.0, 55.0, 80.0, 100.0, 125.0, 150.0, 175.0]
            .into_iter()
            .zip(0u32..)
            .flat_map(|(inc, i)| {
                (0..3).map(move |j| {
                    let hs = 120.0 * f64::from(j) + 45.0 * f64::from(i % 2);
                    let azi = (45.0 * f64::from(i) + 120.0 * f64::from(j) + 20.0) % 360.0;
                    DesignedPosition {
                        id: format!("P{:02}", i * 3 + j + 1),
                        inc,
                        azi,
                        hs: hs % 360.0,
                    }
                })
            })
            .collect()),
        other => Err(DesignError::UnknownName(other.to_string())),
    }
}

/// A design from a CSV file with columns `inc,azi,hs` (optional `pos`).
pub fn design_file(path: &Path) -> Result<Vec<DesignedPosition>, DesignError> {
    let t = Table::read(path, &["inc", "azi", "hs"])?;
    let mut seen = std::collections::HashMap::<String, u64>::new();
    t.rows()
        .enumerate()
        .map(|(k, r)| {
            let id = r
                .text("pos")
                .map_or_else(|| format!("P{:02}", k + 1), str::to_string);
            if id.contains([',', '"', '\n', '\r']) || id.starts_with('#') {
                return Err(DesignError::BadName {
                    at: r.location("pos"),
                    name: id,
                });
            }
            if let Some(first) = seen.insert(id.clone(), r.line()) {
                return Err(DesignError::DuplicateName {
                    at: r.location("pos"),
                    name: id,
                    first,
                });
            }
            let inc = r.number("inc")?;
            if !(0.0..=180.0).contains(&inc) {
                return Err(DesignError::InclinationOutOfRange {
                    at: r.location("inc"),
                    value: inc,
                });
            }
            Ok(DesignedPosition {
                id,
                inc,
                azi: mwd_core::wrap_degrees(r.number("azi")?),
                hs: mwd_core::wrap_degrees(r.number("hs")?),
            })
        })
        .collect()
}

/// Noise of a simulated stand run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise {
    /// Accelerometer noise per sample and axis, g (1σ).
    pub accel_g: f64,
    /// Magnetometer noise per sample and axis, nT (1σ).
    pub mag_nt: f64,
    /// Stand dial error per angle and position, degrees (1σ): the probe sits at the
    /// reference angles plus this error, the file records the reference.
    pub dial_deg: f64,
}

/// Simulated readings of one position: the true orientation and the raw samples.
#[derive(Debug, Clone)]
pub struct SimulatedPosition {
    /// The design.
    pub position: DesignedPosition,
    /// Where the probe really was.
    pub actual: Orientation<f64>,
    /// Raw `(G, B)` samples.
    pub samples: Vec<(Vec3<f64>, Vec3<f64>)>,
}

/// The noise generators of a run, one per kind.
struct Generators {
    accel: Normal<f64>,
    mag: Normal<f64>,
    dial: Normal<f64>,
}

impl Generators {
    fn new(noise: Noise) -> Result<Self, SimulateError> {
        let normal = |kind: NoiseKind, value: f64| {
            Normal::new(0.0, value)
                .ok()
                .filter(|_| value.is_finite() && value >= 0.0)
                .ok_or(SimulateError::Noise { kind, value })
        };
        Ok(Self {
            accel: normal(NoiseKind::Accelerometer, noise.accel_g)?,
            mag: normal(NoiseKind::Magnetometer, noise.mag_nt)?,
            dial: normal(NoiseKind::Dial, noise.dial_deg)?,
        })
    }

    /// Where the probe really sits: the design's angles plus dial error (an
    /// inclination pushed past 0 or 180° comes back with the high side turned over).
    fn actual(&self, p: &DesignedPosition, rng: &mut ChaCha8Rng) -> Orientation<f64> {
        let mut inc = p.inc + self.dial.sample(rng);
        let mut hs = p.hs + self.dial.sample(rng);
        let azi = p.azi + self.dial.sample(rng);
        if inc < 0.0 {
            inc = -inc;
            hs += 180.0;
        } else if inc > 180.0 {
            inc = 360.0 - inc;
            hs += 180.0;
        }
        Orientation {
            inclination: inc,
            azimuth: azi,
            toolface: hs,
        }
    }

    fn noisy(&self, g: Vec3<f64>, b: Vec3<f64>, rng: &mut ChaCha8Rng) -> (Vec3<f64>, Vec3<f64>) {
        let gn = g + Vec3::new(
            self.accel.sample(rng),
            self.accel.sample(rng),
            self.accel.sample(rng),
        );
        let bn = b + Vec3::new(
            self.mag.sample(rng),
            self.mag.sample(rng),
            self.mag.sample(rng),
        );
        (gn, bn)
    }
}

/// Simulates `samples` readings at each position; the same seed gives the same run.
pub fn simulate(
    truth: &Truth,
    design: &[DesignedPosition],
    noise: Noise,
    samples: usize,
    seed: u64,
) -> Result<Vec<SimulatedPosition>, SimulateError> {
    let gen = Generators::new(noise)?;
    if samples == 0 {
        return Err(SimulateError::NoSamples);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let probe = ProbeCorrection::new(&truth.model());
    let field = EarthField {
        gravity: truth.field.gravity,
        b_total: truth.field.b_total_nt,
        dip: truth.field.dip_deg,
    };
    let mut out = Vec::with_capacity(design.len());
    for p in design {
        let actual = gen.actual(p, &mut rng);
        let (g, b) = ideal_vectors(actual, field);
        let mut s = Vec::with_capacity(samples);
        for _ in 0..samples {
            let (gn, bn) = gen.noisy(g, b, &mut rng);
            let raw = probe
                .sense(gn, bn)
                .ok_or_else(|| SimulateError::NoReading {
                    position: p.id.clone(),
                })?;
            s.push(raw);
        }
        out.push(SimulatedPosition {
            position: p.clone(),
            actual,
            samples: s,
        });
    }
    Ok(out)
}

/// A simulated stand file's comment lines: the notes, then the metadata `fit`
/// reads back (probe, field, dip, declination).
pub(crate) fn stand_csv_head(
    notes: &[String],
    probe_id: Option<&str>,
    field: &crate::sim::truth::TruthField,
) -> String {
    let mut s = String::new();
    for n in notes {
        let _ = writeln!(s, "# {n}");
    }
    if let Some(id) = probe_id {
        let _ = writeln!(s, "# probe = {id}");
    }
    let _ = writeln!(s, "# field_total_nt = {}", field.b_total_nt);
    let _ = writeln!(s, "# dip_deg = {}", field.dip_deg);
    if let Some(d) = field.declination_deg {
        let _ = writeln!(s, "# declination_deg = {d}");
    }
    s
}

/// The simulated run as a stand CSV, metadata first.
pub fn to_stand_csv(truth: &Truth, sim: &[SimulatedPosition], header_notes: &[String]) -> String {
    let mut s = stand_csv_head(header_notes, truth.probe_id.as_deref(), &truth.field);
    let _ = writeln!(s, "pos,inc,azi,hs,gx,gy,gz,bx,by,bz");
    for p in sim {
        for (g, b) in &p.samples {
            let d = &p.position;
            let _ = writeln!(
                s,
                "{},{},{},{},{:e},{:e},{:e},{:e},{:e},{:e}",
                d.id, d.inc, d.azi, d.hs, g.x, g.y, g.z, b.x, b.y, b.z
            );
        }
    }
    s
}

/// The simulated run as a stand CSV in `profile`'s layout (its column names, sensor
/// axes and units, angle conventions): what that stand would have written, so the
/// profile path can be exercised from a truth. The simulated readings are tool-frame
/// values in DESIGN.md's units; each is mapped back through the profile's inverse.
pub fn to_stand_csv_with(
    truth: &Truth,
    sim: &[SimulatedPosition],
    header_notes: &[String],
    profile: &crate::read::profile::Profile,
) -> String {
    let mut s = String::new();
    for n in header_notes {
        let _ = writeln!(s, "# {n}");
    }
    if let Some(id) = &truth.probe_id {
        let _ = writeln!(s, "# probe = {id}");
    }
    let _ = writeln!(s, "# field_total_nt = {}", truth.field.b_total_nt);
    let _ = writeln!(s, "# dip_deg = {}", truth.field.dip_deg);
    if let Some(d) = truth.field.declination_deg {
        let _ = writeln!(s, "# declination_deg = {d}");
    }
    // The simulated stand writes no temperature column (the truth has one
    // temperature), even where the profile would read one.
    let columns: Vec<&str> = profile
        .stand_columns()
        .into_iter()
        .filter(|c| *c != profile.columns.temp)
        .collect();
    let _ = writeln!(s, "{}", columns.join(","));
    for p in sim {
        for (g, b) in &p.samples {
            let d = &p.position;
            let _ = write!(
                s,
                "{},{},{},{}",
                d.id,
                profile.stand_inclination(d.inc),
                profile.stand_azimuth(d.azi),
                profile.stand_toolface(d.hs),
            );
            // Only the channels of the profile's sensor set (its header's).
            let sets = [
                (
                    mwd_core::Sensor::Accelerometer,
                    profile.accelerometer.to_sensor(*g),
                ),
                (
                    mwd_core::Sensor::Magnetometer,
                    profile.magnetometer.to_sensor(*b),
                ),
            ];
            for (_, v) in sets.iter().filter(|(t, _)| profile.sensors.has(*t)) {
                for x in v {
                    let _ = write!(s, ",{x:e}");
                }
            }
            let _ = writeln!(s);
        }
    }
    s
}
