//! The probe's per-sample pipeline (DESIGN.md "Data flow"): linearize each axis →
//! limit filter per channel → FIR low-pass per channel → non-orthogonality and
//! misalignment per triad.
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
//! of ramping up from zero; [`PipelineOutput::settled`] turns true once every delay
//! line has seen `N` real samples.

use crate::filter::{FirCoefficients, FirState, LimitConfig, LimitFilter, LimitOutcome};
use crate::{ProbeCorrection, Real, Vec3};

/// One sensor channel: limit filter then FIR.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelFilter<T, const N: usize> {
    limit: LimitFilter<T>,
    fir: FirState<T, N>,
}

impl<T: Real, const N: usize> Default for ChannelFilter<T, N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real, const N: usize> ChannelFilter<T, N> {
    /// A channel that has seen nothing.
    #[inline(always)]
    pub const fn new() -> Self {
        Self {
            limit: LimitFilter::new(),
            fir: FirState::new(),
        }
    }

    /// Filters one sample; `None` until the channel's first finite sample.
    #[inline]
    pub fn process(
        &mut self,
        limit: &LimitConfig<T>,
        fir: &FirCoefficients<T, N>,
        x: T,
    ) -> Option<(T, LimitOutcome)> {
        let first = self.limit.last().is_none();
        let (y, outcome) = self.limit.process(limit, x);
        let y = y?;
        if first {
            self.fir.prime(y);
        }
        Some((self.fir.process(fir, y), outcome))
    }

    /// Forgets this channel's state.
    pub fn reset(&mut self) {
        self.limit = LimitFilter::new();
        self.fir.reset();
    }

    /// True once the FIR has seen `N` samples since start-up.
    pub fn is_settled(&self) -> bool {
        self.fir.is_settled()
    }
}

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

/// The six channels' filter state (limit filters and FIR histories, `2N` samples
/// each): the bulk of a probe's RAM, kept apart from the pipeline's settings.
///
/// Rust cannot promise to build a several-kilobyte value in place, and every
/// temporary copy costs a firmware stack that much. [`PipelineState::new`] is a
/// `const fn` whose value is all zero bits, so firmware keeps the state in a
/// `static` (in `.bss`: no flash, no copy) and lends it to a [`ProbePipeline`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PipelineState<T, const N: usize> {
    channels: [ChannelFilter<T, N>; 6],
}

impl<T: Real, const N: usize> Default for PipelineState<T, N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real, const N: usize> PipelineState<T, N> {
    /// Six channels that have seen nothing.
    pub const fn new() -> Self {
        Self {
            channels: [ChannelFilter::new(); 6],
        }
    }
}

/// The whole six-channel pipeline with one shared FIR, running on a borrowed
/// [`PipelineState`].
#[derive(Debug)]
pub struct ProbePipeline<'s, T, const N: usize> {
    correction: ProbeCorrection<T>,
    fir: FirCoefficients<T, N>,
    accelerometer_limit: LimitConfig<T>,
    magnetometer_limit: LimitConfig<T>,
    state: &'s mut PipelineState<T, N>,
}

impl<'s, T: Real, const N: usize> ProbePipeline<'s, T, N> {
    /// A pipeline with the given correction, FIR and limit settings (accelerometer
    /// deviation in g, magnetometer in nT) on `state`, which it resets.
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
            state,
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

    /// Forgets all filter state.
    pub fn reset(&mut self) {
        // In place, one channel at a time: a whole new array would be a
        // several-kilobyte temporary on a small stack.
        for c in &mut self.state.channels {
            c.reset();
        }
    }

    /// Processes one raw sample; `None` until every channel has had a finite sample.
    pub fn push(&mut self, g_raw: Vec3<T>, b_raw: Vec3<T>) -> Option<PipelineOutput<T>> {
        let [gx, gy, gz] = self.correction.accelerometer.linearize(g_raw).to_array();
        let [bx, by, bz] = self.correction.magnetometer.linearize(b_raw).to_array();
        let mut out = [T::zero(); 6];
        let mut held = 0u8;
        let mut complete = true;
        let inputs = [gx, gy, gz, bx, by, bz];
        for (i, ((ch, x), y)) in self
            .state
            .channels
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
            match ch.process(limit, &self.fir, x) {
                Some((v, outcome)) => {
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
        let [gx, gy, gz, bx, by, bz] = out;
        Some(PipelineOutput {
            gravity: self.correction.accelerometer.align(Vec3::new(gx, gy, gz)),
            field: self.correction.magnetometer.align(Vec3::new(bx, by, bz)),
            settled: self.state.channels.iter().all(ChannelFilter::is_settled),
            held,
        })
    }
}
