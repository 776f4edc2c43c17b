//! Format version 2's payload: a fixed little-endian layout (no varints), so a
//! firmware engineer can read it with a hex dump and a Python `struct` call.
//!
//! | field | size |
//! |---|---|
//! | probe id length `n` (`u8`, ≤ 32) | 1 |
//! | probe id, UTF-8 | n |
//! | fit time, Unix seconds (`u64`) | 8 |
//! | flags (`u8`): bit 0 accelerometer, bit 1 magnetometer (one or both), bit 2 temperature range; other bits 0 | 1 |
//! | if bit 2: range `min_c`, `max_c` (`f64`) | 16 |
//! | per triad present, accelerometer first: [triad](#triad) | |
//!
//! <a id="triad"></a>A triad: full scale x, y, z (`f64` × 3); the τ⁰ values of the 18
//! fitted parameters (`f64` × 18, in [`PARAMS`] order); the drift degree of each of
//! the six groups ([`GROUPS`], `u8` × 6, each ≤ 3, all 0 without a range); then the
//! drift terms (`f32`): for each group, for each of its three parameters, the τ¹…τᵈ
//! coefficients. The τ⁰ terms stay `f64` (a bias in counts needs it); a drift term
//! is a change over the range and `f32`'s seven digits hold it.
//!
//! Canonical: a group's degree is the highest non-zero term of its parameters, so
//! one calibration has exactly one blob; a payload that declares a degree whose top
//! terms are all zero is refused.

use super::{BlobError, PROBE_ID_CAPACITY};
use crate::thermal::{Drift, ThermalAxis, ThermalTriadModel, DRIFT_TERMS, MAX_DRIFT_DEGREE};
use crate::{Misalignment, NonOrthogonality, SensorSet, TemperatureRange};

/// Flag bit: the payload holds an accelerometer triad.
pub const FLAG_ACCELEROMETER: u8 = 1;
/// Flag bit: the payload holds a magnetometer triad.
pub const FLAG_MAGNETOMETER: u8 = 2;
/// Flag bit: the payload holds a temperature range (and may hold drift terms).
pub const FLAG_TEMPERATURE: u8 = 4;

/// The 18 fitted parameters of a triad, in payload order.
pub const PARAMS: [&str; 18] = [
    "x.c0", "x.c1", "x.c2", "x.c3", "y.c0", "y.c1", "y.c2", "y.c3", "z.c0", "z.c1", "z.c2", "z.c3",
    "w_xy", "w_xz", "w_yz", "alpha", "beta", "gamma",
];

/// The six degree groups, each three of [`PARAMS`] (by index), in payload order:
/// offsets, scales, second- and third-order terms, non-orthogonality, misalignment.
pub const GROUPS: [(&str, [usize; 3]); 6] = [
    ("c0", [0, 4, 8]),
    ("c1", [1, 5, 9]),
    ("c2", [2, 6, 10]),
    ("c3", [3, 7, 11]),
    ("non_orthogonality", [12, 13, 14]),
    ("misalignment", [15, 16, 17]),
];

/// Bytes of a triad with the given group degrees.
pub fn triad_len(degrees: &[u8; 6]) -> usize {
    let terms: usize = degrees.iter().map(|d| 3 * usize::from(*d)).sum();
    (3 + PARAMS.len()) * 8 + GROUPS.len() + 4 * terms
}

/// The 18 parameters' drifts of `t`, in [`PARAMS`] order.
pub fn params(t: &ThermalTriadModel<f64>) -> [Drift<f64>; 18] {
    let [x, y, z] = &t.axes;
    let [x0, x1, x2, x3] = x.coefficients;
    let [y0, y1, y2, y3] = y.coefficients;
    let [z0, z1, z2, z3] = z.coefficients;
    let n = &t.non_orthogonality;
    let m = &t.misalignment;
    [
        x0, x1, x2, x3, y0, y1, y2, y3, z0, z1, z2, z3, n.w_xy, n.w_xz, n.w_yz, m.alpha, m.beta,
        m.gamma,
    ]
}

/// The triad with full scales `fs` and parameters `p` (inverse of [`params`]).
pub fn from_params(fs: [f64; 3], p: [Drift<f64>; 18]) -> ThermalTriadModel<f64> {
    let [x0, x1, x2, x3, y0, y1, y2, y3, z0, z1, z2, z3, w_xy, w_xz, w_yz, alpha, beta, gamma] = p;
    let [fx, fy, fz] = fs;
    ThermalTriadModel {
        axes: [
            ThermalAxis {
                full_scale: fx,
                coefficients: [x0, x1, x2, x3],
            },
            ThermalAxis {
                full_scale: fy,
                coefficients: [y0, y1, y2, y3],
            },
            ThermalAxis {
                full_scale: fz,
                coefficients: [z0, z1, z2, z3],
            },
        ],
        non_orthogonality: NonOrthogonality { w_xy, w_xz, w_yz },
        misalignment: Misalignment { alpha, beta, gamma },
    }
}

/// The degree of each group: its highest term that is non-zero in any parameter.
pub fn degrees(t: &ThermalTriadModel<f64>) -> [u8; 6] {
    degrees_of(&params(t))
}

/// [`degrees`] of the 18 parameters' drifts in [`PARAMS`] order.
fn degrees_of(p: &[Drift<f64>; 18]) -> [u8; 6] {
    GROUPS.map(|(_, members)| {
        members
            .iter()
            .filter_map(|&i| p.get(i))
            .map(|d| d.iter().rposition(|x| *x != 0.0).unwrap_or(0))
            .max()
            .unwrap_or(0) as u8
    })
}

/// Rounds every drift term (τ¹…τ³) to `f32`, as the payload stores it.
pub fn round_drift(t: &ThermalTriadModel<f64>) -> ThermalTriadModel<f64> {
    let p = params(t).map(|d| {
        let [a0, a1, a2, a3] = d;
        let r = |x: f64| f64::from(x as f32);
        [a0, r(a1), r(a2), r(a3)]
    });
    from_params(t.axes.each_ref().map(|a| a.full_scale), p)
}

/// Writes little-endian fields into a slice, failing (not panicking) when full.
pub struct Writer<'a> {
    out: &'a mut [u8],
    at: usize,
}

impl<'a> Writer<'a> {
    /// A writer at the start of `out`.
    pub fn new(out: &'a mut [u8]) -> Self {
        Self { out, at: 0 }
    }

    /// Bytes written.
    pub fn len(&self) -> usize {
        self.at
    }

    /// True when nothing was written.
    pub fn is_empty(&self) -> bool {
        self.at == 0
    }

    /// Appends `bytes`.
    pub fn bytes(&mut self, bytes: &[u8]) -> Result<(), BlobError> {
        let end = self.at + bytes.len();
        self.out
            .get_mut(self.at..end)
            .ok_or(BlobError::BufferTooSmall)?
            .copy_from_slice(bytes);
        self.at = end;
        Ok(())
    }

    fn f64(&mut self, x: f64) -> Result<(), BlobError> {
        self.bytes(&x.to_le_bytes())
    }

    fn f32(&mut self, x: f32) -> Result<(), BlobError> {
        self.bytes(&x.to_le_bytes())
    }
}

/// Reads little-endian fields from a payload; running out is [`BlobError::Malformed`]
/// (the CRC already matched, so a short payload was written that way). A clone
/// reads on from the same place (to read a part again).
#[derive(Clone)]
pub struct Reader<'a> {
    rest: &'a [u8],
}

impl<'a> Reader<'a> {
    /// A reader over `payload`.
    pub fn new(payload: &'a [u8]) -> Self {
        Self { rest: payload }
    }

    /// True when every byte was read.
    pub fn is_done(&self) -> bool {
        self.rest.is_empty()
    }

    /// The next `n` bytes.
    pub fn take(&mut self, n: usize) -> Result<&'a [u8], BlobError> {
        let (head, rest) = self.rest.split_at_checked(n).ok_or(BlobError::Malformed)?;
        self.rest = rest;
        Ok(head)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], BlobError> {
        let (head, rest) = self
            .rest
            .split_first_chunk::<N>()
            .ok_or(BlobError::Malformed)?;
        self.rest = rest;
        Ok(*head)
    }

    /// A `u8`.
    pub fn u8(&mut self) -> Result<u8, BlobError> {
        self.array::<1>().map(|[b]| b)
    }

    /// A `u64`.
    pub fn u64(&mut self) -> Result<u64, BlobError> {
        self.array().map(u64::from_le_bytes)
    }

    fn f64(&mut self) -> Result<f64, BlobError> {
        self.array().map(f64::from_le_bytes)
    }

    fn f32(&mut self) -> Result<f32, BlobError> {
        self.array().map(f32::from_le_bytes)
    }
}

/// Writes the identity fields and the flags of a two-triad blob.
pub fn write_head(
    w: &mut Writer<'_>,
    probe_id: &str,
    fit_time: u64,
    range: Option<&TemperatureRange<f64>>,
) -> Result<(), BlobError> {
    write_head_for(w, probe_id, fit_time, range, SensorSet::Both)
}

/// The flag bits of a sensor set.
pub fn sensor_flags(sensors: SensorSet) -> u8 {
    match sensors {
        SensorSet::Both => FLAG_ACCELEROMETER | FLAG_MAGNETOMETER,
        SensorSet::Accelerometer => FLAG_ACCELEROMETER,
        SensorSet::Magnetometer => FLAG_MAGNETOMETER,
    }
}

/// Writes the identity fields and the flags of a blob holding `sensors`.
pub fn write_head_for(
    w: &mut Writer<'_>,
    probe_id: &str,
    fit_time: u64,
    range: Option<&TemperatureRange<f64>>,
    sensors: SensorSet,
) -> Result<(), BlobError> {
    let id = probe_id.as_bytes();
    if id.len() > PROBE_ID_CAPACITY {
        return Err(BlobError::ProbeIdTooLong);
    }
    w.bytes(&[id.len() as u8])?;
    w.bytes(id)?;
    w.bytes(&fit_time.to_le_bytes())?;
    let mut flags = sensor_flags(sensors);
    if range.is_some() {
        flags |= FLAG_TEMPERATURE;
    }
    w.bytes(&[flags])?;
    if let Some(r) = range {
        w.f64(r.min())?;
        w.f64(r.max())?;
    }
    Ok(())
}

/// A payload's head: the identity fields, the flags and the range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Head<'a> {
    /// The probe id.
    pub probe_id: &'a str,
    /// Fit time, Unix seconds.
    pub fit_time: u64,
    /// The flags (only known bits).
    pub flags: u8,
    /// The calibrated range, when the flags say there is one.
    pub range: Option<TemperatureRange<f64>>,
}

/// Reads the identity fields and the flags: probe id, fit time, flags (only known
/// bits) and the range when the flags say there is one.
pub fn read_head<'a>(r: &mut Reader<'a>) -> Result<Head<'a>, BlobError> {
    let n = usize::from(r.u8()?);
    if n > PROBE_ID_CAPACITY {
        return Err(BlobError::Malformed);
    }
    let probe_id = core::str::from_utf8(r.take(n)?).map_err(|_| BlobError::Malformed)?;
    let fit_time = r.u64()?;
    let flags = r.u8()?;
    if flags & !(FLAG_ACCELEROMETER | FLAG_MAGNETOMETER | FLAG_TEMPERATURE) != 0 {
        return Err(BlobError::Malformed);
    }
    let range = if flags & FLAG_TEMPERATURE != 0 {
        let (min, max) = (r.f64()?, r.f64()?);
        Some(TemperatureRange::new(min, max).map_err(|_| BlobError::Malformed)?)
    } else {
        None
    };
    Ok(Head {
        probe_id,
        fit_time,
        flags,
        range,
    })
}

/// Writes one triad (its drift terms narrowed to `f32`).
pub fn write_triad(w: &mut Writer<'_>, t: &ThermalTriadModel<f64>) -> Result<(), BlobError> {
    for a in &t.axes {
        w.f64(a.full_scale)?;
    }
    let p = params(t);
    for d in &p {
        w.f64(d[0])?;
    }
    let deg = degrees(t);
    w.bytes(&deg)?;
    for ((_, members), d) in GROUPS.iter().zip(deg) {
        for &i in members {
            let drift = p.get(i).ok_or(BlobError::Malformed)?;
            for term in drift.iter().skip(1).take(usize::from(d)) {
                w.f32(*term as f32)?;
            }
        }
    }
    Ok(())
}

/// Reads one triad; `thermal` says whether drift terms are allowed.
// Not inlined: a probe's decoder calls it from several small frames, and its own
// (a triad's worth) should be on the stack only while it runs.
#[inline(never)]
pub fn read_triad(r: &mut Reader<'_>, thermal: bool) -> Result<ThermalTriadModel<f64>, BlobError> {
    let fs = [r.f64()?, r.f64()?, r.f64()?];
    let mut p = [[0.0f64; DRIFT_TERMS]; 18];
    for d in p.iter_mut() {
        d[0] = r.f64()?;
    }
    let deg: [u8; 6] = r.array()?;
    for ((_, members), d) in GROUPS.iter().zip(deg) {
        if usize::from(d) > MAX_DRIFT_DEGREE || (d > 0 && !thermal) {
            return Err(BlobError::Malformed);
        }
        for &i in members {
            let drift = p.get_mut(i).ok_or(BlobError::Malformed)?;
            for term in drift.iter_mut().skip(1).take(usize::from(d)) {
                *term = f64::from(r.f32()?);
            }
        }
    }
    // A declared degree whose top terms are all zero is a second encoding of a
    // lower-degree model.
    if degrees_of(&p) != deg {
        return Err(BlobError::Malformed);
    }
    Ok(from_params(fs, p))
}
