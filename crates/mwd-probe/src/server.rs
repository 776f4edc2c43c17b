//! The probe side of the link: answers commands, swaps calibrations all-or-nothing,
//! and runs the per-sample pipeline, streaming raw samples or surveys.

use crate::config::{ConfigError, ProbeConfig};
use crate::positioner::Positioner;
use mwd_core::blob::{SingleTemperature, SingleTemperatureError};
use mwd_core::filter::LimitConfig;
use mwd_core::pipeline::{PipelineState, ProbePipeline, SurveyCheck};
use mwd_core::{ProbeCorrection, ProbeModel, ReferenceField, Survey};
use mwd_hal::link::{
    BlobBytes, NackReason, ProbeInfo, QcFlags, RawSampleMsg, Request, Response, StreamKind,
    Streamed, SurveyMsg,
};
use mwd_hal::RawSample;

/// The blob's model as the probe runs it (`f32`) and its probe id, checked. Not
/// inlined: the `f64` calibration lives only in this frame.
#[inline(never)]
fn verified_model(bytes: &[u8]) -> Result<(ProbeModel<f32>, heapless::String<32>), LoadError> {
    // The probe reads no temperature yet: it cannot run a temperature model, and
    // running its mid-range values would look right and be wrong.
    let mut cal = SingleTemperature {
        probe_id: heapless::String::new(),
        fit_time: 0,
        model: ProbeModel::identity(),
    };
    cal.decode_into(bytes).map_err(|e| match e {
        SingleTemperatureError::Blob(e) => LoadError::Blob(e),
        SingleTemperatureError::TemperatureModel => LoadError::TemperatureModel,
    })?;
    // The blob was checked in f64; the probe runs it in f32, where a coefficient
    // can overflow to infinity or a full scale underflow to zero.
    let model: ProbeModel<f32> = cal.model.cast();
    if let Some((sensor, field)) = model.invalid_field() {
        return Err(mwd_core::blob::BlobError::InvalidCoefficient { sensor, field }.into());
    }
    let mut id = heapless::String::new();
    let _ = id.push_str(&cal.probe_id);
    Ok((model, id))
}

/// Why a calibration was not loaded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LoadError {
    /// The blob did not verify.
    Blob(mwd_core::blob::BlobError),
    /// The blob holds a temperature model, which this probe cannot run yet (it
    /// reads no temperature).
    TemperatureModel,
}

impl From<mwd_core::blob::BlobError> for LoadError {
    fn from(e: mwd_core::blob::BlobError) -> Self {
        LoadError::Blob(e)
    }
}

impl core::fmt::Display for LoadError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            LoadError::Blob(e) => write!(f, "{e}"),
            LoadError::TemperatureModel => f.write_str(
                "the blob holds a temperature model; this probe reads no temperature and runs only single-temperature calibrations",
            ),
        }
    }
}

/// The probe: its [`ProbeConfig`], checked, and the pipeline running on a borrowed
/// [`PipelineState`] (see there for why it is borrowed), with a FIR of capacity `N`.
#[derive(Debug)]
pub struct ProbeServer<'s, const N: usize> {
    firmware: &'static str,
    sample_rate: f32,
    simulated: bool,
    fir_taps: u16,
    /// Limit filters (accelerometer, magnetometer) with a calibration loaded.
    calibrated_limits: (LimitConfig<f32>, LimitConfig<f32>),
    blob: Option<(BlobBytes, heapless::String<32>)>,
    pipeline: ProbePipeline<'s, f32, N>,
    stream: Option<(StreamKind, u16)>,
    seq: u32,
}

impl<'s, const N: usize> ProbeServer<'s, N> {
    /// A probe without calibration configured by `config`, its filters running on
    /// `state`; an error when `config` cannot run with a FIR of capacity `N`.
    pub fn new(
        state: &'s mut PipelineState<f32, N>,
        config: &ProbeConfig,
    ) -> Result<Self, ConfigError> {
        let fir = config.fir_coefficients::<N>()?;
        let (g, b) = config.uncalibrated_limits.build("uncalibrated")?;
        let calibrated_limits = config.calibrated_limits.build("calibrated")?;
        let mut pipeline = ProbePipeline::new(
            state,
            ProbeCorrection::new(&ProbeModel::identity()),
            fir,
            g,
            b,
        );
        // |G| against 1 g until the host tells the probe its field.
        pipeline.set_check(SurveyCheck {
            reference: ReferenceField::gravity_only(),
            limits: config.qc_limits,
        });
        Ok(Self {
            firmware: config.firmware,
            sample_rate: config.sample_rate_hz() as f32,
            simulated: config.simulated,
            // At most N, and N fits the filter state in RAM: far below u16::MAX.
            fir_taps: u16::try_from(fir.len()).unwrap_or(u16::MAX),
            calibrated_limits,
            blob: None,
            pipeline,
            stream: None,
            seq: 0,
        })
    }

    /// The loaded blob, if any.
    pub fn calibration(&self) -> Option<&[u8]> {
        self.blob.as_ref().map(|(b, _)| b.as_slice())
    }

    /// Verifies `bytes` as a blob and, only if it is good, makes it the calibration.
    pub fn load_calibration(&mut self, bytes: &[u8]) -> Result<(), LoadError> {
        if bytes.len() > mwd_hal::link::LINK_BLOB_CAPACITY {
            return Err(mwd_core::blob::BlobError::Oversized {
                found: bytes.len(),
                max: mwd_hal::link::LINK_BLOB_CAPACITY,
            }
            .into());
        }
        let (model, id) = verified_model(bytes)?;
        // Everything is checked: swap in.
        self.pipeline.set_correction(ProbeCorrection::new(&model));
        let (g, b) = self.calibrated_limits;
        self.pipeline.set_limits(g, b);
        self.pipeline.reset();
        // In place: the old blob's buffer takes the new bytes (no second 512-byte
        // copy on the stack).
        let (blob, probe_id) = self.blob.get_or_insert_with(Default::default);
        blob.clear();
        // Cannot fail: the length was checked above.
        let _ = blob.extend_from_slice(bytes);
        *probe_id = id;
        Ok(())
    }

    /// Answers one request.
    pub fn handle(&mut self, req: Request, stand: &mut impl Positioner) -> Response {
        let command = req.command();
        let nack = |reason| Response::Nack { command, reason };
        match req {
            Request::Ping { nonce } => Response::Pong { nonce },
            Request::GetInfo => Response::Info(self.info()),
            Request::GetCalibration => match &self.blob {
                Some((b, _)) => Response::Calibration(b.clone()),
                None => nack(NackReason::NoCalibration),
            },
            Request::SetCalibration(bytes) => match self.load_calibration(&bytes) {
                Ok(()) => Response::Ack(command),
                Err(LoadError::Blob(e)) => nack(NackReason::BadBlob(e.into())),
                Err(LoadError::TemperatureModel) => nack(NackReason::Unsupported),
            },
            Request::StartStream { kind, decimation } => {
                if decimation == 0 {
                    return nack(NackReason::BadParameter);
                }
                self.stream = Some((kind, decimation));
                Response::Ack(command)
            }
            Request::StopStream => {
                self.stream = None;
                Response::Ack(command)
            }
            Request::SetReference { b_total, dip } => {
                // The same checks as every host command's (finite, > 0, ±90°).
                let Ok(reference) = ReferenceField::new(1.0, Some(b_total), Some(dip)) else {
                    return nack(NackReason::BadParameter);
                };
                let mut check = *self.pipeline.check();
                check.reference = reference;
                self.pipeline.set_check(check);
                Response::Ack(command)
            }
            Request::SetOrientation { inc, azi, hs } => {
                if !(azi.is_finite() && hs.is_finite() && (0.0..=180.0).contains(&inc)) {
                    return nack(NackReason::BadParameter);
                }
                if self.simulated && stand.set_orientation(inc, azi, hs) {
                    // The filters should not blend the old orientation into the new.
                    self.pipeline.reset();
                    Response::Ack(command)
                } else {
                    nack(NackReason::Unsupported)
                }
            }
        }
    }

    fn info(&self) -> ProbeInfo {
        let mut firmware = heapless::String::new();
        let _ = firmware.push_str(
            self.firmware
                .get(..self.firmware.len().min(32))
                .unwrap_or(""),
        );
        ProbeInfo {
            firmware,
            protocol: mwd_hal::link::PROTOCOL_VERSION,
            probe_id: self
                .blob
                .as_ref()
                .map(|(_, id)| id.clone())
                .unwrap_or_default(),
            sample_rate_hz: self.sample_rate,
            fir_taps: self.fir_taps,
            calibrated: self.blob.is_some(),
            simulated: self.simulated,
        }
    }

    /// Runs one sample through the pipeline; returns the messages to stream (raw
    /// counts, survey), if any.
    pub fn on_sample(&mut self, raw: &RawSample) -> [Option<Streamed>; 2] {
        self.seq = self.seq.wrapping_add(1);
        let out = self.pipeline.push(raw.gravity_counts(), raw.field_counts());
        let Some((kind, decimation)) = self.stream else {
            return [None, None];
        };
        if !self.seq.is_multiple_of(u32::from(decimation)) {
            return [None, None];
        }
        let raw_msg = || {
            let [a, b, c] = raw.accelerometer;
            let [d, e, f] = raw.magnetometer;
            Streamed::Raw(RawSampleMsg {
                seq: self.seq,
                counts: [a, b, c, d, e, f],
                temperature_centi_c: raw.temperature_centi_c,
            })
        };
        // The pipeline's last stage, only when a survey is to be sent.
        let survey_msg = || {
            let out = out?;
            let s = Survey::from_vectors(out.gravity, out.field).ok()?;
            Some(Streamed::Survey(SurveyMsg {
                seq: self.seq,
                inc: s.inclination,
                azi: s.azimuth,
                gtf: s.gravity_toolface,
                mtf: s.magnetic_toolface,
                g_total: s.g_total,
                b_total: s.b_total,
                dip: s.dip,
                settled: out.settled,
                calibrated: self.blob.is_some(),
                qc: QcFlags::from_qc(&self.pipeline.check().qc(&s)),
            }))
        };
        match kind {
            StreamKind::Raw => [Some(raw_msg()), None],
            StreamKind::Survey => [survey_msg(), None],
            StreamKind::RawAndSurvey => [Some(raw_msg()), survey_msg()],
        }
    }
}
