//! The probe side of the link: answers commands, receives calibrations in chunks
//! and swaps them in all-or-nothing, runs the per-sample pipeline (with a
//! temperature model evaluated at the probe's temperature), and streams raw samples
//! or surveys.

pub use crate::blob_buffers::BlobBuffers;
use crate::blob_buffers::BLOB_CAPACITY;
use crate::config::{ConfigError, ProbeConfig, DECIMATOR_ACCUMULATORS, DECIMATOR_TAPS};
use crate::positioner::Positioner;
use crate::store::BlobStore;
use crate::trust::TrustedKey;
use mwd_core::blob::signature::{self as sig, SignatureError};
use mwd_core::blob::{BlobError, ProbeCalibration};
use mwd_core::filter::{DecimatorCoefficients, DecimatorState, LimitConfig};
use mwd_core::pipeline::{PipelineOutput, PipelineState, ProbePipeline, SurveyCheck};
use mwd_core::{GravitySurvey, InRange, ProbeModel, Qc, ReferenceField, SensorSet, Survey};
use mwd_hal::link::{
    AuditInfo, CalibrationAudit, CalibrationInfo, CalibrationSource, Chunk, FrameError, KeyId,
    LogMsg, NackReason, Name, ProbeInfo, QcFlags, RawSampleMsg, Request, ResetReason, Response,
    StoreFault, StoreRefusal, StoreStatus, StreamKind, Streamed, SurveyMsg, TemperatureSpan,
    UploadFault, LINK_CHUNK,
};
use mwd_hal::RawSample;

/// Lowest temperature the probe takes from its sensor or the link, °C (absolute zero).
pub const MIN_TEMPERATURE_C: f32 = -273.15;
/// Highest temperature the probe takes, °C: what centi-°C in an `i16` hold.
pub const MAX_TEMPERATURE_C: f32 = 327.67;
/// Fastest rate a simulated oven may be set to, °C per minute.
pub const MAX_OVEN_RATE_C_PER_MIN: f32 = 60.0;

/// Why a calibration was not loaded.
#[derive(Debug, Clone, PartialEq)]
pub enum LoadError {
    /// The blob did not verify.
    Blob(BlobError),
    /// The blob was fitted for another probe (and was not committed as
    /// commissioning).
    ProbeMismatch {
        /// The blob's probe id.
        blob: Name,
        /// This probe's serial.
        serial: &'static str,
    },
    /// The blob is empty or larger than [`BLOB_CAPACITY`].
    Size(usize),
    /// The probe has a trusted key and the blob is unsigned.
    Unsigned {
        /// The probe's key id.
        probe: KeyId,
    },
    /// The blob is signed by another key.
    OtherKey {
        /// The key id the blob names.
        blob: KeyId,
        /// The probe's key id.
        probe: KeyId,
    },
    /// The signature names the probe's key but does not verify.
    BadSignature,
}

impl From<BlobError> for LoadError {
    fn from(e: BlobError) -> Self {
        LoadError::Blob(e)
    }
}

impl core::fmt::Display for LoadError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            LoadError::Blob(e) => write!(f, "{e}"),
            LoadError::ProbeMismatch { blob, serial } => write!(
                f,
                "the blob was fitted for probe '{blob}', this probe is '{serial}' (commission it to load it anyway)"
            ),
            LoadError::Size(n) => write!(f, "a blob of {n} bytes: the probe holds 1…{BLOB_CAPACITY}"),
            // The link's words, so the host and the probe say the same.
            LoadError::Unsigned { probe } => {
                write!(f, "{}", NackReason::Unsigned { probe: *probe })
            }
            LoadError::OtherKey { blob, probe } => write!(
                f,
                "{}",
                NackReason::OtherKey {
                    blob: *blob,
                    probe: *probe
                }
            ),
            LoadError::BadSignature => write!(f, "{}", NackReason::BadSignature),
        }
    }
}

impl LoadError {
    /// Why a stored blob with this fault is not loaded at boot.
    pub fn store_refusal(&self) -> StoreRefusal {
        match self {
            LoadError::Blob(e) => StoreRefusal::Blob((*e).into()),
            LoadError::ProbeMismatch { .. } => StoreRefusal::ProbeMismatch,
            LoadError::Size(_) => StoreRefusal::Size,
            LoadError::Unsigned { .. } => StoreRefusal::Unsigned,
            LoadError::OtherKey { blob, .. } => StoreRefusal::OtherKey { blob: *blob },
            LoadError::BadSignature => StoreRefusal::BadSignature,
        }
    }

    /// The reason a `Nack` gives for it.
    pub fn nack_reason(&self) -> NackReason {
        match self {
            LoadError::Blob(e) => NackReason::BadBlob((*e).into()),
            LoadError::ProbeMismatch { .. } => NackReason::ProbeMismatch,
            LoadError::Size(_) => NackReason::Upload(UploadFault::TooLarge {
                capacity: BLOB_CAPACITY as u16,
            }),
            LoadError::Unsigned { probe } => NackReason::Unsigned { probe: *probe },
            LoadError::OtherKey { blob, probe } => NackReason::OtherKey {
                blob: *blob,
                probe: *probe,
            },
            LoadError::BadSignature => NackReason::BadSignature,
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

/// Blocks of conversions whose clipping a survey can still show: at least a
/// survey's span (FIR taps plus the decimator's priming blocks, 111 + 5 as the
/// probe is configured); a longer span keeps the flag exact and counts the last
/// `CLIP_HISTORY` blocks.
pub const CLIP_HISTORY: usize = 128;

/// Full-scale conversions per block over the last [`CLIP_HISTORY`] blocks, and
/// how long the latest still reaches into a survey: what makes a survey
/// `CLIPPED`. A clipped reading is the ADC's range, not the sensor: every
/// survey whose filters hold one is flagged, never only the one in its block.
#[derive(Debug, Clone, Copy)]
struct Clipping {
    /// In the block under way.
    block: u8,
    /// Per block, the newest at `at`.
    ring: [u8; CLIP_HISTORY],
    at: usize,
    /// The sum of `ring` over the span.
    in_span: u16,
    /// Blocks, from the newest, that a survey's filters hold.
    span: usize,
    /// Blocks until the newest clipped one leaves the span (0: none in it).
    hold: usize,
}

impl Clipping {
    fn new(span: usize) -> Self {
        Self {
            block: 0,
            ring: [0; CLIP_HISTORY],
            at: 0,
            in_span: 0,
            span,
            hold: 0,
        }
    }

    /// Ends a block: its count enters the span, the oldest leaves it.
    fn end_block(&mut self) {
        let n = CLIP_HISTORY;
        self.at = (self.at + 1) % n;
        let kept = self.span.clamp(1, n);
        // The block that leaves the counted span.
        let leaving = self
            .ring
            .get((self.at + n - kept) % n)
            .copied()
            .unwrap_or(0);
        self.in_span = self.in_span.saturating_sub(u16::from(leaving));
        if let Some(slot) = self.ring.get_mut(self.at) {
            *slot = self.block;
        }
        self.in_span = self.in_span.saturating_add(u16::from(self.block));
        self.hold = if self.block > 0 {
            self.span.max(1)
        } else {
            self.hold.saturating_sub(1)
        };
        self.block = 0;
    }

    /// The full-scale conversions a survey ending now holds (at least 1 while
    /// any is in its span).
    fn survey_count(&self) -> u16 {
        if self.hold > 0 {
            self.in_span.max(1)
        } else {
            0
        }
    }
}

/// The calibration in force: where its blob is (its model is the server's `cal`).
#[derive(Debug, Clone, Copy)]
struct Loaded {
    /// Which of the two blob buffers holds it.
    buffer: usize,
    /// Its length, bytes (≤ [`BLOB_CAPACITY`]).
    len: u16,
    /// Loaded with the commissioning override (its probe id is not the serial).
    commissioned: bool,
    /// Its audit trail (`GetAudit`; the SHA-256 is computed again from the blob
    /// when asked, and the fit time is the model's: 40 bytes of RAM less).
    trail: Trail,
}

/// What the audit trail keeps of the loaded calibration.
#[derive(Debug, Clone, Copy)]
struct Trail {
    /// The calibration digest (the SHA-256's first 8 bytes), which surveys carry.
    digest: [u8; sig::DIGEST_LEN],
    signer: Option<KeyId>,
    verified: bool,
    upload_time: u64,
    upload_seq: u32,
    upload_number: u32,
    source: CalibrationSource,
    /// Its generation in the store (`None`: not stored).
    generation: Option<u32>,
}

/// How a commit came: from the store, over the link with the host's time, or
/// from the application.
#[derive(Debug, Clone, Copy)]
struct Origin {
    commission: bool,
    /// The host's Unix time (0: unknown).
    upload_time: u64,
    /// Where the blob came from; an upload is counted as one.
    source: CalibrationSource,
}

impl Origin {
    fn link(&self) -> bool {
        self.source == CalibrationSource::Upload
    }
}

/// An upload under way, into the buffer the loaded calibration is not in.
#[derive(Debug, Clone, Copy)]
struct Upload {
    total: u16,
    received: u16,
}

/// The probe: its [`ProbeConfig`], checked, and the pipeline running on a borrowed
/// [`PipelineState`] (see there for why it is borrowed), with a FIR of capacity `N`,
/// behind an anti-alias decimator of `D` taps whose six channel states hold `A`
/// partial sums each.
pub struct ProbeServer<
    's,
    const N: usize,
    const D: usize = DECIMATOR_TAPS,
    const A: usize = DECIMATOR_ACCUMULATORS,
> {
    firmware: &'static str,
    serial: &'static str,
    /// The shop key it loads signed blobs of only (`None`: signatures unchecked).
    trusted_key: Option<&'static TrustedKey>,
    /// Uploads committed over the link since boot, and commits refused.
    uploads: u32,
    refused: u32,
    sample_rate: f32,
    simulated: bool,
    fir_taps: u16,
    temperature_step: f32,
    /// Limit filters (accelerometer, magnetometer) with a calibration loaded.
    calibrated_limits: (LimitConfig<f32>, LimitConfig<f32>),
    /// Two blob buffers: the loaded calibration's and the one an upload fills, so
    /// an upload that fails or stops half-way leaves the loaded one as it was.
    buffers: &'s mut [[u8; BLOB_CAPACITY]; 2],
    loaded: Option<Loaded>,
    upload: Option<Upload>,
    /// The calibration's model, in f32 (decoded in place; the identity without one).
    cal: ProbeCalibration,
    /// The reading (clamped to the range) a temperature model was last evaluated
    /// at; `None` while it is the mid-range model of a probe without a reading.
    evaluated_at: Option<f32>,
    /// The latest temperature reading, centi-°C (`None`: no usable reading).
    temperature: Option<i16>,
    /// The temperature QC bits of the current reading (0 without a temperature
    /// model).
    temperature_qc: u16,
    pipeline: ProbePipeline<'s, f32, N>,
    stream: Option<(StreamKind, u16)>,
    seq: u32,
    decimator: DecimatorCoefficients<f32, D>,
    channels: DecimatorState<f32, A, 6>,
    /// Conversions into the current block of `R` (`decimator.factor()`).
    block: u32,
    /// The number the next conversion should carry (`None`: none taken yet).
    next_conversion: Option<u32>,
    /// Conversions missed, and the gaps they made (saturating).
    missed_conversions: u32,
    gaps: u32,
    clipping: Clipping,
    dropped_frames: u32,
    /// Times a temperature model was evaluated (for tests and measurements).
    evaluations: u32,
    /// Why the probe last reset (the firmware says; `Unknown` until it does).
    reset_reason: ResetReason,
    /// What the calibration store gave at boot.
    boot_store: StoreStatus,
    /// Why the last accepted commit was not stored (`None`: it was, or none).
    commit_fault: Option<StoreFault>,
    /// A log message the serve loop has yet to send ([`Self::take_log`]).
    log: Option<LogMsg>,
    /// Where accepted commits are written ([`Self::attach_store`]).
    store: Option<&'s mut dyn BlobStore>,
}

impl<const N: usize, const D: usize, const A: usize> core::fmt::Debug for ProbeServer<'_, N, D, A> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("ProbeServer")
            .field("firmware", &self.firmware)
            .field("serial", &self.serial)
            .field("loaded", &self.loaded)
            .field("store", &self.boot_store)
            .finish_non_exhaustive()
    }
}

impl<'s, const N: usize, const D: usize, const A: usize> ProbeServer<'s, N, D, A> {
    /// A probe without calibration configured by `config`, its filters running on
    /// `state` and its blobs kept in `blobs`; an error when `config` cannot run
    /// with a FIR of capacity `N`.
    pub fn new(
        state: &'s mut PipelineState<f32, N>,
        blobs: &'s mut BlobBuffers,
        config: &ProbeConfig,
    ) -> Result<Self, ConfigError> {
        config.check_identity()?;
        let fir = config.fir_coefficients::<N>()?;
        let decimator = config.decimator_coefficients::<D, A>()?;
        let (g, b) = config.uncalibrated_limits.build("uncalibrated")?;
        let calibrated_limits = config.calibrated_limits.build("calibrated")?;
        let mut pipeline = ProbePipeline::new(
            state,
            crate::correction::correction(&ProbeModel::identity()),
            fir,
            g,
            b,
        );
        // The FIR's history is real only once the decimator's priming is out of it.
        pipeline.set_input_settling(u32::try_from(decimator.settle_outputs()).unwrap_or(u32::MAX));
        let survey_span = fir.len() + decimator.settle_outputs() + 1;
        // |G| against 1 g until the host tells the probe its field.
        pipeline.set_check(SurveyCheck {
            reference: ReferenceField::gravity_only(),
            limits: config.qc_limits,
        });
        Ok(Self {
            firmware: config.firmware,
            serial: config.serial,
            trusted_key: config.trusted_key,
            uploads: 0,
            refused: 0,
            sample_rate: config.sample_rate_hz() as f32,
            simulated: config.simulated,
            // At most N, and N fits the filter state in RAM: far below u16::MAX.
            fir_taps: u16::try_from(fir.len()).unwrap_or(u16::MAX),
            temperature_step: config.temperature_step_c,
            calibrated_limits,
            buffers: &mut blobs.0,
            loaded: None,
            upload: None,
            cal: ProbeCalibration::empty(),
            evaluated_at: None,
            temperature: None,
            temperature_qc: 0,
            pipeline,
            stream: None,
            seq: 0,
            decimator,
            channels: DecimatorState::new(),
            block: 0,
            next_conversion: None,
            missed_conversions: 0,
            gaps: 0,
            clipping: Clipping::new(survey_span),
            dropped_frames: 0,
            evaluations: 0,
            reset_reason: ResetReason::Unknown,
            boot_store: StoreStatus::NoStore,
            commit_fault: None,
            log: None,
            store: None,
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
        let l = self.loaded.as_ref()?;
        self.buffers
            .get(l.buffer)
            .and_then(|b| b.get(..usize::from(l.len)))
    }

    /// The loaded calibration, as `Info` reports it.
    pub fn calibration_info(&self) -> Option<CalibrationInfo> {
        let l = self.loaded?;
        Some(CalibrationInfo {
            probe_id: self.cal.probe_id.clone(),
            fit_time: self.cal.fit_time,
            bytes: l.len,
            range: self.cal.range().map(|r| TemperatureSpan {
                min_c: r.min(),
                max_c: r.max(),
            }),
            commissioned: l.commissioned,
            accelerometer_only: self.cal.sensors == SensorSet::Accelerometer,
            source: l.trail.source,
        })
    }

    /// The audit trail, as `GetAudit` reports it (the SHA-256 computed here, from
    /// the loaded blob, which verified when it was committed).
    pub fn audit(&self) -> AuditInfo {
        let calibration = self.loaded.as_ref().and_then(|l| {
            let (unsigned, _) = sig::split_signature(self.calibration()?).ok()?;
            let t = l.trail;
            Some(CalibrationAudit {
                sha256: hash(unsigned),
                fit_time: self.cal.fit_time,
                signer: t.signer,
                verified: t.verified,
                upload_time: t.upload_time,
                upload_seq: t.upload_seq,
                upload_number: t.upload_number,
                source: t.source,
                generation: t.generation,
            })
        });
        AuditInfo {
            uploads: self.uploads,
            refused: self.refused,
            calibration,
            store: self.boot_store,
            commit_fault: self.commit_fault,
        }
    }

    /// Boots from `store`: loads its newest committed blob with the checks an
    /// upload gets (container and CRC, the signature on a keyed probe, the probe
    /// id against the serial unless it was committed as commissioning on this
    /// serial), and keeps the store for the commits to come. A store with no
    /// blob, a damaged one, or one whose newest blob fails, leaves the probe
    /// uncalibrated; an older blob is never
    /// taken instead (the probe never surveys with a calibration older than the
    /// last one committed). Returns what the store gave, which `Audit` reports.
    pub fn attach_store(&mut self, store: &'s mut dyn BlobStore) -> StoreStatus {
        let status = self.load_stored(&mut *store);
        self.boot_store = status;
        self.store = Some(store);
        status
    }

    #[inline(never)]
    fn load_stored(&mut self, store: &mut dyn BlobStore) -> StoreStatus {
        let spare = self.spare();
        let Some(buffer) = self.buffers.get_mut(spare) else {
            return StoreStatus::Empty;
        };
        let stored = match store.load(buffer) {
            Err(f) => return StoreStatus::Unreadable(f),
            Ok(None) => return StoreStatus::Empty,
            Ok(Some(s)) => s,
        };
        let generation = stored.generation;
        let refused = |e: LoadError| StoreStatus::Refused {
            generation,
            reason: e.store_refusal(),
        };
        let len = stored.len;
        if len == 0 || len > BLOB_CAPACITY {
            return refused(LoadError::Size(len));
        }
        self.upload = None;
        let origin = Origin {
            // The override holds on the probe it was given on only.
            commission: stored.commissioned_on == Some(crate::store::serial_crc(self.serial)),
            upload_time: 0,
            source: CalibrationSource::Flash,
        };
        // Fits: len ≤ BLOB_CAPACITY < u16::MAX.
        match self.commit(spare, len as u16, origin) {
            Ok(()) => {
                if let Some(l) = self.loaded.as_mut() {
                    l.trail.generation = Some(generation);
                }
                StoreStatus::Loaded { generation }
            }
            Err(e) => refused(e),
        }
    }

    /// Writes the calibration just accepted over the link to the store, if
    /// there is one; it runs whether or not that succeeds, and `Audit` and a
    /// log message say which.
    #[inline(never)]
    fn store_accepted(&mut self) {
        let Some(store) = self.store.as_mut() else {
            return;
        };
        let Some(l) = self.loaded.as_mut() else {
            return;
        };
        let Some(blob) = self
            .buffers
            .get(l.buffer)
            .and_then(|b| b.get(..usize::from(l.len)))
        else {
            return;
        };
        let serial = self.serial;
        match store.commit(blob, l.commissioned.then_some(serial)) {
            Ok(generation) => {
                l.trail.generation = Some(generation);
                self.commit_fault = None;
                self.log = Some(LogMsg::StoreCommitted { generation });
            }
            Err(fault) => {
                l.trail.generation = None;
                self.commit_fault = Some(fault);
                self.log = Some(LogMsg::StoreCommitFailed { fault });
            }
        }
    }

    /// Records why the probe last reset (the firmware reads it at boot), which
    /// `Info` reports.
    pub fn set_reset_reason(&mut self, reason: ResetReason) {
        self.reset_reason = reason;
    }

    /// Why the probe last reset, as set by [`Self::set_reset_reason`].
    pub fn reset_reason(&self) -> ResetReason {
        self.reset_reason
    }

    /// What the calibration store gave at boot.
    pub fn store_status(&self) -> StoreStatus {
        self.boot_store
    }

    /// The log message a booted probe sends first: its reset reason and what its
    /// store gave.
    pub fn boot_log(&self) -> LogMsg {
        LogMsg::Booted {
            reset_reason: self.reset_reason,
            store: self.boot_store,
        }
    }

    /// The log message the probe has to send, if any (e.g. after a commit: whether
    /// it was stored); the serve loop sends it as [`Streamed::Log`]. Only the
    /// latest is kept.
    pub fn take_log(&mut self) -> Option<LogMsg> {
        self.log.take()
    }

    /// The loaded calibration's digest (the first 8 bytes of its SHA-256), which
    /// surveys carry.
    pub fn calibration_digest(&self) -> Option<[u8; sig::DIGEST_LEN]> {
        self.loaded.as_ref().map(|l| l.trail.digest)
    }

    /// The trusted key's id (`None`: the probe does not check signatures).
    pub fn trusted_key_id(&self) -> Option<KeyId> {
        self.trusted_key.map(|k| k.key_id())
    }

    /// The loaded calibration's model (the identity before one is loaded).
    pub fn calibration_model(&self) -> &ProbeCalibration {
        &self.cal
    }

    /// The buffer an upload goes into: the one the loaded calibration is not in.
    fn spare(&self) -> usize {
        match &self.loaded {
            Some(l) => 1 - l.buffer,
            None => 0,
        }
    }

    /// Verifies `bytes` as a blob for this probe and, only if it is good, makes it
    /// the calibration (as an upload committed with `commission`).
    pub fn load_calibration(&mut self, bytes: &[u8], commission: bool) -> Result<(), LoadError> {
        if bytes.is_empty() || bytes.len() > BLOB_CAPACITY {
            return Err(LoadError::Size(bytes.len()));
        }
        let spare = self.spare();
        if let Some(dst) = self
            .buffers
            .get_mut(spare)
            .and_then(|b| b.get_mut(..bytes.len()))
        {
            dst.copy_from_slice(bytes);
        }
        self.upload = None;
        // Fits: checked against the capacity above.
        self.commit(
            spare,
            bytes.len() as u16,
            Origin {
                commission,
                upload_time: 0,
                source: CalibrationSource::Preloaded,
            },
        )
    }

    /// Verifies the `len` bytes in buffer `buffer` and swaps them in; otherwise
    /// leaves the loaded calibration as it was. The order: the container and its
    /// CRC, the signature (a keyed probe trusts nothing in the blob before it
    /// verifies), the payload, the probe id against the serial.
    // Not inlined: its decoding must not stay in the caller's frame.
    #[inline(never)]
    fn commit(&mut self, buffer: usize, len: u16, origin: Origin) -> Result<(), LoadError> {
        let result = self.commit_checked(buffer, len, origin);
        if origin.link() {
            match result {
                Ok(()) => self.uploads = self.uploads.wrapping_add(1),
                Err(_) => self.refused = self.refused.wrapping_add(1),
            }
        }
        if let (Ok(()), Some(l)) = (&result, self.loaded.as_mut()) {
            l.trail.upload_number = if origin.link() { self.uploads } else { 0 };
        }
        result
    }

    fn commit_checked(&mut self, buffer: usize, len: u16, origin: Origin) -> Result<(), LoadError> {
        let commission = origin.commission;
        let bytes = self
            .buffers
            .get(buffer)
            .and_then(|b| b.get(..usize::from(len)))
            .ok_or(LoadError::Size(usize::from(len)))?;
        let (unsigned, block) = sig::split_signature(bytes)?;
        let verified = check_trust(self.trusted_key, unsigned, block.as_ref())?;
        let digest = sig::digest_of(&hash(unsigned));
        // Decoded in place (one model in RAM); on a refusal the old blob, which
        // verified when it was loaded, is decoded back.
        let result = match self.cal.decode_into(bytes) {
            Err(e) => Err(LoadError::Blob(e)),
            Ok(()) => {
                let matches = self.serial.is_empty() || self.cal.probe_id.as_str() == self.serial;
                if matches || commission {
                    Ok(!matches)
                } else {
                    Err(LoadError::ProbeMismatch {
                        blob: self.cal.probe_id.clone(),
                        serial: self.serial,
                    })
                }
            }
        };
        let commissioned = match result {
            Ok(c) => c,
            Err(e) => {
                self.restore();
                return Err(e);
            }
        };
        // Everything is checked: swap in.
        self.loaded = Some(Loaded {
            buffer,
            len,
            commissioned,
            trail: Trail {
                digest,
                signer: block.map(|b| b.key_id),
                verified,
                upload_time: origin.upload_time,
                upload_seq: self.seq,
                upload_number: 0,
                source: origin.source,
                generation: None,
            },
        });
        self.evaluated_at = None;
        self.evaluate(true);
        let (g, b) = self.calibrated_limits;
        self.pipeline.set_limits(g, b);
        self.reset_filters();
        self.update_temperature_qc();
        Ok(())
    }

    /// The loaded calibration's model back in `cal` after a refused commit.
    #[inline(never)]
    fn restore(&mut self) {
        let old = self.loaded.and_then(|l| {
            self.buffers
                .get(l.buffer)
                .and_then(|b| b.get(..usize::from(l.len)))
        });
        let ok = match old {
            Some(bytes) => self.cal.decode_into(bytes).is_ok(),
            None => false,
        };
        if !ok {
            // No calibration before (or, impossibly, one that no longer decodes):
            // none now, and the pipeline is told so.
            let was_loaded = self.loaded.take().is_some();
            self.cal = ProbeCalibration::empty();
            if was_loaded {
                self.pipeline
                    .set_correction(crate::correction::correction(&ProbeModel::identity()));
            }
        }
    }

    /// Takes the probe's temperature reading, °C (`None`: no reading, or the sensor
    /// failed). A reading that is not finite or beyond
    /// [`MIN_TEMPERATURE_C`]…[`MAX_TEMPERATURE_C`] counts as none. It is kept in
    /// centi-°C, as the link carries it, and a temperature model is evaluated at
    /// that value once it has moved more than the configured step (clamped to
    /// the calibrated range) from where it was last evaluated; call it before
    /// [`Self::on_sample`] for each sample (or as often as the sensor is read).
    pub fn set_temperature(&mut self, reading: Option<f32>) {
        self.temperature = reading
            .filter(|t| (MIN_TEMPERATURE_C..=MAX_TEMPERATURE_C).contains(t))
            .map(|t| libm::roundf(t * 100.0) as i16);
        if self.cal.thermal && self.loaded.is_some() {
            self.evaluate(false);
            self.update_temperature_qc();
        }
    }

    /// The temperature the probe runs at, °C: its latest reading.
    pub fn temperature_c(&self) -> Option<f32> {
        self.temperature.map(centi_to_c)
    }

    /// Sets the correction from the calibration: a single-temperature model once
    /// (`force`, at a load); a temperature model at the reading when it has moved
    /// more than the step from where it was evaluated (or `force`), keeping the
    /// model of the last good reading when there is none now (the mid-range model
    /// if never).
    fn evaluate(&mut self, force: bool) {
        if !self.cal.thermal {
            if force {
                let (model, _) = self.cal.at(0.0);
                self.pipeline
                    .set_correction(crate::correction::correction(&model));
            }
            return;
        }
        let range = self.cal.model.range;
        let (at, clamped) = match self.temperature.map(centi_to_c) {
            Some(t) => (t, Some(t.max(range.min()).min(range.max()))),
            None if force || self.evaluated_at.is_none() => (range.mid(), None),
            None => return,
        };
        let moved = match (self.evaluated_at, clamped) {
            (Some(e), Some(c)) => (c - e).abs() > self.temperature_step,
            (None, Some(_)) => true,
            (_, None) => false,
        };
        if !(force || moved) {
            return;
        }
        self.evaluated_at = clamped;
        let (model, _) = self.cal.model.at(at);
        self.pipeline
            .set_correction(crate::correction::correction(&model));
        self.evaluations = self.evaluations.wrapping_add(1);
    }

    /// How many times a temperature model was evaluated so far (at a load, and
    /// whenever the temperature moved more than the step).
    pub fn thermal_evaluations(&self) -> u32 {
        self.evaluations
    }

    fn update_temperature_qc(&mut self) {
        self.temperature_qc = if self.cal.thermal && self.loaded.is_some() {
            QcFlags::temperature(match self.temperature {
                Some(c) => self.cal.model.range.tau(centi_to_c(c)).1,
                None => InRange::NotFinite,
            })
        } else {
            0
        };
    }

    /// Answers one frame from the link (what a `FrameDecoder` gave): a request as
    /// [`Self::handle`] does, a frame of another protocol version with
    /// [`Response::VersionMismatch`] (its CRC was good: a peer speaking another
    /// version, which should be told), anything else damaged with nothing.
    /// `dropped_frames` is the transmit queue's count, which `Info` reports.
    pub fn serve_frame(
        &mut self,
        frame: Result<Request, FrameError>,
        stand: &mut impl Positioner,
        dropped_frames: u32,
    ) -> Option<Response> {
        self.dropped_frames = dropped_frames;
        match frame {
            Ok(req) => Some(self.handle(req, stand)),
            Err(FrameError::Version(received)) => Some(Response::VersionMismatch { received }),
            Err(_) => None,
        }
    }

    /// Answers one request.
    #[inline(never)]
    pub fn handle(&mut self, req: Request, stand: &mut impl Positioner) -> Response {
        let command = req.command();
        let nack = |reason| Response::Nack { command, reason };
        let upload = |fault| nack(NackReason::Upload(fault));
        match req {
            Request::Ping { nonce } => Response::Pong { nonce },
            Request::GetInfo => Response::Info(self.info()),
            Request::GetAudit => Response::Audit(self.audit()),
            Request::GetCalibration { offset } => {
                let Some(blob) = self.calibration() else {
                    return nack(NackReason::NoCalibration);
                };
                let Some(rest) = blob.get(usize::from(offset)..) else {
                    return nack(NackReason::BadParameter);
                };
                let mut bytes = Chunk::new();
                let _ =
                    bytes.extend_from_slice(rest.get(..rest.len().min(LINK_CHUNK)).unwrap_or(&[]));
                Response::Calibration {
                    // A blob is at most BLOB_CAPACITY (< u16::MAX) bytes.
                    total: blob.len() as u16,
                    offset,
                    bytes,
                }
            }
            Request::BeginCalibration { total } => {
                if total == 0 || usize::from(total) > BLOB_CAPACITY {
                    return upload(UploadFault::TooLarge {
                        capacity: BLOB_CAPACITY as u16,
                    });
                }
                self.upload = Some(Upload { total, received: 0 });
                Response::Ack(command)
            }
            Request::CalibrationChunk { offset, bytes } => {
                let Some(u) = self.upload else {
                    return upload(UploadFault::NotStarted);
                };
                if offset != u.received {
                    return upload(UploadFault::Offset {
                        expected: u.received,
                    });
                }
                let end = usize::from(offset) + bytes.len();
                if end > usize::from(u.total) {
                    return upload(UploadFault::Overrun { total: u.total });
                }
                let spare = self.spare();
                if let Some(dst) = self
                    .buffers
                    .get_mut(spare)
                    .and_then(|b| b.get_mut(usize::from(offset)..end))
                {
                    dst.copy_from_slice(&bytes);
                }
                // end ≤ total, a u16.
                self.upload = Some(Upload {
                    received: end as u16,
                    ..u
                });
                Response::Ack(command)
            }
            Request::CommitCalibration {
                commission,
                upload_time,
            } => {
                let Some(u) = self.upload else {
                    return upload(UploadFault::NotStarted);
                };
                if u.received < u.total {
                    return upload(UploadFault::Incomplete {
                        received: u.received,
                        total: u.total,
                    });
                }
                // Done with these bytes, taken or not: a new upload starts afresh.
                self.upload = None;
                let origin = Origin {
                    commission,
                    upload_time,
                    source: CalibrationSource::Upload,
                };
                match self.commit(self.spare(), u.total, origin) {
                    Ok(()) => {
                        self.store_accepted();
                        Response::Ack(command)
                    }
                    Err(e) => nack(e.nack_reason()),
                }
            }
            Request::AbortCalibration => {
                self.upload = None;
                Response::Ack(command)
            }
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
            Request::SetTemperature {
                temp_c,
                rate_c_per_min,
            } => {
                if !((MIN_TEMPERATURE_C..=MAX_TEMPERATURE_C).contains(&temp_c)
                    && rate_c_per_min.abs() <= MAX_OVEN_RATE_C_PER_MIN)
                {
                    return nack(NackReason::BadParameter);
                }
                if self.simulated && stand.set_temperature(temp_c, rate_c_per_min) {
                    Response::Ack(command)
                } else {
                    nack(NackReason::Unsupported)
                }
            }
        }
    }

    #[inline(never)]
    fn info(&self) -> ProbeInfo {
        let name = |s: &str| {
            let mut n = Name::new();
            // Cut at a character boundary within the capacity.
            let mut end = s.len().min(n.capacity());
            while !s.is_char_boundary(end) {
                end -= 1;
            }
            let _ = n.push_str(s.get(..end).unwrap_or(""));
            n
        };
        ProbeInfo {
            firmware: name(self.firmware),
            protocol: mwd_hal::link::PROTOCOL_VERSION,
            serial: name(self.serial),
            sample_rate_hz: self.sample_rate,
            fir_taps: self.fir_taps,
            simulated: self.simulated,
            calibration: self.calibration_info(),
            temperature_centi_c: self.temperature,
            dropped_frames: self.dropped_frames,
            trusted_key: self.trusted_key_id(),
            reset_reason: self.reset_reason,
            missed_conversions: self.missed_conversions,
            gaps: self.gaps,
        }
    }

    /// Blocks of conversions a survey's filters hold (FIR taps, the decimator's
    /// priming blocks and the block under way): a full-scale conversion in any
    /// of them flags the survey `CLIPPED`.
    pub fn survey_span_blocks(&self) -> usize {
        self.clipping.span
    }

    /// Conversions into the block under way (0: at a block boundary).
    pub fn block_phase(&self) -> usize {
        self.block as usize
    }

    /// Conversions missed so far and the gaps they made, as `Info` reports them.
    pub fn missed_conversions(&self) -> (u32, u32) {
        (self.missed_conversions, self.gaps)
    }

    /// Takes the conversion the ADC numbered `index` (a wrapping count of its
    /// conversions, e.g. its DRDY pulses): as [`Self::on_conversion`], after a
    /// gap in the numbering first counting the conversions missed and
    /// restarting the filters, so no survey joins data across the gap (the
    /// surveys are unsettled until the filters have filled again).
    pub fn on_numbered_conversion(&mut self, index: u32, raw: &RawSample) -> [Option<Streamed>; 2] {
        self.number(index);
        self.on_conversion(raw)
    }

    /// Checks `index` against the number expected: a gap is counted and the
    /// filters restart. A number behind the expected one (the front end
    /// restarted its count) is a gap of unknown length.
    #[inline]
    pub fn number(&mut self, index: u32) {
        if let Some(expected) = self.next_conversion {
            let missed = index.wrapping_sub(expected);
            if missed != 0 {
                if missed < u32::MAX / 2 {
                    self.missed_conversions = self.missed_conversions.saturating_add(missed);
                }
                self.gaps = self.gaps.saturating_add(1);
                self.reset_filters();
            }
        }
        // `acquire` moves it on past this conversion.
        self.next_conversion = Some(index);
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
        if raw.is_clipped() {
            self.clipping.block = self.clipping.block.saturating_add(1);
        }
        self.next_conversion = self.next_conversion.map(|n| n.wrapping_add(1));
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
        self.clipping.end_block();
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
                temperature_centi_c: self.temperature,
            })
        };
        // The pipeline's last stage, only when a survey is to be sent.
        let survey_msg = || {
            let out = out?;
            let check = self.pipeline.check();
            let cal_digest = self.calibration_digest().unwrap_or_default();
            let clipped = self.clipping.survey_count();
            let clipped_qc = if clipped > 0 { QcFlags::CLIPPED } else { 0 };
            let msg = if self.cal.sensors == SensorSet::Accelerometer {
                // The accelerometer alone: no azimuth, magnetic toolface, |B| or
                // dip, and QC of |G| only (whatever reference the host set).
                let g = GravitySurvey::from_gravity(out.gravity).ok()?;
                let qc = QcFlags::from_qc(&Qc::check_gravity(&g, &check.reference, &check.limits));
                SurveyMsg {
                    seq: self.seq,
                    inc: g.inclination,
                    azi: None,
                    gtf: g.gravity_toolface,
                    mtf: None,
                    g_total: g.g_total,
                    b_total: None,
                    dip: None,
                    settled: out.settled,
                    calibrated: true,
                    qc: QcFlags(qc.0 | self.temperature_qc | clipped_qc),
                    temperature_centi_c: self.temperature,
                    cal_digest,
                    clipped,
                }
            } else {
                let s = Survey::from_vectors(out.gravity, out.field).ok()?;
                let qc = QcFlags::from_qc(&check.qc(&s));
                SurveyMsg {
                    seq: self.seq,
                    inc: s.inclination,
                    azi: s.azimuth,
                    gtf: s.gravity_toolface,
                    mtf: s.magnetic_toolface,
                    g_total: s.g_total,
                    b_total: Some(s.b_total),
                    dip: Some(s.dip),
                    settled: out.settled,
                    calibrated: self.loaded.is_some(),
                    qc: QcFlags(qc.0 | self.temperature_qc | clipped_qc),
                    temperature_centi_c: self.temperature,
                    cal_digest,
                    clipped,
                }
            };
            Some(Streamed::Survey(msg))
        };
        match kind {
            StreamKind::Raw => [Some(raw_msg()), None],
            StreamKind::Survey => [survey_msg(), None],
            StreamKind::RawAndSurvey => [Some(raw_msg()), survey_msg()],
        }
    }
}

/// The trust policy: a probe without a key takes any blob (signature unchecked:
/// `false`); a keyed one only a blob whose signature by its key verifies (`true`).
/// Not inlined, and called before the payload is decoded, so the verifier's stack
/// and the decoder's are never in use at once.
#[inline(never)]
fn check_trust(
    key: Option<&TrustedKey>,
    unsigned: &[u8],
    block: Option<&sig::SignatureBlock>,
) -> Result<bool, LoadError> {
    let Some(key) = key else {
        return Ok(false);
    };
    let probe = key.key_id();
    let Some(block) = block else {
        return Err(LoadError::Unsigned { probe });
    };
    match crate::trust::verify(unsigned, block, key) {
        Ok(()) => Ok(true),
        Err(SignatureError::OtherKey { block, .. }) => {
            Err(LoadError::OtherKey { blob: block, probe })
        }
        Err(_) => Err(LoadError::BadSignature),
    }
}

/// SHA-256 of the unsigned blob, for the audit trail. Not inlined, for the same
/// reason as [`check_trust`].
#[inline(never)]
fn hash(unsigned: &[u8]) -> [u8; 32] {
    sig::sha256(unsigned)
}

/// centi-°C to °C, as the probe evaluates its model (and a host reproducing it).
pub fn centi_to_c(centi: i16) -> f32 {
    f32::from(centi) * 0.01
}
