//! `mwd-calib probe …`: talk to a probe (or `mwd-probe-sim`) over a serial port.

use crate::atomic::write_atomic;
use crate::probe::link::HostLink;
use anyhow::{anyhow, bail, Context, Result};
use mwd_calib::sim::stand_run::DesignedPosition;
use mwd_core::blob::signature::{self, calibration_digest};
use mwd_core::blob::{BlobError, Calibration};
use mwd_core::SensorSet;
use mwd_hal::link::{
    AuditInfo, BlobFault, CalibrationAudit, CalibrationSource, Hex8, NackReason, ProbeInfo,
    QcFlags, Request, Response, StoreFault, StoreRefusal, StoreStatus, StreamKind, SurveyMsg,
};
use std::fmt::Write as _;
use std::io::BufRead;
use std::path::Path;
use std::time::Instant;

/// The probe's `Info`.
pub fn probe_info(link: &mut HostLink) -> Result<ProbeInfo> {
    match link.expect_ack(&Request::GetInfo)? {
        Response::Info(i) => Ok(i),
        other => bail!("unexpected answer to GetInfo: {other:?}"),
    }
}

/// The probe's audit trail (`GetAudit`).
pub fn probe_audit(link: &mut HostLink) -> Result<AuditInfo> {
    match link.expect_ack(&Request::GetAudit)? {
        Response::Audit(a) => Ok(a),
        other => bail!("unexpected answer to GetAudit: {other:?}"),
    }
}

/// What `Info` says of the probe's trusted key, in words.
pub fn trust_text(key: Option<[u8; 8]>) -> String {
    match key {
        Some(k) => format!("key {} (loads only calibrations signed by it)", Hex8(k)),
        None => "no key: signatures not checked (loads unsigned and signed calibrations)".into(),
    }
}

/// A centi-°C reading as text.
fn temperature_text(t: Option<i16>) -> String {
    t.map(|c| format!("{:.2} °C", f64::from(c) / 100.0))
        .unwrap_or_else(|| "— (no reading)".into())
}

/// Where the running calibration came from, in words.
fn source_text(s: CalibrationSource) -> &'static str {
    match s {
        CalibrationSource::Flash => "the probe's calibration store, at boot",
        CalibrationSource::Upload => "uploaded since boot",
        CalibrationSource::Preloaded => {
            "given at start by the program running the probe (not stored)"
        }
    }
}

/// A store fault, in words.
pub fn store_fault_text(f: StoreFault) -> &'static str {
    match f {
        StoreFault::Flash => "the flash reported an error",
        StoreFault::Corrupted => {
            "a committed record is damaged (flash damage, or data another program wrote); the calibration it held is lost and an older one is not used in its place: upload the calibration again"
        }
        StoreFault::Full => {
            "the store's commit counter is at its end (a record of generation 4 294 967 295): erase the store to commit again"
        }
        StoreFault::Layout => "the store region does not suit the store",
        _ => "an unknown store fault",
    }
}

/// A stored blob's check failure, in words.
fn blob_fault_text(b: BlobFault) -> &'static str {
    match b {
        BlobFault::Truncated => "it is cut short",
        BlobFault::Oversized => "it is longer than a calibration",
        BlobFault::Length => "its length field disagrees with its size",
        BlobFault::Magic => "it is not a calibration blob",
        BlobFault::Version => "its format version is not one this firmware reads",
        BlobFault::Crc => "its CRC does not match",
        BlobFault::Malformed => "its payload does not decode",
        BlobFault::Coefficient => "a coefficient is unusable",
        BlobFault::Sensors => "its sensors are ones the probe cannot survey with",
    }
}

/// What the probe's store gave at boot, in words (`serial`: the probe's).
pub fn store_text(s: StoreStatus, serial: &str) -> String {
    let refused = |r: StoreRefusal| -> String {
        match r {
            StoreRefusal::Blob(b) => {
                format!("the stored blob does not verify: {}", blob_fault_text(b))
            }
            StoreRefusal::ProbeMismatch if serial.is_empty() => {
                "the stored blob was fitted for another probe".into()
            }
            StoreRefusal::ProbeMismatch => format!(
                "the stored blob was fitted for another probe than this one ('{serial}'), and not commissioned on it"
            ),
            r => r.to_string(),
        }
    };
    match s {
        StoreStatus::Refused { generation, reason } => format!(
            "generation {generation} refused at boot: {} (booted uncalibrated)",
            refused(reason)
        ),
        StoreStatus::Unreadable(f) => {
            format!(
                "unreadable at boot: {} (booted uncalibrated)",
                store_fault_text(f)
            )
        }
        s => s.to_string(),
    }
}

/// Whether the running calibration is in the probe's store, in words.
fn stored_text(a: &AuditInfo, c: &CalibrationAudit) -> String {
    match (c.generation, a.commit_fault, a.store) {
        (Some(g), _, _) => format!("generation {g} (survives a reset)"),
        (None, Some(f), _) if c.source == CalibrationSource::Upload => {
            format!(
                "NOT stored ({}): runs from RAM, lost at the next reset",
                store_fault_text(f)
            )
        }
        (None, _, StoreStatus::NoStore) => {
            "no (this probe has no store: lost at the next reset)".into()
        }
        (None, _, _) => "no (lost at the next reset)".into(),
    }
}

/// The probe's info (and its audit trail, when it was read) as the `probe info`
/// table.
pub fn info_text(i: &ProbeInfo, audit: Option<&AuditInfo>) -> String {
    let yes = |b: bool| if b { "yes" } else { "no" };
    let mut t = String::new();
    let _ = writeln!(t, "firmware      {}", i.firmware);
    let _ = writeln!(t, "protocol      {}", i.protocol);
    let _ = writeln!(
        t,
        "serial        {}",
        if i.serial.is_empty() {
            "— (not provisioned: calibrations are not checked against it)"
        } else {
            i.serial.as_str()
        }
    );
    let _ = writeln!(t, "sample rate   {} Hz", i.sample_rate_hz);
    let _ = writeln!(t, "FIR taps      {}", i.fir_taps);
    let _ = writeln!(t, "simulated     {}", yes(i.simulated));
    let _ = writeln!(t, "trust         {}", trust_text(i.trusted_key));
    let _ = writeln!(
        t,
        "temperature   {}",
        temperature_text(i.temperature_centi_c)
    );
    let _ = writeln!(
        t,
        "dropped       {} frames (transmit queue full)",
        i.dropped_frames
    );
    let _ = writeln!(
        t,
        "gaps          {} conversions missed in {} gaps (the filters restart across each)",
        i.missed_conversions, i.gaps
    );
    let _ = writeln!(t, "last reset    {}", i.reset_reason);
    if let Some(a) = audit {
        let _ = writeln!(t, "store         {}", store_text(a.store, &i.serial));
    }
    let _ = writeln!(t, "calibrated    {}", yes(i.calibration.is_some()));
    if let Some(c) = &i.calibration {
        let _ = writeln!(t, "probe id      {}", c.probe_id);
        let _ = writeln!(
            t,
            "fit time      {}",
            crate::calfile::format_time(c.fit_time)
        );
        let _ = writeln!(t, "blob          {} bytes", c.bytes);
        let _ = writeln!(t, "source        {}", source_text(c.source));
        let _ = match c.range {
            Some(r) => writeln!(
                t,
                "model         temperature model, calibrated {}…{} °C",
                r.min_c, r.max_c
            ),
            None => writeln!(t, "model         single temperature"),
        };
        let _ = writeln!(
            t,
            "sensors       {}",
            if c.accelerometer_only {
                "accelerometer only (surveys carry no azimuth, MTF, Btotal or dip)"
            } else {
                "accelerometer and magnetometer"
            }
        );
        let _ = writeln!(
            t,
            "commissioned  {}",
            if c.commissioned {
                "yes (loaded with the override: fitted for another serial)"
            } else {
                "no"
            }
        );
    }
    if let Some(a) = audit {
        let _ = writeln!(
            t,
            "uploads       {} committed since boot, {} refused",
            a.uploads, a.refused
        );
        if let Some(c) = &a.calibration {
            let digest = signature::digest_of(&c.sha256);
            let _ = writeln!(t, "stored        {}", stored_text(a, c));
            let _ = writeln!(t, "cal digest    {}", Hex8(digest));
            let _ = writeln!(t, "sha256        {}", mwd_calib::digest::hex(&c.sha256));
            let _ = writeln!(
                t,
                "signer        {}",
                match (c.signer, c.verified) {
                    (Some(k), true) => format!("key {} (verified with the probe's key)", Hex8(k)),
                    (Some(k), false) =>
                        format!("key {} (not checked: the probe has no key)", Hex8(k)),
                    (None, _) => "unsigned".into(),
                }
            );
            let _ = writeln!(
                t,
                "uploaded      {}",
                if c.upload_number == 0 {
                    "at boot (not over the link)".to_string()
                } else {
                    format!(
                        "upload {} since boot, at {} (host clock), probe sample #{}",
                        c.upload_number,
                        if c.upload_time == 0 {
                            "an unknown time".to_string()
                        } else {
                            crate::calfile::format_time(c.upload_time)
                        },
                        c.upload_seq
                    )
                }
            );
        }
    }
    t
}

/// Prints the probe's info and audit trail.
pub fn info(link: &mut HostLink) -> Result<String> {
    let i = probe_info(link)?;
    let a = probe_audit(link)?;
    Ok(info_text(&i, Some(&a)))
}

/// The probe's trust policy applied on the host before anything is sent, in the
/// probe's own words (its `Nack`'s): a keyed probe takes only blobs signed by its
/// key. (Whether the signature verifies only the probe can tell: the host does
/// not hold its key.)
pub fn check_trust(path: &Path, bytes: &[u8], probe: &ProbeInfo) -> Result<()> {
    let Some(key) = probe.trusted_key else {
        return Ok(());
    };
    let (_, block) = mwd_core::blob::split_signature(bytes)
        .map_err(|e| anyhow!("{}: {e}; nothing was sent", path.display()))?;
    let reason = match block {
        None => NackReason::Unsigned { probe: key },
        Some(b) if b.key_id != key => NackReason::OtherKey {
            blob: b.key_id,
            probe: key,
        },
        Some(_) => return Ok(()),
    };
    bail!(
        "{}: {reason}; nothing was sent (sign it with `mwd-calib sign --key` and the shop's key)",
        path.display()
    )
}

/// Reads a blob for upload and checks, before anything is sent, that it verifies
/// (the probe's own decoder runs here too, so a blob it would refuse in `f32` is
/// refused before sending): the bytes to send, the calibration, and whether the
/// file was format 1 (the bytes are then its format-2 rewrite).
pub fn uploadable(path: &Path) -> Result<(Vec<u8>, Calibration, bool)> {
    let bytes = crate::input::read_bounded(path, mwd_core::blob::MAX_BLOB_LEN as u64)?;
    let cal = Calibration::decode(&bytes)
        .map_err(|e| anyhow!("{}: {e}; nothing was sent", path.display()))?;
    // A probe reads the format the host writes: an old (version 1) file goes as
    // the same calibration in version 2. Not a signed one: the rewrite would drop
    // its signature (a keyed probe would then refuse it as unsigned, an unkeyed
    // one record another digest than the file's).
    let version_1 = Calibration::version_of(&bytes) == Some(1);
    if version_1 && mwd_core::blob::split_signature(&bytes)?.1.is_some() {
        bail!(
            "{}: a signed format-1 blob: the probe reads format 2, and rewriting it would drop the signature; nothing was sent (write it as format 2 — `mwd-calib inspect --json {} > cal.json`, `mwd-calib pack cal.json -o cal2.cal` — and sign that)",
            path.display(),
            path.display()
        );
    }
    let bytes = if version_1 {
        cal.to_bytes()
            .map_err(|e| anyhow!("{}: {e}; nothing was sent", path.display()))?
            .to_vec()
    } else {
        bytes
    };
    mwd_core::blob::ProbeCalibration::decode(&bytes).map_err(|e| match e {
        BlobError::MissingTriad(_) | BlobError::NoTriad => {
            anyhow!("{}: {e}; nothing was sent", path.display())
        }
        e => anyhow!(
            "{}: {e} (in the probe's f32); nothing was sent",
            path.display()
        ),
    })?;
    Ok((bytes, cal, version_1))
}

/// The refusal of a blob fitted for another probe, naming both.
fn mismatch(path: &Path, blob_id: &str, serial: &str) -> anyhow::Error {
    anyhow!(
        "{}: fitted for probe '{blob_id}', but this probe is '{serial}'; nothing was loaded (a calibration belongs to its probe: upload that probe's blob, or pass --commission to load this one anyway, which the probe records)",
        path.display()
    )
}

/// Uploads a blob: verified locally, checked against the probe's serial, sent in
/// chunks, committed, read back and compared.
pub fn upload(link: &mut HostLink, path: &Path, commission: bool) -> Result<String> {
    let (bytes, cal, cal_was_version_1) = uploadable(path)?;
    link.stop_streams()?;
    let probe = probe_info(link)?;
    let other = !probe.serial.is_empty() && probe.serial.as_str() != cal.probe_id.as_str();
    if other && !commission {
        return Err(mismatch(path, &cal.probe_id, &probe.serial));
    }
    check_trust(path, &bytes, &probe)?;
    if usize::from(u16::MAX) < bytes.len() {
        bail!("{}: too large to send", path.display());
    }
    match link.upload_blob(&bytes, commission)? {
        Response::Ack(_) => {}
        Response::Nack {
            reason: NackReason::ProbeMismatch,
            ..
        } => return Err(mismatch(path, &cal.probe_id, &probe.serial)),
        Response::Nack { reason, .. } => {
            bail!(
                "{}: the probe refused it: {reason}; it keeps its calibration",
                path.display()
            )
        }
        other => bail!("unexpected answer to CommitCalibration: {other:?}"),
    }
    let back = link.download_blob()?;
    if back != bytes {
        bail!(
            "{}: the probe acknowledged the calibration but reads back a different blob ({} bytes)",
            path.display(),
            back.len()
        );
    }
    let mut text = format!(
        "uploaded {} ({} bytes, probe {}, {}{}) and verified the read-back\n",
        path.display(),
        bytes.len(),
        cal.probe_id,
        match cal.model.range() {
            Some(r) => format!("temperature model {:.2}…{:.2} °C", r.min(), r.max()),
            None => "single temperature".into(),
        },
        match cal.model.sensors() {
            SensorSet::Accelerometer => ", accelerometer only: surveys carry no azimuth",
            _ => "",
        }
    );
    // The probe's audit trail names what it loaded: its SHA-256 against the one
    // computed here.
    let (unsigned, _) = mwd_core::blob::split_signature(&bytes)?;
    let sha = signature::sha256(unsigned);
    let audit = probe_audit(link)?;
    match audit.calibration {
        Some(c) if c.sha256 == sha => {
            let _ = writeln!(
                text,
                "calibration digest {} (sha256 {}), upload {} since boot",
                Hex8(calibration_digest(unsigned)),
                mwd_calib::digest::hex(&sha),
                c.upload_number
            );
            let _ = writeln!(text, "stored        {}", stored_text(&audit, &c));
            if audit.commit_fault.is_some() {
                eprintln!(
                    "mwd-calib: warning: the probe took the calibration but could not store it: it runs from RAM and is lost at the next reset"
                );
            }
            if cal_was_version_1 {
                let _ = writeln!(
                    text,
                    "note: {} is format 1; it was sent as the same calibration in format 2, whose digest the probe and its surveys carry (`probe download` writes that blob)",
                    path.display()
                );
            }
        }
        Some(c) => bail!(
            "{}: the probe reports SHA-256 {} for the calibration it loaded, but the blob's is {}",
            path.display(),
            mwd_calib::digest::hex(&c.sha256),
            mwd_calib::digest::hex(&sha)
        ),
        None => bail!(
            "{}: the probe acknowledged the calibration but its audit trail has none",
            path.display()
        ),
    }
    if other {
        let _ = writeln!(
            text,
            "commissioned: probe '{}' now runs a calibration fitted for '{}' (recorded, shown by `probe info`)",
            probe.serial, cal.probe_id
        );
    }
    if cal.model.range().is_some() && probe.temperature_centi_c.is_none() {
        eprintln!(
            "mwd-calib: warning: the probe reports no temperature reading: its surveys with this temperature model are flagged temp-unknown"
        );
    }
    Ok(text)
}

/// Downloads the probe's blob to `out` (atomically, after checking it).
pub fn download(link: &mut HostLink, out: &Path) -> Result<String> {
    link.stop_streams()?;
    let bytes = link.download_blob()?;
    let cal = Calibration::decode(&bytes)
        .map_err(|e| anyhow!("the probe's calibration does not verify: {e}; not written"))?;
    write_atomic(out, &bytes)?;
    Ok(format!(
        "downloaded {} bytes (probe {}) to {}\n",
        bytes.len(),
        cal.probe_id,
        out.display()
    ))
}

/// Sets a simulated probe's oven.
pub fn oven(link: &mut HostLink, temp_c: f64, rate_c_per_min: f64) -> Result<()> {
    match link.expect_ack(&Request::SetTemperature {
        temp_c: temp_c as f32,
        rate_c_per_min: rate_c_per_min as f32,
    })? {
        Response::Ack(_) => Ok(()),
        other => bail!("unexpected answer to SetTemperature: {other:?}"),
    }
}

/// Moves a simulated probe.
pub fn orient(link: &mut HostLink, inc: f64, azi: f64, hs: f64) -> Result<()> {
    match link.expect_ack(&Request::SetOrientation {
        inc: inc as f32,
        azi: azi as f32,
        hs: hs as f32,
    })? {
        Response::Ack(_) => Ok(()),
        other => bail!("unexpected answer to SetOrientation: {other:?}"),
    }
}

fn fmt_opt(v: Option<f32>) -> String {
    v.map(|x| format!("{x:.4}")).unwrap_or_default()
}

/// Sets the local field the probe QCs surveys against.
pub fn set_reference(link: &mut HostLink, b_total: f32, dip: f32) -> Result<()> {
    link.expect_ack(&Request::SetReference { b_total, dip })
        .with_context(|| format!("setting the QC reference (|B| {b_total} nT, dip {dip}°)"))?;
    Ok(())
}

/// The QC column: `pass`, or `fail` and the failed checks (a clipped survey
/// with its count of full-scale conversions); `n/a` for a survey of raw counts
/// (an uncalibrated probe), where a check against 1 g means nothing, unless it
/// is clipped, which fails it whatever the calibration.
fn qc_text(s: &SurveyMsg) -> String {
    let clipped = s.qc.0 & QcFlags::CLIPPED != 0;
    let detail = if clipped {
        format!(" ({} conversions at the ADC's full scale)", s.clipped)
    } else {
        String::new()
    };
    if !s.calibrated && !clipped {
        "n/a".into()
    } else if !s.calibrated {
        format!("fail clipped{detail}")
    } else if s.qc.pass() {
        "pass".into()
    } else {
        format!("fail {}{detail}", s.qc.failures())
    }
}

/// Which checks the probe made (`Gtotal`, plus `Btotal` and `dip` once a reference
/// field is set — it stays set until the probe restarts or is given another —
/// and `temp` with a temperature model).
fn qc_checked(s: &SurveyMsg) -> String {
    if !s.calibrated {
        return String::new();
    }
    let mut out = String::from("Gtotal");
    for (bit, name) in [
        (QcFlags::B_TOTAL_CHECKED, " Btotal"),
        (QcFlags::DIP_CHECKED, " dip"),
        (QcFlags::TEMP_CHECKED, " temp"),
    ] {
        if s.qc.0 & bit != 0 {
            out.push_str(name);
        }
    }
    out
}

/// True when every number of a survey message is finite (a probe that sends NaN
/// or infinity has a fault; such a survey is dropped, never printed).
fn finite_survey(s: &SurveyMsg) -> bool {
    [s.inc, s.g_total]
        .into_iter()
        .chain(
            [s.azi, s.gtf, s.mtf, s.b_total, s.dip]
                .into_iter()
                .flatten(),
        )
        .all(f32::is_finite)
}

/// Streams `count` surveys (every `decimation`-th sample), as CSV or text, to
/// `sink`, one line at a time and flushed as it arrives: the stream is a log, so
/// an interrupt keeps every survey received.
pub fn stream(
    link: &mut HostLink,
    count: usize,
    decimation: u16,
    csv: bool,
    settled_only: bool,
    sink: &mut dyn std::io::Write,
) -> Result<()> {
    // A survey comes every `decimation` samples: wait that long, plus the link's
    // timeout, before calling the stream stopped.
    let rate = match link.expect_ack(&Request::GetInfo)? {
        Response::Info(i) if i.sample_rate_hz.is_finite() && i.sample_rate_hz > 0.0 => {
            f64::from(i.sample_rate_hz)
        }
        _ => bail!("the probe's Info gives no usable sample rate"),
    };
    let wait = link.timeout + std::time::Duration::from_secs_f64(f64::from(decimation) / rate);
    link.expect_ack(&Request::StartStream {
        kind: StreamKind::Survey,
        decimation,
    })?;
    let mut emit = |line: &str| -> Result<()> {
        sink.write_all(line.as_bytes())
            .and_then(|()| sink.flush())
            .context("cannot write the stream output")
    };
    if csv {
        emit("seq,inc,azi,gtf,mtf,g_total,b_total,dip,temp,settled,calibrated,qc,qc_checked,cal_digest\n")?;
    }
    let mut got = 0;
    let mut warned_uncalibrated = false;
    let mut last_seq: Option<u32> = None;
    let result = (|| -> Result<()> {
        while got < count {
            let deadline = Instant::now() + wait;
            let s: Option<SurveyMsg> = link.next_streamed(deadline, |m| match m {
                Response::Survey(s) => Some(*s),
                _ => None,
            })?;
            let Some(s) = s else {
                bail!(
                    "the survey stream stopped: no survey within {wait:?} (a probe sends none \
                     while its calibration gives readings it cannot survey: check the blob is \
                     this probe's: `survey --cal` the readings of a `probe capture`)"
                )
            };
            // Surveys come every `decimation` samples: a longer step is surveys the
            // probe dropped (its transmit queue was full), said, not hidden.
            if let Some(last) = last_seq {
                let step = s.seq.wrapping_sub(last);
                let d = u32::from(decimation.max(1));
                if step > d && step < u32::MAX / 2 {
                    eprintln!(
                        "mwd-calib: warning: {} survey(s) missing between #{last} and #{}: the probe dropped them (its transmit queue was full; `probe info` counts dropped frames)",
                        step / d - 1,
                        s.seq
                    );
                }
            }
            last_seq = Some(s.seq);
            if settled_only && !s.settled {
                continue;
            }
            if !finite_survey(&s) {
                eprintln!(
                    "mwd-calib: warning: survey #{} from the probe carries a non-finite value; dropped",
                    s.seq
                );
                continue;
            }
            got += 1;
            if csv {
                emit(&format!(
                    "{},{:.5},{},{},{},{:.6},{},{},{},{},{},{},{},{}\n",
                    s.seq,
                    s.inc,
                    fmt_opt(s.azi),
                    fmt_opt(s.gtf),
                    fmt_opt(s.mtf),
                    s.g_total,
                    s.b_total.map(|b| format!("{b:.2}")).unwrap_or_default(),
                    s.dip.map(|d| format!("{d:.4}")).unwrap_or_default(),
                    s.temperature_centi_c
                        .map(|c| format!("{:.2}", f64::from(c) / 100.0))
                        .unwrap_or_default(),
                    s.settled,
                    s.calibrated,
                    qc_text(&s),
                    qc_checked(&s),
                    s.digest().map(|d| Hex8(d).to_string()).unwrap_or_default()
                ))?;
            } else {
                if !s.calibrated && !warned_uncalibrated {
                    warned_uncalibrated = true;
                    emit(
                        "note: the probe has no calibration: its surveys are of raw ADC counts \
                         (G and B in counts), not g and nT; upload a blob first\n",
                    )?;
                }
                // Calibrated: g and nT; uncalibrated: counts, which have no decimals.
                // Not measured (an accelerometer-only calibration): a dash.
                let (g, b) = match (s.calibrated, s.b_total) {
                    (true, Some(b)) => (format!("{:.5} g", s.g_total), format!("{b:.1} nT")),
                    (true, None) => (format!("{:.5} g", s.g_total), "—".into()),
                    (false, b) => (
                        format!("{:.0} counts", s.g_total),
                        b.map(|b| format!("{b:.0} counts")).unwrap_or("—".into()),
                    ),
                };
                let dip = match s.dip {
                    Some(d) => format!("{d:>7.3}°"),
                    None => format!("{:>8}", "—"),
                };
                let angle = |v: Option<f32>| match v {
                    Some(x) => format!("{x:>8.3}°"),
                    None => format!("{:>9}", "—"),
                };
                let checked = qc_checked(&s);
                let line = format!(
                    "#{:<7} INC {:>8.3}°  AZ {}  GTF {}  MTF {}  G {g}  B {b}  dip {dip}  T {}  QC {}{}{}\n",
                    s.seq,
                    s.inc,
                    angle(s.azi),
                    angle(s.gtf),
                    angle(s.mtf),
                    s.temperature_centi_c
                        .map(|c| format!("{:.2} °C", f64::from(c) / 100.0))
                        .unwrap_or_else(|| "—".into()),
                    qc_text(&s),
                    if checked.is_empty() {
                        String::new()
                    } else {
                        format!(" ({checked})")
                    },
                    if s.settled { "" } else { "  (settling)" }
                );
                emit(&line)?;
            }
        }
        Ok(())
    })();
    link.stop_streams()?;
    result
}

/// Reference field written into a captured stand file.
#[derive(Debug, Clone, Copy)]
pub struct CaptureField {
    /// nT.
    pub b_total: f64,
    /// Degrees.
    pub dip: f64,
    /// Degrees.
    pub declination: Option<f64>,
}

/// Walks a stand design position by position and records raw samples.
pub fn capture(
    link: &mut HostLink,
    design: &[DesignedPosition],
    samples: usize,
    settle: usize,
    auto_stand: bool,
    field: CaptureField,
) -> Result<String> {
    if samples == 0 {
        bail!("--samples must be at least 1");
    }
    let probe = probe_info(link)?;
    if auto_stand && !probe.simulated {
        bail!("--auto-stand moves a simulated stand; this probe ({}) is real: drop the flag and follow the prompts", probe.firmware);
    }
    let mut csv = String::new();
    let _ = writeln!(
        csv,
        "# captured by mwd-calib probe capture from {}",
        probe.firmware
    );
    // The probe's own serial: `fit` names the blob for it, and `probe upload`
    // then checks that the blob goes back into this probe.
    if !probe.serial.is_empty() {
        let _ = writeln!(csv, "# probe = {}", probe.serial);
    }
    let _ = writeln!(csv, "# field_total_nt = {}", field.b_total);
    let _ = writeln!(csv, "# dip_deg = {}", field.dip);
    if let Some(d) = field.declination {
        let _ = writeln!(csv, "# declination_deg = {d}");
    }
    csv.push_str("pos,inc,azi,hs,gx,gy,gz,bx,by,bz,temp\n");
    let bar = indicatif::ProgressBar::new((design.len() * samples) as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} samples {msg}")
            .map_err(|e| anyhow!("{e}"))?
            .progress_chars("=> "),
    );
    let stdin = std::io::stdin();
    for (k, p) in design.iter().enumerate() {
        bar.set_prefix(format!("{} ({}/{})", p.id, k + 1, design.len()));
        if auto_stand {
            orient(link, p.inc, p.azi, p.hs)?;
        } else {
            bar.suspend(|| {
                eprintln!(
                    "Set the stand to position {} of {}: {}  INC {}°  AZ {}°  HS {}°, let it settle, then press Enter.",
                    k + 1,
                    design.len(),
                    p.id,
                    p.inc,
                    p.azi,
                    p.hs
                )
            });
            let mut line = String::new();
            if stdin
                .lock()
                .read_line(&mut line)
                .context("cannot read the confirmation")?
                == 0
            {
                bail!(
                    "input closed before position {}: capture abandoned, nothing written",
                    p.id
                );
            }
        }
        link.expect_ack(&Request::StartStream {
            kind: StreamKind::Raw,
            decimation: 1,
        })?;
        let mut taken = 0;
        let mut skipped = 0;
        while taken < samples {
            let deadline = Instant::now() + link.timeout;
            let raw = link.next_streamed(deadline, |m| match m {
                Response::Raw(r) => Some(*r),
                _ => None,
            })?;
            let Some(r) = raw else {
                link.stop_streams().ok();
                bail!(
                    "no raw samples from the probe at position {} within {:?}",
                    p.id,
                    link.timeout
                );
            };
            if skipped < settle {
                skipped += 1;
                continue;
            }
            let [gx, gy, gz, bx, by, bz] = r.counts;
            let temp = r
                .temperature_centi_c
                .map(|t| format!("{:.2}", f64::from(t) / 100.0))
                .unwrap_or_default();
            let _ = writeln!(
                csv,
                "{},{},{},{},{gx},{gy},{gz},{bx},{by},{bz},{temp}",
                p.id, p.inc, p.azi, p.hs
            );
            taken += 1;
            bar.inc(1);
        }
        link.stop_streams()?;
    }
    bar.finish_with_message("done");
    Ok(csv)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A clipped survey reads as a failure with its count, calibrated or not;
    /// an unclipped one as before.
    #[test]
    fn a_clipped_survey_says_why_it_fails() {
        let mut s = SurveyMsg {
            seq: 1,
            inc: 37.0,
            azi: Some(211.0),
            gtf: None,
            mtf: None,
            g_total: 1.0,
            b_total: Some(53650.0),
            dip: Some(57.16),
            settled: true,
            calibrated: true,
            qc: QcFlags(QcFlags::B_TOTAL_CHECKED | QcFlags::DIP_CHECKED),
            temperature_centi_c: None,
            cal_digest: [1; 8],
            clipped: 0,
        };
        assert_eq!(qc_text(&s), "pass");
        s.qc.0 |= QcFlags::CLIPPED;
        s.clipped = 12;
        assert_eq!(
            qc_text(&s),
            "fail clipped (12 conversions at the ADC's full scale)"
        );
        s.calibrated = false;
        assert_eq!(
            qc_text(&s),
            "fail clipped (12 conversions at the ADC's full scale)"
        );
        s.qc.0 &= !QcFlags::CLIPPED;
        assert_eq!(qc_text(&s), "n/a");
    }

    /// The store's boot report reads as words, not Rust debug names.
    #[test]
    fn store_reports_are_plain_words() {
        let refused = |reason| StoreStatus::Refused {
            generation: 4,
            reason,
        };
        let crc = store_text(refused(StoreRefusal::Blob(BlobFault::Crc)), "SN-1");
        assert!(crc.contains("its CRC does not match"), "{crc}");
        for debug in ["(Crc)", "(Truncated)", "(Magic)"] {
            for b in [BlobFault::Crc, BlobFault::Truncated, BlobFault::Magic] {
                let t = store_text(refused(StoreRefusal::Blob(b)), "SN-1");
                assert!(!t.contains(debug), "{t}");
            }
        }
        let other = store_text(refused(StoreRefusal::ProbeMismatch), "SN-1");
        assert!(other.contains("'SN-1'"), "{other}");
        let damaged = store_text(StoreStatus::Unreadable(StoreFault::Corrupted), "SN-1");
        assert!(
            damaged.contains("damaged") && damaged.contains("booted uncalibrated"),
            "{damaged}"
        );
        assert!(store_fault_text(StoreFault::Full).contains("commit counter"));
        assert!(!store_fault_text(StoreFault::Full).contains("no room"));
    }
}
