//! Streaming FIR with a compile-time tap capacity `N`, no allocation.
//!
//! The state keeps the input history in time order in a buffer of `2N` samples
//! (`[[T; N]; 2]`, contiguous). A new sample is appended; when the buffer is full the
//! newest `N` samples are moved to the front (once every `N` samples, about one copy
//! per sample). The `N` most recent samples are therefore always one contiguous slice:
//! no modulo in the inner loop, and a block of input is filtered in place in the
//! history, eight outputs at a time (each tap is loaded once for eight products),
//! which the compiler turns into SIMD on the host. The per-sample dot product runs on
//! independent accumulators (which keeps a Cortex-M4F's FPU pipeline busy); with
//! symmetric taps it adds each mirrored pair of samples first, one multiply per pair,
//! eight pairs per loop step. The history's empty state is all zero bits, so a state
//! in a `static` costs no flash.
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
    /// `h` reversed: `reversed[i]` multiplies the sample `N − 1 − i` steps old, so
    /// the dot product runs forward over the time-ordered history.
    reversed: [T; N],
    taps: usize,
    /// `h[k] = h[N−1−k]` over the whole capacity: the per-sample path then folds
    /// the pairs, one multiply for two taps.
    symmetric: bool,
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
        let mut reversed = [T::zero(); N];
        for (d, s) in reversed.iter_mut().rev().zip(taps) {
            *d = *s;
        }
        let symmetric = reversed
            .iter()
            .zip(reversed.iter().rev())
            .all(|(a, b)| a == b);
        Ok(Self {
            reversed,
            taps: taps.len(),
            symmetric,
        })
    }

    /// A filter that passes its input through unchanged (`h = [1]`; no taps when
    /// `N = 0`).
    pub fn passthrough() -> Self {
        let mut reversed = [T::zero(); N];
        if let Some(last) = reversed.last_mut() {
            *last = T::one();
        }
        Self {
            reversed,
            taps: N.min(1),
            symmetric: N <= 1,
        }
    }

    /// The designed taps `h[0..taps]` (without the zero padding), in order.
    pub fn tap(&self, k: usize) -> Option<T> {
        if k < self.taps {
            self.reversed.get(N - 1 - k).copied()
        } else {
            None
        }
    }

    /// Number of designed taps.
    pub fn len(&self) -> usize {
        self.taps
    }

    /// True when there are no taps.
    pub fn is_empty(&self) -> bool {
        self.taps == 0
    }

    /// Group delay in samples of a symmetric (linear-phase) design.
    pub fn delay(&self) -> usize {
        self.taps.saturating_sub(1) / 2
    }
}

/// One channel's FIR history.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirState<T, const N: usize> {
    /// Time-ordered history; `buf[start .. start + N]` are the last `N` inputs.
    buf: [[T; N]; 2],
    /// Where the last `N` inputs begin, in `0..=N` (zero when empty, so an empty
    /// state is all zero bits and a `static` of it costs no flash).
    start: usize,
    seen: usize,
}

impl<T: Real, const N: usize> Default for FirState<T, N> {
    fn default() -> Self {
        Self::new()
    }
}

const LANES: usize = 8;

#[inline(always)]
fn dot<T: Real>(a: &[T], b: &[T]) -> T {
    let (ac, ar) = a.as_chunks::<LANES>();
    let (bc, br) = b.as_chunks::<LANES>();
    // Written out lane by lane so it is unrolled at any optimization level
    // (`opt-level = "s"` firmware builds included).
    let z = T::zero();
    let (mut a0, mut a1, mut a2, mut a3, mut a4, mut a5, mut a6, mut a7) = (z, z, z, z, z, z, z, z);
    for (x, y) in ac.iter().zip(bc) {
        let [x0, x1, x2, x3, x4, x5, x6, x7] = *x;
        let [y0, y1, y2, y3, y4, y5, y6, y7] = *y;
        a0 = a0 + x0 * y0;
        a1 = a1 + x1 * y1;
        a2 = a2 + x2 * y2;
        a3 = a3 + x3 * y3;
        a4 = a4 + x4 * y4;
        a5 = a5 + x5 * y5;
        a6 = a6 + x6 * y6;
        a7 = a7 + x7 * y7;
    }
    let mut tail = T::zero();
    for (p, q) in ar.iter().zip(br) {
        tail = tail + *p * *q;
    }
    ((a0 + a4) + (a2 + a6)) + ((a1 + a5) + (a3 + a7)) + tail
}

/// `Σ h[i]·x[i]` for a symmetric `h` (linear phase): `Σ h[i]·(x[i] + x[n−1−i])`
/// over the first half, plus the middle tap: half the multiplies, four lanes.
#[inline(always)]
fn dot_symmetric<T: Real>(h: &[T], x: &[T]) -> T {
    let n = h.len().min(x.len());
    let half = n / 2;
    let z = T::zero();
    let (Some(hl), Some(xl), Some(xr)) = (h.get(..half), x.get(..half), x.get(n - half..n)) else {
        return dot(h, x);
    };
    let mid = if n % 2 == 1 {
        h.get(half).zip(x.get(half)).map_or(z, |(a, b)| *a * *b)
    } else {
        z
    };
    let (hc, hrem) = hl.as_chunks::<8>();
    let (xc, xrem) = xl.as_chunks::<8>();
    let (rrem, rc) = xr.as_rchunks::<8>();
    let (mut a0, mut a1, mut a2, mut a3) = (z, z, z, z);
    for ((h8, x8), r8) in hc.iter().zip(xc).zip(rc.iter().rev()) {
        let [h0, h1, h2, h3, h4, h5, h6, h7] = *h8;
        let [x0, x1, x2, x3, x4, x5, x6, x7] = *x8;
        let [r0, r1, r2, r3, r4, r5, r6, r7] = *r8;
        a0 = a0 + h0 * (x0 + r7);
        a1 = a1 + h1 * (x1 + r6);
        a2 = a2 + h2 * (x2 + r5);
        a3 = a3 + h3 * (x3 + r4);
        a0 = a0 + h4 * (x4 + r3);
        a1 = a1 + h5 * (x5 + r2);
        a2 = a2 + h6 * (x6 + r1);
        a3 = a3 + h7 * (x7 + r0);
    }
    // Then four pairs at a time, then one.
    let (hc, hrem) = hrem.as_chunks::<4>();
    let (xc, xrem) = xrem.as_chunks::<4>();
    let (rrem, rc) = rrem.as_rchunks::<4>();
    for ((h4, x4), r4) in hc.iter().zip(xc).zip(rc.iter().rev()) {
        let [h0, h1, h2, h3] = *h4;
        let [x0, x1, x2, x3] = *x4;
        let [r0, r1, r2, r3] = *r4;
        a0 = a0 + h0 * (x0 + r3);
        a1 = a1 + h1 * (x1 + r2);
        a2 = a2 + h2 * (x2 + r1);
        a3 = a3 + h3 * (x3 + r0);
    }
    let mut tail = mid;
    for ((hh, a), b) in hrem.iter().zip(xrem).zip(rrem.iter().rev()) {
        tail = tail + *hh * (*a + *b);
    }
    ((a0 + a2) + (a1 + a3)) + tail
}

/// Eight consecutive outputs: `out[j] = Σ_i h[i]·x[i + j]`, `x.len() ≥ h.len() + 7`.
#[inline(always)]
fn dot8<T: Real>(h: &[T], x: &[T]) -> [T; LANES] {
    let mut acc = [T::zero(); LANES];
    for (hi, w) in h.iter().zip(x.windows(LANES)) {
        if let Some(w) = w.first_chunk::<LANES>() {
            for (a, xv) in acc.iter_mut().zip(w) {
                *a = *a + *hi * *xv;
            }
        }
    }
    acc
}

impl<T: Real, const N: usize> FirState<T, N> {
    /// An empty (all-zero) history.
    #[inline(always)]
    pub const fn new() -> Self {
        Self {
            buf: [[T::ZERO; N]; 2],
            start: 0,
            seen: 0,
        }
    }

    /// Zeroes the history (in place: no temporary copy of the buffer).
    pub fn reset(&mut self) {
        self.buf.iter_mut().for_each(|half| half.fill(T::zero()));
        self.start = 0;
        self.seen = 0;
    }

    /// Fills the history with `x`, as if `x` had been the input forever: the output
    /// then starts at the steady state instead of ramping up from zero. It does not
    /// count towards [`Self::is_settled`], which counts real samples.
    pub fn prime(&mut self, x: T) {
        self.buf.iter_mut().for_each(|half| half.fill(x));
        self.start = 0;
        self.seen = 0;
    }

    /// True once the history holds `N` real samples (the output is no longer a
    /// start-up transient).
    pub fn is_settled(&self) -> bool {
        self.seen >= N
    }

    /// Moves the last `N` samples to the front when there is no room left.
    #[inline]
    fn make_room(&mut self) {
        if self.start >= N {
            let [front, back] = &mut self.buf;
            front.copy_from_slice(back);
            self.start = 0;
        }
    }

    /// Filters one sample.
    #[inline]
    pub fn process(&mut self, c: &FirCoefficients<T, N>, x: T) -> T {
        self.make_room();
        let start = self.start + 1;
        let flat = self.buf.as_flattened_mut();
        if let Some(s) = flat.get_mut(start + N - 1) {
            *s = x;
        }
        self.start = start;
        self.seen = self.seen.saturating_add(1);
        match flat.get(start..start + N) {
            Some(window) if c.symmetric => dot_symmetric(&c.reversed, window),
            Some(window) => dot(&c.reversed, window),
            None => T::zero(),
        }
    }

    /// Filters a block: `output[k]` gets the filtered `input[k]`, for as many samples
    /// as the shorter of the two holds (returned).
    pub fn process_block(
        &mut self,
        c: &FirCoefficients<T, N>,
        input: &[T],
        output: &mut [T],
    ) -> usize {
        let total = input.len().min(output.len());
        if N == 0 {
            // No taps: the response is zero (and there is no history to fill).
            output.iter_mut().take(total).for_each(|y| *y = T::zero());
            return total;
        }
        let (mut input, mut output) = (
            input.get(..total).unwrap_or(&[]),
            output.get_mut(..total).unwrap_or(&mut []),
        );
        while !input.is_empty() {
            self.make_room();
            let end = self.start + N;
            let take = (2 * N - end).min(input.len());
            let (now, rest) = input.split_at(take);
            let (out_now, out_rest) = core::mem::take(&mut output).split_at_mut(take);
            let flat = self.buf.as_flattened_mut();
            if let Some(dst) = flat.get_mut(end..end + take) {
                dst.copy_from_slice(now);
            }
            // Output j uses history flat[end + j + 1 − N ..= end + j].
            let base = end + 1 - N;
            let history = flat.get(base..end + take).unwrap_or(&[]);
            let (blocks, tail) = out_now.as_chunks_mut::<LANES>();
            for (b, out8) in blocks.iter_mut().enumerate() {
                if let Some(x) = history.get(b * LANES..b * LANES + N + LANES - 1) {
                    *out8 = dot8(&c.reversed, x);
                }
            }
            let done = blocks.len() * LANES;
            for (j, y) in tail.iter_mut().enumerate() {
                if let Some(x) = history.get(done + j..done + j + N) {
                    *y = dot(&c.reversed, x);
                }
            }
            self.start += take;
            self.seen = self.seen.saturating_add(take);
            input = rest;
            output = out_rest;
        }
        total
    }

    /// Filters a block in place.
    pub fn process_in_place(&mut self, c: &FirCoefficients<T, N>, data: &mut [T]) {
        for x in data.iter_mut() {
            *x = self.process(c, *x);
        }
    }
}

/// Channels a [`FirHistories`] holds: a probe's six.
pub const HISTORY_CHANNELS: usize = 6;

/// The FIR histories of six channels in `7N` samples instead of six
/// [`FirState`]s' `12N`: each channel has a run of `L = ⌊7N/6⌋` samples whose
/// last `N` are its window, contiguous; a new sample is appended, and when the
/// run is full its newest `N − 1` samples move to the front (once every
/// `L − N + 1` samples: every 19 for the paper's 111 taps). The window is then
/// filtered exactly as [`FirState`] filters its own, with the symmetric fold.
/// Empty state is all zero bits (a `static` costs no flash).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirHistories<T, const N: usize> {
    buf: [[T; N]; HISTORY_CHANNELS + 1],
    /// Per channel: samples appended beyond its first window (`end − N`).
    filled: [usize; HISTORY_CHANNELS],
}

impl<T: Real, const N: usize> Default for FirHistories<T, N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real, const N: usize> FirHistories<T, N> {
    /// Each channel's run of samples.
    const RUN: usize = N * (HISTORY_CHANNELS + 1) / HISTORY_CHANNELS;

    /// Empty (all-zero) histories.
    #[inline(always)]
    pub const fn new() -> Self {
        Self {
            buf: [[T::ZERO; N]; HISTORY_CHANNELS + 1],
            filled: [0; HISTORY_CHANNELS],
        }
    }

    fn run(&mut self, channel: usize) -> &mut [T] {
        let l = Self::RUN;
        self.buf
            .as_flattened_mut()
            .get_mut(channel * l..channel * l + l)
            .unwrap_or(&mut [])
    }

    /// Zeroes `channel`'s history.
    pub fn reset(&mut self, channel: usize) {
        self.run(channel).fill(T::zero());
        self.set(channel, 0);
    }

    /// Fills `channel`'s history with `x`, as if `x` had been its input forever
    /// (the caller counts real samples: the pipeline, which feeds all six at
    /// once, counts its samples once).
    pub fn prime(&mut self, channel: usize, x: T) {
        self.run(channel).fill(x);
        self.set(channel, 0);
    }

    fn set(&mut self, channel: usize, filled: usize) {
        if let Some(f) = self.filled.get_mut(channel) {
            *f = filled;
        }
    }

    /// Filters one sample of `channel` (0…5; another channel gives 0).
    #[inline]
    pub fn process(&mut self, channel: usize, c: &FirCoefficients<T, N>, x: T) -> T {
        let l = Self::RUN;
        let (Some(run), Some(filled)) = (
            self.buf
                .as_flattened_mut()
                .get_mut(channel * l..channel * l + l),
            self.filled.get_mut(channel),
        ) else {
            return T::zero();
        };
        Self::step(run, filled, c, x)
    }

    /// Filters one sample of each channel.
    #[inline(always)]
    pub fn process_all(
        &mut self,
        c: &FirCoefficients<T, N>,
        x: [T; HISTORY_CHANNELS],
    ) -> [T; HISTORY_CHANNELS] {
        let mut y = x;
        let runs = self
            .buf
            .as_flattened_mut()
            .chunks_exact_mut(Self::RUN.max(1));
        for (((run, filled), x), y) in runs.zip(self.filled.iter_mut()).zip(x).zip(y.iter_mut()) {
            *y = Self::step(run, filled, c, x);
        }
        y
    }

    /// One sample into one channel's run.
    #[inline(always)]
    fn step(run: &mut [T], filled: &mut usize, c: &FirCoefficients<T, N>, x: T) -> T {
        let l = Self::RUN;
        let mut end = N + *filled;
        if end >= l && run.len() == l && N > 0 {
            // Full: the newest N − 1 samples to the front, `B = L − N + 1` at a
            // time, front to back, so that no copy overlaps its source (B = 1 for
            // N < 6, whose run is the window itself).
            let step = l + 1 - N;
            let mut to = 0;
            while to + 1 < N {
                let n = step.min(N - 1 - to);
                if let Some((dst, src)) = run
                    .get_mut(to..to + step + n)
                    .and_then(|r| r.split_at_mut_checked(step))
                {
                    if let (Some(d), Some(s)) = (dst.get_mut(..n), src.get(..n)) {
                        d.copy_from_slice(s);
                    }
                }
                to += n;
            }
            end = N - 1;
        }
        if let Some(s) = run.get_mut(end) {
            *s = x;
        }
        end += 1;
        // The window as an array: its length is known where it is filtered.
        let start = end.saturating_sub(N);
        *filled = start;
        match run.get(start..).and_then(|w| w.first_chunk::<N>()) {
            Some(window) if c.symmetric => dot_symmetric(&c.reversed, window),
            Some(window) => dot(&c.reversed, window),
            None => T::zero(),
        }
    }
}
