//! Designing the anti-alias cascade with the window-method designer (Kaiser).
//!
//! Every stage is a Kaiser-window low-pass ([`FirSpec::Plain`], the same designer
//! as the paper's FIR) with its pass edge at the paper's pass edge and its stop
//! edge at `F − protect`, `F` the stage's output rate: whatever lies in the
//! stopband is attenuated before it folds, and whatever folds between `protect`
//! and `F/2` is removed by the stages after it, so at the pipeline rate nothing
//! folds into `0…protect` (0–10 Hz at 20 Hz) without the full attenuation.
//!
//! The stage factors are chosen among every ordering of the ratio's factors
//! into at most [`MAX_DECIMATION_STAGES`] stages, for the fewest
//! multiply-adds per ADC sample plus one per 512 bytes of RAM (taps, and each
//! channel's partial sums).

use super::decimate::{DecimatorCoefficients, DecimatorError, MAX_DECIMATION_STAGES};
use super::design::{odd_at_least, DesignError, FirPlan, FirSpec, MAX_DESIGN_TAPS};
use super::window::{kaiser_beta, Window};
use core::f64::consts::PI;

/// Largest ADC-to-pipeline ratio a design accepts (32 kSPS to 20 Hz is 1600).
pub const MAX_DECIMATION_RATIO: usize = 4096;

/// What cascade to design.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecimatorSpec {
    /// The ADC's data rate, Hz: a whole multiple of `output_rate`.
    pub adc_rate: f64,
    /// The pipeline rate, Hz.
    pub output_rate: f64,
    /// Passband edge, Hz (the paper's `fp = (1+n)·f0`).
    pub pass_hz: f64,
    /// Protected band `0…protect_hz` at the output, at most half the output rate.
    pub protect_hz: f64,
    /// Attenuation of everything that would fold into the protected band, dB.
    pub attenuation_db: f64,
}

/// Why a cascade cannot be designed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DecimatorDesignError {
    /// A parameter is NaN or infinite.
    #[error("{0} must be a finite number")]
    NonFinite(&'static str),
    /// A parameter must be positive.
    #[error("{0} must be greater than 0")]
    NotPositive(&'static str),
    /// The ADC rate is not a whole multiple of the output rate.
    #[error("the ADC rate {adc} Hz is not a whole multiple of the pipeline rate {output} Hz")]
    NotAMultiple {
        /// ADC rate, Hz.
        adc: f64,
        /// Output rate, Hz.
        output: f64,
    },
    /// The ratio is above [`MAX_DECIMATION_RATIO`].
    #[error("the ADC rate is {ratio} times the pipeline rate, at most {MAX_DECIMATION_RATIO}")]
    RatioTooLarge {
        /// ADC rate / output rate.
        ratio: f64,
    },
    /// The protected band reaches above the output's Nyquist frequency.
    #[error("the protected band {protect} Hz is above half the pipeline rate ({nyquist} Hz)")]
    ProtectAboveNyquist {
        /// Requested, Hz.
        protect: f64,
        /// Output rate / 2, Hz.
        nyquist: f64,
    },
    /// The pass edge is not below the protected band's edge.
    #[error("the pass edge {pass} Hz must be below the protected band's edge {protect} Hz")]
    PassAboveProtect {
        /// Pass edge, Hz.
        pass: f64,
        /// Protected edge, Hz.
        protect: f64,
    },
    /// Attenuation outside what Kaiser's formula covers.
    #[error("attenuation {0} dB is outside 21…200 dB")]
    AttenuationOutOfRange(f64),
    /// No split into stages has designs within the designer's tap limit.
    #[error("no cascade of at most {MAX_DECIMATION_STAGES} stages of at most {MAX_DESIGN_TAPS} taps reaches the attenuation")]
    NoCascade,
    /// A stage cannot be designed.
    #[error("decimation stage: {0}")]
    Stage(DesignError),
    /// The designed taps do not fit the destination.
    #[error(transparent)]
    Coefficients(DecimatorError),
}

/// A designed cascade, before its taps are computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecimatorPlan {
    /// ADC rate, Hz.
    pub adc_rate: f64,
    /// Output rate, Hz.
    pub output_rate: f64,
    stages: [(usize, Option<FirPlan>); MAX_DECIMATION_STAGES],
    count: usize,
}

fn finite(name: &'static str, v: f64) -> Result<f64, DecimatorDesignError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(DecimatorDesignError::NonFinite(name))
    }
}

fn positive(name: &'static str, v: f64) -> Result<f64, DecimatorDesignError> {
    if finite(name, v)? > 0.0 {
        Ok(v)
    } else {
        Err(DecimatorDesignError::NotPositive(name))
    }
}

/// Kaiser's order for a stage at `fs` from `pass` to `stop`, or `None` beyond the
/// designer's limit.
fn stage_taps(attenuation: f64, fs: f64, pass: f64, stop: f64) -> Option<usize> {
    let transition = 2.0 * PI * (stop - pass) / fs;
    let n = (attenuation - 8.0) / (2.285 * transition) + 1.0;
    odd_at_least(n).ok()
}

impl DecimatorSpec {
    /// The probe's cascade from `adc_rate` to 20 Hz: flat to the paper's pass edge
    /// (0.75 Hz), 0–10 Hz protected by 90 dB.
    pub const fn probe(adc_rate: f64) -> Self {
        Self {
            adc_rate,
            output_rate: 20.0,
            pass_hz: 0.75,
            protect_hz: 10.0,
            attenuation_db: 90.0,
        }
    }

    /// ADC rate / output rate, when it is a whole number in range.
    pub fn ratio(&self) -> Result<usize, DecimatorDesignError> {
        let adc = positive("ADC rate", self.adc_rate)?;
        let out = positive("output rate", self.output_rate)?;
        let r = adc / out;
        if r > MAX_DECIMATION_RATIO as f64 {
            return Err(DecimatorDesignError::RatioTooLarge { ratio: r });
        }
        let n = libm::round(r);
        if n < 1.0 || libm::fabs(r - n) > 1e-9 * n {
            return Err(DecimatorDesignError::NotAMultiple { adc, output: out });
        }
        Ok(n as usize)
    }

    /// Checks the parameters and chooses the stages.
    pub fn plan(&self) -> Result<DecimatorPlan, DecimatorDesignError> {
        let ratio = self.ratio()?;
        let pass = positive("pass edge", self.pass_hz)?;
        let protect = positive("protected band", self.protect_hz)?;
        let a = finite("attenuation", self.attenuation_db)?;
        if !(21.0..=200.0).contains(&a) {
            return Err(DecimatorDesignError::AttenuationOutOfRange(a));
        }
        let nyquist = self.output_rate / 2.0;
        if protect > nyquist {
            return Err(DecimatorDesignError::ProtectAboveNyquist { protect, nyquist });
        }
        if pass >= protect {
            return Err(DecimatorDesignError::PassAboveProtect { pass, protect });
        }
        let mut best: Option<(f64, usize, [usize; MAX_DECIMATION_STAGES])> = None;
        let mut factors = [1usize; MAX_DECIMATION_STAGES];
        self.search(ratio, 0, &mut factors, &mut best);
        let mut plan = DecimatorPlan {
            adc_rate: self.adc_rate,
            output_rate: self.output_rate,
            stages: [(1, None); MAX_DECIMATION_STAGES],
            count: 0,
        };
        if ratio == 1 {
            return Ok(plan);
        }
        let (_, count, factors) = best.ok_or(DecimatorDesignError::NoCascade)?;
        let beta = kaiser_beta(a);
        let mut fs = self.adc_rate;
        for (slot, m) in plan.stages.iter_mut().zip(factors).take(count) {
            let out = fs / m as f64;
            let stop = out - protect;
            let taps = stage_taps(a, fs, pass, stop).ok_or(DecimatorDesignError::NoCascade)?;
            let fir = FirSpec::Plain {
                sample_rate: fs,
                taps,
                cutoff: (pass + stop) / 2.0,
                window: Window::Kaiser { beta },
            }
            .plan()
            .map_err(DecimatorDesignError::Stage)?;
            *slot = (m, Some(fir));
            fs = out;
        }
        plan.count = count;
        Ok(plan)
    }

    /// The cost of the stages `factors` (first stage first), or `None` when one
    /// needs more taps than the designer makes.
    fn cost(&self, factors: &[usize]) -> Option<f64> {
        let (mut fs, mut step) = (self.adc_rate, 1.0);
        let (mut macs, mut taps, mut accs) = (0.0, 0usize, 0usize);
        for &m in factors {
            let out = fs / m as f64;
            let l = stage_taps(self.attenuation_db, fs, self.pass_hz, out - self.protect_hz)?;
            macs += l as f64 / m as f64 / step;
            taps += l;
            accs += (l - 1) / m + 1;
            step *= m as f64;
            fs = out;
        }
        // One multiply-add per ADC sample is worth 512 bytes: taps once, partial
        // sums per channel (six channels of f32).
        Some(macs + (4 * taps + 24 * accs) as f64 / 512.0)
    }

    /// Every ordered split of `rest` into stages ≥ 2 after `factors[..depth]`.
    fn search(
        &self,
        rest: usize,
        depth: usize,
        factors: &mut [usize; MAX_DECIMATION_STAGES],
        best: &mut Option<(f64, usize, [usize; MAX_DECIMATION_STAGES])>,
    ) {
        if rest == 1 {
            if depth == 0 {
                return;
            }
            if let Some(c) = factors.get(..depth).and_then(|f| self.cost(f)) {
                // Strictly better, so that among equals the fewer stages (found
                // first) stay.
                if best.is_none_or(|(b, n, _)| c < b || (c == b && depth < n)) {
                    *best = Some((c, depth, *factors));
                }
            }
            return;
        }
        if depth == MAX_DECIMATION_STAGES {
            return;
        }
        for m in 2..=rest {
            if rest.is_multiple_of(m) {
                if let Some(f) = factors.get_mut(depth) {
                    *f = m;
                }
                self.search(rest / m, depth + 1, factors, best);
            }
        }
    }
}

impl DecimatorPlan {
    /// Number of stages (0 when the ADC runs at the pipeline rate).
    pub fn stages(&self) -> usize {
        self.count
    }

    /// Stage `i`: its factor and its FIR design (at its input rate).
    pub fn stage(&self, i: usize) -> Option<(usize, FirPlan)> {
        if i >= self.count {
            return None;
        }
        let (m, plan) = self.stages.get(i)?;
        Some((*m, (*plan)?))
    }

    /// The whole factor, ADC samples per output.
    pub fn ratio(&self) -> usize {
        (0..self.count)
            .filter_map(|i| self.stage(i))
            .map(|(m, _)| m)
            .product()
    }

    /// Taps of all stages.
    pub fn taps(&self) -> usize {
        (0..self.count)
            .filter_map(|i| self.stage(i))
            .map(|(_, p)| p.taps)
            .sum()
    }

    /// Polyphase slots of all stages (`M·⌈L/M⌉` each): the capacity a
    /// [`DecimatorCoefficients`] needs.
    pub fn slots(&self) -> usize {
        (0..self.count)
            .filter_map(|i| self.stage(i))
            .map(|(m, p)| p.taps.div_ceil(m) * m)
            .sum()
    }

    /// Group delay, seconds: `Σ (Lᵢ − 1)/2` at each stage's input rate.
    pub fn delay_seconds(&self) -> f64 {
        (0..self.count)
            .filter_map(|i| self.stage(i))
            .map(|(_, p)| p.delay_seconds())
            .sum()
    }

    /// The taps, computed and packed for a cascade of capacity `C`.
    pub fn coefficients<T: crate::Real, const C: usize>(
        &self,
    ) -> Result<DecimatorCoefficients<T, C>, DecimatorDesignError> {
        let mut buf = [T::zero(); C];
        let mut spans = [(1usize, 0usize, 0usize); MAX_DECIMATION_STAGES];
        let mut offset = 0;
        for (i, span) in spans.iter_mut().enumerate().take(self.count) {
            let Some((m, p)) = self.stage(i) else {
                continue;
            };
            let room = buf.get_mut(offset..).unwrap_or(&mut []);
            let t = p.taps_into(room).map_err(|_| {
                DecimatorDesignError::Coefficients(DecimatorError::TooManyTaps {
                    needed: self.slots(),
                    capacity: C,
                })
            })?;
            *span = (m, offset, t.len());
            offset += t.len();
        }
        let mut stages: [(usize, &[T]); MAX_DECIMATION_STAGES] = [(1, &[]); MAX_DECIMATION_STAGES];
        for (s, (m, o, n)) in stages.iter_mut().zip(spans) {
            *s = (m, buf.get(o..o + n).unwrap_or(&[]));
        }
        DecimatorCoefficients::new(stages.get(..self.count).unwrap_or(&[]))
            .map_err(DecimatorDesignError::Coefficients)
    }
}

impl<T: crate::Real, const C: usize> DecimatorCoefficients<T, C> {
    /// `|H(f)|` of the cascade at `f` Hz for an ADC at `adc_rate`: the product of
    /// the stages' responses, each at its own input rate (the single-rate
    /// equivalent `H₁(z)·H₂(z^M₁)·…` before the last fold).
    pub fn magnitude_response(&self, f: f64, adc_rate: f64) -> f64 {
        let (mut h, mut fs) = (1.0, adc_rate);
        for i in 0..self.stages() {
            if let Some((m, taps)) = self.stage(i) {
                let w = 2.0 * PI * f / fs;
                let (mut re, mut im) = (0.0, 0.0);
                for k in 0..taps {
                    let t = self.tap(i, k).unwrap_or(T::zero()).to_f64_lossless();
                    let (s, c) = libm::sincos(w * k as f64);
                    re += t * c;
                    im -= t * s;
                }
                h *= libm::sqrt(re * re + im * im);
                fs /= m as f64;
            }
        }
        h
    }
}
