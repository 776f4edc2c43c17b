//! What moves a probe on command: the emulator's simulated stand, or nothing.

/// Something that can move a simulated probe (the emulator's stand), so
/// `SetOrientation` reaches it through the [`crate::ProbeServer`].
pub trait Positioner {
    /// Moves the probe; false when this probe cannot be moved (a real one).
    fn set_orientation(&mut self, inc: f32, azi: f32, hs: f32) -> bool;
}

/// A probe that cannot be moved by command (a real probe in the string).
#[derive(Debug, Clone, Copy, Default)]
pub struct Fixed;

impl Positioner for Fixed {
    fn set_orientation(&mut self, _: f32, _: f32, _: f32) -> bool {
        false
    }
}
