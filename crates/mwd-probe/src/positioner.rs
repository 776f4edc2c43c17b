//! What moves (and heats) a probe on command: the emulator's simulated stand and
//! oven, or nothing.

/// Something that can move a simulated probe (the emulator's stand), so
/// `SetOrientation` reaches it through the [`crate::ProbeServer`], and heat it
/// (its oven: `SetTemperature`).
pub trait Positioner {
    /// Moves the probe; false when this probe cannot be moved (a real one).
    fn set_orientation(&mut self, inc: f32, azi: f32, hs: f32) -> bool;
    /// Puts the probe at `temp_c`, moving at `rate_c_per_min` from now on; false
    /// when it has no oven (a real probe, the default).
    fn set_temperature(&mut self, temp_c: f32, rate_c_per_min: f32) -> bool {
        let _ = (temp_c, rate_c_per_min);
        false
    }
}

/// A probe that cannot be moved by command (a real probe in the string).
#[derive(Debug, Clone, Copy, Default)]
pub struct Fixed;

impl Positioner for Fixed {
    fn set_orientation(&mut self, _: f32, _: f32, _: f32) -> bool {
        false
    }
}
