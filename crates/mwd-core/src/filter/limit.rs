//! The limit filter (paper §2.2): a sample that jumps further than the allowed
//! deviation from the last accepted one is a spike: it is dropped and the last
//! accepted value is held.
//!
//! A pure limit filter locks out after a genuine step (every later sample is "too
//! far"). This one re-acquires: rejected samples that agree with each other (each
//! within the allowed deviation of the rejected one before it) are counted, and
//! after `reacquire_after` of them in a row the newest is accepted as the new level.
//! Isolated spikes, or bursts of disagreeing spikes, never re-acquire.
//!
//! Start-up: the first finite sample is accepted as is (there is nothing to compare
//! it with). A non-finite sample is always rejected and breaks a re-acquisition run.

use crate::Real;

/// A limit filter's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitConfig<T> {
    max_step: T,
    reacquire_after: u16,
}

/// An invalid limit-filter setting.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum LimitConfigError {
    /// The allowed deviation is not a positive finite number.
    #[error("the limit filter's allowed deviation must be a positive finite number")]
    MaxStep,
}

impl<T: Real> LimitConfig<T> {
    /// Allowed deviation `max_step` (in the channel's unit) and the number of
    /// consecutive consistent rejections after which a new level is accepted
    /// (0: never, the paper's pure limit filter).
    pub fn new(max_step: T, reacquire_after: u16) -> Result<Self, LimitConfigError> {
        if max_step.is_finite() && max_step > T::zero() {
            Ok(Self {
                max_step,
                reacquire_after,
            })
        } else {
            Err(LimitConfigError::MaxStep)
        }
    }

    /// A limit filter that accepts every finite sample (for channels in unknown
    /// units): an infinite allowed deviation, which holds even where `x − last`
    /// overflows.
    pub fn disabled() -> Self {
        Self {
            max_step: T::infinity(),
            reacquire_after: 0,
        }
    }

    /// The allowed deviation.
    pub fn max_step(&self) -> T {
        self.max_step
    }

    /// The re-acquisition count.
    pub fn reacquire_after(&self) -> u16 {
        self.reacquire_after
    }
}

/// What the filter did with a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LimitOutcome {
    /// Within the allowed deviation (or the first sample): passed on.
    Accepted,
    /// Rejected: the last accepted value was held.
    Held,
    /// Rejected so often, consistently, that it was accepted as a new level.
    Reacquired,
}

/// One channel's limit-filter state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LimitFilter<T> {
    last: Option<T>,
    candidate: T,
    run: u16,
}

impl<T: Real> LimitFilter<T> {
    /// A filter that has seen nothing.
    pub const fn new() -> Self {
        Self {
            last: None,
            candidate: T::ZERO,
            run: 0,
        }
    }

    /// The last accepted value.
    pub fn last(&self) -> Option<T> {
        self.last
    }

    /// Filters `x`: the value to pass on (`None` until a finite sample has arrived)
    /// and what was done.
    pub fn process(&mut self, cfg: &LimitConfig<T>, x: T) -> (Option<T>, LimitOutcome) {
        if !x.is_finite() {
            self.run = 0;
            return (self.last, LimitOutcome::Held);
        }
        let Some(last) = self.last else {
            self.last = Some(x);
            return (self.last, LimitOutcome::Accepted);
        };
        if (x - last).abs() <= cfg.max_step {
            self.last = Some(x);
            self.run = 0;
            return (self.last, LimitOutcome::Accepted);
        }
        if self.run > 0 && (x - self.candidate).abs() <= cfg.max_step {
            self.run = self.run.saturating_add(1);
        } else {
            self.run = 1;
        }
        self.candidate = x;
        if cfg.reacquire_after > 0 && self.run >= cfg.reacquire_after {
            self.last = Some(x);
            self.run = 0;
            return (self.last, LimitOutcome::Reacquired);
        }
        (self.last, LimitOutcome::Held)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(cfg: &LimitConfig<f64>, xs: &[f64]) -> ([f64; 16], [LimitOutcome; 16]) {
        let mut f = LimitFilter::new();
        let mut out = [0.0; 16];
        let mut what = [LimitOutcome::Accepted; 16];
        for (i, x) in xs.iter().enumerate() {
            let (y, o) = f.process(cfg, *x);
            out[i] = y.unwrap();
            what[i] = o;
        }
        (out, what)
    }

    #[test]
    fn drops_spikes_and_holds() {
        let cfg = LimitConfig::new(1.0, 3).unwrap();
        let (y, _) = run(&cfg, &[0.0, 0.5, 9.0, 0.7, -8.0, f64::NAN, 1.2]);
        assert_eq!(&y[..7], &[0.0, 0.5, 0.5, 0.7, 0.7, 0.7, 1.2]);
    }

    #[test]
    fn reacquires_a_genuine_step_but_not_scattered_spikes() {
        use LimitOutcome::*;
        let cfg = LimitConfig::new(1.0, 3).unwrap();
        let (y, o) = run(&cfg, &[0.0, 5.0, 5.1, 5.2, 5.3]);
        assert_eq!(&y[..5], &[0.0, 0.0, 0.0, 5.2, 5.3]);
        assert_eq!(&o[..5], &[Accepted, Held, Held, Reacquired, Accepted]);
        // Three rejected samples in a row that disagree with each other.
        let (y, _) = run(&cfg, &[0.0, 5.0, -5.0, 9.0, 0.1]);
        assert_eq!(&y[..5], &[0.0, 0.0, 0.0, 0.0, 0.1]);
        // The pure limit filter (0) locks out, as the paper's would.
        let pure = LimitConfig::new(1.0, 0).unwrap();
        let (y, _) = run(&pure, &[0.0, 5.0, 5.0, 5.0, 5.0, 5.0]);
        assert_eq!(&y[..6], &[0.0; 6]);
    }

    #[test]
    fn first_finite_sample_starts_the_filter() {
        let cfg = LimitConfig::new(1.0, 3).unwrap();
        let mut f = LimitFilter::new();
        assert_eq!(f.process(&cfg, f64::NAN), (None, LimitOutcome::Held));
        assert_eq!(f.process(&cfg, 42.0), (Some(42.0), LimitOutcome::Accepted));
        assert!(LimitConfig::new(0.0, 3).is_err());
        assert!(LimitConfig::new(f64::NAN, 3).is_err());
    }
}
