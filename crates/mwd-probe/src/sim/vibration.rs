//! Disturbances of a probe at the ADC's rate: drill-string vibration on the
//! accelerometers and mud-pump pulsation on the magnetometers, as tones and as
//! random vibration in a band (a random-phase multisine: components at random
//! frequencies in the band, equal amplitudes, random phases, the usual way a
//! vibration controller synthesizes a flat random spectrum).
//!
//! Nothing is stored per component: each one's frequency and phase follow from
//! the seed and its index by a hash, so a simulated probe in firmware carries the
//! description only. The disturbance has its own seed, so the sensor noise is
//! the same sequence with and without it.

/// Most tones per triad.
pub const MAX_TONES: usize = 4;

/// Components of a random-vibration band, per axis.
pub const RANDOM_COMPONENTS: usize = 24;

/// A sinusoid on each axis of a triad (each axis its own phase).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tone {
    /// Frequency, Hz.
    pub frequency_hz: f64,
    /// Amplitude per axis, in the triad's unit (g or nT).
    pub amplitude: f64,
}

/// Random vibration, flat between two frequencies, on each axis of a triad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RandomBand {
    /// Lower edge, Hz.
    pub low_hz: f64,
    /// Upper edge, Hz.
    pub high_hz: f64,
    /// RMS per axis, in the triad's unit.
    pub rms: f64,
}

/// What disturbs one triad.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriadDisturbance {
    /// Tones.
    pub tones: heapless::Vec<Tone, MAX_TONES>,
    /// Random vibration.
    pub random: Option<RandomBand>,
}

/// What disturbs the probe: each triad's tones and random vibration.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Disturbance {
    /// On the accelerometers, g.
    pub accelerometer: TriadDisturbance,
    /// On the magnetometers, nT.
    pub magnetometer: TriadDisturbance,
    /// Seed of the components' random frequencies and phases.
    pub seed: u64,
}

/// Why a disturbance cannot be simulated.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DisturbanceError {
    /// A frequency outside `0 < f < ADC rate / 2` (above it the ADC's own
    /// digital filter would have removed it; the simulation would fold it).
    #[error(
        "{triad} {what} {frequency} Hz must lie between 0 and half the ADC rate ({nyquist} Hz)"
    )]
    Frequency {
        /// `"accelerometer"` or `"magnetometer"`.
        triad: &'static str,
        /// `"tone"`, `"random band low edge"`, `"random band high edge"`.
        what: &'static str,
        /// The frequency, Hz.
        frequency: f64,
        /// Half the ADC rate, Hz.
        nyquist: f64,
    },
    /// An amplitude or RMS that is negative or not finite.
    #[error("{triad} {what} {value} must be a finite number ≥ 0")]
    Amplitude {
        /// `"accelerometer"` or `"magnetometer"`.
        triad: &'static str,
        /// `"tone amplitude"` or `"random RMS"`.
        what: &'static str,
        /// The value.
        value: f64,
    },
    /// This build has no disturbance simulation (`mwd-probe` without its
    /// `disturbance` feature).
    #[error("this build simulates no vibration or pulsation (feature `disturbance`)")]
    NotBuiltIn,
    /// A random band whose edges are not increasing.
    #[error("{triad} random band: low edge {low} Hz must be below the high edge {high} Hz")]
    Band {
        /// `"accelerometer"` or `"magnetometer"`.
        triad: &'static str,
        /// Low edge, Hz.
        low: f64,
        /// High edge, Hz.
        high: f64,
    },
}

#[cfg(feature = "disturbance")]
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Uniform in [0, 1) from a key.
#[cfg(feature = "disturbance")]
fn unit(key: u64) -> f64 {
    (mix(key) >> 11) as f64 / (1u64 << 53) as f64
}

impl TriadDisturbance {
    #[cfg(feature = "disturbance")]
    fn check(&self, triad: &'static str, nyquist: f64) -> Result<(), DisturbanceError> {
        let freq = |what, f: f64| {
            if f.is_finite() && f > 0.0 && f < nyquist {
                Ok(())
            } else {
                Err(DisturbanceError::Frequency {
                    triad,
                    what,
                    frequency: f,
                    nyquist,
                })
            }
        };
        let amp = |what, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(DisturbanceError::Amplitude {
                    triad,
                    what,
                    value: v,
                })
            }
        };
        for t in &self.tones {
            freq("tone", t.frequency_hz)?;
            amp("tone amplitude", t.amplitude)?;
        }
        if let Some(r) = self.random {
            freq("random band low edge", r.low_hz)?;
            freq("random band high edge", r.high_hz)?;
            amp("random RMS", r.rms)?;
            if r.low_hz >= r.high_hz {
                return Err(DisturbanceError::Band {
                    triad,
                    low: r.low_hz,
                    high: r.high_hz,
                });
            }
        }
        Ok(())
    }

    /// The disturbance on `axis` at time `t` (s); `key` tells triads apart.
    #[cfg(feature = "disturbance")]
    fn at(&self, seed: u64, key: u64, axis: u64, t: f64) -> f64 {
        use core::f64::consts::TAU;
        let base = mix(seed ^ key.wrapping_mul(0x9E37_79B9_7F4A_7C15))
            ^ axis.wrapping_mul(0xD1B5_4A32_D192_ED03);
        let mut v = 0.0;
        for (i, tone) in self.tones.iter().enumerate() {
            let phase = TAU * unit(base ^ (i as u64).wrapping_mul(0xA24B_AED4_963E_E407));
            v += tone.amplitude * libm::sin(TAU * tone.frequency_hz * t + phase);
        }
        if let Some(r) = self.random {
            // Equal components: RMS² = K·a²/2.
            let a = r.rms * libm::sqrt(2.0 / RANDOM_COMPONENTS as f64);
            for i in 0..RANDOM_COMPONENTS as u64 {
                let k = base ^ (0x100 + i).wrapping_mul(0x9FB2_1C65_1E98_DF25);
                let f = r.low_hz + (r.high_hz - r.low_hz) * unit(k);
                let phase = TAU * unit(k ^ 0x5555_5555_5555_5555);
                v += a * libm::sin(TAU * f * t + phase);
            }
        }
        v
    }
}

impl Disturbance {
    /// None at all.
    pub fn none() -> Self {
        Self::default()
    }

    /// True when nothing disturbs the probe.
    pub fn is_none(&self) -> bool {
        let quiet = |d: &TriadDisturbance| d.tones.is_empty() && d.random.is_none();
        quiet(&self.accelerometer) && quiet(&self.magnetometer)
    }

    /// Checks the frequencies against an ADC at `adc_rate_hz` and the sizes.
    #[cfg(feature = "disturbance")]
    pub fn check(&self, adc_rate_hz: f64) -> Result<(), DisturbanceError> {
        let nyquist = adc_rate_hz / 2.0;
        self.accelerometer.check("accelerometer", nyquist)?;
        self.magnetometer.check("magnetometer", nyquist)
    }

    /// The disturbance added to gravity (g) and field (nT) at time `t`, s.
    #[cfg(feature = "disturbance")]
    pub fn at(&self, t: f64) -> ([f64; 3], [f64; 3]) {
        let a = &self.accelerometer;
        let m = &self.magnetometer;
        (
            [0, 1, 2].map(|axis| a.at(self.seed, 1, axis, t)),
            [0, 1, 2].map(|axis| m.at(self.seed, 2, axis, t)),
        )
    }
}
