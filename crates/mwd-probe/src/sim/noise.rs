//! Sensor noise without `std` or allocation.

/// A small, fast, seedable generator (SplitMix64) with near-Gaussian samples:
/// the sum of twelve uniforms less six (Irwin–Hall: mean 0, variance 1, tails
/// cut at ±6σ). Integer arithmetic only: the simulated probe draws six numbers
/// per ADC conversion, and on a Cortex-M4F a Box–Muller transform (logarithm,
/// square root, sine and cosine in software double precision) cost some
/// 8 000 instructions a pair. No allocation or `std`.
#[derive(Debug, Clone)]
pub struct Noise {
    state: u64,
}

impl Noise {
    /// A generator from `seed` (the same seed gives the same noise).
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Standard (near-)normal: twelve 16-bit uniforms from three draws.
    pub fn gaussian(&mut self) -> f64 {
        let mut sum: u64 = 0;
        for _ in 0..3 {
            let z = self.next_u64();
            sum += (z & 0xFFFF) + ((z >> 16) & 0xFFFF) + ((z >> 32) & 0xFFFF) + (z >> 48);
        }
        // Each uniform is (k + ½) / 65536, k = 0…65535: the sum's mean is 6.
        (sum as f64 + 6.0) / 65_536.0 - 6.0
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
