//! Sensor noise without `std` or allocation.

/// A small, fast, seedable generator (SplitMix64) with Gaussian samples by
/// Box–Muller: enough for sensor noise, and no allocation or `std`.
#[derive(Debug, Clone)]
pub struct Noise {
    state: u64,
    spare: Option<f64>,
}

impl Noise {
    /// A generator from `seed` (the same seed gives the same noise).
    pub fn new(seed: u64) -> Self {
        Self {
            state: seed,
            spare: None,
        }
    }

    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1].
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }

    /// Standard normal.
    pub fn gaussian(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let r = libm::sqrt(-2.0 * libm::log(self.uniform()));
        let (s, c) = libm::sincos(2.0 * core::f64::consts::PI * self.uniform());
        self.spare = Some(r * s);
        r * c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_noise_and_roughly_standard_normal() {
        let (mut a, mut b) = (Noise::new(4), Noise::new(4));
        let xs: [f64; 4000] = core::array::from_fn(|_| a.gaussian());
        assert!(xs.iter().all(|x| *x == b.gaussian()));
        let mean = xs.iter().sum::<f64>() / 4000.0;
        let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / 4000.0;
        assert!(
            mean.abs() < 0.06 && (var - 1.0).abs() < 0.08,
            "{mean} {var}"
        );
    }
}
