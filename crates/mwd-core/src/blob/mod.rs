//! The coefficient blob (`*.cal`): a probe's calibration as the firmware loads it.
//!
//! Container (all little-endian), the same in every format version:
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 4 | magic `b"MWDC"` |
//! | 4 | 2 | format version (`u16`: 2 is written; 1 and 2 are read) |
//! | 6 | 2 | payload length `L` (`u16`) |
//! | 8 | L | payload (version 1: [`v1`], postcard; version 2: [`v2`], fixed layout) |
//! | 8+L | 4 | CRC-32/ISO-HDLC (the zlib CRC) of bytes `0..8+L` (`u32`) |
//! | 12+L | 78 | optional: a [`signature`] block (tag `MWDS`, key id, Ed25519 signature of bytes `0..12+L`) |
//!
//! Version 2 adds the temperature model and its calibrated range and says which
//! triads the blob holds (both, or one: an accelerometer-only probe,
//! [`CalibrationModel::ConstantTriad`]); a version-1 blob reads as a
//! single-temperature model of both.
//! Decoding needs no allocation and refuses every malformed input with its own
//! [`BlobError`].

pub mod narrow;
pub mod signature;
#[cfg(feature = "blob-v1")]
pub mod v1;
pub mod v2;

pub use narrow::ProbeCalibration;
pub use signature::{split_signature, SignatureBlock};

use crate::thermal::{ThermalProbeModel, ThermalTriadModel};
use crate::{InRange, ProbeModel, SensorSet, TemperatureRange, TriadModel, Triads};

/// The magic tag at offset 0.
pub const MAGIC: [u8; 4] = *b"MWDC";
/// The format version this code writes.
pub const FORMAT_VERSION: u16 = 2;
/// The format versions this code reads (version 1 with the `blob-v1` feature: the
/// host reads old files; a probe's image, which only ever gets what the host sends,
/// leaves it out).
#[cfg(feature = "blob-v1")]
pub const READ_VERSIONS: &[u16] = &[1, 2];
/// The format versions this code reads (version 1 with the `blob-v1` feature).
#[cfg(not(feature = "blob-v1"))]
pub const READ_VERSIONS: &[u16] = &[2];
/// Largest accepted blob, bytes: two triads with cubic drift in every parameter
/// (2 × 390 B), the identity and the range, with room for a signature.
pub const MAX_BLOB_LEN: usize = 1024;
/// Bytes before the payload.
pub const HEADER_LEN: usize = 8;
/// Bytes of the trailing CRC.
pub const CRC_LEN: usize = 4;
/// Longest probe id, bytes of UTF-8.
pub const PROBE_ID_CAPACITY: usize = 32;
/// Highest temperature a calibrated range (or a reading) may name, °C.
pub const MAX_TEMPERATURE_C: f64 = 1000.0;
/// Narrowest calibrated range, °C (a single plateau's fit spans 1 °C).
pub const MIN_RANGE_SPAN_C: f64 = 1.0;
/// Latest fit time, Unix seconds: 9999-12-31T23:59:59Z.
pub const MAX_FIT_TIME: u64 = 253_402_300_799;

fn check_fit_time(t: u64) -> Result<u64, BlobError> {
    if t > MAX_FIT_TIME {
        return Err(BlobError::ImplausibleFitTime(t));
    }
    Ok(t)
}

fn check_range(r: &TemperatureRange<f64>) -> Result<(), BlobError> {
    if r.min() < -273.15 || r.max() > MAX_TEMPERATURE_C || r.max() - r.min() < MIN_RANGE_SPAN_C {
        return Err(BlobError::ImplausibleRange);
    }
    Ok(())
}

/// CRC-32/ISO-HDLC (zlib's `crc32`) of `bytes`.
pub fn crc32(bytes: &[u8]) -> u32 {
    crate::crc32::Crc32::checksum(bytes)
}

pub use crate::sensor::Sensor;

/// Why a blob was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum BlobError {
    /// Shorter than its header, or than the length the header declares.
    #[error("blob truncated: {found} bytes, need {needed}")]
    Truncated {
        /// Bytes needed.
        needed: usize,
        /// Bytes present.
        found: usize,
    },
    /// Longer than [`MAX_BLOB_LEN`].
    #[error("blob too large: {found} bytes, at most {max}")]
    Oversized {
        /// Bytes present.
        found: usize,
        /// The limit.
        max: usize,
    },
    /// Bytes after the CRC: the header's length does not match the input.
    #[error("blob length mismatch: header says {expected} bytes, input has {found}")]
    TrailingBytes {
        /// Length the header declares.
        expected: usize,
        /// Bytes present.
        found: usize,
    },
    /// The first four bytes are not [`MAGIC`].
    #[error("not a calibration blob (magic bytes {found:#04x?}, not \"MWDC\")")]
    BadMagic {
        /// The bytes found.
        found: [u8; 4],
    },
    /// A format version this code does not know.
    #[error("unknown blob format version {0} (this build reads versions {READ_VERSIONS:?})")]
    UnknownVersion(u16),
    /// The CRC does not match the contents.
    #[error("blob CRC mismatch: stored {stored:#010x}, computed {computed:#010x}")]
    BadCrc {
        /// CRC stored in the blob.
        stored: u32,
        /// CRC of the contents.
        computed: u32,
    },
    /// The CRC matches but the payload does not decode, or is not the canonical
    /// encoding of what it decodes to (written by a faulty encoder).
    #[error("blob payload does not decode as a calibration of its format version")]
    Malformed,
    /// A coefficient is unusable (non-finite, non-monotonic, or implausible: see
    /// [`implausible_field`]).
    #[error("blob has an invalid {sensor} coefficient: {field}")]
    InvalidCoefficient {
        /// The triad.
        sensor: Sensor,
        /// The parameter.
        field: crate::ModelField,
    },
    /// A temperature model unusable somewhere in its range: the plain model there
    /// fails [`validate`].
    #[error("blob has an invalid {sensor} coefficient at {temp_c} °C: {field}")]
    InvalidAtTemperature {
        /// The triad.
        sensor: Sensor,
        /// The parameter.
        field: crate::ModelField,
        /// Where in the range, °C (rounded).
        temp_c: i16,
    },
    /// The calibrated temperature range is not a probe's: below absolute zero,
    /// above [`MAX_TEMPERATURE_C`], or narrower than [`MIN_RANGE_SPAN_C`].
    #[error("blob's calibrated temperature range is implausible (must lie within -273.15…1000 °C and span at least 1 °C)")]
    ImplausibleRange,
    /// A fit time after 9999-12-31T23:59:59Z, which no calendar date names.
    #[error("blob's fit time {0} is after the year 9999")]
    ImplausibleFitTime(u64),
    /// The blob holds a magnetometer alone, and the decoder that read it
    /// ([`ProbeCalibration`], the probe's) surveys with an accelerometer (alone,
    /// or with a magnetometer): [`Calibration::decode`] reads such blobs, for the
    /// host.
    #[error("blob holds {0} only; the probe surveys with an accelerometer (alone, or with a magnetometer for azimuth)")]
    MissingTriad(&'static str),
    /// The flags name no triad: a calibration of nothing.
    #[error(
        "blob holds no sensor triad (its flags name neither an accelerometer nor a magnetometer)"
    )]
    NoTriad,
    /// The probe id is longer than [`PROBE_ID_CAPACITY`] bytes.
    #[error("probe id longer than {PROBE_ID_CAPACITY} bytes")]
    ProbeIdTooLong,
    /// The output buffer cannot hold the encoded blob.
    #[error("output buffer too small for the blob")]
    BufferTooSmall,
    /// A signature block after the CRC is cut short.
    #[error("signature block truncated: {found} bytes after the CRC, a block is {needed}")]
    SignatureTruncated {
        /// Bytes of a block.
        needed: usize,
        /// Bytes present after the CRC.
        found: usize,
    },
    /// A signature block of an algorithm this build does not know.
    #[error("signature block of unknown algorithm {0} (this build knows 1, Ed25519)")]
    UnknownSignatureAlgorithm(u16),
    /// More than one signature block (or signing an already-signed blob).
    #[error("the blob has more than one signature block")]
    MultipleSignatures,
}

/// A probe's calibration: what `mwd-calib fit` writes and the firmware loads.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// The probe's serial or id, UTF-8.
    pub probe_id: heapless::String<PROBE_ID_CAPACITY>,
    /// When the fit was made, seconds since 1970-01-01T00:00:00Z.
    pub fit_time: u64,
    /// The correction parameters, in `f64` (the firmware narrows them to `f32`).
    pub model: CalibrationModel,
}

/// The correction a blob carries: one model, or one that drifts with temperature.
///
/// An enum rather than a model with an optional range, so code that was written for
/// a single temperature cannot use a temperature model's mid-range values by
/// accident: it has to ask [`CalibrationModel::at`] with a temperature.
// No heap to box the larger variant in (no_std); a calibration is made rarely and
// moved little.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum CalibrationModel {
    /// Valid at every temperature (a single-temperature calibration).
    Constant(ProbeModel<f64>),
    /// Each parameter a polynomial in temperature over the calibrated range. The
    /// drift terms (τ¹…τ³) hold `f32` values, as the blob stores them.
    Thermal(ThermalProbeModel<f64>),
    /// One triad valid at every temperature: an accelerometer-only probe (or a
    /// magnetometer fitted alone). The other triad is absent, not an identity.
    ConstantTriad {
        /// Which triad.
        sensor: Sensor,
        /// Its correction.
        model: TriadModel<f64>,
    },
    /// One triad whose parameters drift with temperature over `range`.
    ThermalTriad {
        /// Which triad.
        sensor: Sensor,
        /// The calibrated range, °C.
        range: TemperatureRange<f64>,
        /// Its correction (drift terms as `f32` values).
        model: ThermalTriadModel<f64>,
    },
}

/// Why [`CalibrationModel::at`] has no two-triad model to give.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ModelAtError {
    /// A temperature model was asked without a temperature.
    #[error(transparent)]
    NeedsTemperature(#[from] NeedsTemperature),
    /// The calibration holds one triad ([`CalibrationModel::triads_at`] gives it).
    #[error("the calibration holds the {0} only")]
    OneTriad(Sensor),
}

/// A temperature-dependent calibration was asked for its model without a
/// temperature.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("the calibration is temperature-dependent: a temperature is needed")]
pub struct NeedsTemperature;

impl CalibrationModel {
    /// The plain model at `temp` (°C), and where `temp` lies in the calibrated
    /// range (clamped outside it, see [`ThermalProbeModel::at`]). A constant model
    /// needs no temperature and is [`InRange::Inside`] at every one.
    ///
    /// Both triads only: a one-triad calibration is [`ModelAtError::OneTriad`]
    /// (see [`CalibrationModel::triads_at`]).
    pub fn at(&self, temp: Option<f64>) -> Result<(ProbeModel<f64>, InRange), ModelAtError> {
        let (t, where_) = self.triads_at(temp)?;
        match t.both() {
            Some(m) => Ok((m, where_)),
            None => Err(ModelAtError::OneTriad(
                t.iter()
                    .map(|(s, _)| s)
                    .next()
                    .unwrap_or(Sensor::Accelerometer),
            )),
        }
    }

    /// The plain model of every triad held at `temp` (°C), and where `temp` lies in
    /// the calibrated range: [`CalibrationModel::at`] for any sensor set.
    pub fn triads_at(
        &self,
        temp: Option<f64>,
    ) -> Result<(Triads<TriadModel<f64>>, InRange), NeedsTemperature> {
        match (self, temp) {
            (CalibrationModel::Constant(m), _) => Ok(((*m).into(), InRange::Inside)),
            (CalibrationModel::ConstantTriad { sensor, model }, _) => {
                Ok((Triads::one(*sensor, *model), InRange::Inside))
            }
            (CalibrationModel::Thermal(t), Some(temp)) => {
                let (m, where_) = t.at(temp);
                Ok((m.into(), where_))
            }
            (
                CalibrationModel::ThermalTriad {
                    sensor,
                    range,
                    model,
                },
                Some(temp),
            ) => {
                let (m, where_) = model.at(range, temp);
                Ok((Triads::one(*sensor, m), where_))
            }
            (CalibrationModel::Thermal(_) | CalibrationModel::ThermalTriad { .. }, None) => {
                Err(NeedsTemperature)
            }
        }
    }

    /// The single-temperature two-triad model, or `None` (a temperature model, or
    /// one triad: see [`CalibrationModel::constant_triads`]).
    pub fn constant(&self) -> Option<&ProbeModel<f64>> {
        match self {
            CalibrationModel::Constant(m) => Some(m),
            _ => None,
        }
    }

    /// The single-temperature model of every triad held, or `None` for a
    /// temperature model.
    pub fn constant_triads(&self) -> Option<Triads<TriadModel<f64>>> {
        match self {
            CalibrationModel::Constant(m) => Some((*m).into()),
            CalibrationModel::ConstantTriad { sensor, model } => Some(Triads::one(*sensor, *model)),
            _ => None,
        }
    }

    /// The calibrated range of a temperature model.
    pub fn range(&self) -> Option<&TemperatureRange<f64>> {
        match self {
            CalibrationModel::Constant(_) | CalibrationModel::ConstantTriad { .. } => None,
            CalibrationModel::Thermal(t) => Some(&t.range),
            CalibrationModel::ThermalTriad { range, .. } => Some(range),
        }
    }

    /// Which triads the calibration holds.
    pub fn sensors(&self) -> SensorSet {
        match self {
            CalibrationModel::Constant(_) | CalibrationModel::Thermal(_) => SensorSet::Both,
            CalibrationModel::ConstantTriad { sensor, .. }
            | CalibrationModel::ThermalTriad { sensor, .. } => SensorSet::only(*sensor),
        }
    }

    /// Every triad held, as a temperature model (degree 0 for a constant model).
    pub fn triads(&self) -> Triads<ThermalTriadModel<f64>> {
        match self {
            CalibrationModel::Constant(p) => Triads::Both {
                accelerometer: ThermalTriadModel::constant(&p.accelerometer),
                magnetometer: ThermalTriadModel::constant(&p.magnetometer),
            },
            CalibrationModel::Thermal(t) => Triads::Both {
                accelerometer: t.accelerometer,
                magnetometer: t.magnetometer,
            },
            CalibrationModel::ConstantTriad { sensor, model } => {
                Triads::one(*sensor, ThermalTriadModel::constant(model))
            }
            CalibrationModel::ThermalTriad { sensor, model, .. } => Triads::one(*sensor, *model),
        }
    }
}

/// Largest misalignment angle a blob may carry, degrees. A probe's sensors are
/// mounted to a fraction of a degree; the Table 1 truth needs 3.9°.
pub const MAX_MISALIGNMENT_DEG: f64 = 10.0;
/// Largest non-orthogonality entry `|w|` a blob may carry (Table 1 truth: 0.05).
pub const MAX_NON_ORTHOGONALITY: f64 = 0.2;
/// Range of a full scale and of the scale coefficient `c1` (in the raw and the
/// output unit: counts, volts, g, m/s², nT).
pub const SCALE_RANGE: (f64, f64) = (1e-6, 1e9);
/// Largest bias relative to the scale, `|c0| ≤ MAX_BIAS_RATIO · c1`.
pub const MAX_BIAS_RATIO: f64 = 10.0;

/// The first coefficient of `triad` that is finite but physically implausible
/// (see the constants above), or `None`.
pub fn implausible_field(triad: &TriadModel<f64>) -> Option<crate::ModelField> {
    use crate::{Axis, ModelField};
    let (lo, hi) = SCALE_RANGE;
    let in_range = |v: f64| (lo..=hi).contains(&v);
    for (axis, p) in [Axis::X, Axis::Y, Axis::Z]
        .into_iter()
        .zip(triad.axes.iter())
    {
        if !in_range(p.full_scale) {
            return Some(ModelField::FullScale(axis));
        }
        let [c0, c1, c2, c3] = p.coefficients;
        if !in_range(c1) {
            return Some(ModelField::Coefficient(axis, 1));
        }
        if c0.abs() > MAX_BIAS_RATIO * c1 {
            return Some(ModelField::Coefficient(axis, 0));
        }
        if c2.abs() > c1 {
            return Some(ModelField::Coefficient(axis, 2));
        }
        if c3.abs() > c1 {
            return Some(ModelField::Coefficient(axis, 3));
        }
    }
    let n = &triad.non_orthogonality;
    let m = &triad.misalignment;
    let w = [
        (n.w_xy, ModelField::NonOrthogonality("w_xy")),
        (n.w_xz, ModelField::NonOrthogonality("w_xz")),
        (n.w_yz, ModelField::NonOrthogonality("w_yz")),
    ];
    let angles = [
        (m.alpha, ModelField::Misalignment("alpha")),
        (m.beta, ModelField::Misalignment("beta")),
        (m.gamma, ModelField::Misalignment("gamma")),
    ];
    w.into_iter()
        .find(|(v, _)| v.abs() > MAX_NON_ORTHOGONALITY)
        .or_else(|| {
            angles
                .into_iter()
                .find(|(v, _)| v.abs() > MAX_MISALIGNMENT_DEG)
        })
        .map(|(_, field)| field)
}

/// Checks a model as the blob carries it: every coefficient finite, each axis
/// monotonic, and every value plausible ([`implausible_field`]).
pub fn validate(model: &ProbeModel<f64>) -> Result<(), BlobError> {
    for (sensor, triad) in model.triads() {
        validate_triad(sensor, triad)?;
    }
    Ok(())
}

/// [`validate`] for one triad.
pub fn validate_triad(sensor: Sensor, triad: &TriadModel<f64>) -> Result<(), BlobError> {
    match triad.invalid_field().or_else(|| implausible_field(triad)) {
        Some(field) => Err(BlobError::InvalidCoefficient { sensor, field }),
        None => Ok(()),
    }
}

/// Checks a temperature model: usable ([`ThermalProbeModel::invalid_field`]) and
/// plausible ([`implausible_field`]) at nine temperatures across its range.
pub fn validate_thermal(model: &ThermalProbeModel<f64>) -> Result<(), BlobError> {
    validate_thermal_triads(
        &model.range,
        &Triads::Both {
            accelerometer: model.accelerometer,
            magnetometer: model.magnetometer,
        },
    )
}

/// [`validate_thermal`] for the triads held over `range` (either sensor set):
/// the usability of each over the range first, then plausibility at nine τ.
pub fn validate_thermal_triads(
    range: &TemperatureRange<f64>,
    triads: &Triads<ThermalTriadModel<f64>>,
) -> Result<(), BlobError> {
    check_range(range)?;
    let rounded = |t: f64| libm::round(t).clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16;
    for (sensor, triad) in triads.iter() {
        if let Some((field, tau)) = triad.invalid_field() {
            return Err(BlobError::InvalidAtTemperature {
                sensor,
                field,
                temp_c: rounded(range.temp_of(tau)),
            });
        }
    }
    for i in 0..=8u8 {
        let tau = f64::from(i) / 4.0 - 1.0;
        for (sensor, triad) in triads.iter() {
            if let Some(field) = implausible_field(&triad.at_tau(tau)) {
                return Err(BlobError::InvalidAtTemperature {
                    sensor,
                    field,
                    temp_c: rounded(range.temp_of(tau)),
                });
            }
        }
    }
    Ok(())
}

fn validate_model(model: &CalibrationModel) -> Result<(), BlobError> {
    match model {
        CalibrationModel::Constant(m) => validate(m),
        CalibrationModel::Thermal(t) => validate_thermal(t),
        CalibrationModel::ConstantTriad { sensor, model } => validate_triad(*sensor, model),
        CalibrationModel::ThermalTriad {
            sensor,
            range,
            model,
        } => validate_thermal_triads(range, &Triads::one(*sensor, *model)),
    }
}

fn probe_id(id: &str) -> Result<heapless::String<PROBE_ID_CAPACITY>, BlobError> {
    let mut s = heapless::String::new();
    s.push_str(id).map_err(|_| BlobError::ProbeIdTooLong)?;
    Ok(s)
}

impl Calibration {
    /// A single-temperature calibration for probe `probe_id`.
    pub fn new(probe_id: &str, fit_time: u64, model: ProbeModel<f64>) -> Result<Self, BlobError> {
        validate(&model)?;
        Ok(Self {
            probe_id: self::probe_id(probe_id)?,
            fit_time: check_fit_time(fit_time)?,
            model: CalibrationModel::Constant(model),
        })
    }

    /// A temperature-compensated calibration for probe `probe_id`. The drift terms
    /// are rounded to `f32` here, as the blob stores them, so the calibration in
    /// memory is the one the probe will run.
    pub fn thermal(
        probe_id: &str,
        fit_time: u64,
        model: &ThermalProbeModel<f64>,
    ) -> Result<Self, BlobError> {
        let model = ThermalProbeModel {
            range: model.range,
            accelerometer: v2::round_drift(&model.accelerometer),
            magnetometer: v2::round_drift(&model.magnetometer),
        };
        validate_thermal(&model)?;
        Ok(Self {
            probe_id: self::probe_id(probe_id)?,
            fit_time: check_fit_time(fit_time)?,
            model: CalibrationModel::Thermal(model),
        })
    }

    /// A single-temperature calibration of one triad (an accelerometer-only
    /// probe, or a magnetometer fitted alone).
    pub fn triad(
        probe_id: &str,
        fit_time: u64,
        sensor: Sensor,
        model: TriadModel<f64>,
    ) -> Result<Self, BlobError> {
        validate_triad(sensor, &model)?;
        Ok(Self {
            probe_id: self::probe_id(probe_id)?,
            fit_time: check_fit_time(fit_time)?,
            model: CalibrationModel::ConstantTriad { sensor, model },
        })
    }

    /// A temperature-compensated calibration of one triad, its drift terms rounded
    /// to `f32` as in [`Calibration::thermal`].
    pub fn thermal_triad(
        probe_id: &str,
        fit_time: u64,
        sensor: Sensor,
        range: TemperatureRange<f64>,
        model: &ThermalTriadModel<f64>,
    ) -> Result<Self, BlobError> {
        let model = CalibrationModel::ThermalTriad {
            sensor,
            range,
            model: v2::round_drift(model),
        };
        validate_model(&model)?;
        Ok(Self {
            probe_id: self::probe_id(probe_id)?,
            fit_time: check_fit_time(fit_time)?,
            model,
        })
    }

    /// Writes the blob (format version 2) into `out`, returning its length. Refuses
    /// an invalid model, so a blob that cannot be loaded is never written.
    pub fn encode(&self, out: &mut [u8]) -> Result<usize, BlobError> {
        validate_model(&self.model)?;
        let (header, rest) = out
            .split_at_mut_checked(HEADER_LEN)
            .ok_or(BlobError::BufferTooSmall)?;
        let mut w = v2::Writer::new(rest);
        v2::write_head_for(
            &mut w,
            &self.probe_id,
            self.fit_time,
            self.model.range(),
            self.model.sensors(),
        )?;
        for (_, triad) in self.model.triads().iter() {
            v2::write_triad(&mut w, triad)?;
        }
        let payload_len = w.len();
        let total = HEADER_LEN + payload_len + CRC_LEN;
        let oversized = BlobError::Oversized {
            found: total,
            max: MAX_BLOB_LEN,
        };
        if total > MAX_BLOB_LEN {
            return Err(oversized);
        }
        let len16 = u16::try_from(payload_len).map_err(|_| oversized)?;
        let mut h = [0u8; HEADER_LEN];
        let (m, vl) = h.split_at_mut(4);
        m.copy_from_slice(&MAGIC);
        let (v, l) = vl.split_at_mut(2);
        v.copy_from_slice(&FORMAT_VERSION.to_le_bytes());
        l.copy_from_slice(&len16.to_le_bytes());
        header.copy_from_slice(&h);
        let body = out
            .get(..HEADER_LEN + payload_len)
            .ok_or(BlobError::BufferTooSmall)?;
        let crc = crc32(body).to_le_bytes();
        out.get_mut(HEADER_LEN + payload_len..total)
            .ok_or(BlobError::BufferTooSmall)?
            .copy_from_slice(&crc);
        Ok(total)
    }

    /// The blob as a fixed-capacity byte vector.
    pub fn to_bytes(&self) -> Result<heapless::Vec<u8, MAX_BLOB_LEN>, BlobError> {
        let mut buf = [0u8; MAX_BLOB_LEN];
        let n = self.encode(&mut buf)?;
        let mut v = heapless::Vec::new();
        v.extend_from_slice(buf.get(..n).ok_or(BlobError::BufferTooSmall)?)
            .map_err(|_| BlobError::BufferTooSmall)?;
        Ok(v)
    }

    /// The format version of a blob's bytes, when its header is there.
    pub fn version_of(bytes: &[u8]) -> Option<u16> {
        let v = bytes.get(4..6)?;
        Some(u16::from_le_bytes([*v.first()?, *v.get(1)?]))
    }

    /// Reads and verifies a blob (version 1 or 2, signed or not). Checks run in a
    /// fixed order (size, magic, version, length, signature block, CRC, payload,
    /// coefficients), so each corruption has one error. A signature block is only
    /// checked for its form; whether it verifies needs a key
    /// ([`signature::verify`]).
    pub fn decode(bytes: &[u8]) -> Result<Self, BlobError> {
        let (version, payload) = open(bytes)?;
        #[cfg(feature = "blob-v1")]
        if version == 1 {
            let (probe_id, fit_time, model) = v1::decode_payload(payload)?;
            return Ok(Calibration {
                probe_id,
                fit_time: check_fit_time(fit_time)?,
                model: CalibrationModel::Constant(model),
            });
        }
        let _ = version;
        decode_v2(payload)
    }
}

/// The container checks every decoder shares (size, magic, version, length, an
/// optional signature block, CRC: [`split_signature`]): the format version and the
/// payload. The signature is not verified here; that needs a key
/// ([`signature::verify`]).
fn open(bytes: &[u8]) -> Result<(u16, &[u8]), BlobError> {
    let (unsigned, _) = split_signature(bytes)?;
    let version = Calibration::version_of(unsigned).ok_or(BlobError::Malformed)?;
    let payload = unsigned
        .get(HEADER_LEN..unsigned.len().saturating_sub(CRC_LEN))
        .ok_or(BlobError::Malformed)?;
    Ok((version, payload))
}

/// The error for a payload that lacks a triad.
fn missing_triad(flags: u8) -> BlobError {
    match (
        flags & v2::FLAG_ACCELEROMETER != 0,
        flags & v2::FLAG_MAGNETOMETER != 0,
    ) {
        (true, false) => BlobError::MissingTriad("an accelerometer"),
        (false, true) => BlobError::MissingTriad("a magnetometer"),
        (false, false) => BlobError::NoTriad,
        (true, true) => BlobError::Malformed,
    }
}

/// A version-2 payload ([`v2`]).
fn decode_v2(payload: &[u8]) -> Result<Calibration, BlobError> {
    let mut r = v2::Reader::new(payload);
    let v2::Head {
        probe_id: id,
        fit_time,
        flags,
        range,
    } = v2::read_head(&mut r)?;
    let has = |bit| flags & bit != 0;
    let thermal = range.is_some();
    let accelerometer = if has(v2::FLAG_ACCELEROMETER) {
        Some(v2::read_triad(&mut r, thermal)?)
    } else {
        None
    };
    let magnetometer = if has(v2::FLAG_MAGNETOMETER) {
        Some(v2::read_triad(&mut r, thermal)?)
    } else {
        None
    };
    if !r.is_done() {
        return Err(BlobError::Malformed);
    }
    let triads = match (accelerometer, magnetometer) {
        (Some(accelerometer), Some(magnetometer)) => Triads::Both {
            accelerometer,
            magnetometer,
        },
        (Some(a), None) => Triads::Accelerometer(a),
        (None, Some(m)) => Triads::Magnetometer(m),
        (None, None) => return Err(BlobError::NoTriad),
    };
    let model = match (range, triads) {
        (
            Some(range),
            Triads::Both {
                accelerometer,
                magnetometer,
            },
        ) => CalibrationModel::Thermal(ThermalProbeModel {
            range,
            accelerometer,
            magnetometer,
        }),
        (
            None,
            Triads::Both {
                accelerometer,
                magnetometer,
            },
        ) => CalibrationModel::Constant(ProbeModel {
            accelerometer: accelerometer.at_tau(0.0),
            magnetometer: magnetometer.at_tau(0.0),
        }),
        (Some(range), one) => {
            let (sensor, model) = single(one)?;
            CalibrationModel::ThermalTriad {
                sensor,
                range,
                model,
            }
        }
        (None, one) => {
            let (sensor, model) = single(one)?;
            CalibrationModel::ConstantTriad {
                sensor,
                model: model.at_tau(0.0),
            }
        }
    };
    validate_model(&model)?;
    Ok(Calibration {
        probe_id: probe_id(id)?,
        fit_time: check_fit_time(fit_time)?,
        model,
    })
}

/// The triad of a one-triad set.
fn single(
    t: Triads<ThermalTriadModel<f64>>,
) -> Result<(Sensor, ThermalTriadModel<f64>), BlobError> {
    match t {
        Triads::Accelerometer(m) => Ok((Sensor::Accelerometer, m)),
        Triads::Magnetometer(m) => Ok((Sensor::Magnetometer, m)),
        Triads::Both { .. } => Err(BlobError::Malformed),
    }
}
