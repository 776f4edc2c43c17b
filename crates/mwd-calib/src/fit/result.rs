//! What a fit gives back: per triad the correction, its parameters with
//! uncertainties, the optimization stages and the paper's costs.

use mwd_core::blob::Sensor;
use mwd_core::{Axis, ProbeModel, TriadModel};
use serde::ser::SerializeStruct;
use serde::{Serialize, Serializer};
use std::fmt;

/// A fitted parameter of a triad, in the order of the parameter vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Parameter {
    /// Coefficient `c<power>` of an axis's linearization polynomial (`x.c0` …).
    Coefficient {
        /// The axis.
        axis: Axis,
        /// The power of `raw / full_scale` it multiplies, 0…3.
        power: u8,
    },
    /// Non-orthogonality `w_xy`.
    WXy,
    /// Non-orthogonality `w_xz`.
    WXz,
    /// Non-orthogonality `w_yz`.
    WYz,
    /// Misalignment α (about z), degrees.
    Alpha,
    /// Misalignment β (about y), degrees.
    Beta,
    /// Misalignment γ (about x), degrees.
    Gamma,
    /// The local dip the magnetometer's refinement fits, degrees.
    LocalDip,
}

impl Parameter {
    /// The unit of the parameter's value for `sensor`: coefficients are in the
    /// triad's output unit (`raw / full_scale` is dimensionless), angles in degrees.
    pub fn unit(self, sensor: Sensor) -> &'static str {
        match self {
            Parameter::Coefficient { .. } => match sensor {
                Sensor::Accelerometer => "g",
                Sensor::Magnetometer => "nT",
            },
            Parameter::WXy | Parameter::WXz | Parameter::WYz => "dimensionless",
            Parameter::Alpha | Parameter::Beta | Parameter::Gamma | Parameter::LocalDip => "°",
        }
    }

    /// What the parameter does, in a few words.
    pub fn meaning(self) -> &'static str {
        match self {
            Parameter::Coefficient { power: 0, .. } => "bias",
            Parameter::Coefficient { power: 1, .. } => "scale",
            Parameter::Coefficient { power: 2, .. } => "quadratic term",
            Parameter::Coefficient { .. } => "cubic term",
            Parameter::WXy | Parameter::WXz | Parameter::WYz => "non-orthogonality",
            Parameter::Alpha => "misalignment about z",
            Parameter::Beta => "misalignment about y",
            Parameter::Gamma => "misalignment about x",
            Parameter::LocalDip => "local dip",
        }
    }
}

impl fmt::Display for Parameter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Parameter::Coefficient { axis, power } => write!(f, "{axis}.c{power}"),
            Parameter::WXy => f.write_str("w_xy"),
            Parameter::WXz => f.write_str("w_xz"),
            Parameter::WYz => f.write_str("w_yz"),
            Parameter::Alpha => f.write_str("alpha_deg"),
            Parameter::Beta => f.write_str("beta_deg"),
            Parameter::Gamma => f.write_str("gamma_deg"),
            Parameter::LocalDip => f.write_str("dip_deg"),
        }
    }
}

impl Serialize for Parameter {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// One fitted parameter.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParamEstimate {
    /// Which (serialized as `x.c0`, `w_xy`, `alpha_deg` …).
    pub name: Parameter,
    /// Value, in [`Parameter::unit`].
    pub value: f64,
    /// One standard deviation, from the Jacobian at the optimum (refined fits only).
    pub sigma: Option<f64>,
}

/// An optimization stage of a triad's fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// The paper's Q1 with Nelder–Mead: its cost is the *relative* Q1, Q1 / DP²
    /// (dimensionless), since the overall scale is free during this stage.
    Q1,
    /// The paper's Q2 with Nelder–Mead: mean squared angle error, degrees².
    Q2,
    /// Levenberg–Marquardt over every parameter: its cost is the sum of squared
    /// residuals, each divided by its noise (dimensionless).
    Refinement,
}

impl fmt::Display for Stage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Stage::Q1 => "Q1 (Nelder–Mead)",
            Stage::Q2 => "Q2 (Nelder–Mead)",
            Stage::Refinement => "refinement (Levenberg–Marquardt)",
        })
    }
}

/// What one optimization stage did.
#[derive(Debug, Clone, PartialEq)]
pub struct StageReport {
    /// The triad.
    pub sensor: Sensor,
    /// The stage (its cost is described there).
    pub stage: Stage,
    /// Cost at the start.
    pub cost_start: f64,
    /// Cost at the end.
    pub cost_end: f64,
    /// Iterations run.
    pub iterations: u64,
    /// The iteration limit stopped it.
    pub hit_iteration_limit: bool,
    /// Residuals minus parameters (refinement only): the refinement's final cost is
    /// near this when the noise levels it was given match the stand.
    pub degrees_of_freedom: Option<usize>,
}

impl StageReport {
    /// The stage's name with its triad (`accelerometer Q1 (Nelder–Mead)`).
    pub fn name(&self) -> String {
        format!("{} {}", self.sensor, self.stage)
    }
}

/// As JSON the stage is one string, `"accelerometer Q1 (Nelder–Mead)"`.
impl Serialize for StageReport {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let dof = self.degrees_of_freedom;
        let mut st = s.serialize_struct("StageReport", 5 + usize::from(dof.is_some()))?;
        st.serialize_field("stage", &self.name())?;
        st.serialize_field("cost_start", &self.cost_start)?;
        st.serialize_field("cost_end", &self.cost_end)?;
        st.serialize_field("iterations", &self.iterations)?;
        st.serialize_field("hit_iteration_limit", &self.hit_iteration_limit)?;
        if let Some(d) = dof {
            st.serialize_field("degrees_of_freedom", &d)?;
        }
        st.end()
    }
}

/// One triad's fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TriadFit {
    /// The correction.
    pub model: TriadModel<f64>,
    /// Its parameters with uncertainties.
    pub parameters: Vec<ParamEstimate>,
    /// The stages, in order.
    pub stages: Vec<StageReport>,
    /// Final Q1, the magnitude spread: the mean of `(D_i − DP)²` over the positions,
    /// `D_i` the corrected magnitude and `DP` its RMS, in output units² (g², nT²).
    /// The Q1 stage's cost is this divided by `DP²`, hence much smaller for nT.
    pub q1: f64,
    /// Final Q2, the angle misfit: the sum over positions of the squared angle
    /// errors (accelerometer ΔINC and sin INC·ΔHS; magnetometer sin INC·ΔAZ and
    /// Δdip), divided by the number of positions, degrees².
    pub q2: f64,
}

/// The whole fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProbeFit {
    /// Accelerometer.
    pub accelerometer: TriadFit,
    /// Magnetometer.
    pub magnetometer: TriadFit,
    /// The local dip the magnetometer fit found, degrees.
    pub fitted_dip_deg: f64,
    /// Things the technician should know.
    pub warnings: Vec<String>,
}

impl ProbeFit {
    /// The correction of both triads, as the blob stores it.
    pub fn model(&self) -> ProbeModel<f64> {
        ProbeModel {
            accelerometer: self.accelerometer.model,
            magnetometer: self.magnetometer.model,
        }
    }

    /// One triad's fit.
    pub fn triad(&self, sensor: Sensor) -> &TriadFit {
        match sensor {
            Sensor::Accelerometer => &self.accelerometer,
            Sensor::Magnetometer => &self.magnetometer,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_and_stages_serialize_as_their_names() {
        let p = Parameter::Coefficient {
            axis: Axis::Y,
            power: 2,
        };
        assert_eq!(serde_json::to_string(&p).unwrap(), "\"y.c2\"");
        assert_eq!(p.unit(Sensor::Magnetometer), "nT");
        assert_eq!(Parameter::Alpha.to_string(), "alpha_deg");
        assert_eq!(Parameter::WXz.unit(Sensor::Accelerometer), "dimensionless");
        let st = StageReport {
            sensor: Sensor::Magnetometer,
            stage: Stage::Q2,
            cost_start: 2.0,
            cost_end: 1.0,
            iterations: 7,
            hit_iteration_limit: false,
            degrees_of_freedom: None,
        };
        assert_eq!(
            serde_json::to_string(&st).unwrap(),
            r#"{"stage":"magnetometer Q2 (Nelder–Mead)","cost_start":2.0,"cost_end":1.0,"iterations":7,"hit_iteration_limit":false}"#
        );
    }
}
