//! The netduinoplus2 build's ADC: the simulated ADS131M06 (`mwd_hal`'s
//! datasheet-written model) behind `SpiDevice`, read by the same
//! [`AdcFrontEnd`] as the probe board's chip, its analog inputs driven by the
//! simulated probe's sensors.
//!
//! Each conversion: the sensors' counts are turned into volts by the inverse of
//! the datasheet's transfer function (V = code · V_REF / (gain · 2^23),
//! SBAS949A §8.5.1.5), the model is let run one conversion period (one DRDY
//! stand-in tick), and the driver reads the frame. The model's transfer
//! function then gives back the same codes (both ends saturate at the 24-bit
//! full scale), so the probe sees what the simulated sensors made, through the
//! driver's framing, CRC and STATUS checks.

use super::adc::AdcFrontEnd;
use core::cell::RefCell;
use mwd_hal::ads131m06::sim::{Ads131m06Sim, SimBusError, SimDelay, SimSpi, SimSyncReset, V_REF};
use mwd_hal::ads131m06::Error as AdcError;
use mwd_hal::front_end::{ErrorKind, FrontEnd, FrontEndError, RawSample};
use mwd_probe::sim::{SimError, SimulatedFrontEnd};
use mwd_probe::Positioner;
use static_cell::StaticCell;

/// The simulated device, where it stays.
static DEVICE: StaticCell<RefCell<Ads131m06Sim>> = StaticCell::new();

/// The parts the front end is built of: the simulated device, powered up on the
/// datasheet's nominal 8.192 MHz CLKIN.
pub struct SimAdcParts {
    device: &'static RefCell<Ads131m06Sim>,
}

impl SimAdcParts {
    /// The device, once (`None` on a second call).
    pub fn new() -> Option<Self> {
        let device = DEVICE.try_init(RefCell::new(Ads131m06Sim::default()))?;
        Some(Self { device })
    }
}

/// The driver's front end over the simulated device.
pub type SimAdc = AdcFrontEnd<SimSpi<'static>, SimSyncReset<'static>, SimDelay<'static>>;

/// Why a conversion could not be had: the sensors could not make it (the
/// conversion is still made and read, at the inputs it had), or the driver
/// could not read it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SimAdcError {
    /// The simulated sensors.
    Sensors(SimError),
    /// The ADC, as its driver reports it.
    Adc(AdcError<SimBusError>),
}

impl FrontEndError for SimAdcError {
    fn kind(&self) -> ErrorKind {
        match self {
            Self::Sensors(e) => e.kind(),
            Self::Adc(e) => e.kind(),
        }
    }
}

/// The simulated probe's sensors on the simulated ADS131M06, read by
/// [`AdcFrontEnd`].
pub struct SimulatedAdc {
    sensors: SimulatedFrontEnd,
    device: &'static RefCell<Ads131m06Sim>,
    adc: SimAdc,
    /// Volts per count of each channel (V_REF / (gain · 2^23)).
    volts_per_count: [f64; 6],
    /// The conversion period, ns.
    period_ns: u64,
    /// The model's time at which the current tick ends, ns.
    tick_end_ns: u64,
}

/// Conversions the driver may drop while its filter settles at boot before the
/// front end gives up waiting (it drops two at 1000 SPS).
const SETTLING_READS: usize = 8;

impl SimulatedAdc {
    /// The driver brought up on the device (init, the probe's rate), its
    /// settling conversions read, and the ticks put half a period away from
    /// the conversions, so that each tick holds exactly one and a frame read
    /// at a tick's start never meets one.
    pub fn new(parts: SimAdcParts, sensors: SimulatedFrontEnd) -> Self {
        let device = parts.device;
        let mut adc = AdcFrontEnd::new(
            SimSpi(device),
            SimSyncReset(device),
            SimDelay(device),
            mwd_hal::ads131m06::sim::CLKIN_HZ,
        );
        let volts_per_count = adc
            .gains()
            .map(|g| V_REF / (f64::from(g.max(1)) * 8_388_608.0));
        let period_ns = device
            .try_borrow()
            .map(|d| d.period_ns() as u64)
            .unwrap_or(1_000_000)
            .max(1);
        let advance = |ns: u64| {
            if let Ok(mut d) = device.try_borrow_mut() {
                d.advance_ns(ns);
            }
        };
        let edges = || device.try_borrow().map(|d| d.drdy_edges()).unwrap_or(0);
        let now = || device.try_borrow().map(|d| d.now_ns()).unwrap_or(0);
        let pending = || device.try_borrow().map(|d| d.drdy_low()).unwrap_or(false);
        for _ in 0..SETTLING_READS {
            advance(period_ns);
            if adc.read_sample().is_ok() {
                break;
            }
        }
        // Nothing left in the two-deep buffer: a conversion kept there would
        // put every later read one behind its tick.
        for _ in 0..mwd_hal::ads131m06::BUFFER_DEPTH {
            if pending() {
                let _ = adc.read_sample();
            }
        }
        // Find the next conversion to within an eighth of a period, read it
        // (the boot inputs', 0 V), and end the tick half a period after it.
        let e0 = edges();
        for _ in 0..9 {
            advance(period_ns / 8);
            if edges() != e0 {
                break;
            }
        }
        let tick_end_ns = now() + period_ns / 2;
        let _ = adc.read_sample();
        advance(tick_end_ns.saturating_sub(now()));
        Self {
            sensors,
            device,
            adc,
            volts_per_count,
            period_ns,
            tick_end_ns,
        }
    }

    /// Conversions that could not be had, so far: the sensors' and the
    /// driver's (saturating).
    pub fn failures(&self) -> u32 {
        self.sensors.failures().saturating_add(self.adc.failures())
    }
}

impl FrontEnd for SimulatedAdc {
    type Error = SimAdcError;
    fn read_sample(&mut self) -> Result<RawSample, SimAdcError> {
        let made = self.sensors.read_sample();
        self.tick_end_ns = self.tick_end_ns.saturating_add(self.period_ns);
        if let Ok(mut d) = self.device.try_borrow_mut() {
            if let Ok(s) = &made {
                let [a, b, c] = s.accelerometer;
                let [x, y, z] = s.magnetometer;
                let mut volts = [0.0; 6];
                for ((v, code), k) in volts
                    .iter_mut()
                    .zip([a, b, c, x, y, z])
                    .zip(self.volts_per_count)
                {
                    *v = f64::from(code) * k;
                }
                d.set_inputs(volts);
            }
            let ns = self.tick_end_ns.saturating_sub(d.now_ns());
            d.advance_ns(ns);
        }
        let read = self.adc.read_sample().map_err(SimAdcError::Adc);
        made.map_err(SimAdcError::Sensors)?;
        read
    }

    fn read_temperature(&mut self) -> Result<Option<f32>, SimAdcError> {
        self.sensors
            .read_temperature()
            .map_err(SimAdcError::Sensors)
    }
}

/// The simulated probe's stand and oven, as the sensors'.
impl Positioner for SimulatedAdc {
    fn set_orientation(&mut self, inc: f32, azi: f32, hs: f32) -> bool {
        self.sensors.set_orientation(inc, azi, hs)
    }
    fn set_temperature(&mut self, temp_c: f32, rate_c_per_min: f32) -> bool {
        self.sensors.set_temperature(temp_c, rate_c_per_min)
    }
}
