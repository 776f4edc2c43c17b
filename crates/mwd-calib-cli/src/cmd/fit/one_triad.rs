//! `mwd-calib fit` on stand data holding one triad (an accelerometer-only probe,
//! or a magnetometer on its own stand): that triad is fitted alone and the blob
//! holds it alone (docs/DESIGN.md "Sensor sets").

use crate::deliver::{deliver, Deliveries};
use anyhow::Result;
use mwd_calib::fit::FitOptions;
use mwd_calib::read::stand::StandData;
use mwd_calib::run::{self, RunContext};

/// Fits the one triad `stand` holds, prints the report, writes the blob.
pub fn run(
    stand: &StandData,
    opts: &FitOptions,
    spec_inc: f64,
    ctx: &RunContext<'_>,
    deliveries: &Deliveries<'_>,
) -> Result<()> {
    let outcome = run::fit_one_triad(stand, opts, spec_inc, ctx)?;
    deliver(&outcome, deliveries)
}
