//! The simulated probe's temperature over time (its oven): a constant, a ramp, or
//! a logged series. No `std`, no allocation: a series is borrowed for the life of
//! the program (the emulator reads it from a file once).

/// Lowest temperature a profile may reach, °C (absolute zero).
pub const MIN_C: f64 = -273.15;
/// Highest, °C: what the link's centi-°C (`i16`) hold.
pub const MAX_C: f64 = 327.67;

/// Why a temperature profile is refused.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum ProfileError {
    /// A temperature is not a finite number in [`MIN_C`]…[`MAX_C`].
    Temperature(f64),
    /// A ramp's rate is not a finite number > 0 °C/min.
    Rate(f64),
    /// A series without points.
    Empty,
    /// A series point whose time is not finite or not after the previous point's.
    Time {
        /// Index of the point.
        index: usize,
        /// Its time, s.
        t_s: f64,
    },
}

impl core::fmt::Display for ProfileError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ProfileError::Temperature(t) => write!(
                f,
                "temperature {t} °C: must be a finite number from {MIN_C} to {MAX_C} °C"
            ),
            ProfileError::Rate(r) => write!(f, "rate {r} °C/min: must be a finite number > 0"),
            ProfileError::Empty => f.write_str("a temperature series needs at least one point"),
            ProfileError::Time { index, t_s } => write!(
                f,
                "point {}: time {t_s} s must be a finite number after the previous point's",
                index + 1
            ),
        }
    }
}

impl core::error::Error for ProfileError {}

/// The probe's temperature as a function of time since the profile started.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TemperatureProfile {
    /// Always this, °C.
    Constant(f64),
    /// From `from_c` towards `to_c` at `rate_c_per_min`, then held at `to_c`.
    Ramp {
        /// Start, °C.
        from_c: f64,
        /// End, °C.
        to_c: f64,
        /// Rate of change, °C per minute (> 0).
        rate_c_per_min: f64,
    },
    /// A logged series of `(t_s, temp_c)` points, times increasing: linear between
    /// points, the first point's temperature before it, the last's after.
    Series(&'static [(f64, f64)]),
}

fn temperature(t: f64) -> Result<f64, ProfileError> {
    if t.is_finite() && (MIN_C..=MAX_C).contains(&t) {
        Ok(t)
    } else {
        Err(ProfileError::Temperature(t))
    }
}

impl TemperatureProfile {
    /// A constant temperature, checked.
    pub fn constant(temp_c: f64) -> Result<Self, ProfileError> {
        Ok(Self::Constant(temperature(temp_c)?))
    }

    /// A ramp, checked.
    pub fn ramp(from_c: f64, to_c: f64, rate_c_per_min: f64) -> Result<Self, ProfileError> {
        if !(rate_c_per_min.is_finite() && rate_c_per_min > 0.0) {
            return Err(ProfileError::Rate(rate_c_per_min));
        }
        Ok(Self::Ramp {
            from_c: temperature(from_c)?,
            to_c: temperature(to_c)?,
            rate_c_per_min,
        })
    }

    /// A logged series, checked: at least one point, times finite and strictly
    /// increasing, temperatures in range.
    pub fn series(points: &'static [(f64, f64)]) -> Result<Self, ProfileError> {
        if points.is_empty() {
            return Err(ProfileError::Empty);
        }
        let mut last = f64::NEG_INFINITY;
        for (index, &(t_s, temp_c)) in points.iter().enumerate() {
            if !(t_s.is_finite() && t_s > last) {
                return Err(ProfileError::Time { index, t_s });
            }
            temperature(temp_c)?;
            last = t_s;
        }
        Ok(Self::Series(points))
    }

    /// The temperature `t_s` seconds after the profile started, °C.
    pub fn at(&self, t_s: f64) -> f64 {
        match *self {
            TemperatureProfile::Constant(c) => c,
            TemperatureProfile::Ramp {
                from_c,
                to_c,
                rate_c_per_min,
            } => {
                let moved = rate_c_per_min * t_s.max(0.0) / 60.0;
                if to_c >= from_c {
                    (from_c + moved).min(to_c)
                } else {
                    (from_c - moved).max(to_c)
                }
            }
            TemperatureProfile::Series(points) => {
                let Some(&(t0, c0)) = points.first() else {
                    return 0.0;
                };
                if t_s <= t0 {
                    return c0;
                }
                // The last point at or before t_s, and the one after it.
                let i = points.partition_point(|&(t, _)| t <= t_s);
                match (points.get(i.wrapping_sub(1)), points.get(i)) {
                    (Some(&(ta, ca)), Some(&(tb, cb))) => ca + (cb - ca) * (t_s - ta) / (tb - ta),
                    (Some(&(_, c)), None) => c,
                    _ => c0,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles_follow_their_definition() {
        let c = TemperatureProfile::constant(60.0).unwrap();
        assert_eq!((c.at(0.0), c.at(1e6)), (60.0, 60.0));
        // Cooling from 150 °C at 2 °C/min: 140 °C after 5 minutes, 25 °C for good
        // after 62.5 minutes.
        let r = TemperatureProfile::ramp(150.0, 25.0, 2.0).unwrap();
        assert_eq!(r.at(0.0), 150.0);
        assert!((r.at(300.0) - 140.0).abs() < 1e-12);
        assert_eq!(r.at(3750.0), 25.0);
        assert_eq!(r.at(1e6), 25.0);
        let w = TemperatureProfile::ramp(0.0, 100.0, 6.0).unwrap();
        assert!((w.at(90.0) - 9.0).abs() < 1e-12);
        static POINTS: [(f64, f64); 3] = [(10.0, 20.0), (20.0, 40.0), (40.0, 0.0)];
        let s = TemperatureProfile::series(&POINTS).unwrap();
        assert_eq!(s.at(0.0), 20.0);
        assert_eq!(s.at(15.0), 30.0);
        assert_eq!(s.at(20.0), 40.0);
        assert_eq!(s.at(30.0), 20.0);
        assert_eq!(s.at(99.0), 0.0);
    }

    #[test]
    fn bad_profiles_are_refused() {
        assert!(matches!(
            TemperatureProfile::constant(f64::NAN),
            Err(ProfileError::Temperature(t)) if t.is_nan()
        ));
        assert!(matches!(
            TemperatureProfile::constant(-300.0),
            Err(ProfileError::Temperature(_))
        ));
        assert!(matches!(
            TemperatureProfile::constant(400.0),
            Err(ProfileError::Temperature(_))
        ));
        assert_eq!(
            TemperatureProfile::ramp(0.0, 10.0, 0.0),
            Err(ProfileError::Rate(0.0))
        );
        assert_eq!(
            TemperatureProfile::ramp(0.0, 10.0, -1.0),
            Err(ProfileError::Rate(-1.0))
        );
        assert!(matches!(
            TemperatureProfile::ramp(0.0, f64::INFINITY, 1.0),
            Err(ProfileError::Temperature(_))
        ));
        static EMPTY: [(f64, f64); 0] = [];
        assert_eq!(TemperatureProfile::series(&EMPTY), Err(ProfileError::Empty));
        static BACK: [(f64, f64); 3] = [(0.0, 1.0), (5.0, 2.0), (5.0, 3.0)];
        assert_eq!(
            TemperatureProfile::series(&BACK),
            Err(ProfileError::Time { index: 2, t_s: 5.0 })
        );
        static HOT: [(f64, f64); 2] = [(0.0, 1.0), (5.0, 1000.0)];
        assert_eq!(
            TemperatureProfile::series(&HOT),
            Err(ProfileError::Temperature(1000.0))
        );
    }
}
