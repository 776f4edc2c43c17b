//! Window-method FIR low-pass design (paper §2.2), allocation-free.
//!
//! Two ways to ask for a filter: the paper's ([`FirSpec::Paper`]: data-signal centre
//! frequency `f0`, factor `n`, transition coefficient `Ct`, window → band edges,
//! order) and the plain one ([`FirSpec::Plain`]: taps, cutoff, window). Both give a
//! [`FirPlan`]; its taps equal `scipy.signal.firwin(taps, cutoff, window=…, fs=…)`.

use super::window::{kaiser_beta, Window};
use core::f64::consts::PI;

/// The most taps a design may have.
pub const MAX_DESIGN_TAPS: usize = 2047;

/// The window family for the paper's parameterization (Kaiser's β follows from the
/// attenuation asked for).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WindowFamily {
    /// Rectangular.
    Rectangular,
    /// Hann.
    Hann,
    /// Hamming (the paper's choice).
    Hamming,
    /// Blackman.
    Blackman,
    /// Kaiser: order and β from the attenuation.
    Kaiser,
}

/// What filter to design.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FirSpec {
    /// The paper's parameterization: pass edge `fp = (1+n)·f0`, stop edge
    /// `fs = fp·(1+Ct)`, cutoff midway, order from the window's transition width.
    Paper {
        /// Sampling rate, Hz (20 in the probe).
        sample_rate: f64,
        /// Centre frequency of the data signal, Hz (0.5…0.7).
        f0: f64,
        /// The factor `n` (0.5…0.7).
        n: f64,
        /// The transition coefficient `Ct` (0.2…0.8).
        ct: f64,
        /// The window family.
        window: WindowFamily,
        /// Required stopband attenuation, dB: mandatory for Kaiser; for the fixed
        /// windows, a check that the window reaches it.
        attenuation_db: Option<f64>,
    },
    /// Tap count, cutoff and window given directly.
    Plain {
        /// Sampling rate, Hz.
        sample_rate: f64,
        /// Number of taps (odd).
        taps: usize,
        /// Cutoff (−6 dB point of the ideal response), Hz.
        cutoff: f64,
        /// The window.
        window: Window,
    },
}

/// Band edges of a paper-style design.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandEdges {
    /// Pass edge, Hz.
    pub pass_hz: f64,
    /// Stop edge, Hz.
    pub stop_hz: f64,
    /// Pass edge, rad/sample.
    pub omega_p: f64,
    /// Stop edge, rad/sample.
    pub omega_s: f64,
    /// Transition width `Δω = ωs − ωp`, rad/sample.
    pub transition: f64,
}

/// A designed filter, before its taps are computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirPlan {
    /// Sampling rate, Hz.
    pub sample_rate: f64,
    /// Number of taps `N` (odd: type I, linear phase).
    pub taps: usize,
    /// Cutoff, Hz.
    pub cutoff_hz: f64,
    /// The window, with Kaiser's β resolved.
    pub window: Window,
    /// The stopband attenuation the window predicts, dB.
    pub predicted_attenuation_db: f64,
    /// Band edges, for a paper-style design.
    pub edges: Option<BandEdges>,
}

/// Why a filter cannot be designed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DesignError {
    /// A parameter is NaN or infinite.
    #[error("{0} must be a finite number")]
    NonFinite(&'static str),
    /// A parameter must be positive.
    #[error("{0} must be greater than 0")]
    NotPositive(&'static str),
    /// A parameter must not be negative.
    #[error("{name} must be ≥ 0 (got {value})")]
    Negative {
        /// The parameter.
        name: &'static str,
        /// What was given.
        value: f64,
    },
    /// The cutoff is not strictly between 0 and Nyquist.
    #[error(
        "cutoff {cutoff} Hz must lie strictly between 0 and the Nyquist frequency {nyquist} Hz"
    )]
    CutoffOutOfRange {
        /// Requested cutoff, Hz.
        cutoff: f64,
        /// Half the sampling rate, Hz.
        nyquist: f64,
    },
    /// The stop edge is at or above Nyquist.
    #[error(
        "stop edge {stop} Hz is at or above the Nyquist frequency {nyquist} Hz: lower f0, n or Ct"
    )]
    StopEdgeAboveNyquist {
        /// The stop edge, Hz.
        stop: f64,
        /// Half the sampling rate, Hz.
        nyquist: f64,
    },
    /// An even tap count (not linear-phase type I).
    #[error("{0} taps: use an odd number (type I linear phase, integer delay)")]
    EvenTaps(usize),
    /// More taps than the designer or the destination allows.
    #[error("the design needs {needed} taps, more than the maximum {max}")]
    TooManyTaps {
        /// Taps needed.
        needed: usize,
        /// The limit.
        max: usize,
    },
    /// The window cannot reach the requested attenuation.
    #[error("the {window} window reaches at most {max_db} dB, {wanted_db} dB was asked for: use a stronger window or Kaiser")]
    AttenuationUnreachable {
        /// The window's name.
        window: &'static str,
        /// What it reaches, dB.
        max_db: f64,
        /// What was asked, dB.
        wanted_db: f64,
    },
    /// Kaiser without an attenuation.
    #[error("a Kaiser design needs the stopband attenuation in dB")]
    AttenuationRequired,
    /// Kaiser attenuation outside what the formula covers.
    #[error("attenuation {0} dB is outside 21…200 dB for a Kaiser design")]
    AttenuationOutOfRange(f64),
    /// Kaiser β negative.
    #[error("Kaiser beta {0} must be ≥ 0")]
    NegativeBeta(f64),
    /// Kaiser β so large the window underflows to nothing (and I0(β) overflows).
    #[error("Kaiser beta {0} is above {MAX_KAISER_BETA} (beta 21 already gives 200 dB)")]
    BetaTooLarge(f64),
    /// The order formula asks for far more taps than allowed (the estimate, not
    /// a saturated count).
    #[error("the design needs about {estimate:.3e} taps, more than the maximum {max}")]
    OrderTooLarge {
        /// The order formula's value.
        estimate: f64,
        /// The limit.
        max: usize,
    },
}

/// Largest Kaiser β a design accepts.
pub const MAX_KAISER_BETA: f64 = 50.0;

fn finite(name: &'static str, v: f64) -> Result<f64, DesignError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(DesignError::NonFinite(name))
    }
}

fn positive(name: &'static str, v: f64) -> Result<f64, DesignError> {
    if finite(name, v)? > 0.0 {
        Ok(v)
    } else {
        Err(DesignError::NotPositive(name))
    }
}

pub(super) fn odd_at_least(n: f64) -> Result<usize, DesignError> {
    // Guard the cast: an order in the millions is refused, not wrapped.
    if n.is_nan() || n >= (MAX_DESIGN_TAPS * 4) as f64 {
        return Err(DesignError::OrderTooLarge {
            estimate: n,
            max: MAX_DESIGN_TAPS,
        });
    }
    // A hair of tolerance keeps 110.00000000000001 from becoming 111 → 113.
    let mut n = libm::ceil(n - 1e-9).max(3.0) as usize;
    if n.is_multiple_of(2) {
        n += 1;
    }
    if n > MAX_DESIGN_TAPS {
        return Err(DesignError::TooManyTaps {
            needed: n,
            max: MAX_DESIGN_TAPS,
        });
    }
    Ok(n)
}

impl FirSpec {
    /// The paper's example and the probe's filter: `f0` 0.5 Hz, `n` 0.5, `Ct` 0.8,
    /// Hamming (111 taps at 20 Hz).
    pub const fn paper_example(sample_rate: f64) -> Self {
        FirSpec::Paper {
            sample_rate,
            f0: 0.5,
            n: 0.5,
            ct: 0.8,
            window: WindowFamily::Hamming,
            attenuation_db: None,
        }
    }

    /// The sampling rate the design is for, Hz.
    pub const fn sample_rate(&self) -> f64 {
        match *self {
            FirSpec::Paper { sample_rate, .. } | FirSpec::Plain { sample_rate, .. } => sample_rate,
        }
    }

    /// The same design for another sampling rate (the paper's design then has
    /// another order; a plain design keeps its taps and cutoff in Hz).
    pub const fn with_sample_rate(mut self, hz: f64) -> Self {
        match &mut self {
            FirSpec::Paper { sample_rate, .. } | FirSpec::Plain { sample_rate, .. } => {
                *sample_rate = hz;
            }
        }
        self
    }

    /// Checks the parameters and works out the design.
    pub fn plan(&self) -> Result<FirPlan, DesignError> {
        match *self {
            FirSpec::Plain {
                sample_rate,
                taps,
                cutoff,
                window,
            } => {
                let nyquist = positive("sample rate", sample_rate)? / 2.0;
                let cutoff = finite("cutoff", cutoff)?;
                if !(cutoff > 0.0 && cutoff < nyquist) {
                    return Err(DesignError::CutoffOutOfRange { cutoff, nyquist });
                }
                if taps == 0 {
                    return Err(DesignError::NotPositive("taps"));
                }
                if taps.is_multiple_of(2) {
                    return Err(DesignError::EvenTaps(taps));
                }
                if taps > MAX_DESIGN_TAPS {
                    return Err(DesignError::TooManyTaps {
                        needed: taps,
                        max: MAX_DESIGN_TAPS,
                    });
                }
                if let Window::Kaiser { beta } = window {
                    if finite("Kaiser beta", beta)? < 0.0 {
                        return Err(DesignError::NegativeBeta(beta));
                    }
                    if beta > MAX_KAISER_BETA {
                        return Err(DesignError::BetaTooLarge(beta));
                    }
                }
                Ok(FirPlan {
                    sample_rate,
                    taps,
                    cutoff_hz: cutoff,
                    window,
                    predicted_attenuation_db: window.attenuation_db(),
                    edges: None,
                })
            }
            FirSpec::Paper {
                sample_rate,
                f0,
                n,
                ct,
                window,
                attenuation_db,
            } => {
                let nyquist = positive("sample rate", sample_rate)? / 2.0;
                positive("f0", f0)?;
                // n = 0 puts the pass edge at f0; below it the pass edge falls
                // under the data signal's centre frequency.
                if finite("n", n)? < 0.0 {
                    return Err(DesignError::Negative {
                        name: "n",
                        value: n,
                    });
                }
                positive("Ct", ct)?;
                if let Some(a) = attenuation_db {
                    finite("attenuation", a)?;
                }
                let pass_hz = (1.0 + n) * f0;
                let stop_hz = pass_hz * (1.0 + ct);
                if stop_hz >= nyquist {
                    return Err(DesignError::StopEdgeAboveNyquist {
                        stop: stop_hz,
                        nyquist,
                    });
                }
                let omega_p = 2.0 * PI * pass_hz / sample_rate;
                let omega_s = 2.0 * PI * stop_hz / sample_rate;
                let transition = omega_s - omega_p;
                // The fixed windows: order from the window's transition width.
                let fixed = |w: Window| {
                    if let Some(a) = attenuation_db {
                        if a > w.attenuation_db() {
                            return Err(DesignError::AttenuationUnreachable {
                                window: w.name(),
                                max_db: w.attenuation_db(),
                                wanted_db: a,
                            });
                        }
                    }
                    // Only Kaiser has no fixed factor; its order comes from the
                    // attenuation (the arm below).
                    let k = w
                        .transition_factor()
                        .ok_or(DesignError::AttenuationRequired)?;
                    Ok((w, odd_at_least(k * PI / transition)?))
                };
                // Every family by name: a new one cannot fall into another's design.
                let (window, taps) = match window {
                    WindowFamily::Rectangular => fixed(Window::Rectangular)?,
                    WindowFamily::Hann => fixed(Window::Hann)?,
                    WindowFamily::Hamming => fixed(Window::Hamming)?,
                    WindowFamily::Blackman => fixed(Window::Blackman)?,
                    WindowFamily::Kaiser => {
                        let a = attenuation_db.ok_or(DesignError::AttenuationRequired)?;
                        if !(21.0..=200.0).contains(&a) {
                            return Err(DesignError::AttenuationOutOfRange(a));
                        }
                        let n = (a - 8.0) / (2.285 * transition) + 1.0;
                        (
                            Window::Kaiser {
                                beta: kaiser_beta(a),
                            },
                            odd_at_least(n)?,
                        )
                    }
                };
                Ok(FirPlan {
                    sample_rate,
                    taps,
                    cutoff_hz: (pass_hz + stop_hz) / 2.0,
                    window,
                    predicted_attenuation_db: match window {
                        Window::Kaiser { .. } => attenuation_db.unwrap_or(0.0),
                        w => w.attenuation_db(),
                    },
                    edges: Some(BandEdges {
                        pass_hz,
                        stop_hz,
                        omega_p,
                        omega_s,
                        transition,
                    }),
                })
            }
        }
    }
}

impl FirPlan {
    /// Group delay, samples: `(N − 1) / 2` (0 for a plan without taps, which
    /// [`Self::taps_into`] refuses).
    pub fn delay_samples(&self) -> usize {
        self.taps.saturating_sub(1) / 2
    }

    /// Group delay, seconds.
    pub fn delay_seconds(&self) -> f64 {
        self.delay_samples() as f64 / self.sample_rate
    }

    /// Cutoff in rad/sample, `ωc`.
    pub fn omega_c(&self) -> f64 {
        2.0 * PI * self.cutoff_hz / self.sample_rate
    }

    /// Writes the taps `h[k] = (ωc/π)·sinc(ωc·(k−M)/π)·w[k]`, normalized to unit DC
    /// gain, into the start of `out`; returns the filled part. A plan with no taps
    /// (its fields are public, so one can be written by hand) is refused.
    pub fn taps_into<'a, T: crate::Real>(
        &self,
        out: &'a mut [T],
    ) -> Result<&'a mut [T], DesignError> {
        let last = self
            .taps
            .checked_sub(1)
            .ok_or(DesignError::NotPositive("taps"))?;
        let available = out.len();
        let out = out.get_mut(..self.taps).ok_or(DesignError::TooManyTaps {
            needed: self.taps,
            max: available,
        })?;
        let c = self.omega_c() / PI;
        let m = last as f64 / 2.0;
        let h = |k: usize| {
            let x = c * (k as f64 - m);
            let sinc = if x == 0.0 {
                1.0
            } else {
                libm::sin(PI * x) / (PI * x)
            };
            c * sinc * self.window.value(k, self.taps)
        };
        // Mirror the first half so the taps are exactly symmetric (linear phase to the
        // last bit; the FIR folds symmetric taps).
        let hs = |k: usize| h(k.min(last - k));
        let sum: f64 = (0..self.taps).map(hs).sum();
        for (k, o) in out.iter_mut().enumerate() {
            *o = T::of(hs(k) / sum);
        }
        Ok(out)
    }
}

/// `|H(f)|` of the filter `taps` at `f` Hz for sampling rate `sample_rate`.
pub fn magnitude_response(taps: &[f64], f: f64, sample_rate: f64) -> f64 {
    let w = 2.0 * PI * f / sample_rate;
    let (mut re, mut im) = (0.0, 0.0);
    for (k, h) in taps.iter().enumerate() {
        let (s, c) = libm::sincos(w * k as f64);
        re += h * c;
        im -= h * s;
    }
    libm::sqrt(re * re + im * im)
}
