//! A certificate checked against itself: every number it derives is recomputed
//! from its own data, and against a blob's model. Each refusal says which part
//! of the certificate disagrees.

use super::build::terms_from;
use super::thermal;
use super::types::*;
use crate::fit::Parameter;
use crate::Sensor;

/// Which part of a certificate disagrees, and how (the message names the field).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CheckError {
    /// A format version not read, or a section the version does not have.
    #[error("{0}")]
    Version(String),
    /// The identity or reference field: a missing name, a malformed digest, a
    /// value out of range.
    #[error("{0}")]
    Identity(String),
    /// The triads' coefficients: order, names, values, σ.
    #[error("{0}")]
    Triads(String),
    /// The ISCWSA terms do not follow from the coefficients' σ.
    #[error("{0}")]
    ErrorTerms(String),
    /// The positions or the verdict do not follow from each other.
    #[error("{0}")]
    Verdict(String),
    /// The temperature model's section disagrees with itself or the rest.
    #[error("{0}")]
    Thermal(String),
    /// The certificate is not of this blob's model.
    #[error("{0}")]
    Model(String),
}

fn is_digest(s: &str) -> bool {
    s.len() == 64
        && s.bytes()
            .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
}

/// Equal within rounding: a saved certificate's derived numbers are recomputed
/// here in the same `f64` arithmetic, so only a printing round trip may differ.
fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-300)
}

/// Why a saved certificate cannot be one `fit` wrote: its derived numbers (the
/// ISCWSA terms from the coefficients' σ, the verdict's maxima, RMS and pass from
/// the positions) are recomputed and must agree, digests must be SHA-256 hex and
/// every number plausible. A hand-edited coefficient σ, error or verdict shows up
/// here. `Err` names the field.
pub fn check(c: &Certificate) -> Result<(), CheckError> {
    if !(OLDEST_READABLE_VERSION..=CERTIFICATE_VERSION).contains(&c.version) {
        return Err(CheckError::Version(format!(
            "version {}, expected {OLDEST_READABLE_VERSION}…{CERTIFICATE_VERSION}",
            c.version
        )));
    }
    if c.version < 2 && c.thermal.is_some() {
        return Err(CheckError::Version(format!(
            "version {} has no thermal section (temperature models are version 2)",
            c.version
        )));
    }
    let id = &c.identity;
    if id.probe_id.trim().is_empty() {
        return Err(CheckError::Identity("identity.probe_id is empty".into()));
    }
    for (field, f) in id
        .inputs
        .iter()
        .map(|f| ("identity.inputs[].sha256", f))
        .chain([("identity.blob.sha256", &id.blob)])
    {
        if !is_digest(&f.sha256) {
            return Err(CheckError::Identity(format!(
                "{field} of {:?} is not a SHA-256 (64 lowercase hex digits): {:?}",
                f.name, f.sha256
            )));
        }
    }
    if id.inputs.is_empty() {
        return Err(CheckError::Identity(
            "identity.inputs is empty: the certificate covers no stand file".into(),
        ));
    }
    let rf = &c.reference_field;
    if !(rf.total_nt.is_finite() && rf.total_nt > 0.0) {
        return Err(CheckError::Identity(format!(
            "reference_field.total_nt {} is not a field",
            rf.total_nt
        )));
    }
    for (field, v) in [
        ("reference_field.dip_deg", rf.dip_deg),
        ("reference_field.fitted_dip_deg", rf.fitted_dip_deg),
    ] {
        if !(v.is_finite() && v.abs() <= 90.0) {
            return Err(CheckError::Identity(format!("{field} {v} is not a dip")));
        }
    }
    // The triads: accelerometer then magnetometer, known unique names, finite
    // values and non-negative σ.
    let sensors = ["accelerometer", "magnetometer"];
    if c.triads.len() != 2 || c.triads.iter().zip(sensors).any(|(t, s)| t.sensor != s) {
        return Err(CheckError::Triads(
            "triads must be the accelerometer, then the magnetometer".into(),
        ));
    }
    for t in &c.triads {
        let mut seen = std::collections::HashSet::new();
        if t.full_scale.iter().any(|f| !(f.is_finite() && *f > 0.0)) {
            return Err(CheckError::Triads(format!(
                "triads[{}].full_scale {:?} is not positive",
                t.sensor, t.full_scale
            )));
        }
        for k in &t.coefficients {
            if parameter_named(&k.name).is_none() {
                return Err(CheckError::Triads(format!(
                    "{} coefficient {:?} is not a parameter of the model",
                    t.sensor, k.name
                )));
            }
            if !seen.insert(k.name.as_str()) {
                return Err(CheckError::Triads(format!(
                    "{} coefficient {} appears twice",
                    t.sensor, k.name
                )));
            }
            if !k.value.is_finite() || k.sigma.is_some_and(|s| !(s.is_finite() && s >= 0.0)) {
                return Err(CheckError::Triads(format!(
                    "{} {}: value {} σ {:?} is not a finite number",
                    t.sensor, k.name, k.value, k.sigma
                )));
            }
        }
    }
    // The ISCWSA terms follow from the coefficients' σ.
    let lookup = |sensor: Sensor, name: Parameter| {
        let t = c.triads.get(usize::from(sensor == Sensor::Magnetometer))?;
        let k = t.coefficients.iter().find(|k| k.name == name.to_string())?;
        Some((k.value, k.sigma?))
    };
    let expected = terms_from(lookup);
    if c.error_terms.len() != expected.len() {
        return Err(CheckError::ErrorTerms(format!(
            "error_terms has {} terms, the ISCWSA set has {}",
            c.error_terms.len(),
            expected.len()
        )));
    }
    for (t, e) in c.error_terms.iter().zip(&expected) {
        let agree = match (t.predicted, e.predicted) {
            (Some(a), Some(b)) => same(a, b),
            (None, None) => true,
            _ => false,
        };
        if t.name != e.name || !agree || !same(t.standard, e.standard) {
            return Err(CheckError::ErrorTerms(format!(
                "error term {}: predicted {:?} (standard {}) is not what the coefficients' σ give ({:?}, standard {})",
                t.name, t.predicted, t.standard, e.predicted, e.standard
            )));
        }
    }
    // The verdict follows from the positions.
    let v = &c.verdict;
    if c.positions.is_empty() || c.stand_design.positions != c.positions.len() {
        return Err(CheckError::Verdict(format!(
            "stand_design.positions is {} but the certificate lists {} positions",
            c.stand_design.positions,
            c.positions.len()
        )));
    }
    let stat = |f: &dyn Fn(&Position) -> Option<f64>| {
        let v: Vec<(f64, &str)> = c
            .positions
            .iter()
            .filter_map(|p| f(p).map(|x| (x, p.pos.as_str())))
            .collect();
        let max = v.iter().map(|(x, _)| x.abs()).fold(0.0, f64::max);
        let rms = if v.is_empty() {
            0.0
        } else {
            (v.iter().map(|(x, _)| x * x).sum::<f64>() / v.len() as f64).sqrt()
        };
        let at = v
            .iter()
            .max_by(|a, b| a.0.abs().total_cmp(&b.0.abs()))
            .map(|(_, p)| p.to_string());
        (max, rms, at)
    };
    let (inc_max, inc_rms, inc_at) = stat(&|p| p.after.map(|d| d.inc_deg));
    let (azi_max, azi_rms, azi_at) = stat(&|p| p.after.and_then(|d| d.azi_deg));
    for (field, stated, computed) in [
        ("verdict.max_inc_deg", v.max_inc_deg, inc_max),
        ("verdict.rms_inc_deg", v.rms_inc_deg, inc_rms),
        ("verdict.max_azi_deg", v.max_azi_deg, azi_max),
        ("verdict.rms_azi_deg", v.rms_azi_deg, azi_rms),
    ] {
        if !same(stated, computed) {
            return Err(CheckError::Verdict(format!(
                "{field} is {stated} but the positions' errors after correction give {computed}"
            )));
        }
    }
    if v.max_inc_position != inc_at || v.max_azi_position != azi_at {
        return Err(CheckError::Verdict(
            "verdict: the positions of the largest errors are not the positions' own".into(),
        ));
    }
    let qc = c.positions.iter().filter(|p| !p.qc_pass).count();
    if v.qc_failures != qc {
        return Err(CheckError::Verdict(format!(
            "verdict.qc_failures is {} but {qc} positions fail QC",
            v.qc_failures
        )));
    }
    let pass = c.positions.iter().all(|p| p.after.is_some())
        && inc_max <= v.spec_inc_deg
        && azi_max <= v.spec_azi_deg
        && v.field_failures.is_empty();
    if v.pass != pass {
        return Err(CheckError::Verdict(format!(
            "verdict.pass is {} but the errors after correction against the spec (|ΔINC| ≤ {}°, |ΔAZ| ≤ {}°) give {}",
            v.pass, v.spec_inc_deg, v.spec_azi_deg, pass
        )));
    }
    if c.version < 3 && c.signature.is_some() {
        return Err(CheckError::Version(format!(
            "version {} has no signature (signed certificates are version 3)",
            c.version
        )));
    }
    match &c.thermal {
        Some(t) => check_thermal(c, t),
        // From version 3 a single-temperature certificate names its stand's
        // temperatures; a plateau needs a temperature model.
        None => match c
            .positions
            .iter()
            .find(|p| p.plateau.is_some() || (c.version < 3 && p.temp_c.is_some()))
        {
            Some(p) => Err(CheckError::Thermal(format!(
                "position {}: a temperature or plateau, but the certificate has no thermal section",
                p.pos
            ))),
            None => Ok(()),
        },
    }
}

/// The thermal section against itself and the rest (see [`check`]): degrees the
/// plateaus can determine, τ⁰ terms that are `triads`, positions inside their
/// plateau and the range, plateau maxima and the verdict's plateaus recomputed.
fn check_thermal(c: &Certificate, t: &Thermal) -> Result<(), CheckError> {
    let [lo, hi] = t.range_c;
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(CheckError::Thermal(format!(
            "thermal.range_c {:?} is not a temperature range",
            t.range_c
        )));
    }
    if !same(t.reference_temp_c, 0.5 * (lo + hi)) || !same(t.half_range_c, 0.5 * (hi - lo)) {
        return Err(CheckError::Thermal(format!(
            "thermal.reference_temp_c {} and half_range_c {} are not the middle and half of the range {lo}…{hi} °C",
            t.reference_temp_c, t.half_range_c
        )));
    }
    let n = t.plateaus.len();
    if n < 2 {
        return Err(CheckError::Thermal(format!(
            "thermal.plateaus has {n}: a temperature model needs at least 2 plateaus"
        )));
    }
    let d = &t.degrees;
    for (group, degree) in [
        ("offsets", d.offsets),
        ("scales", d.scales),
        ("higher", d.higher),
        ("non_orthogonality", d.non_orthogonality),
        ("misalignment", d.misalignment),
    ] {
        if degree > mwd_core::thermal::MAX_DRIFT_DEGREE {
            return Err(CheckError::Thermal(format!(
                "thermal.degrees.{group} {degree} is beyond the largest degree, {}",
                mwd_core::thermal::MAX_DRIFT_DEGREE
            )));
        }
    }
    // The triads: the same parameters as `triads`, τ⁰ their value and σ.
    if t.triads.len() != c.triads.len()
        || t.triads
            .iter()
            .zip(&c.triads)
            .any(|(a, b)| a.sensor != b.sensor)
    {
        return Err(CheckError::Thermal(
            "thermal.triads must be the accelerometer, then the magnetometer".into(),
        ));
    }
    for (tt, plain) in t.triads.iter().zip(&c.triads) {
        if tt.full_scale != plain.full_scale {
            return Err(CheckError::Thermal(format!(
                "thermal {} full_scale {:?} is not the triad's {:?}",
                tt.sensor, tt.full_scale, plain.full_scale
            )));
        }
        if tt.coefficients.len() != plain.coefficients.len() {
            return Err(CheckError::Thermal(format!(
                "thermal {} has {} drifts for {} coefficients",
                tt.sensor,
                tt.coefficients.len(),
                plain.coefficients.len()
            )));
        }
        for (k, p) in tt.coefficients.iter().zip(&plain.coefficients) {
            let at = format!("thermal {} {}", tt.sensor, k.name);
            if k.name != p.name {
                return Err(CheckError::Thermal(format!(
                    "{at}: the triad's coefficient here is {}",
                    p.name
                )));
            }
            let degree = d
                .of(&k.name)
                .ok_or_else(|| CheckError::Thermal(format!("{at}: no drift group")))?;
            if k.degree != degree {
                return Err(CheckError::Thermal(format!(
                    "{at}: degree {} but its group's is {degree}",
                    k.degree
                )));
            }
            if degree + 1 > n {
                return Err(CheckError::Thermal(format!(
                    "{at}: a degree-{degree} drift needs at least {} temperature plateaus, the certificate has {n}",
                    degree + 1
                )));
            }
            if k.terms.len() != degree + 1 || k.sigmas.len() != degree + 1 {
                return Err(CheckError::Thermal(format!(
                    "{at}: {} terms and {} σ for degree {degree} (expected {} each)",
                    k.terms.len(),
                    k.sigmas.len(),
                    degree + 1
                )));
            }
            if k.terms.iter().any(|v| !v.is_finite())
                || k.sigmas.iter().any(|s| !(s.is_finite() && *s >= 0.0))
            {
                return Err(CheckError::Thermal(format!(
                    "{at}: terms {:?} σ {:?} are not finite numbers",
                    k.terms, k.sigmas
                )));
            }
            if k.terms.first() != Some(&p.value) || k.sigmas.first().copied() != p.sigma {
                return Err(CheckError::Thermal(format!(
                    "{at}: τ⁰ term {:?} ± {:?} is not the triad's coefficient {} ± {:?}",
                    k.terms.first(),
                    k.sigmas.first(),
                    p.value,
                    p.sigma
                )));
            }
        }
    }
    for p in &c.positions {
        let Some((temp, k)) = p.temp_c.zip(p.plateau) else {
            return Err(CheckError::Thermal(format!(
                "position {}: a thermal certificate's position needs temp_c and plateau",
                p.pos
            )));
        };
        let Some(pl) = t.plateaus.get(k) else {
            return Err(CheckError::Thermal(format!(
                "position {}: plateau {k}, the certificate has {n}",
                p.pos
            )));
        };
        if !(temp.is_finite() && pl.min_c <= temp && temp <= pl.max_c) {
            return Err(CheckError::Thermal(format!(
                "position {}: {temp} °C is outside its plateau's {}…{} °C",
                p.pos, pl.min_c, pl.max_c
            )));
        }
    }
    // Plateaus: coldest first, inside the range, holding the positions.
    let mut last = f64::NEG_INFINITY;
    for (i, p) in t.plateaus.iter().enumerate() {
        let ok = [p.temp_c, p.min_c, p.max_c].iter().all(|v| v.is_finite())
            && p.min_c <= p.temp_c
            && p.temp_c <= p.max_c
            && lo <= p.min_c
            && p.max_c <= hi
            && p.temp_c > last;
        if !ok {
            return Err(CheckError::Thermal(format!(
                "thermal.plateaus[{i}]: {}…{} °C (mean {}) is not a plateau after the last, inside the range {lo}…{hi} °C",
                p.min_c, p.max_c, p.temp_c
            )));
        }
        last = p.temp_c;
        let count = c.positions.iter().filter(|x| x.plateau == Some(i)).count();
        if count != p.positions {
            return Err(CheckError::Thermal(format!(
                "thermal.plateaus[{i}].positions is {} but {count} positions name it",
                p.positions
            )));
        }
        let mine = || c.positions.iter().filter(move |x| x.plateau == Some(i));
        let (bi, ba) = thermal::maxima(mine(), |x| x.before);
        let (ai, aa) = thermal::maxima(mine(), |x| x.after);
        for (field, stated, computed) in [
            ("before_max_inc_deg", p.before_max_inc_deg, bi),
            ("before_max_azi_deg", p.before_max_azi_deg, ba),
            ("max_inc_deg", p.max_inc_deg, ai),
            ("max_azi_deg", p.max_azi_deg, aa),
        ] {
            if !same(stated, computed) {
                return Err(CheckError::Thermal(format!(
                    "thermal.plateaus[{i}].{field} is {stated} but its positions give {computed}"
                )));
            }
        }
        for (field, v) in [
            ("own_max_inc_deg", p.own_max_inc_deg),
            ("own_max_azi_deg", p.own_max_azi_deg),
        ] {
            if !(v.is_finite() && (0.0..=180.0).contains(&v)) {
                return Err(CheckError::Thermal(format!(
                    "thermal.plateaus[{i}].{field} {v} is not an angle error"
                )));
            }
        }
        for k in &p.coefficients {
            if parameter_named(&k.name).is_none()
                || !k.value.is_finite()
                || k.sigma.is_some_and(|s| !(s.is_finite() && s >= 0.0))
            {
                return Err(CheckError::Thermal(format!(
                    "thermal.plateaus[{i}] {} {}: value {} σ {:?} is not a coefficient",
                    k.sensor, k.name, k.value, k.sigma
                )));
            }
        }
    }
    let plateau_at = |i: Option<usize>| i.and_then(|i| c.positions.get(i)).and_then(|p| p.plateau);
    let inc_at = plateau_at(thermal::argmax_index(&c.positions, |p| {
        p.after.map(|d| d.inc_deg)
    }));
    let azi_at = plateau_at(thermal::argmax_index(&c.positions, |p| {
        p.after.and_then(|d| d.azi_deg)
    }));
    if t.max_inc_plateau != inc_at || t.max_azi_plateau != azi_at {
        return Err(CheckError::Thermal(format!(
            "thermal.max_inc_plateau {:?} / max_azi_plateau {:?} are not the plateaus of the largest errors ({inc_at:?}, {azi_at:?})",
            t.max_inc_plateau, t.max_azi_plateau
        )));
    }
    for cv in &t.cross_validation {
        if cv.degree > mwd_core::thermal::MAX_DRIFT_DEGREE || cv.degree + 2 > n {
            return Err(CheckError::Thermal(format!(
                "thermal.cross_validation: degree {} cannot be tested by {n} plateaus (it needs {})",
                cv.degree,
                cv.degree + 2
            )));
        }
        if cv.held_out.len() != n {
            return Err(CheckError::Thermal(format!(
                "thermal.cross_validation degree {}: {} plateaus held out, the certificate has {n}",
                cv.degree,
                cv.held_out.len()
            )));
        }
        for (h, p) in cv.held_out.iter().zip(&t.plateaus) {
            let numbers = [h.max_inc_deg, h.max_azi_deg, h.rms_pointing_deg];
            if !same(h.temp_c, p.temp_c)
                || numbers.iter().any(|v| !(v.is_finite() && *v >= 0.0))
                || cv.score_deg.is_some_and(|s| !(s.is_finite() && s >= 0.0))
            {
                return Err(CheckError::Thermal(format!(
                    "thermal.cross_validation degree {}: the plateau held out at {} °C is not a plateau or its errors are not finite",
                    cv.degree, h.temp_c
                )));
            }
        }
    }
    Ok(())
}

/// Whether a thermal certificate's drift terms are the blob's temperature model,
/// exactly, and its range the blob's: `Err` names the first that differs.
pub fn check_against_thermal_model(
    c: &Certificate,
    model: &mwd_core::thermal::ThermalProbeModel<f64>,
) -> Result<(), CheckError> {
    let t = c.thermal.as_ref().ok_or(CheckError::Model(
        "the blob is temperature-compensated but the certificate has no thermal section".into(),
    ))?;
    if t.range_c != [model.range.min(), model.range.max()] {
        return Err(CheckError::Model(format!(
            "calibrated range {:?} °C, the blob has {}…{} °C",
            t.range_c,
            model.range.min(),
            model.range.max()
        )));
    }
    for (tt, m) in t
        .triads
        .iter()
        .zip([&model.accelerometer, &model.magnetometer])
    {
        let fs = m.axes.map(|a| a.full_scale);
        if tt.full_scale != fs {
            return Err(CheckError::Model(format!(
                "{} full_scale {:?}, the blob has {:?}",
                tt.sensor, tt.full_scale, fs
            )));
        }
        for k in &tt.coefficients {
            let blob = thermal::drift_of(m, &k.name).ok_or_else(|| {
                CheckError::Model(format!("{} {} is not in the blob", tt.sensor, k.name))
            })?;
            for (power, b) in blob.iter().enumerate() {
                let cert = k.terms.get(power).copied().unwrap_or(0.0);
                if cert != *b {
                    return Err(CheckError::Model(format!(
                        "{} {} τ^{power} is {cert} in the certificate, {b} in the blob",
                        tt.sensor, k.name
                    )));
                }
            }
        }
    }
    Ok(())
}

/// Whether the certificate's coefficients are the blob's `model`, exactly (the
/// blob and the certificate both carry the fit's `f64`s): `Err` names the first
/// coefficient that differs.
pub fn check_against_model(
    c: &Certificate,
    model: &mwd_core::ProbeModel<f64>,
) -> Result<(), CheckError> {
    for (t, m) in c
        .triads
        .iter()
        .zip([&model.accelerometer, &model.magnetometer])
    {
        let fs = m.axes.map(|a| a.full_scale);
        if t.full_scale != fs {
            return Err(CheckError::Model(format!(
                "{} full_scale {:?}, the blob has {:?}",
                t.sensor, t.full_scale, fs
            )));
        }
        for k in &t.coefficients {
            let blob = match parameter_named(&k.name) {
                Some(Parameter::Coefficient { axis, power }) => m
                    .axes
                    .get(axis as usize)
                    .and_then(|a| a.coefficients.get(usize::from(power)))
                    .copied(),
                Some(Parameter::WXy) => Some(m.non_orthogonality.w_xy),
                Some(Parameter::WXz) => Some(m.non_orthogonality.w_xz),
                Some(Parameter::WYz) => Some(m.non_orthogonality.w_yz),
                Some(Parameter::Alpha) => Some(m.misalignment.alpha),
                Some(Parameter::Beta) => Some(m.misalignment.beta),
                Some(Parameter::Gamma) => Some(m.misalignment.gamma),
                // The local dip is the stand's, not the probe's: not in the blob.
                Some(Parameter::LocalDip) | None => None,
            };
            if let Some(b) = blob {
                if b != k.value {
                    return Err(CheckError::Model(format!(
                        "{} {} is {} in the certificate, {b} in the blob",
                        t.sensor, k.name, k.value
                    )));
                }
            }
        }
    }
    Ok(())
}
