//! The thermal fit's data: what is asked (degrees per parameter group, options),
//! what it gives (the model with σ, each plateau's own fit, the degree choice and
//! its evidence) and why it can fail.

use crate::fit::{FitError, FitOptions, Parameter, ProbeFit, StageReport};
use crate::read::stand::StandPosition;
use mwd_core::blob::Sensor;
use mwd_core::thermal::{ThermalFault, ThermalProbeModel};
use std::fmt;

/// A group of parameters that shares one degree in τ.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParameterGroup {
    /// Linearization offsets `c0` (biases).
    Offsets,
    /// Linearization scales `c1`.
    Scales,
    /// Linearization higher terms `c2`, `c3`.
    Higher,
    /// Non-orthogonality `w_xy`, `w_xz`, `w_yz`.
    NonOrthogonality,
    /// Misalignment α, β, γ.
    Misalignment,
}

impl ParameterGroup {
    /// The group of a triad parameter.
    pub fn of(p: Parameter) -> Self {
        match p {
            Parameter::Coefficient { power: 0, .. } => Self::Offsets,
            Parameter::Coefficient { power: 1, .. } => Self::Scales,
            Parameter::Coefficient { .. } => Self::Higher,
            Parameter::WXy | Parameter::WXz | Parameter::WYz => Self::NonOrthogonality,
            _ => Self::Misalignment,
        }
    }
}

impl fmt::Display for ParameterGroup {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Offsets => "offsets",
            Self::Scales => "scales",
            Self::Higher => "higher terms",
            Self::NonOrthogonality => "non-orthogonality",
            Self::Misalignment => "misalignment",
        })
    }
}

/// The degree in τ of each parameter group, 0…3.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Degrees {
    /// Of the offsets `c0`.
    pub offsets: usize,
    /// Of the scales `c1`.
    pub scales: usize,
    /// Of the higher terms `c2`, `c3`.
    pub higher: usize,
    /// Of the non-orthogonality.
    pub non_orthogonality: usize,
    /// Of the misalignment.
    pub misalignment: usize,
}

impl Degrees {
    /// Every group at degree `d`.
    pub fn all(d: usize) -> Self {
        Self {
            offsets: d,
            scales: d,
            higher: d,
            non_orthogonality: d,
            misalignment: d,
        }
    }

    /// The degree of `group`.
    pub fn of(&self, group: ParameterGroup) -> usize {
        match group {
            ParameterGroup::Offsets => self.offsets,
            ParameterGroup::Scales => self.scales,
            ParameterGroup::Higher => self.higher,
            ParameterGroup::NonOrthogonality => self.non_orthogonality,
            ParameterGroup::Misalignment => self.misalignment,
        }
    }

    pub(super) fn groups(&self) -> [(ParameterGroup, usize); 5] {
        [
            ParameterGroup::Offsets,
            ParameterGroup::Scales,
            ParameterGroup::Higher,
            ParameterGroup::NonOrthogonality,
            ParameterGroup::Misalignment,
        ]
        .map(|g| (g, self.of(g)))
    }

    /// The highest degree of the groups a fit of `order` has.
    pub(super) fn max_used(&self, order: usize) -> usize {
        self.groups()
            .into_iter()
            .filter(|(g, _)| *g != ParameterGroup::Higher || order >= 2)
            .map(|(_, d)| d)
            .max()
            .unwrap_or(0)
    }
}

/// How to fit over temperature.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThermalOptions {
    /// The per-plateau fit's options (order, noise weights, …); the joint
    /// refinement uses the same order and weights.
    pub fit: FitOptions,
    /// Degrees per group; `None`: chosen by cross-validation where the plateaus can
    /// test min(2, plateaus − 1), else that (see [`DegreeChoice`]).
    pub degrees: Option<Degrees>,
    /// Sorted position temperatures further apart than this start a new plateau, °C.
    pub plateau_gap_c: f64,
    /// Run the leave-one-plateau-out cross-validation (it chooses the default
    /// degree and is reported; it costs one reduced fit per plateau and degree).
    pub cross_validate: bool,
}

impl Default for ThermalOptions {
    fn default() -> Self {
        Self {
            fit: FitOptions::default(),
            degrees: None,
            plateau_gap_c: 5.0,
            cross_validate: true,
        }
    }
}

/// One coefficient of the thermal model: the τ^`power` term of a triad parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ThermalParameter {
    /// The triad.
    pub sensor: Sensor,
    /// The parameter (as in the plain fit).
    pub name: Parameter,
    /// The power of τ it multiplies, 0…3.
    pub power: u8,
}

impl fmt::Display for ThermalParameter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} {}·τ^{}", self.sensor, self.name, self.power)
    }
}

impl serde::Serialize for ThermalParameter {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// One fitted coefficient.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ThermalEstimate {
    /// Which.
    pub parameter: ThermalParameter,
    /// Value, in the parameter's unit ([`Parameter::unit`]) per τ^power.
    pub value: f64,
    /// One standard deviation: the joint refinement's cluster-robust covariance.
    pub sigma: f64,
}

/// A temperature plateau and its own fit: the two-triad fit by default, a
/// one-triad fit for a probe with one sensor ([`TriadPlateauFit`](crate::fit::TriadPlateauFit)).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PlateauFit<F = ProbeFit> {
    /// Mean of its positions' temperatures, °C.
    pub temp_c: f64,
    /// Coldest position, °C.
    pub min_c: f64,
    /// Warmest position, °C.
    pub max_c: f64,
    /// Indices of its positions in the input.
    pub positions: Vec<usize>,
    /// The ordinary fit of these positions alone.
    pub fit: F,
}

/// The whole thermal fit.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ThermalFit {
    /// The thermal model of both triads and its range.
    pub model: ThermalProbeModel<f64>,
    /// The calibrated range, °C (the coldest and warmest position).
    pub range_c: (f64, f64),
    /// The degrees used.
    pub degrees: Degrees,
    /// The plateaus, coldest first.
    pub plateaus: Vec<PlateauFit>,
    /// Every fitted coefficient with its σ (the magnetometer's local dip last).
    pub parameters: Vec<ThermalEstimate>,
    /// The joint refinement of each triad.
    pub stages: Vec<StageReport>,
    /// The local dip of the joint magnetometer fit, degrees.
    pub fitted_dip_deg: f64,
    /// Things the technician should know.
    pub warnings: Vec<String>,
    /// How the degrees were chosen, with the leave-one-plateau-out evidence.
    pub degree_choice: Option<DegreeChoice>,
}

/// The angle errors at one stand position: surveyed with a model, against the
/// stand's reference angles, degrees.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PositionError {
    /// Surveyed minus reference inclination.
    pub inc: f64,
    /// Surveyed minus reference azimuth (`None` where the azimuth is undefined).
    pub azi: Option<f64>,
}

impl ThermalFit {
    /// The errors of the thermal model at `positions`, each corrected at its own
    /// temperature; `None` for a position without one or whose survey fails.
    pub fn errors_at(&self, positions: &[StandPosition]) -> Vec<Option<PositionError>> {
        errors_with(positions, |t| self.model.at(t).0)
    }
}

/// The errors at `positions` of the model `model_at(temp)` gives for each
/// position's temperature; `None` for a position without one or whose survey fails.
pub fn errors_with(
    positions: &[StandPosition],
    model_at: impl Fn(f64) -> mwd_core::ProbeModel<f64>,
) -> Vec<Option<PositionError>> {
    positions
        .iter()
        .map(|p| {
            let m = model_at(p.temp?);
            let (g, b) = mwd_core::ProbeCorrection::new(&m).correct(p.g_raw, p.b_raw);
            let s = mwd_core::Survey::from_vectors(g, b).ok()?;
            Some(PositionError {
                inc: s.inclination - p.inc,
                azi: s.azimuth.map(|a| mwd_core::angle_difference(a, p.azi)),
            })
        })
        .collect()
}

/// Why a stand run cannot be fitted over temperature.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ThermalFitError {
    /// A position has no temperature.
    #[error("position '{position}' has no temperature: a thermal fit needs a temp column")]
    NoTemperature {
        /// The position's id.
        position: String,
    },
    /// A position's temperature is not finite.
    #[error("position '{position}' has a non-finite temperature")]
    BadTemperature {
        /// The position's id.
        position: String,
    },
    /// The plateau gap option is not a positive number.
    #[error("the plateau gap must be a positive number of °C, got {0}")]
    PlateauGap(f64),
    /// A degree above 3.
    #[error("degree {degree} for the {group} is not supported (0…3)")]
    Degree {
        /// The group.
        group: ParameterGroup,
        /// The degree asked for.
        degree: usize,
    },
    /// Not enough plateaus for a degree.
    #[error("a degree-{degree} drift of the {group} needs at least {needed} temperature plateaus, the stand run has {plateaus}")]
    TooFewPlateaus {
        /// The group.
        group: ParameterGroup,
        /// The degree asked for.
        degree: usize,
        /// Plateaus found.
        plateaus: usize,
        /// Plateaus needed (degree + 1).
        needed: usize,
    },
    /// A plateau's own fit failed.
    #[error("plateau at {temp_c:.1} °C: {source}")]
    Plateau {
        /// The plateau's mean temperature, °C.
        temp_c: f64,
        /// Why.
        source: FitError,
    },
    /// The stand run as a whole is unusable (field, readings).
    #[error(transparent)]
    Fit(#[from] FitError),
    /// A coefficient the plateaus cannot determine.
    #[error("the {parameter} coefficient cannot be determined from these plateaus (the joint fit is singular): lower its group's degree")]
    Unidentifiable {
        /// The coefficient.
        parameter: ThermalParameter,
    },
    /// The fitted model is unusable somewhere in the range.
    #[error("the fitted thermal model is unusable: {0}")]
    Unusable(ThermalFault<f64>),
}

/// One plateau left out: how the model fitted without it surveys it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct HeldOutPlateau {
    /// The plateau's mean temperature, °C.
    pub temp_c: f64,
    /// Positions surveyed.
    pub positions: usize,
    /// True when the plateau lies between the others (an end plateau is outside
    /// the reduced range, where the model is clamped: a harder test than the probe
    /// will see inside its calibrated range).
    pub interior: bool,
    /// Max |ΔINC|, degrees.
    pub max_inc_deg: f64,
    /// Max |ΔAZ| over INC 5…175°, degrees.
    pub max_azi_deg: f64,
    /// RMS pointing error, degrees.
    pub rms_pointing_deg: f64,
}

/// The cross-validation of one degree (every group at it).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DegreeCheck {
    /// The degree tested.
    pub degree: usize,
    /// Each plateau left out in turn, coldest first.
    pub held_out: Vec<HeldOutPlateau>,
    /// RMS pointing error over the interior plateaus' positions, degrees (`None`
    /// without interior plateaus).
    pub score_deg: Option<f64>,
}

/// How the degrees were chosen, with the evidence.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DegreeChoice {
    /// The degrees used.
    pub degrees: Degrees,
    /// In words.
    pub how: String,
    /// The cross-validation behind it (may be empty).
    pub checks: Vec<DegreeCheck>,
}
