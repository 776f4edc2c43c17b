//! The probe side of the link: answers commands, swaps calibrations all-or-nothing,
//! and runs the per-sample pipeline, streaming raw samples or surveys.

use crate::config::{ConfigError, ProbeConfig, DECIMATOR_ACCUMULATORS, DECIMATOR_TAPS};
use crate::positioner::Positioner;
use mwd_core::blob::{SingleTemperature, SingleTemperatureError};
use mwd_core::filter::{DecimatorCoefficients, DecimatorState, LimitConfig};
use mwd_core::pipeline::{PipelineOutput, PipelineState, ProbePipeline, SurveyCheck};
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

/// The end of a block of conversions: the six channels' decimated, linearized
/// values ([`ProbeServer::acquire`]), or none when the decimators restarted
/// during the block.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlockEnd {
    decimated: Option<[f32; 6]>,
}

/// The probe: its [`ProbeConfig`], checked, and the pipeline running on a borrowed
/// [`PipelineState`] (see there for why it is borrowed), with a FIR of capacity `N`,
/// behind an anti-alias decimator of `D` taps whose six channel states hold `A`
/// partial sums each.
#[derive(Debug)]
pub struct ProbeServer<
    's,
    const N: usize,
    const D: usize = DECIMATOR_TAPS,
    const A: usize = DECIMATOR_ACCUMULATORS,
> {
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
    decimator: DecimatorCoefficients<f32, D>,
    channels: DecimatorState<f32, A, 6>,
    /// Conversions into the current block of `R` (`decimator.factor()`).
    block: u32,
}

impl<'s, const N: usize, const D: usize, const A: usize> ProbeServer<'s, N, D, A> {
    /// A probe without calibration configured by `config`, its filters running on
    /// `state`; an error when `config` cannot run with a FIR of capacity `N`.
    pub fn new(
        state: &'s mut PipelineState<f32, N>,
        config: &ProbeConfig,
    ) -> Result<Self, ConfigError> {
        let fir = config.fir_coefficients::<N>()?;
        let decimator = config.decimator_coefficients::<D, A>()?;
        let (g, b) = config.uncalibrated_limits.build("uncalibrated")?;
        let calibrated_limits = config.calibrated_limits.build("calibrated")?;
        let mut pipeline = ProbePipeline::new(
            state,
            ProbeCorrection::new(&ProbeModel::identity()),
            fir,
            g,
            b,
        );
        // The FIR's history is real only once the decimator's priming is out of it.
        pipeline.set_input_settling(u32::try_from(decimator.settle_outputs()).unwrap_or(u32::MAX));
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
            decimator,
            channels: DecimatorState::new(),
            block: 0,
        })
    }

    /// Forgets every filter's state: the limit filters and FIRs at once, the
    /// decimators at the next block boundary (they then prime themselves).
    fn reset_filters(&mut self) {
        self.pipeline.reset();
        self.channels.reset();
    }

    /// The ADC conversions per pipeline sample.
    pub fn decimation_factor(&self) -> usize {
        self.decimator.factor()
    }

    /// The decimator's group delay, ADC samples.
    pub fn decimator_delay_samples(&self) -> usize {
        self.decimator.delay_samples()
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
        self.reset_filters();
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
                    self.reset_filters();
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

    /// Takes one ADC conversion (every one the ADC makes, at its data rate):
    /// linearizes it, runs it through each channel's anti-alias decimator, and at
    /// the end of each block of `R` conversions runs the pipeline-rate sample
    /// (limit, FIR, align, survey); returns the messages to stream then (the raw
    /// message carries the block's last conversion), if any. The same as
    /// [`Self::acquire`] then, at a block's end, [`Self::on_block_end`].
    pub fn on_conversion(&mut self, raw: &RawSample) -> [Option<Streamed>; 2] {
        match self.acquire(raw) {
            Some(end) => self.on_block_end(raw, end),
            None => [None, None],
        }
    }

    /// The ADC-rate half of [`Self::on_conversion`]: linearizes one conversion
    /// and decimates it; at the end of a block, what the pipeline-rate half
    /// takes.
    #[inline]
    pub fn acquire(&mut self, raw: &RawSample) -> Option<BlockEnd> {
        let (g, b) = self
            .pipeline
            .linearize(raw.gravity_counts(), raw.field_counts());
        let out = self
            .channels
            .process(&self.decimator, [g.x, g.y, g.z, b.x, b.y, b.z]);
        self.block += 1;
        if (self.block as usize) < self.decimator.factor() {
            return None;
        }
        self.block = 0;
        Some(BlockEnd { decimated: out })
    }

    /// The pipeline-rate half of [`Self::on_conversion`], at a block's end
    /// (`raw` its last conversion): limit, FIR, align, survey, and the messages
    /// to stream.
    pub fn on_block_end(&mut self, raw: &RawSample, end: BlockEnd) -> [Option<Streamed>; 2] {
        self.seq = self.seq.wrapping_add(1);
        // A decimator restarting after a reset gives nothing for that block.
        let out = end.decimated.and_then(|[gx, gy, gz, bx, by, bz]| {
            self.pipeline.push_linearized(
                mwd_core::Vec3::new(gx, gy, gz),
                mwd_core::Vec3::new(bx, by, bz),
            )
        });
        self.stream_messages(raw, out)
    }

    /// Runs one sample through the pipeline without decimation, for a front end
    /// that delivers the pipeline rate itself (what a probe that polls its ADC
    /// once per sample does: whatever lies above half the rate folds in);
    /// returns the messages to stream (raw counts, survey), if any.
    pub fn on_sample(&mut self, raw: &RawSample) -> [Option<Streamed>; 2] {
        self.seq = self.seq.wrapping_add(1);
        let out = self.pipeline.push(raw.gravity_counts(), raw.field_counts());
        self.stream_messages(raw, out)
    }

    fn stream_messages(
        &self,
        raw: &RawSample,
        out: Option<PipelineOutput<f32>>,
    ) -> [Option<Streamed>; 2] {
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
