//! Anti-alias decimation from the ADC's rate to the pipeline's: a cascade of
//! linear-phase FIR stages, each low-passing and keeping one sample in `M`.
//!
//! Each stage runs in the transposed polyphase form: every input is multiplied
//! into the partial sums of the `⌈L/M⌉` outputs it belongs to, and a sum is handed
//! on when its last input has arrived. The state is those partial sums, not an
//! input history: `⌈L/M⌉` numbers per stage instead of `L` (7 instead of 65 for a
//! 65-tap stage decimating by 10), which is what lets six channels decimate
//! within a probe's RAM. The arithmetic is the direct form's: each output is the
//! sum of the same `L` products.
//!
//! As with [`super::FirCoefficients`], coefficients and state are separate types:
//! one [`DecimatorCoefficients`] serves the six channels, whose partial sums live
//! in one [`DecimatorState`] of `K` channels (they share the block phases, which
//! are counted once). The taps are kept in polyphase order (for each phase of the
//! block, the taps it meets, contiguous), so the per-input loop is a plain
//! multiply-add over two contiguous rows. Output `m` of a stage is `Σ h[k]·x[mM + M − 1 − k]` (it is
//! emitted with the last input of its block), so a cascade of total factor `R`
//! emits output `s` with input `sR + R − 1`: a whole number of blocks since the
//! first input.
use crate::Real;

/// Most stages a cascade may have.
pub const MAX_DECIMATION_STAGES: usize = 4;

/// Why a cascade cannot be built from the given stages.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum DecimatorError {
    /// More stages than [`MAX_DECIMATION_STAGES`].
    #[error("{0} decimation stages, at most {MAX_DECIMATION_STAGES}")]
    TooManyStages(usize),
    /// A stage decimates by 0 or by more than 65 535.
    #[error("decimation stage {stage}: factor {factor} must be 1…65535")]
    BadFactor {
        /// The stage, from 0.
        stage: usize,
        /// Its factor.
        factor: usize,
    },
    /// A stage without taps.
    #[error("decimation stage {0} has no taps")]
    NoTaps(usize),
    /// The taps of all stages do not fit the capacity.
    #[error("the decimator needs {needed} taps, more than its capacity {capacity}")]
    TooManyTaps {
        /// Taps of all stages.
        needed: usize,
        /// The capacity.
        capacity: usize,
    },
    /// A tap is NaN or infinite.
    #[error("decimation stage {0} has a tap that is not a finite number")]
    NonFiniteTap(usize),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
struct Stage {
    factor: u16,
    taps: u16,
    /// Where this stage's `factor × accumulators` polyphase slots begin in the
    /// packed array: row `r` holds `h[r + jM]`, `j = 0…accumulators − 1` (zero
    /// past the last tap).
    offset: u16,
    /// Where its partial sums begin in a state's array.
    acc_offset: u16,
    /// `⌈taps / factor⌉`: outputs one input contributes to.
    accumulators: u16,
}

/// A cascade's taps, in polyphase order, with each stage's factor (shared by
/// every channel). `C` counts slots: `M·⌈L/M⌉` per stage (a few more than `L`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecimatorCoefficients<T, const C: usize> {
    taps: [T; C],
    stages: [Stage; MAX_DECIMATION_STAGES],
    count: usize,
}

impl<T: Real, const C: usize> DecimatorCoefficients<T, C> {
    /// No stages: every input is an output (an ADC already at the pipeline rate).
    pub fn passthrough() -> Self {
        Self {
            taps: [T::zero(); C],
            stages: [Stage::default(); MAX_DECIMATION_STAGES],
            count: 0,
        }
    }

    /// A cascade from `(factor, taps)` per stage, first stage (the ADC side) first.
    pub fn new(stages: &[(usize, &[T])]) -> Result<Self, DecimatorError> {
        if stages.len() > MAX_DECIMATION_STAGES {
            return Err(DecimatorError::TooManyStages(stages.len()));
        }
        let needed: usize = stages
            .iter()
            .map(|(m, t)| {
                let m = (*m).max(1);
                t.len().div_ceil(m) * m
            })
            .sum();
        if needed > C || needed > usize::from(u16::MAX) {
            return Err(DecimatorError::TooManyTaps {
                needed,
                capacity: C,
            });
        }
        let mut out = Self::passthrough();
        let (mut offset, mut acc_offset) = (0usize, 0usize);
        for (i, ((factor, taps), slot)) in stages.iter().zip(out.stages.iter_mut()).enumerate() {
            let f = u16::try_from(*factor).ok().filter(|f| *f > 0).ok_or(
                DecimatorError::BadFactor {
                    stage: i,
                    factor: *factor,
                },
            )?;
            if taps.is_empty() {
                return Err(DecimatorError::NoTaps(i));
            }
            if taps.iter().any(|h| !h.is_finite()) {
                return Err(DecimatorError::NonFiniteTap(i));
            }
            // `f > 0` (above); `max` tells the compiler too, so no division-by-
            // zero path is left in firmware.
            let m = usize::from(f).max(1);
            let accumulators = taps.len().div_ceil(m);
            let slots = out
                .taps
                .get_mut(offset..offset + m * accumulators)
                .unwrap_or(&mut []);
            for (k, h) in taps.iter().enumerate() {
                if let Some(d) = slots.get_mut((k % m) * accumulators + k / m) {
                    *d = *h;
                }
            }
            // Both below `needed ≤ u16::MAX` (checked above), and the partial sums
            // (at most one per tap) too.
            *slot = Stage {
                factor: f,
                taps: taps.len() as u16,
                offset: offset as u16,
                acc_offset: acc_offset as u16,
                accumulators: accumulators as u16,
            };
            offset += m * accumulators;
            acc_offset += accumulators;
        }
        out.count = stages.len();
        Ok(out)
    }

    fn active(&self) -> &[Stage] {
        self.stages.get(..self.count).unwrap_or(&[])
    }

    /// Number of stages (0: pass-through).
    pub fn stages(&self) -> usize {
        self.count
    }

    /// Stage `i`'s factor and number of taps.
    pub fn stage(&self, i: usize) -> Option<(usize, usize)> {
        let s = self.active().get(i)?;
        Some((usize::from(s.factor), usize::from(s.taps)))
    }

    /// Tap `k` of stage `i`, `h[k]`.
    pub fn tap(&self, i: usize, k: usize) -> Option<T> {
        let s = self.active().get(i)?;
        if k >= usize::from(s.taps) {
            return None;
        }
        let (m, n) = (usize::from(s.factor).max(1), usize::from(s.accumulators));
        self.taps
            .get(usize::from(s.offset) + (k % m) * n + k / m)
            .copied()
    }

    /// Polyphase slots of all stages (what the capacity `C` must hold).
    pub fn slots(&self) -> usize {
        self.active()
            .iter()
            .map(|s| usize::from(s.factor) * usize::from(s.accumulators))
            .sum()
    }

    /// The whole cascade's factor `R` (inputs per output).
    pub fn factor(&self) -> usize {
        self.active()
            .iter()
            .map(|s| usize::from(s.factor))
            .product()
    }

    /// Taps of all stages.
    pub fn taps(&self) -> usize {
        self.active().iter().map(|s| usize::from(s.taps)).sum()
    }

    /// Partial sums a channel's [`DecimatorState`] must hold.
    pub fn accumulators(&self) -> usize {
        self.active()
            .iter()
            .map(|s| usize::from(s.accumulators))
            .sum()
    }

    /// Length of the cascade's impulse response, input samples:
    /// `L₁ + (L₂ − 1)·M₁ + (L₃ − 1)·M₁M₂ + …`.
    pub fn span(&self) -> usize {
        let (mut span, mut step) = (1usize, 1usize);
        for s in self.active() {
            span += (usize::from(s.taps) - 1) * step;
            step *= usize::from(s.factor);
        }
        span
    }

    /// Group delay, input samples (linear phase: half the span).
    pub fn delay_samples(&self) -> usize {
        (self.span() - 1) / 2
    }

    /// Outputs after a restart before one depends on real input only:
    /// `⌈span / R⌉` (the priming transient, which the pipeline's `settled` waits
    /// out).
    pub fn settle_outputs(&self) -> usize {
        self.span().div_ceil(self.factor().max(1))
    }
}

/// `a[k] += h·x[k]`, written out for six channels (a probe's), which keeps the
/// inputs in registers and loads each tap once even at `opt-level = "s"`.
#[inline(always)]
fn mac<T: Real, const K: usize>(a: &mut [T; K], h: T, x: &[T; K]) {
    if let (Some(a6), Some(x6)) = (a.first_chunk_mut::<6>(), x.first_chunk::<6>()) {
        let [a0, a1, a2, a3, a4, a5] = a6;
        let [x0, x1, x2, x3, x4, x5] = *x6;
        *a0 = *a0 + h * x0;
        *a1 = *a1 + h * x1;
        *a2 = *a2 + h * x2;
        *a3 = *a3 + h * x3;
        *a4 = *a4 + h * x4;
        *a5 = *a5 + h * x5;
        if K == 6 {
            return;
        }
    }
    let skip = if K >= 6 { 6 } else { 0 };
    for (a, x) in a.iter_mut().zip(x).skip(skip) {
        *a = *a + h * *x;
    }
}

/// The partial sums of `K` channels and their shared block phases.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecimatorState<T, const A: usize, const K: usize = 1> {
    /// Partial sum `j` of every channel side by side: one tap, loaded once,
    /// meets the `K` channels' inputs.
    acc: [[T; K]; A],
    phase: [u16; MAX_DECIMATION_STAGES],
    /// False until the first block start after [`Self::new`] or [`Self::reset`],
    /// where the state is primed with that input (all zero bits when new).
    running: bool,
    outputs: u32,
}

impl<T: Real, const A: usize, const K: usize> Default for DecimatorState<T, A, K> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real, const A: usize, const K: usize> DecimatorState<T, A, K> {
    /// A state that will prime itself with its first input.
    pub const fn new() -> Self {
        Self {
            acc: [[T::ZERO; K]; A],
            phase: [0; MAX_DECIMATION_STAGES],
            running: false,
            outputs: 0,
        }
    }

    /// Restarts at the next block boundary: inputs until then are dropped (the
    /// block in progress gives no output), and the first input of the next block
    /// primes the state as if it had been the input forever. Blocks keep their
    /// place in time, so outputs stay one per `R` inputs since the first.
    pub fn reset(&mut self) {
        self.running = false;
    }

    /// Zero history, running from now: the response of a filter at rest (for
    /// comparison with a reference implementation).
    pub fn clear(&mut self) {
        self.acc = [[T::zero(); K]; A];
        self.phase = [0; MAX_DECIMATION_STAGES];
        self.running = true;
        self.outputs = 0;
    }

    /// True once `c`'s outputs depend on real input only (see
    /// [`DecimatorCoefficients::settle_outputs`]).
    pub fn is_settled<const C: usize>(&self, c: &DecimatorCoefficients<T, C>) -> bool {
        self.running && self.outputs as usize >= c.settle_outputs()
    }

    /// Outputs since the last restart (saturating).
    pub fn outputs(&self) -> u32 {
        self.outputs
    }

    /// Fills the partial sums as if `x` had been every input so far (at a block
    /// start): output `m + j` has had `x·Σ_{k ≥ (j+1)M} h[k]`.
    fn prime<const C: usize>(&mut self, c: &DecimatorCoefficients<T, C>, x: &[T; K]) {
        for (i, s) in c.active().iter().enumerate() {
            let m = usize::from(s.factor);
            let (a0, n) = (usize::from(s.acc_offset), usize::from(s.accumulators));
            for j in 0..n {
                let tail = ((j + 1) * m..usize::from(s.taps))
                    .filter_map(|k| c.tap(i, k))
                    .fold(T::zero(), |a, h| a + h);
                if let Some(a) = self.acc.get_mut(a0 + j) {
                    for (a, v) in a.iter_mut().zip(x) {
                        *a = *v * tail;
                    }
                }
            }
        }
    }

    /// Takes one input per channel; returns one output per channel at the end of
    /// each block of `R` inputs (`None` otherwise, and for the block in progress
    /// at a restart).
    #[inline]
    pub fn process<const C: usize>(
        &mut self,
        c: &DecimatorCoefficients<T, C>,
        x: [T; K],
    ) -> Option<[T; K]> {
        let stages = c.active();
        if !self.running && self.phase.iter().take(stages.len()).all(|p| *p == 0) {
            self.prime(c, &x);
            self.running = true;
            self.outputs = 0;
        }
        let mut v = x;
        for (s, phase) in stages.iter().zip(self.phase.iter_mut()) {
            let m = usize::from(s.factor);
            let p = usize::from(*phase);
            let (a0, n) = (usize::from(s.acc_offset), usize::from(s.accumulators));
            if self.running {
                // This input is tap `r + jM` of the output `j` blocks ahead: row r.
                let row = usize::from(s.offset) + (m - 1 - p) * n;
                let row = c.taps.get(row..row + n).unwrap_or(&[]);
                let accs = self.acc.get_mut(a0..a0 + n).unwrap_or(&mut []);
                for (a, h) in accs.iter_mut().zip(row) {
                    mac(a, *h, &v);
                }
            }
            if p + 1 < m {
                *phase += 1;
                return None;
            }
            *phase = 0;
            // The oldest sum is complete: hand it on, shift the others down.
            let accs = self.acc.get_mut(a0..a0 + n).unwrap_or(&mut []);
            let mut prev: Option<&mut [T; K]> = None;
            for a in accs.iter_mut() {
                match prev {
                    Some(p) => *p = *a,
                    None => v = *a,
                }
                prev = Some(a);
            }
            if let Some(p) = prev {
                *p = [T::zero(); K];
            }
        }
        if !self.running {
            return None;
        }
        self.outputs = self.outputs.saturating_add(1);
        Some(v)
    }
}
