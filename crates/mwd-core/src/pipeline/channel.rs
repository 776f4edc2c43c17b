//! One sensor channel: the limit filter, then the FIR (the nonlinear stage first).

use crate::filter::{FirCoefficients, FirState, LimitConfig, LimitFilter, LimitOutcome};
use crate::Real;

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
