//! The probe's per-sample pipeline, raw counts to a checked survey (docs/DESIGN.md,
//! "Data flow in the probe"), one stage per module:
//!
//! 1. linearize each axis ([`crate::TriadCorrection::linearize`]);
//! 2. limit filter, then FIR low-pass, per channel (as [`channel`]'s
//!    `ChannelFilter`, with the six FIR histories in one
//!    [`crate::filter::FirHistories`]);
//! 3. non-orthogonality and misalignment per triad ([`crate::TriadCorrection::align`]);
//! 4. [`check`]: survey angles and their QC against the reference field.
//!
//! [`ProbePipeline::push`] runs 1–3, [`ProbePipeline::push_survey`] all four; the
//! filter state lives in [`state`]. [`ProbePipeline::linearize`] and
//! [`ProbePipeline::push_linearized`] are `push`'s two halves, for an acquisition
//! that decimates in between (`mwd_probe::ProbeServer::on_conversion`).
//!
//! The linearization and the limit filter are nonlinear, so they run before the FIR;
//! the matrix corrections are linear and commute with it, so they run once on the
//! filtered components. Filtering is on sensor components, never on angles.
//!
//! The filter state ([`PipelineState`]) is borrowed, not owned, so firmware can keep
//! its several kilobytes in a `static` rather than on the stack.
//!
//! Start-up: each channel's FIR delay line is filled with that channel's first
//! accepted sample, so a probe at rest reads correctly from the first sample instead
//! of ramping up from zero; the FIRs run once every channel has had one (the six
//! together), and [`PipelineOutput::settled`] turns true once they have seen `N`
//! real samples after the upstream transient ([`ProbePipeline::set_input_settling`]).

pub mod channel;
pub mod check;
pub mod state;

pub use channel::ChannelFilter;
pub use check::{Checked, SurveyCheck};
pub use state::PipelineState;

use crate::filter::{FirCoefficients, LimitConfig, LimitOutcome};
use crate::{ProbeCorrection, Real, SurveyError, Vec3};

/// The filtered, corrected vectors of one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PipelineOutput<T> {
    /// Gravity, g, in the probe housing frame.
    pub gravity: Vec3<T>,
    /// Field, nT, in the probe housing frame.
    pub field: Vec3<T>,
    /// Every channel's FIR has seen `N` real samples.
    pub settled: bool,
    /// Channels whose sample the limit filter held this time (bit 0 = gx … bit 5 = bz).
    pub held: u8,
}

/// The whole six-channel pipeline with one shared FIR, running on a borrowed
/// [`PipelineState`].
#[derive(Debug)]
pub struct ProbePipeline<'s, T, const N: usize> {
    correction: ProbeCorrection<T>,
    fir: FirCoefficients<T, N>,
    accelerometer_limit: LimitConfig<T>,
    magnetometer_limit: LimitConfig<T>,
    check: SurveyCheck<T>,
    state: &'s mut PipelineState<T, N>,
    /// Leading inputs that are an upstream filter's start-up transient.
    input_settling: u32,
    /// Complete samples since the last reset (saturating).
    pushed: u32,
}

/// One sample through the whole pipeline: the filtered, corrected vectors and
/// their checked survey.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurveyOutput<T> {
    /// The vectors the survey was computed from, and the filters' status.
    pub vectors: PipelineOutput<T>,
    /// The survey and its QC, or why there is none (a zero or non-finite vector).
    pub checked: Result<Checked<T>, SurveyError>,
}

impl<'s, T: Real, const N: usize> ProbePipeline<'s, T, N> {
    /// A pipeline with the given correction, FIR and limit settings (accelerometer
    /// deviation in g, magnetometer in nT) on `state`, which it resets. Surveys are
    /// checked against [`SurveyCheck::gravity_only`] until [`Self::set_check`].
    pub fn new(
        state: &'s mut PipelineState<T, N>,
        correction: ProbeCorrection<T>,
        fir: FirCoefficients<T, N>,
        accelerometer_limit: LimitConfig<T>,
        magnetometer_limit: LimitConfig<T>,
    ) -> Self {
        let mut pipeline = Self {
            correction,
            fir,
            accelerometer_limit,
            magnetometer_limit,
            check: SurveyCheck::gravity_only(),
            state,
            input_settling: 0,
            pushed: 0,
        };
        pipeline.reset();
        pipeline
    }

    /// Replaces the correction (the filters' state is kept: it is in linearized
    /// units, which a new calibration changes, so callers normally [`Self::reset`]).
    pub fn set_correction(&mut self, correction: ProbeCorrection<T>) {
        self.correction = correction;
    }

    /// Replaces the limit-filter settings (they are in linearized units, which a
    /// calibration defines).
    pub fn set_limits(&mut self, accelerometer: LimitConfig<T>, magnetometer: LimitConfig<T>) {
        self.accelerometer_limit = accelerometer;
        self.magnetometer_limit = magnetometer;
    }

    /// Replaces what surveys are checked against.
    pub fn set_check(&mut self, check: SurveyCheck<T>) {
        self.check = check;
    }

    /// What surveys are checked against.
    pub fn check(&self) -> &SurveyCheck<T> {
        &self.check
    }

    /// Forgets all filter state.
    pub fn reset(&mut self) {
        // In place, one channel at a time: a whole new array would be a
        // several-kilobyte temporary on a small stack.
        for (i, l) in self.state.limits.iter_mut().enumerate() {
            *l = crate::filter::LimitFilter::new();
            self.state.fir.reset(i);
        }
        self.pushed = 0;
    }

    /// How many samples after a reset are still an upstream filter's start-up
    /// transient (an anti-alias decimator's priming,
    /// [`crate::filter::DecimatorCoefficients::settle_outputs`]): `settled` then
    /// waits for `N` samples after them, so that the FIR's whole history is real.
    pub fn set_input_settling(&mut self, samples: u32) {
        self.input_settling = samples;
    }

    /// Stage 1 alone: the linearized gravity and field of a raw sample, for an
    /// acquisition that decimates between linearization and the limit filter
    /// (the sensors' nonlinearity acts on the instantaneous signal, so it is
    /// undone before any averaging).
    #[inline]
    pub fn linearize(&self, g_raw: Vec3<T>, b_raw: Vec3<T>) -> (Vec3<T>, Vec3<T>) {
        (
            self.correction.accelerometer.linearize(g_raw),
            self.correction.magnetometer.linearize(b_raw),
        )
    }

    /// Processes one raw sample; `None` until every channel has had a finite sample.
    pub fn push(&mut self, g_raw: Vec3<T>, b_raw: Vec3<T>) -> Option<PipelineOutput<T>> {
        let (g, b) = self.linearize(g_raw, b_raw);
        self.push_linearized(g, b)
    }

    /// Stages 2–3 (limit, FIR, align) on a linearized sample ([`Self::linearize`],
    /// then decimated); `None` until every channel has had a finite sample.
    pub fn push_linearized(&mut self, g: Vec3<T>, b: Vec3<T>) -> Option<PipelineOutput<T>> {
        let [gx, gy, gz] = g.to_array();
        let [bx, by, bz] = b.to_array();
        let mut out = [T::zero(); 6];
        let mut held = 0u8;
        let mut complete = true;
        let inputs = [gx, gy, gz, bx, by, bz];
        for (i, ((lf, x), y)) in self
            .state
            .limits
            .iter_mut()
            .zip(inputs)
            .zip(out.iter_mut())
            .enumerate()
        {
            let limit = if i < 3 {
                &self.accelerometer_limit
            } else {
                &self.magnetometer_limit
            };
            // The limit filter; the FIR is primed with the channel's first
            // accepted sample (as `ChannelFilter` does).
            let first = lf.last().is_none();
            let (v, outcome) = lf.process(limit, x);
            match v {
                Some(v) => {
                    if first {
                        self.state.fir.prime(i, v);
                    }
                    *y = v;
                    if outcome == LimitOutcome::Held {
                        held |= 1 << i;
                    }
                }
                None => complete = false,
            }
        }
        if !complete {
            return None;
        }
        self.pushed = self.pushed.saturating_add(1);
        let [gx, gy, gz, bx, by, bz] = self.state.fir.process_all(&self.fir, out);
        Some(PipelineOutput {
            gravity: self.correction.accelerometer.align(Vec3::new(gx, gy, gz)),
            field: self.correction.magnetometer.align(Vec3::new(bx, by, bz)),
            // Every channel's FIR has had each of these samples since its reset.
            settled: self.pushed as usize >= self.input_settling as usize + N,
            held,
        })
    }

    /// Processes one raw sample through every stage, to a checked survey; `None`
    /// until every channel has had a finite sample.
    pub fn push_survey(&mut self, g_raw: Vec3<T>, b_raw: Vec3<T>) -> Option<SurveyOutput<T>> {
        let vectors = self.push(g_raw, b_raw)?;
        Some(SurveyOutput {
            checked: self.check.survey(vectors.gravity, vectors.field),
            vectors,
        })
    }
}
