//! Symmetric windows for the window-method FIR design, as `scipy.signal.get_window(…,
//! fftbins=False)` defines them.

use core::f64::consts::PI;

/// A design window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Window {
    /// Rectangular (scipy `boxcar`): transition 1.8π/N, 21 dB.
    Rectangular,
    /// Hann: transition 6.2π/N, 44 dB.
    Hann,
    /// Hamming (the paper's choice): transition 6.6π/N, 53 dB.
    Hamming,
    /// Blackman: transition 11π/N, 74 dB.
    Blackman,
    /// Kaiser with shape parameter β.
    Kaiser {
        /// Shape parameter β (0 is rectangular).
        beta: f64,
    },
}

impl Window {
    /// Transition-width factor `k` in `Δω = k·π / N`; `None` for Kaiser, whose order
    /// comes from the attenuation formula instead.
    pub fn transition_factor(&self) -> Option<f64> {
        match self {
            Window::Rectangular => Some(1.8),
            Window::Hann => Some(6.2),
            Window::Hamming => Some(6.6),
            Window::Blackman => Some(11.0),
            Window::Kaiser { .. } => None,
        }
    }

    /// The minimum stopband attenuation the window guarantees, dB.
    pub fn attenuation_db(&self) -> f64 {
        match *self {
            Window::Rectangular => 21.0,
            Window::Hann => 44.0,
            Window::Hamming => 53.0,
            Window::Blackman => 74.0,
            Window::Kaiser { beta } => kaiser_attenuation(beta),
        }
    }

    /// The lower-case name (scipy's, except `rectangular` for `boxcar`).
    pub fn name(&self) -> &'static str {
        match self {
            Window::Rectangular => "rectangular",
            Window::Hann => "hann",
            Window::Hamming => "hamming",
            Window::Blackman => "blackman",
            Window::Kaiser { .. } => "kaiser",
        }
    }

    /// Window value at sample `k` of `n` (symmetric, peak 1 at the centre).
    pub fn value(&self, k: usize, n: usize) -> f64 {
        if n <= 1 {
            return 1.0;
        }
        let x = 2.0 * PI * k as f64 / (n - 1) as f64;
        match *self {
            Window::Rectangular => 1.0,
            Window::Hann => 0.5 - 0.5 * libm::cos(x),
            Window::Hamming => 0.54 - 0.46 * libm::cos(x),
            Window::Blackman => 0.42 - 0.5 * libm::cos(x) + 0.08 * libm::cos(2.0 * x),
            Window::Kaiser { beta } => {
                let alpha = (n - 1) as f64 / 2.0;
                let r = (k as f64 - alpha) / alpha;
                bessel_i0(beta * libm::sqrt((1.0 - r * r).max(0.0))) / bessel_i0(beta)
            }
        }
    }
}

/// Kaiser's β for a stopband attenuation of `a` dB (Kaiser 1974, as scipy's
/// `kaiser_beta`).
pub fn kaiser_beta(a: f64) -> f64 {
    if a > 50.0 {
        0.1102 * (a - 8.7)
    } else if a >= 21.0 {
        0.5842 * libm::pow(a - 21.0, 0.4) + 0.07886 * (a - 21.0)
    } else {
        0.0
    }
}

/// The attenuation a Kaiser window of shape `beta` gives: the inverse of
/// [`kaiser_beta`] (bisection on the monotonic middle branch).
pub fn kaiser_attenuation(beta: f64) -> f64 {
    if beta.is_nan() || beta <= 0.0 {
        return 21.0;
    }
    if beta >= kaiser_beta(50.0) {
        return beta / 0.1102 + 8.7;
    }
    let (mut lo, mut hi) = (21.0, 50.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if kaiser_beta(mid) < beta {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Modified Bessel function of the first kind, order 0, by its power series
/// (converges for every β a filter uses; terms fall below 1e-17 relative).
pub(crate) fn bessel_i0(x: f64) -> f64 {
    let q = x * x / 4.0;
    let mut term = 1.0;
    let mut sum = 1.0;
    for k in 1..500 {
        let kf = k as f64;
        term *= q / (kf * kf);
        sum += term;
        if term < sum * 1e-17 {
            break;
        }
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn i0_matches_tabulated_values() {
        // Abramowitz & Stegun table 9.8: I0(1) = 1.266065878, I0(5) = 27.23987182.
        assert!((bessel_i0(0.0) - 1.0).abs() < 1e-15);
        assert!((bessel_i0(1.0) - 1.266_065_877_752_008).abs() < 1e-12);
        assert!((bessel_i0(5.0) - 27.239_871_823_604_45).abs() < 1e-9);
    }

    // kaiser_beta and kaiser_attenuation against scipy: tests/filters.rs.
}
