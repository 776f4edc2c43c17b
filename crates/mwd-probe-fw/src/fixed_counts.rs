//! The front end of the application-size build (feature `application-size`): the
//! serving image with the simulated probe taken out, so that `measure.sh` can
//! report the flash the probe application itself needs. The simulated front end
//! (double-precision sensing, its trigonometry and Newton solves, the drifting
//! truth) is QEMU's stand-in for sensors a real probe has in hardware, and it is
//! not what a probe ships; this front end gives every conversion the same six
//! counts, through `black_box` so that nothing downstream is folded away. The
//! image boots and serves like the serving image (its surveys are of those
//! counts), and is never used for anything but that measurement.

use core::hint::black_box;
use mwd_hal::{FrontEnd, RawSample};
use mwd_probe::sim::SimError;
use mwd_probe::Positioner;

/// Six fixed counts (a probe lying still, as raw ADC codes).
#[derive(Debug)]
pub struct FixedCounts {
    counts: [i32; 6],
}

impl FixedCounts {
    /// The front end, with counts of a probe at rest.
    pub fn new() -> Self {
        Self {
            counts: [120_000, -80_000, 7_900_000, 2_400_000, 1_100_000, 4_200_000],
        }
    }

    /// Conversions that could not be made: none.
    pub fn failures(&self) -> u32 {
        0
    }
}

impl Default for FixedCounts {
    fn default() -> Self {
        Self::new()
    }
}

impl FrontEnd for FixedCounts {
    type Error = SimError;
    fn read_sample(&mut self) -> Result<RawSample, SimError> {
        let [a, b, c, d, e, f] = black_box(self.counts);
        Ok(RawSample {
            accelerometer: [a, b, c],
            magnetometer: [d, e, f],
        })
    }

    fn read_temperature(&mut self) -> Result<Option<f32>, SimError> {
        Ok(Some(black_box(25.0)))
    }
}

/// A probe in the string: it cannot be moved or heated by command.
impl Positioner for FixedCounts {
    fn set_orientation(&mut self, _inc: f32, _azi: f32, _hs: f32) -> bool {
        false
    }
}
