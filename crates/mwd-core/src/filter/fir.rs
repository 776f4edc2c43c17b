//! Streaming FIR with a compile-time tap capacity `N`, no allocation.
//!
//! The delay line is stored twice in a row (`[[T; N]; 2]`, contiguous), so the `N`
//! most recent samples are always one contiguous slice: no modulo in the inner loop.
//! The dot product runs on eight independent accumulators, which lets the compiler
//! use SIMD on the host and keeps the FPU pipeline busy on a Cortex-M4F.

use crate::Real;

/// More taps than the filter's capacity `N`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{taps} taps do not fit a filter of capacity {capacity}")]
pub struct TooManyTaps {
    /// Taps given.
    pub taps: usize,
    /// The capacity `N`.
    pub capacity: usize,
}

/// FIR coefficients `h[0..N]` (shared by every channel that uses them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirCoefficients<T, const N: usize> {
    h: [T; N],
    taps: usize,
}

impl<T: Real, const N: usize> FirCoefficients<T, N> {
    /// Coefficients from `taps` (at most `N`; the rest are zero, which leaves the
    /// response and the delay `(taps − 1) / 2` unchanged).
    pub fn new(taps: &[T]) -> Result<Self, TooManyTaps> {
        if taps.len() > N {
            return Err(TooManyTaps {
                taps: taps.len(),
                capacity: N,
            });
        }
        let mut h = [T::zero(); N];
        for (d, s) in h.iter_mut().zip(taps) {
            *d = *s;
        }
        Ok(Self {
            h,
            taps: taps.len(),
        })
    }

    /// The designed taps (without the zero padding).
    pub fn taps(&self) -> &[T] {
        self.h.get(..self.taps).unwrap_or(&[])
    }

    /// Group delay in samples of a symmetric (linear-phase) design.
    pub fn delay(&self) -> usize {
        self.taps.saturating_sub(1) / 2
    }
}

/// One channel's FIR delay line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirState<T, const N: usize> {
    line: [[T; N]; 2],
    head: usize,
    seen: usize,
}

impl<T: Real, const N: usize> Default for FirState<T, N> {
    fn default() -> Self {
        Self::new()
    }
}

#[inline(always)]
fn dot<T: Real>(a: &[T], b: &[T]) -> T {
    const LANES: usize = 8;
    let (ac, ar) = a.as_chunks::<LANES>();
    let (bc, br) = b.as_chunks::<LANES>();
    let mut acc = [T::zero(); LANES];
    for (x, y) in ac.iter().zip(bc) {
        for ((s, p), q) in acc.iter_mut().zip(x).zip(y) {
            *s = *s + *p * *q;
        }
    }
    let mut tail = T::zero();
    for (p, q) in ar.iter().zip(br) {
        tail = tail + *p * *q;
    }
    let [a0, a1, a2, a3, a4, a5, a6, a7] = acc;
    ((a0 + a4) + (a2 + a6)) + ((a1 + a5) + (a3 + a7)) + tail
}

impl<T: Real, const N: usize> FirState<T, N> {
    /// An empty (all-zero) delay line.
    pub fn new() -> Self {
        Self {
            line: [[T::zero(); N]; 2],
            head: 0,
            seen: 0,
        }
    }

    /// Zeroes the delay line.
    pub fn reset(&mut self) {
        *self = Self::new();
    }

    /// Fills the delay line with `x`, as if `x` had been the input forever: the
    /// output then starts at the steady state instead of ramping up from zero. It
    /// does not count towards [`Self::is_settled`], which counts real samples.
    pub fn prime(&mut self, x: T) {
        self.line = [[x; N]; 2];
        self.seen = 0;
    }

    /// True once the delay line holds `N` real samples (the output is no longer a
    /// start-up transient).
    pub fn is_settled(&self) -> bool {
        self.seen >= N
    }

    /// Filters one sample.
    #[inline]
    pub fn process(&mut self, c: &FirCoefficients<T, N>, x: T) -> T {
        let i = self.head;
        let flat = self.line.as_flattened_mut();
        if let Some(s) = flat.get_mut(i) {
            *s = x;
        }
        if let Some(s) = flat.get_mut(i + N) {
            *s = x;
        }
        // flat[i] is the newest sample and flat[i + k] the one k samples older.
        let y = match flat.get(i..i + N) {
            Some(window) => dot(&c.h, window),
            None => T::zero(),
        };
        self.head = if i == 0 { N.saturating_sub(1) } else { i - 1 };
        self.seen = self.seen.saturating_add(1);
        y
    }

    /// Filters a block: `output[k]` gets the filtered `input[k]`, for as many samples
    /// as the shorter of the two holds (returned).
    pub fn process_block(
        &mut self,
        c: &FirCoefficients<T, N>,
        input: &[T],
        output: &mut [T],
    ) -> usize {
        let mut n = 0;
        for (x, y) in input.iter().zip(output.iter_mut()) {
            *y = self.process(c, *x);
            n += 1;
        }
        n
    }

    /// Filters a block in place.
    pub fn process_in_place(&mut self, c: &FirCoefficients<T, N>, data: &mut [T]) {
        for x in data.iter_mut() {
            *x = self.process(c, *x);
        }
    }
}

/// Direct convolution `y[n] = Σ h[k]·x[n−k]` with zero initial state, in `f64`: the
/// textbook definition the streaming filter is checked against.
pub fn direct_convolution(h: &[f64], x: &[f64], y: &mut [f64]) {
    for (n, out) in y.iter_mut().enumerate().take(x.len()) {
        *out = h
            .iter()
            .enumerate()
            .filter_map(|(k, hk)| n.checked_sub(k).and_then(|j| x.get(j)).map(|xj| hk * xj))
            .sum();
    }
}
