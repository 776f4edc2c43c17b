//! A blob decoded straight to the `f32` model a probe runs, in little memory.
//!
//! [`super::Calibration::decode`] builds the whole `f64` model (1.2 KB for a
//! temperature model) and checks it; a probe with 16 KiB of RAM cannot hold that
//! beside the blob, its frame buffers and the model it runs.
//! [`ProbeCalibration::decode_into`] makes the same checks, in the same order and
//! with the same errors, holding one `f64` triad at a time (it reads a triad of the
//! payload again where a check needs it), writes the `f32` model into the
//! caller's calibration in place, and checks that form too (a coefficient can
//! overflow there, or cancelling terms leave a scale that is not positive). So a
//! blob that `Calibration::decode` accepts is accepted here unless its `f32` form
//! is unusable, and every refusal is the same error (`tests/blob.rs` compares the
//! two on mutated blobs).
//!
//! A single-temperature calibration is held as its degree-0 temperature model
//! ([`ProbeCalibration::thermal`] false): one layout, written in place, and the
//! model at any temperature is exactly the plain one (τ = 0, every drift term 0).
//!
//! An accelerometer-only calibration ([`ProbeCalibration::sensors`]) holds the
//! identity in place of the magnetometer it does not have: the probe surveys with
//! the accelerometer alone then, and never reads that triad. A magnetometer alone
//! gives no inclination, so a magnetometer-only blob is refused
//! ([`BlobError::MissingTriad`]).

use super::v2::{self, Reader};
use super::{implausible_field, BlobError, Sensor, PROBE_ID_CAPACITY};
use crate::thermal::{ThermalProbeModel, ThermalTriadModel};
use crate::{InRange, ProbeModel, SensorSet, TemperatureRange, TriadModel};

/// A blob as a probe runs it: identity and the model in `f32`.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeCalibration {
    /// The probe id the blob was fitted for.
    pub probe_id: heapless::String<PROBE_ID_CAPACITY>,
    /// When, Unix seconds.
    pub fit_time: u64,
    /// The model, narrowed to `f32`; a single-temperature calibration's is its
    /// degree-0 form over [`NOMINAL_RANGE_C`].
    pub model: ThermalProbeModel<f32>,
    /// The model depends on temperature (its range is the calibrated range).
    pub thermal: bool,
    /// The triads the blob holds: both, or the accelerometer alone (then
    /// `model.magnetometer` is the identity, and unused).
    pub sensors: SensorSet,
}

/// The range a single-temperature calibration's degree-0 model is given, °C (it
/// is the same everywhere; the range is only there to make τ).
pub const NOMINAL_RANGE_C: (f32, f32) = (0.0, 150.0);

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

/// [`NOMINAL_RANGE_C`] as a range (checked when this is compiled).
const NOMINAL_RANGE: TemperatureRange<f32> =
    match TemperatureRange::<f32>::new_const(NOMINAL_RANGE_C.0, NOMINAL_RANGE_C.1) {
        Some(r) => r,
        None => panic!("the nominal range is a range"),
    };

fn nominal_range() -> TemperatureRange<f32> {
    NOMINAL_RANGE
}

impl Default for ProbeCalibration {
    fn default() -> Self {
        Self::empty()
    }
}

impl ProbeCalibration {
    /// No calibration: the identity model, no probe id.
    pub fn empty() -> Self {
        let identity = ThermalTriadModel::constant(&TriadModel::identity());
        Self {
            probe_id: heapless::String::new(),
            fit_time: 0,
            model: ThermalProbeModel {
                range: nominal_range(),
                accelerometer: identity,
                magnetometer: identity,
            },
            thermal: false,
            sensors: SensorSet::Both,
        }
    }

    /// Reads and verifies a blob (version 1 or 2) as [`super::Calibration::decode`]
    /// does, then narrows it to `f32` and checks that form too
    /// ([`BlobError::InvalidCoefficient`] or [`BlobError::InvalidAtTemperature`]).
    pub fn decode(bytes: &[u8]) -> Result<Self, BlobError> {
        let mut c = Self::empty();
        c.decode_into(bytes)?;
        Ok(c)
    }

    /// [`Self::decode`] into `self`, in place (no second model on the stack). On an
    /// error `self` is partly overwritten: a probe that must keep its calibration
    /// decodes the old blob again (it verified before, so it verifies again).
    // Not inlined: its caller's frame stays small.
    #[inline(never)]
    pub fn decode_into(&mut self, bytes: &[u8]) -> Result<(), BlobError> {
        let (version, payload) = super::open(bytes)?;
        #[cfg(feature = "blob-v1")]
        if version == 1 {
            return self.decode_v1(payload);
        }
        let _ = version;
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
            skim(&mut r, thermal)?;
        }
        let magnetometer = r.clone();
        if has(v2::FLAG_MAGNETOMETER) {
            skim(&mut r, thermal)?;
        }
        if !r.is_done() {
            return Err(BlobError::Malformed);
        }
        // A probe surveys with an accelerometer: a magnetometer alone is refused
        // by name (`Calibration::decode` reads it, for the host).
        let sensors = match SensorSet::of(has(v2::FLAG_ACCELEROMETER), has(v2::FLAG_MAGNETOMETER)) {
            Some(s @ (SensorSet::Both | SensorSet::Accelerometer)) => s,
            _ => return Err(super::missing_triad(flags)),
        };
        let t = Triads {
            accelerometer,
            magnetometer,
            range,
        };
        let identity = ThermalTriadModel::constant(&TriadModel::identity());
        match range {
            Some(range) => narrow_thermal(&t, sensors, range, &mut self.model)?,
            None => {
                // `validate` of the degree-0 model: each triad usable, then plausible.
                for &sensor in sensors.sensors() {
                    constant_checked(&t, sensor)?;
                }
                self.model.range = nominal_range();
                narrow_constant_triad(&t, Sensor::Accelerometer, &mut self.model.accelerometer)?;
                if sensors.has(Sensor::Magnetometer) {
                    narrow_constant_triad(&t, Sensor::Magnetometer, &mut self.model.magnetometer)?;
                }
            }
        }
        if !sensors.has(Sensor::Magnetometer) {
            self.model.magnetometer = identity;
        }
        self.sensors = sensors;
        self.probe_id = super::probe_id(id)?;
        self.fit_time = super::check_fit_time(fit_time)?;
        self.thermal = thermal;
        Ok(())
    }

    /// A version-1 payload (a single-temperature model, `f64` throughout).
    #[cfg(feature = "blob-v1")]
    #[inline(never)]
    fn decode_v1(&mut self, payload: &[u8]) -> Result<(), BlobError> {
        let (probe_id, fit_time, model) = super::v1::decode_payload(payload)?;
        let model: ProbeModel<f32> = model.cast();
        if let Some((sensor, field)) = model.invalid_field() {
            return Err(BlobError::InvalidCoefficient { sensor, field });
        }
        self.model.range = nominal_range();
        self.model.accelerometer = ThermalTriadModel::constant(&model.accelerometer);
        self.model.magnetometer = ThermalTriadModel::constant(&model.magnetometer);
        self.probe_id = probe_id;
        self.fit_time = super::check_fit_time(fit_time)?;
        self.thermal = false;
        self.sensors = SensorSet::Both;
        Ok(())
    }

    /// The calibrated range of a temperature model.
    pub fn range(&self) -> Option<&TemperatureRange<f32>> {
        self.thermal.then_some(&self.model.range)
    }

    /// The plain model at `temp` (°C) and where `temp` lies in the calibrated range
    /// (a single-temperature model is [`InRange::Inside`] everywhere): what the
    /// probe runs.
    pub fn at(&self, temp: f32) -> (ProbeModel<f32>, InRange) {
        if self.thermal {
            self.model.at(temp)
        } else {
            (
                ProbeModel {
                    accelerometer: self.model.accelerometer.at_tau(0.0),
                    magnetometer: self.model.magnetometer.at_tau(0.0),
                },
                InRange::Inside,
            )
        }
    }
}

/// Reads past one triad, checking its layout (the model read is dropped here,
/// not kept in the caller's frame).
#[inline(never)]
fn skim(r: &mut Reader<'_>, thermal: bool) -> Result<(), BlobError> {
    v2::read_triad(r, thermal).map(|_| ())
}

/// One triad read and narrowed to `f32` into `out`.
#[inline(never)]
fn read_narrowed(
    t: &Triads<'_>,
    sensor: Sensor,
    out: &mut ThermalTriadModel<f32>,
) -> Result<(), BlobError> {
    let src = t.read(sensor)?;
    // Field by field into `out`, with no second triad on the stack (what
    // `ThermalTriadModel::cast` gives, written in place).
    let narrow = |d: &[f64; 4], o: &mut [f32; 4]| {
        for (o, x) in o.iter_mut().zip(d) {
            *o = *x as f32;
        }
    };
    for (o, a) in out.axes.iter_mut().zip(&src.axes) {
        o.full_scale = a.full_scale as f32;
        for (oc, c) in o.coefficients.iter_mut().zip(&a.coefficients) {
            narrow(c, oc);
        }
    }
    let (n, m) = (&src.non_orthogonality, &src.misalignment);
    let (on, om) = (&mut out.non_orthogonality, &mut out.misalignment);
    narrow(&n.w_xy, &mut on.w_xy);
    narrow(&n.w_xz, &mut on.w_xz);
    narrow(&n.w_yz, &mut on.w_yz);
    narrow(&m.alpha, &mut om.alpha);
    narrow(&m.beta, &mut om.beta);
    narrow(&m.gamma, &mut om.gamma);
    Ok(())
}

/// `validate` of one degree-0 triad: usable, then plausible.
#[inline(never)]
fn constant_checked(t: &Triads<'_>, sensor: Sensor) -> Result<(), BlobError> {
    let triad = t.read(sensor)?.at_tau(0.0);
    match triad.invalid_field().or_else(|| implausible_field(&triad)) {
        Some(field) => Err(BlobError::InvalidCoefficient { sensor, field }),
        None => Ok(()),
    }
}

/// One checked degree-0 triad in `f32`, checked there, into `out`.
#[inline(never)]
fn narrow_constant_triad(
    t: &Triads<'_>,
    sensor: Sensor,
    out: &mut ThermalTriadModel<f32>,
) -> Result<(), BlobError> {
    let triad: TriadModel<f32> = t.read(sensor)?.at_tau(0.0).cast();
    if let Some(field) = triad.invalid_field() {
        return Err(BlobError::InvalidCoefficient { sensor, field });
    }
    *out = ThermalTriadModel::constant(&triad);
    Ok(())
}

/// The first usability fault of one triad over the range (`ThermalTriadModel::
/// invalid_field`), with the temperature where it was found. Not inlined: each
/// such helper holds one `f64` triad on the stack, and only while it runs.
#[inline(never)]
fn usable(t: &Triads<'_>, sensor: Sensor, range: &TemperatureRange<f64>) -> Result<(), BlobError> {
    match t.read(sensor)?.invalid_field() {
        Some((field, tau)) => Err(BlobError::InvalidAtTemperature {
            sensor,
            field,
            temp_c: rounded(range.temp_of(tau)),
        }),
        None => Ok(()),
    }
}

/// The first of the nine check points (coldest first) where one triad is
/// implausible, and why.
#[inline(never)]
fn first_implausible(
    t: &Triads<'_>,
    sensor: Sensor,
) -> Result<Option<(u8, crate::ModelField)>, BlobError> {
    let triad = t.read(sensor)?;
    Ok((0..=8u8).find_map(|i| implausible_field(&triad.at_tau(check_tau(i))).map(|f| (i, f))))
}

/// One triad narrowed to `f32` into `out`, and checked there at the nine points:
/// usable ([`crate::TriadModel::invalid_field`]) with every scale positive, as the
/// `f64` checks demand of it (a rounding cannot turn a plausible `f64` value
/// unusable except by cancelling large terms, which this catches).
#[inline(never)]
fn narrow_triad(
    t: &Triads<'_>,
    sensor: Sensor,
    range: &TemperatureRange<f32>,
    out: &mut ThermalTriadModel<f32>,
) -> Result<(), BlobError> {
    read_narrowed(t, sensor, out)?;
    for i in 0..=8u8 {
        let tau = check_tau(i) as f32;
        let plain = out.at_tau(tau);
        let field = plain.invalid_field().or_else(|| {
            [crate::Axis::X, crate::Axis::Y, crate::Axis::Z]
                .into_iter()
                .zip(plain.axes.iter())
                .find(|(_, a)| {
                    let [_, c1, _, _] = a.coefficients;
                    c1 <= 0.0
                })
                .map(|(axis, _)| crate::ModelField::Coefficient(axis, 1))
        });
        if let Some(field) = field {
            return Err(BlobError::InvalidAtTemperature {
                sensor,
                field,
                temp_c: rounded(f64::from(range.temp_of(tau))),
            });
        }
    }
    Ok(())
}

/// `validate_thermal`'s checks one triad at a time, then the `f32` model's, the
/// model written into `out`.
fn narrow_thermal(
    t: &Triads<'_>,
    sensors: SensorSet,
    range: TemperatureRange<f64>,
    out: &mut ThermalProbeModel<f32>,
) -> Result<(), BlobError> {
    // 0. A range a probe can have (`validate_thermal` checks it first too).
    super::check_range(&range)?;
    // 1. Usable over the range (`ThermalProbeModel::invalid_field`: accelerometer,
    //    then magnetometer).
    for &sensor in sensors.sensors() {
        usable(t, sensor, &range)?;
    }
    // 2. Plausible at nine temperatures, coldest first, the accelerometer first at
    //    each: the first fault in that order.
    let mut first: Option<(u8, Sensor, crate::ModelField)> = None;
    for &sensor in sensors.sensors() {
        if let Some((i, field)) = first_implausible(t, sensor)? {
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
    out.range = range.cast().map_err(|_| BlobError::Malformed)?;
    narrow_triad(t, Sensor::Accelerometer, &out.range, &mut out.accelerometer)?;
    if sensors.has(Sensor::Magnetometer) {
        narrow_triad(t, Sensor::Magnetometer, &out.range, &mut out.magnetometer)?;
    }
    Ok(())
}
