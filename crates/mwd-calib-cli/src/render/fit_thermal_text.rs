//! The text report of a fit over temperature: each plateau's own fit beside the
//! thermal model at its positions, how the degrees were chosen, the coefficients
//! with σ, and the verdict of the model as the blob stores it.

use super::certificate::cells::temp_text;
use mwd_calib::run::ThermalReport;
use std::fmt::Write as _;

fn max_abs(v: impl Iterator<Item = f64>) -> f64 {
    v.fold(0.0_f64, |m, x| m.max(x.abs()))
}

/// The text report: per plateau, the cross-validation, the coefficients, the
/// refinement, and the verdict of the model as the blob stores it.
pub fn text(r: &ThermalReport) -> String {
    let (inputs, data, t) = (&r.inputs, &r.data, &r.fit);
    let mut s = String::new();
    let d = &t.degrees;
    let _ = writeln!(
        s,
        "thermal fit of {} positions from {inputs}: {} plateaus, calibrated range {:.2}…{:.2} °C",
        data.positions.len(),
        t.plateaus.len(),
        t.range_c.0,
        t.range_c.1
    );
    let _ = writeln!(
        s,
        "degrees in τ = (T − {:.2} °C) / {:.2} °C: offsets {}, scales {}, higher terms {}, non-orthogonality {}, misalignment {}\n",
        t.model.range.mid(),
        t.model.range.half(),
        d.offsets,
        d.scales,
        d.higher,
        d.non_orthogonality,
        d.misalignment
    );
    let _ = writeln!(
        s,
        "{:>9} {:>9} {:>17}   {:>22}   {:>22}",
        "plateau",
        "positions",
        "temperatures",
        "own fit max |ΔINC| |ΔAZ|",
        "thermal max |ΔINC| |ΔAZ|"
    );
    let errors = t.errors_at(&data.positions);
    for p in &t.plateaus {
        let own = p.fit.model();
        let c = mwd_core::ProbeCorrection::new(&own);
        let own_err: Vec<(f64, Option<f64>)> = p
            .positions
            .iter()
            .filter_map(|i| data.positions.get(*i))
            .filter_map(|x| {
                let (g, b) = c.correct(x.g_raw, x.b_raw);
                let sv = mwd_core::Survey::from_vectors(g, b).ok()?;
                Some((
                    sv.inclination - x.inc,
                    sv.azimuth.map(|a| mwd_core::angle_difference(a, x.azi)),
                ))
            })
            .collect();
        let th: Vec<_> = p
            .positions
            .iter()
            .filter_map(|i| errors.get(*i).copied().flatten())
            .collect();
        let _ = writeln!(
            s,
            "{:>6} °C {:>9} {:>7.2}…{:<7.2} °C   {:>10.4}° {:>10.4}°   {:>10.4}° {:>10.4}°",
            temp_text(p.temp_c),
            p.positions.len(),
            p.min_c,
            p.max_c,
            max_abs(own_err.iter().map(|e| e.0)),
            max_abs(own_err.iter().filter_map(|e| e.1)),
            max_abs(th.iter().map(|e| e.inc)),
            max_abs(th.iter().filter_map(|e| e.azi)),
        );
    }
    if let Some(c) = &t.degree_choice {
        let _ = writeln!(s, "\ndegrees: {}", c.how);
        if !c.checks.is_empty() {
            let _ = writeln!(
                s,
                "leave-one-plateau-out (fit without the plateau, survey it; RMS pointing = √(ΔINC² + (sin INC·ΔAZ)²)):"
            );
            let _ = writeln!(
                s,
                "  {:>6}  {:>9}  {:>10}  {:>10}  {:>12}",
                "degree", "left out", "max |ΔINC|", "max |ΔAZ|", "RMS pointing"
            );
            for chk in &c.checks {
                for h in &chk.held_out {
                    let _ = writeln!(
                        s,
                        "  {:>6}  {:>6} °C  {:>9.4}°  {:>9.4}°  {:>11.4}°{}",
                        chk.degree,
                        temp_text(h.temp_c),
                        h.max_inc_deg,
                        h.max_azi_deg,
                        h.rms_pointing_deg,
                        if h.interior {
                            ""
                        } else {
                            "  (end plateau: outside the others' range, clamped)"
                        }
                    );
                }
                if let Some(sc) = chk.score_deg {
                    let _ = writeln!(
                        s,
                        "  {:>6}  interior plateaus: RMS pointing {sc:.4}°",
                        chk.degree
                    );
                }
            }
        }
    }
    let _ = writeln!(s, "\ncoefficients (value ± σ; unit per τ^k):");
    for e in &t.parameters {
        let p = e.parameter;
        let _ = writeln!(
            s,
            "  {:<36} {:>16.9e} ± {:<10.3e} {}",
            p.to_string(),
            e.value,
            e.sigma,
            p.name.unit(p.sensor)
        );
    }
    let _ = writeln!(
        s,
        "\njoint refinement (Levenberg–Marquardt, noise-weighted):"
    );
    for st in &t.stages {
        let _ = writeln!(
            s,
            "  {}: cost {:.4} → {:.4} ({} iterations, {} degrees of freedom)",
            st.name(),
            st.cost_start,
            st.cost_end,
            st.iterations,
            st.degrees_of_freedom.unwrap_or(0)
        );
    }
    let _ = writeln!(s, "fitted local dip {:.4}°", t.fitted_dip_deg);
    for w in &t.warnings {
        let _ = writeln!(s, "warning: {w}");
    }
    verdict(&mut s, r);
    s
}

/// The verdict, as the single-temperature report states it.
fn verdict(s: &mut String, r: &ThermalReport) {
    let e = &r.stored;
    let meets =
        e.unsurveyed == 0 && e.max_inc_deg <= r.spec.inc_deg && e.max_azi_deg <= r.spec.azi_deg;
    let _ = write!(
        s,
        "\nspec ±{}° INC, ±{}° AZ: {} (the model as the blob stores it, every position at its own temperature: max |ΔINC| {:.4}°, max |ΔAZ| {:.4}°",
        r.spec.inc_deg,
        r.spec.azi_deg,
        if meets { "PASS" } else { "FAIL" },
        e.max_inc_deg,
        e.max_azi_deg
    );
    if e.unsurveyed > 0 {
        let _ = write!(s, "; {} position(s) cannot be surveyed", e.unsurveyed);
    }
    s.push_str(")\n");
}
