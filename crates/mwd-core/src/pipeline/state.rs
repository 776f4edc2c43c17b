//! The six channels' filter state, kept apart from the pipeline's settings.

use crate::filter::{FirHistories, LimitFilter};
use crate::Real;

/// The six channels' filter state (limit filters and FIR histories, `7N` samples
/// for the six, [`FirHistories`]): the bulk of a probe's RAM, kept apart from the
/// pipeline's settings.
///
/// Rust cannot promise to build a several-kilobyte value in place, and every
/// temporary copy costs a firmware stack that much. [`PipelineState::new`] is a
/// `const fn` whose value is all zero bits, so firmware keeps the state in a
/// `static` (in `.bss`: no flash, no copy) and lends it to a [`ProbePipeline`](super::ProbePipeline).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PipelineState<T, const N: usize> {
    pub(super) limits: [LimitFilter<T>; 6],
    pub(super) fir: FirHistories<T, N>,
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
            limits: [LimitFilter::new(); 6],
            fir: FirHistories::new(),
        }
    }
}
