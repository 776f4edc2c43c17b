//! Why a shot set gives no calibration.

use super::result::FieldParameter;
use mwd_core::blob::Sensor;
use mwd_core::ModelField;

/// Why a shot set gives no calibration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FieldCalError {
    /// Linearization order outside 1…3.
    #[error("linearization order {0} is not 1, 2 or 3")]
    Order(usize),
    /// A weight, limit or reference is out of range.
    #[error("{0}")]
    Options(String),
    /// Fewer shots than the model needs.
    #[error("{found} shot(s): a field calibration needs at least {need} (8 pointing directions and two 8-shot roll runs is usual)")]
    TooFewShots {
        /// Shots given.
        found: usize,
        /// Shots needed.
        need: usize,
    },
    /// A reading is zero or not finite.
    #[error("shot {shot}: zero or non-finite {sensor} reading")]
    BadReading {
        /// The shot.
        shot: String,
        /// The triad.
        sensor: Sensor,
    },
    /// Every shot reads the same.
    #[error("every shot has the same {sensor} reading: nothing is identifiable; point the tool in different directions and roll it between shots")]
    NoVariation {
        /// The triad.
        sensor: Sensor,
    },
    /// A triad's readings lie in a plane: its ellipsoid is not determined.
    #[error("the {sensor} readings of all shots lie near one plane (normal ({:.2}, {:.2}, {:.2}) in the tool frame, thickness {:.1} % of their spread): its bias, scale and non-orthogonality are not identifiable; {advice}", .normal[0], .normal[1], .normal[2], 100.0 * .thickness)]
    Planar {
        /// The triad.
        sensor: Sensor,
        /// The plane's normal, tool frame.
        normal: [f64; 3],
        /// The readings' smallest spread over their largest.
        thickness: f64,
        /// What shots would help.
        advice: String,
    },
    /// A run with too few shots to be a roll.
    #[error("run '{run}' (first shot {first}) has {shots} shot(s): a roll run needs at least {need} (give the shot an empty run, or add rolled shots)")]
    RunTooSmall {
        /// The run.
        run: String,
        /// Its first shot.
        first: String,
        /// Its shots.
        shots: usize,
        /// Shots needed.
        need: usize,
    },
    /// No roll run at all.
    #[error("no roll run: the alignment of the triads to the tool axis (accelerometer beta_deg, gamma_deg) is not identifiable; add a run of at least 3 shots (8 is usual) at one pointing direction, rolled about the tool axis through a full turn, with the same value in the `run` column")]
    NoRollRun,
    /// No run is rolled far enough.
    #[error("no roll run turns far enough (the most: run '{run}', {arc_deg:.0}°): the tool-axis alignment is not identifiable; roll a run through at least {need_deg:.0}° (a full turn is usual)")]
    RollTooSmall {
        /// The best run.
        run: String,
        /// Its roll arc, degrees.
        arc_deg: f64,
        /// The least arc accepted.
        need_deg: f64,
    },
    /// The closed-form start failed: the readings outline no ellipsoid.
    #[error("the {sensor} readings outline no ellipsoid (the closed-form start failed): add shots in more pointing directions and toolfaces")]
    NoEllipsoid {
        /// The triad.
        sensor: Sensor,
    },
    /// A shot's gravity and field readings are parallel: its orientation is undefined.
    #[error("shot {shot}: gravity and field are parallel, its orientation cannot be found")]
    Parallel {
        /// The shot.
        shot: String,
    },
    /// A parameter the shots cannot see at all.
    #[error("{parameter} is not identifiable from these shots: {advice}")]
    Unidentifiable {
        /// The parameter, or the shot or run whose orientation is undetermined.
        parameter: String,
        /// What would fix it.
        advice: String,
    },
    /// A parameter the shots determine too loosely.
    #[error("{parameter} is poorly determined by these shots (σ {sigma:.3e} {unit} at the given noise > {limit:.1e}{}): {advice}", if *.others > 0 { format!("; {} more parameter(s) beyond their limits", .others) } else { String::new() })]
    PoorlyDetermined {
        /// The parameter.
        parameter: FieldParameter,
        /// Its σ at the noise weights given (not scaled by the residual).
        sigma: f64,
        /// Its unit.
        unit: &'static str,
        /// The limit.
        limit: f64,
        /// How many other parameters are beyond their limits.
        others: usize,
        /// What would fix it.
        advice: &'static str,
    },
    /// A triad's fitted mounting is beyond what the blob holds.
    #[error("the {sensor}'s fitted misalignment α = {alpha:.1}°, β = {beta:.1}°, γ = {gamma:.1}° is beyond the blob's ±{limit:.0}°: {why}")]
    Mounting {
        /// The triad.
        sensor: Sensor,
        /// Fitted angles, degrees.
        alpha: f64,
        /// Fitted β, degrees.
        beta: f64,
        /// Fitted γ, degrees.
        gamma: f64,
        /// The blob's limit, degrees.
        limit: f64,
        /// Which sensor axis leans how far toward which tool axis, and the axis
        /// mapping that removes it (or that none does).
        why: String,
    },
    /// The fit produced a non-finite answer.
    #[error("the fit did not converge to a finite answer")]
    NotFinite,
    /// The fitted model cannot correct (e.g. a non-monotonic axis).
    #[error("the fitted {sensor} model is unusable: invalid {field}")]
    Unusable {
        /// The triad.
        sensor: Sensor,
        /// The field.
        field: ModelField,
    },
}
