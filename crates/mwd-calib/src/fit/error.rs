//! Why a stand run cannot be fitted.

use super::{Parameter, Stage};
use mwd_core::blob::Sensor;
use mwd_core::ModelField;

/// Why a stand run cannot be fitted: each variant names the sensor (and stage or
/// parameter) it concerns, so a program can react without parsing messages.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FitError {
    /// The order is not 1, 2 or 3.
    #[error("polynomial order {0} is not supported (1, 2 or 3)")]
    Order(usize),
    /// The reference field cannot be a real one.
    #[error("the reference field ({b_total} nT, dip {dip}°) is unusable: the total must be positive and the dip within ±90°")]
    InvalidField {
        /// Total field, nT.
        b_total: f64,
        /// Dip, degrees.
        dip: f64,
    },
    /// Not enough positions for a triad's parameters.
    #[error("{positions} stand positions cannot determine the {parameters} {sensor} parameters of an order-{order} fit: need at least {needed}")]
    TooFewPositions {
        /// Distinct positions.
        positions: usize,
        /// Parameters of the triad (the magnetometer's include the fitted local dip).
        parameters: usize,
        /// The triad whose data is short.
        sensor: Sensor,
        /// The order.
        order: usize,
        /// Positions needed.
        needed: usize,
    },
    /// Every position has (nearly) the same high side.
    #[error("all positions are at one toolface (high side spread {spread:.1}°): the cross axes cannot be told apart; rotate the probe to at least three toolfaces")]
    OneToolface {
        /// Largest circular distance between toolfaces of inclined positions, degrees.
        spread: f64,
    },
    /// Every position has (nearly) the same inclination.
    #[error("all positions are at one inclination (spread {spread:.1}°): the tool axis cannot be told from the cross axes; use several inclinations")]
    OneInclination {
        /// Inclination range, degrees.
        spread: f64,
    },
    /// A parameter cannot be identified from this design.
    #[error("the {sensor} parameter {parameter} cannot be determined from these stand positions (the fit is singular)")]
    Unidentifiable {
        /// The triad.
        sensor: Sensor,
        /// The parameter.
        parameter: Parameter,
    },
    /// A position's reading is zero or not finite.
    #[error("position '{position}' has a zero or non-finite {sensor} reading")]
    BadReading {
        /// The position's id.
        position: String,
        /// The triad.
        sensor: Sensor,
    },
    /// The least-squares start has no solution.
    #[error("{sensor}: the readings do not determine a linear map ({reason})")]
    NoLinearMap {
        /// The triad.
        sensor: Sensor,
        /// What the solver said.
        reason: &'static str,
    },
    /// Some axis's reading does not change between positions.
    #[error("{sensor}: the readings do not vary with orientation on every axis")]
    NoVariation {
        /// The triad.
        sensor: Sensor,
    },
    /// After the Q1 stage the corrected magnitudes are zero or not finite.
    #[error("{sensor}: corrected magnitudes vanish")]
    MagnitudesVanish {
        /// The triad.
        sensor: Sensor,
    },
    /// The optimizer failed.
    #[error("the {sensor} {stage} stage failed: {message}")]
    Optimizer {
        /// The triad.
        sensor: Sensor,
        /// The stage.
        stage: Stage,
        /// What the optimizer said.
        message: String,
    },
    /// The fitted correction is unusable.
    #[error("the fitted {sensor} correction is unusable: {field}")]
    Unusable {
        /// The triad.
        sensor: Sensor,
        /// The offending field of the model.
        field: ModelField,
    },
}
