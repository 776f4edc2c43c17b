//! The host end of the probe link over a serial port: framed requests with
//! timeouts and retries, streamed messages collected on the way.

use anyhow::{anyhow, bail, Context, Result};
use mwd_hal::link::{
    encode_wire_frame, Chunk, Command, FrameDecoder, FrameError, Request, Response, LINK_CHUNK,
    MAX_WIRE_FRAME_LEN, PROTOCOL_VERSION,
};
use std::io::{Read, Write};
use std::time::{Duration, Instant};

/// Counts of what arrived, for diagnostics.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Frames decoded.
    pub accepted: u64,
    /// Frames dropped (CRC, COBS, length, version, payload).
    pub rejected: u64,
    /// Log messages the probe sent (printed on stderr, not returned).
    pub logs: u64,
}

/// Anything the link can run over (a serial port, or a test's byte pipe).
pub trait Transport: Read + Write + Send {}
impl<T: Read + Write + Send> Transport for T {}

/// The host end of a probe link.
pub struct HostLink {
    port: Box<dyn Transport>,
    decoder: FrameDecoder,
    /// How long to wait for an answer.
    pub timeout: Duration,
    /// How many times to send a request before giving up.
    pub attempts: u32,
    /// What arrived so far.
    pub stats: LinkStats,
    /// The last frame error seen, for messages.
    pub last_error: Option<FrameError>,
    pending: std::collections::VecDeque<Response>,
}

impl HostLink {
    /// Opens a serial port (see [`crate::probe::serial`] for why every read and write
    /// there has a deadline).
    pub fn open(path: &str, baud: u32, timeout: Duration, attempts: u32) -> Result<Self> {
        if attempts == 0 {
            bail!("--attempts 0: a request needs at least one attempt");
        }
        if timeout.is_zero() {
            bail!("--timeout-ms 0: the probe needs time to answer");
        }
        crate::probe::serial::check_baud(baud)?;
        let port =
            crate::probe::serial::SerialPort::open(path, baud, Duration::from_millis(10), timeout)?;
        Ok(Self::over(Box::new(port), timeout, attempts))
    }

    /// A link over any transport (reads must time out rather than block forever).
    pub fn over(port: Box<dyn Transport>, timeout: Duration, attempts: u32) -> Self {
        Self {
            port,
            decoder: FrameDecoder::new(),
            timeout,
            attempts: attempts.max(1),
            stats: LinkStats::default(),
            last_error: None,
            pending: Default::default(),
        }
    }

    /// Sends one request frame (with the leading delimiter of [`encode_wire_frame`]).
    pub fn send(&mut self, req: &Request) -> Result<()> {
        let mut buf = [0u8; MAX_WIRE_FRAME_LEN];
        let n = encode_wire_frame(req, &mut buf)
            .map_err(|e| anyhow!("cannot encode {:?}: {e}", req.command()))?;
        self.port
            .write_all(buf.get(..n).unwrap_or(&[]))
            .context("cannot write to the probe")?;
        self.port.flush().context("cannot write to the probe")
    }

    /// The next message, or `None` at `deadline`.
    pub fn receive(&mut self, deadline: Instant) -> Result<Option<Response>> {
        let mut buf = [0u8; 512];
        loop {
            // A continuous stream must not keep a caller past its deadline.
            if Instant::now() >= deadline {
                return Ok(None);
            }
            if let Some(m) = self.pending.pop_front() {
                return Ok(Some(m));
            }
            let n = match self.port.read(&mut buf) {
                Ok(n) => n,
                Err(e) if is_quiet(&e) => 0,
                Err(e) => return Err(e).context("cannot read from the probe"),
            };
            for b in buf.iter().take(n) {
                match self.decoder.feed::<Response>(*b) {
                    // The probe's own reports come between any frames (an answer's
                    // too): shown to the user, never taken for an answer.
                    Some(Ok(Response::Log(l))) => {
                        self.stats.accepted += 1;
                        self.stats.logs += 1;
                        eprintln!("mwd-calib: probe: {l}");
                    }
                    Some(Ok(m)) => {
                        self.stats.accepted += 1;
                        self.pending.push_back(m);
                    }
                    Some(Err(e)) => {
                        self.stats.rejected += 1;
                        self.last_error = Some(e);
                    }
                    None => {}
                }
            }
        }
    }

    /// Sends `req` and waits for its answer, skipping streamed messages; retries
    /// on silence. A Nack is an answer (returned, not an error).
    pub fn request(&mut self, req: &Request) -> Result<Response> {
        for attempt in 1..=self.attempts {
            self.send(req)?;
            let deadline = Instant::now() + self.timeout;
            while let Some(m) = self.receive(deadline)? {
                if answers(req, &m) {
                    return Ok(m);
                }
            }
            if attempt < self.attempts {
                eprintln!(
                    "mwd-calib: no answer to {:?} within {:?} (attempt {attempt} of {}), retrying",
                    req.command(),
                    self.timeout,
                    self.attempts
                );
            }
        }
        if let Some(FrameError::Version(v)) = self.last_error {
            bail!(
                "the probe did not answer {:?}: it speaks link protocol version {v}, this mwd-calib speaks {PROTOCOL_VERSION} (use the mwd-calib that matches the probe's firmware, or update the firmware)",
                req.command()
            );
        }
        let detail = self
            .last_error
            .map(|e| format!(" (last link error: {e})"))
            .unwrap_or_default();
        let hint = if self.stats.accepted > 0 {
            format!(
                "the port carries the probe's frames ({} received) but none answered: the probe may be busy streaming for another program, or another program is talking to it",
                self.stats.accepted
            )
        } else if self.stats.rejected > 0 {
            format!(
                "only damaged frames arrived ({} rejected): check the baud rate and the cable",
                self.stats.rejected
            )
        } else {
            "nothing arrived: check the port, the baud rate and that the probe is powered"
                .to_string()
        };
        bail!(
            "the probe did not answer {:?} after {} attempts of {:?}{detail}: {hint}",
            req.command(),
            self.attempts,
            self.timeout
        )
    }

    /// Like [`Self::request`], but a Nack becomes an error naming its reason.
    pub fn expect_ack(&mut self, req: &Request) -> Result<Response> {
        match self.request(req)? {
            Response::Nack { command, reason } => {
                bail!("the probe refused {command:?}: {reason}")
            }
            other => Ok(other),
        }
    }

    /// Sends a blob in chunks (begin, chunks in order, commit with `commission`)
    /// and returns the probe's answer to the commit: `Ack`, or the `Nack` saying
    /// why it kept its old calibration. A refused begin or chunk is an error (the
    /// probe then keeps its old calibration too).
    pub fn upload_blob(&mut self, bytes: &[u8], commission: bool) -> Result<Response> {
        let total = u16::try_from(bytes.len())
            .map_err(|_| anyhow!("a blob of {} bytes cannot be sent", bytes.len()))?;
        self.expect_ack(&Request::BeginCalibration { total })?;
        for (k, c) in bytes.chunks(LINK_CHUNK).enumerate() {
            let chunk = Chunk::from_slice(c).map_err(|_| anyhow!("chunk larger than a frame"))?;
            // k · LINK_CHUNK < total ≤ u16::MAX.
            let offset = (k * LINK_CHUNK) as u16;
            let answer = self.request(&Request::CalibrationChunk {
                offset,
                bytes: chunk,
            });
            match answer {
                Ok(Response::Ack(Command::CalibrationChunk)) => {}
                Ok(Response::Nack { reason, .. }) => {
                    // Leave no half upload behind (the probe would keep it until
                    // the next begin).
                    let _ = self.request(&Request::AbortCalibration);
                    bail!("the probe refused the chunk at byte {offset} of {total}: {reason}")
                }
                Ok(other) => bail!("unexpected answer to CalibrationChunk: {other:?}"),
                Err(e) => {
                    let _ = self.request(&Request::AbortCalibration);
                    return Err(e.context(format!(
                        "sending the chunk at byte {offset} of {total} (the probe keeps its calibration)"
                    )));
                }
            }
        }
        self.request(&Request::CommitCalibration {
            commission,
            upload_time: unix_now(),
        })
    }

    /// Reads the probe's blob a chunk at a time; an error when it has none or its
    /// answers do not add up (a changing total, a wrong offset, no progress).
    pub fn download_blob(&mut self) -> Result<Vec<u8>> {
        let mut out: Vec<u8> = Vec::new();
        let mut expected_total = None;
        loop {
            let offset = u16::try_from(out.len()).map_err(|_| anyhow!("blob too long"))?;
            match self.expect_ack(&Request::GetCalibration { offset })? {
                Response::Calibration {
                    total,
                    offset: at,
                    bytes,
                } => {
                    if at != offset || expected_total.is_some_and(|t| t != total) {
                        bail!("the probe's calibration changed while it was read (or its answers are garbled); read it again");
                    }
                    if usize::from(total) > mwd_core::blob::MAX_BLOB_LEN {
                        bail!("the probe reports a calibration of {total} bytes, more than a blob can be");
                    }
                    expected_total = Some(total);
                    out.extend_from_slice(&bytes);
                    if out.len() > usize::from(total) {
                        bail!("the probe sent more calibration bytes than it announced ({total})");
                    }
                    if out.len() == usize::from(total) {
                        return Ok(out);
                    }
                    if bytes.is_empty() {
                        bail!("the probe sent no bytes at offset {offset} of {total}");
                    }
                }
                other => bail!("unexpected answer to GetCalibration: {other:?}"),
            }
        }
    }

    /// Waits for the next streamed message that `keep` accepts.
    pub fn next_streamed<T>(
        &mut self,
        deadline: Instant,
        keep: impl Fn(&Response) -> Option<T>,
    ) -> Result<Option<T>> {
        while let Some(m) = self.receive(deadline)? {
            if let Some(v) = keep(&m) {
                return Ok(Some(v));
            }
        }
        Ok(None)
    }

    /// Stops any stream and discards what was in flight.
    pub fn stop_streams(&mut self) -> Result<()> {
        self.expect_ack(&Request::StopStream)?;
        self.drain(Duration::from_millis(20))
    }

    /// Discards whatever arrives for `quiet`.
    pub fn drain(&mut self, quiet: Duration) -> Result<()> {
        let deadline = Instant::now() + quiet;
        while self.receive(deadline)?.is_some() {}
        Ok(())
    }
}

/// The host's clock, Unix seconds (0 before 1970: unknown), which a commit
/// carries into the probe's audit trail.
pub fn unix_now() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0)
}

/// A read that found nothing yet (the port's timeout), as opposed to a failure.
pub fn is_quiet(e: &std::io::Error) -> bool {
    use std::io::ErrorKind::{Interrupted, TimedOut, WouldBlock};
    matches!(e.kind(), TimedOut | WouldBlock | Interrupted)
}

/// Does `m` answer `req`?
pub fn answers(req: &Request, m: &Response) -> bool {
    match (req, m) {
        (Request::Ping { nonce }, Response::Pong { nonce: n }) => nonce == n,
        (Request::GetInfo, Response::Info(_)) => true,
        (Request::GetAudit, Response::Audit(_)) => true,
        (Request::GetCalibration { offset }, Response::Calibration { offset: o, .. }) => {
            offset == o
        }
        (_, Response::Ack(c)) | (_, Response::Nack { command: c, .. }) => *c == req.command(),
        _ => false,
    }
}
