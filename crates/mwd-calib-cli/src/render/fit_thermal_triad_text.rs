//! The text report of one triad's fit over temperature: each plateau's own fit,
//! the model as the blob stores it at every position, the coefficients with σ.

use mwd_calib::run::ThermalTriadReport;
use mwd_calib::Sensor;
use std::fmt::Write as _;

/// The text report.
pub fn text(r: &ThermalTriadReport) -> String {
    let t = &r.fit;
    let mut s = String::new();
    let d = &t.degrees;
    let (what, unit) = match t.sensor {
        Sensor::Accelerometer => ("ΔINC", "°"),
        Sensor::Magnetometer => ("ΔB", " nT"),
    };
    let _ = writeln!(
        s,
        "thermal fit of the {} alone, {} positions from {}: {} plateaus, calibrated range {:.2}…{:.2} °C",
        t.sensor,
        r.data.positions.len(),
        r.inputs,
        t.plateaus.len(),
        t.range_c.0,
        t.range_c.1
    );
    let _ = writeln!(
        s,
        "degrees in τ = (T − {:.2} °C) / {:.2} °C: offsets {}, scales {}, higher terms {}, non-orthogonality {}, misalignment {}\n",
        t.range.mid(),
        t.range.half(),
        d.offsets,
        d.scales,
        d.higher,
        d.non_orthogonality,
        d.misalignment
    );
    let _ = writeln!(
        s,
        "{:>9} {:>9} {:>17}   thermal max |{what}|",
        "plateau", "positions", "temperatures"
    );
    for p in &t.plateaus {
        let worst = p
            .positions
            .iter()
            .filter_map(|i| r.stored.positions.get(*i))
            .filter_map(|(_, _, e)| *e)
            .fold(0.0_f64, |m, e| m.max(e.abs()));
        let _ = writeln!(
            s,
            "{:>7.2} C {:>9} {:>7.2}…{:<7.2} C   {worst:>10.4}{unit}",
            p.temp_c,
            p.positions.len(),
            p.min_c,
            p.max_c
        );
    }
    let _ = writeln!(s, "\n{:<8} {:>8}  {:>10}", "pos", "temp C", what);
    for (id, temp, e) in &r.stored.positions {
        let e = e.map_or_else(|| "—".to_string(), |e| format!("{e:.4}"));
        let _ = writeln!(s, "{id:<8} {temp:>8.2}  {e:>10}");
    }
    let _ = writeln!(s, "\ncoefficients (value ± σ):");
    for p in &t.parameters {
        let _ = writeln!(
            s,
            "  {:<32} {:>14.6e} ± {:.2e}",
            p.parameter.to_string(),
            p.value,
            p.sigma
        );
    }
    let st = &t.stage;
    let _ = writeln!(
        s,
        "\njoint refinement: cost {:.4e} → {:.4e} in {} iterations",
        st.cost_start, st.cost_end, st.iterations
    );
    for w in &t.warnings {
        let _ = writeln!(s, "warning: {w}");
    }
    let _ = writeln!(
        s,
        "as stored: max |{what}| {:.4}{unit} against {}{unit}",
        r.stored.max_abs, r.limit
    );
    s
}
