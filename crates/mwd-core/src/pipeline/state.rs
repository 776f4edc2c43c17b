//! The six channels' filter state, kept apart from the pipeline's settings.

use super::ChannelFilter;
use crate::Real;

/// The six channels' filter state (limit filters and FIR histories, `2N` samples
/// each): the bulk of a probe's RAM, kept apart from the pipeline's settings.
///
/// Rust cannot promise to build a several-kilobyte value in place, and every
/// temporary copy costs a firmware stack that much. [`PipelineState::new`] is a
/// `const fn` whose value is all zero bits, so firmware keeps the state in a
/// `static` (in `.bss`: no flash, no copy) and lends it to a [`ProbePipeline`](super::ProbePipeline).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PipelineState<T, const N: usize> {
    pub(super) channels: [ChannelFilter<T, N>; 6],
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
