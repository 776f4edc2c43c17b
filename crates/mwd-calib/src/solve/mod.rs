//! The numerical solvers shared by the stand fit, the multi-station analysis and
//! the field calibration: the optimizers (Nelder–Mead, Levenberg–Marquardt), the
//! layout of a triad model as a parameter vector, and the parameter uncertainty
//! from the Jacobian.

pub(crate) mod layout;
pub(crate) mod optimize;
pub(crate) mod uncertainty;
