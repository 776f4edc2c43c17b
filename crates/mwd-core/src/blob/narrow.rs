//! A blob decoded straight to the `f32` model a probe runs, in little memory.
//!
//! [`super::Calibration::decode`] builds the whole `f64` model (1.2 KB for a
//! temperature model) and checks it; a probe with 16 KiB of RAM cannot hold that
//! beside the blob, its frame buffers and the model it runs. [`ProbeCalibration::decode`]
//! makes the same checks, in the same order and with the same errors, holding one
//! `f64` triad at a time (it reads each triad of the payload again where a check
//! needs it), and then checks the `f32` model it produces (a coefficient can
//! overflow there, or a scale underflow). So a blob that `Calibration::decode`
//! accepts is accepted here unless its `f32` form is unusable, and every refusal is
//! the same error (`tests/blob.rs` compares the two on mutated blobs).

use super::v2::{self, Reader};
use super::{implausible_field, BlobError, Sensor, PROBE_ID_CAPACITY};
use crate::thermal::{ThermalProbeModel, ThermalTriadModel};
use crate::{InRange, ProbeModel, TemperatureRange};

/// The model a probe runs.
// No heap to box the larger variant in (no_std); a probe holds one.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum ProbeCalibrationModel {
    /// Valid at every temperature.
    Constant(ProbeModel<f32>),
    /// Evaluated at the probe's temperature ([`ThermalProbeModel::at`]).
    Thermal(ThermalProbeModel<f32>),
}

/// A blob as a probe runs it: identity and the model in `f32`.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeCalibration {
    /// The probe id the blob was fitted for.
    pub probe_id: heapless::String<PROBE_ID_CAPACITY>,
    /// When, Unix seconds.
    pub fit_time: u64,
    /// The model, narrowed to `f32`.
    pub model: ProbeCalibrationModel,
}

/// A temperature rounded to whole °C for an error, as `validate_thermal` does.
fn rounded(t: f64) -> i16 {
    libm::round(t).clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
}

/// τ of the `i`-th of the nine check points (−1, −0.75, …, 1).
fn check_tau(i: u8) -> f64 {
    f64::from(i) / 4.0 - 1.0
}

/// Where the two triads start in a version-2 payload, once its structure checked.
struct Triads<'a> {
    accelerometer: Reader<'a>,
    magnetometer: Reader<'a>,
    range: Option<TemperatureRange<f64>>,
}

impl<'a> Triads<'a> {
    fn read(&self, sensor: Sensor) -> Result<ThermalTriadModel<f64>, BlobError> {
        let mut r = match sensor {
            Sensor::Accelerometer => self.accelerometer.clone(),
            Sensor::Magnetometer => self.magnetometer.clone(),
        };
        v2::read_triad(&mut r, self.range.is_some())
    }
}

const SENSORS: [Sensor; 2] = [Sensor::Accelerometer, Sensor::Magnetometer];

impl ProbeCalibration {
    /// Reads and verifies a blob (version 1 or 2) as [`super::Calibration::decode`]
    /// does, then narrows it to `f32` and checks that form too
    /// ([`BlobError::InvalidCoefficient`] or [`BlobError::InvalidAtTemperature`]).
    pub fn decode(bytes: &[u8]) -> Result<Self, BlobError> {
        let (version, payload) = super::container(bytes)?;
        if version == 1 {
            let c = super::v1::decode_payload(payload)?;
            let model = c.model.constant().ok_or(BlobError::Malformed)?;
            return Ok(Self {
                probe_id: c.probe_id,
                fit_time: c.fit_time,
                model: ProbeCalibrationModel::Constant(narrow_constant(model)?),
            });
        }
        let mut r = Reader::new(payload);
        let v2::Head {
            probe_id: id,
            fit_time,
            flags,
            range,
        } = v2::read_head(&mut r)?;
        let has = |bit| flags & bit != 0;
        let thermal = range.is_some();
        // The structure first, as `decode_v2` reads both triads before any check.
        let accelerometer = r.clone();
        if has(v2::FLAG_ACCELEROMETER) {
            v2::read_triad(&mut r, thermal)?;
        }
        let magnetometer = r.clone();
        if has(v2::FLAG_MAGNETOMETER) {
            v2::read_triad(&mut r, thermal)?;
        }
        if !r.is_done() {
            return Err(BlobError::Malformed);
        }
        match (has(v2::FLAG_ACCELEROMETER), has(v2::FLAG_MAGNETOMETER)) {
            (true, true) => {}
            (true, false) => return Err(BlobError::MissingTriad("an accelerometer")),
            (false, true) => return Err(BlobError::MissingTriad("a magnetometer")),
            (false, false) => return Err(BlobError::Malformed),
        }
        let t = Triads {
            accelerometer,
            magnetometer,
            range,
        };
        let model = match range {
            Some(range) => ProbeCalibrationModel::Thermal(narrow_thermal(&t, range)?),
            None => {
                // `validate` of the degree-0 model: each triad usable, then plausible.
                for sensor in SENSORS {
                    let triad = t.read(sensor)?.at_tau(0.0);
                    if let Some(field) = triad.invalid_field().or_else(|| implausible_field(&triad))
                    {
                        return Err(BlobError::InvalidCoefficient { sensor, field });
                    }
                }
                let model = ProbeModel {
                    accelerometer: t.read(Sensor::Accelerometer)?.at_tau(0.0),
                    magnetometer: t.read(Sensor::Magnetometer)?.at_tau(0.0),
                };
                ProbeCalibrationModel::Constant(narrow_constant(&model)?)
            }
        };
        Ok(Self {
            probe_id: super::probe_id(id)?,
            fit_time,
            model,
        })
    }

    /// The calibrated range of a temperature model.
    pub fn range(&self) -> Option<&TemperatureRange<f32>> {
        match &self.model {
            ProbeCalibrationModel::Constant(_) => None,
            ProbeCalibrationModel::Thermal(t) => Some(&t.range),
        }
    }
}

/// A checked `f64` model in `f32`, checked again there.
fn narrow_constant(model: &ProbeModel<f64>) -> Result<ProbeModel<f32>, BlobError> {
    let m: ProbeModel<f32> = model.cast();
    match m.invalid_field() {
        Some((sensor, field)) => Err(BlobError::InvalidCoefficient { sensor, field }),
        None => Ok(m),
    }
}

/// `validate_thermal`'s checks one triad at a time, then the `f32` model's.
fn narrow_thermal(
    t: &Triads<'_>,
    range: TemperatureRange<f64>,
) -> Result<ThermalProbeModel<f32>, BlobError> {
    // 1. Usable over the range (`ThermalProbeModel::invalid_field`: accelerometer,
    //    then magnetometer).
    for sensor in SENSORS {
        if let Some((field, tau)) = t.read(sensor)?.invalid_field() {
            return Err(BlobError::InvalidAtTemperature {
                sensor,
                field,
                temp_c: rounded(range.temp_of(tau)),
            });
        }
    }
    // 2. Plausible at nine temperatures, coldest first, the accelerometer first at
    //    each: the first fault in that order.
    let mut first: Option<(u8, Sensor, crate::ModelField)> = None;
    for sensor in SENSORS {
        let triad = t.read(sensor)?;
        if let Some((i, field)) =
            (0..=8u8).find_map(|i| implausible_field(&triad.at_tau(check_tau(i))).map(|f| (i, f)))
        {
            if first.is_none_or(|(j, _, _)| i < j) {
                first = Some((i, sensor, field));
            }
        }
    }
    if let Some((i, sensor, field)) = first {
        return Err(BlobError::InvalidAtTemperature {
            sensor,
            field,
            temp_c: rounded(range.temp_of(check_tau(i))),
        });
    }
    // 3. In f32.
    let model = ThermalProbeModel {
        range: range.cast().map_err(|_| BlobError::Malformed)?,
        accelerometer: t.read(Sensor::Accelerometer)?.cast(),
        magnetometer: t.read(Sensor::Magnetometer)?.cast(),
    };
    if let Some(f) = model.invalid_field() {
        return Err(BlobError::InvalidAtTemperature {
            sensor: f.sensor,
            field: f.field,
            temp_c: rounded(f64::from(f.temp)),
        });
    }
    Ok(model)
}

impl ProbeCalibrationModel {
    /// The plain model at `temp` (°C) and where `temp` lies in the calibrated range
    /// (a constant model is [`InRange::Inside`] everywhere): what the probe runs.
    pub fn at(&self, temp: f32) -> (ProbeModel<f32>, InRange) {
        match self {
            ProbeCalibrationModel::Constant(m) => (*m, InRange::Inside),
            ProbeCalibrationModel::Thermal(t) => t.at(temp),
        }
    }
}
