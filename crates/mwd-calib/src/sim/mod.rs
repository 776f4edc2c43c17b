//! Simulated data to test the fits against a known answer: sensor-error truths
//! ([`truth`], and [`thermal_truth`] that drifts with temperature), stand runs
//! simulated from them through a stand design ([`stand_run`]), and a well with
//! drill-string interference for the multi-station analysis ([`well`]). Field
//! shot sets are simulated in `field_cal::simulate`.

pub mod drift;
pub mod stand_run;
pub mod thermal_truth;
pub mod truth;
pub mod well;
