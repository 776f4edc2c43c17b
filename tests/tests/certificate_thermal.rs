//! The certificate of a temperature-compensated calibration (a temperature
//! model's) against independent facts: four simulated plateau files fitted at
//! once; the JSON validates against `docs/certificate.schema.json`; its digests are
//! `sha256sum`'s; its range follows from the stand files' own temperatures; its
//! drift terms and σ are the fit's JSON report's (the drift terms as the blob's
//! `f32`); every position's error after correction is recomputed here from the
//! stand CSV's raw samples with the blob decoded by mwd-core. The HTML is rendered
//! by Chromium and the PDF's pages by pdftoppm where they are installed
//! (`MWD_SCREENSHOT_DIR` keeps the pictures for a look). Records take it; damaged
//! records are found.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use mwd_acceptance::{binary, fixtures};
use mwd_core::blob::Calibration;
use mwd_core::{ProbeCorrection, Survey, Vec3};
use serde_json::Value;
use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

const PLATEAUS: [(&str, &str, &str); 4] = [
    ("cold", "0", "31"),
    ("room", "50", "32"),
    ("warm", "100", "33"),
    ("hot", "150", "34"),
];

/// The fit made once for every test here: its folder, the fit's JSON report and
/// the JSON certificate.
struct Fixture {
    dir: PathBuf,
    report: Value,
    cert: Value,
}

fn mwd_calib(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(binary("mwd-calib"))
        .args(args)
        .output()
        .unwrap()
}

fn ok(o: Output) -> Output {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap().keep();
        let truth = fixtures().join("thermal-truth.toml");
        for (name, temp, seed) in PLATEAUS {
            ok(mwd_calib(&[
                "simulate".as_ref(),
                "--truth".as_ref(),
                truth.as_os_str(),
                "--temps".as_ref(),
                temp.as_ref(),
                "--seed".as_ref(),
                seed.as_ref(),
                "-o".as_ref(),
                dir.join(format!("{name}.csv")).as_os_str(),
            ]));
        }
        let files: Vec<PathBuf> = PLATEAUS
            .iter()
            .map(|(n, _, _)| dir.join(format!("{n}.csv")))
            .collect();
        let mut args: Vec<&std::ffi::OsStr> = vec!["fit".as_ref()];
        args.extend(files.iter().map(|f| f.as_os_str()));
        let (cal, json, html, db) = (
            dir.join("oven.cal"),
            dir.join("cert.json"),
            dir.join("cert.html"),
            dir.join("records.sqlite"),
        );
        args.extend::<[&std::ffi::OsStr; 16]>([
            "--json".as_ref(),
            "--fit-time".as_ref(),
            "2026-03-01T08:00:00Z".as_ref(),
            "--stand-id".as_ref(),
            "OVEN-1".as_ref(),
            "--operator".as_ref(),
            "A. Tester".as_ref(),
            "-o".as_ref(),
            cal.as_os_str(),
            "--certificate-json".as_ref(),
            json.as_os_str(),
            "--certificate".as_ref(),
            html.as_os_str(),
            "--record".as_ref(),
            db.as_os_str(),
            "--probe-id".as_ref(),
        ]);
        args.push("OVEN-PROBE".as_ref());
        let out = ok(mwd_calib(&args));
        let said = String::from_utf8_lossy(&out.stderr);
        assert!(said.contains("recorded #1: probe OVEN-PROBE"), "{said}");
        Fixture {
            report: serde_json::from_slice(&out.stdout).unwrap(),
            cert: serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap(),
            dir,
        }
    })
}

fn sha256sum(p: &Path) -> String {
    let out = Command::new("sha256sum").arg(p).output().unwrap();
    String::from_utf8(out.stdout).unwrap()[..64].to_string()
}

/// One position of a stand CSV: id, reference INC and AZ, the mean raw G and B and
/// the mean temperature.
type CsvPosition = (String, f64, f64, Vec3<f64>, Vec3<f64>, f64);

/// Per position of a stand CSV (in file order), averaged here from the samples.
fn positions(path: &Path) -> Vec<CsvPosition> {
    let text = std::fs::read_to_string(path).unwrap();
    let body: String = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| format!("{l}\n"))
        .collect();
    let mut r = csv::Reader::from_reader(body.as_bytes());
    let mut order: Vec<String> = Vec::new();
    let mut sums: BTreeMap<String, (f64, f64, [f64; 7], f64)> = BTreeMap::new();
    for rec in r.records() {
        let rec = rec.unwrap();
        let v = |i: usize| rec[i].parse::<f64>().unwrap();
        let id = rec[0].to_string();
        let e = sums.entry(id.clone()).or_insert_with(|| {
            order.push(id.clone());
            (v(1), v(2), [0.0; 7], 0.0)
        });
        for (k, col) in (4..=10).enumerate() {
            e.2[k] += v(col);
        }
        e.3 += 1.0;
    }
    order
        .into_iter()
        .map(|id| {
            let (inc, azi, s, n) = sums[&id];
            let m = |k: usize| s[k] / n;
            (
                id,
                inc,
                azi,
                Vec3::new(m(0), m(1), m(2)),
                Vec3::new(m(3), m(4), m(5)),
                m(6),
            )
        })
        .collect()
}

#[test]
fn the_thermal_certificate_validates_and_is_the_blob_and_the_fit() {
    let f = fixture();
    let c = &f.cert;
    let schema_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/certificate.schema.json");
    let schema: Value = serde_json::from_slice(&std::fs::read(schema_path).unwrap()).unwrap();
    let v = jsonschema::draft202012::new(&schema).unwrap();
    let errors: Vec<String> = v
        .iter_errors(c)
        .map(|e| format!("{e} at {}", e.instance_path))
        .collect();
    assert!(errors.is_empty(), "{errors:#?}");
    // A thermal section needs version 2; version 1 has none.
    let mut old = c.clone();
    old["version"] = 1.into();
    assert!(!v.is_valid(&old));
    let mut bad = c.clone();
    bad["thermal"]["degrees"]["scales"] = 4.into();
    assert!(!v.is_valid(&bad));
    assert_eq!(c["version"], 3);

    // Identity: every plateau file's digest, the blob's.
    let id = &c["identity"];
    for (i, (name, _, _)) in PLATEAUS.iter().enumerate() {
        let p = f.dir.join(format!("{name}.csv"));
        assert_eq!(id["inputs"][i]["name"], p.display().to_string());
        assert_eq!(id["inputs"][i]["sha256"], sha256sum(&p));
    }
    let cal_path = f.dir.join("oven.cal");
    assert_eq!(id["blob"]["sha256"], sha256sum(&cal_path));
    assert_eq!(id["blob_written"], true);

    // The range: the coldest and warmest position means ∓ 1 °C (RANGE_MARGIN_C),
    // from the files' own samples.
    let all: Vec<_> = PLATEAUS
        .iter()
        .flat_map(|(n, _, _)| positions(&f.dir.join(format!("{n}.csv"))))
        .collect();
    assert_eq!(all.len(), 96);
    let t = &c["thermal"];
    let lo = all.iter().map(|p| p.5).fold(f64::INFINITY, f64::min) - 1.0;
    let hi = all.iter().map(|p| p.5).fold(f64::NEG_INFINITY, f64::max) + 1.0;
    let range = t["range_c"].as_array().unwrap();
    assert!(
        (range[0].as_f64().unwrap() - lo).abs() < 1e-9,
        "{range:?} vs {lo}"
    );
    assert!(
        (range[1].as_f64().unwrap() - hi).abs() < 1e-9,
        "{range:?} vs {hi}"
    );
    assert!((t["reference_temp_c"].as_f64().unwrap() - (lo + hi) / 2.0).abs() < 1e-9);
    assert_eq!(t["plateaus"].as_array().unwrap().len(), 4);

    // Drift terms and σ: the fit's own report (τ¹… as f32, as the blob stores them).
    let fitted: BTreeMap<String, (f64, f64)> = f.report["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            (
                p["parameter"].as_str().unwrap().to_string(),
                (p["value"].as_f64().unwrap(), p["sigma"].as_f64().unwrap()),
            )
        })
        .collect();
    let mut checked = 0;
    for (ti, triad) in t["triads"].as_array().unwrap().iter().enumerate() {
        let sensor = triad["sensor"].as_str().unwrap();
        for (ki, k) in triad["coefficients"].as_array().unwrap().iter().enumerate() {
            let name = k["name"].as_str().unwrap();
            for (power, (term, sigma)) in k["terms"]
                .as_array()
                .unwrap()
                .iter()
                .zip(k["sigmas"].as_array().unwrap())
                .enumerate()
            {
                let (value, s) = fitted[&format!("{sensor} {name}·τ^{power}")];
                let want = if power == 0 {
                    value
                } else {
                    f64::from(value as f32)
                };
                assert_eq!(term.as_f64().unwrap(), want, "{sensor} {name} τ^{power}");
                assert_eq!(sigma.as_f64().unwrap(), s, "{sensor} {name} σ τ^{power}");
                checked += 1;
            }
            // τ⁰ is the triad's coefficient.
            let plain = &c["triads"][ti]["coefficients"][ki];
            assert_eq!(plain["name"], name);
            assert_eq!(plain["value"], k["terms"][0]);
            assert_eq!(plain["sigma"], k["sigmas"][0]);
        }
    }
    assert_eq!(
        checked,
        fitted.len() - 1,
        "every coefficient but the local dip"
    );
    // ISCWSA terms from the τ⁰ σ: ABXY = mean σ(x.c0, y.c0)·g0.
    let abxy =
        (fitted["accelerometer x.c0·τ^0"].1 + fitted["accelerometer y.c0·τ^0"].1) / 2.0 * 9.80665;
    let term = c["error_terms"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["name"] == "ABXY")
        .unwrap();
    assert!((term["predicted"].as_f64().unwrap() - abxy).abs() < 1e-15);
    // The cross-validation is the fit's.
    let checks = f.report["degree_choice"]["checks"].as_array().unwrap();
    let cv = t["cross_validation"].as_array().unwrap();
    assert_eq!(cv.len(), checks.len());
    assert!(
        cv.iter().any(|x| x["degree"] == 2),
        "degree 2 is tested by 4 plateaus"
    );
    for (a, b) in cv.iter().zip(checks) {
        assert_eq!(a["degree"], b["degree"]);
        assert_eq!(a["held_out"], b["held_out"]);
        assert_eq!(a["score_deg"], b["score_deg"]);
    }

    // Every position's ΔINC and ΔAZ after correction: the blob, decoded by mwd-core,
    // at the position's mean temperature, on its mean raw reading.
    let cal = Calibration::decode(&std::fs::read(&cal_path).unwrap()).unwrap();
    let cp = c["positions"].as_array().unwrap();
    assert_eq!(cp.len(), all.len());
    let mut worst = (0.0_f64, 0usize);
    for (p, (id, inc, azi, g, b, temp)) in cp.iter().zip(&all) {
        assert!(
            p["pos"].as_str().unwrap().ends_with(id.as_str()),
            "{p} vs {id}"
        );
        assert!((p["temp_c"].as_f64().unwrap() - temp).abs() < 1e-9);
        let (m, _) = cal.model.at(Some(*temp)).unwrap();
        let (gc, bc) = ProbeCorrection::new(&m).correct(*g, *b);
        let s = Survey::from_vectors(gc, bc).unwrap();
        let d_inc = s.inclination - inc;
        let after = &p["after"];
        assert!(
            (after["inc_deg"].as_f64().unwrap() - d_inc).abs() < 1e-9,
            "{id}: {after} vs ΔINC {d_inc}"
        );
        if let Some(a) = after["azi_deg"].as_f64() {
            let d_azi = mwd_core::angle_difference(s.azimuth.unwrap(), *azi);
            assert!((a - d_azi).abs() < 1e-8, "{id}: ΔAZ {a} vs {d_azi}");
        }
        let plateau = p["plateau"].as_u64().unwrap() as usize;
        let pl = &t["plateaus"][plateau];
        assert!(pl["min_c"].as_f64().unwrap() <= *temp && *temp <= pl["max_c"].as_f64().unwrap());
        if d_inc.abs() >= worst.0 {
            worst = (d_inc.abs(), plateau);
        }
    }
    assert_eq!(t["max_inc_plateau"], worst.1);
    assert!((c["verdict"]["max_inc_deg"].as_f64().unwrap() - worst.0).abs() < 1e-9);
}

/// The text of every table cell of an HTML certificate, unescaped.
fn html_cells(html: &str) -> Vec<String> {
    html.split("<td")
        .skip(1)
        .filter_map(|c| {
            let body = c.split_once('>')?.1.split_once("</td>")?.0;
            Some(
                body.replace("&lt;", "<")
                    .replace("&gt;", ">")
                    .replace("&quot;", "\"")
                    .replace("&#39;", "'")
                    .replace("&amp;", "&"),
            )
        })
        .collect()
}

/// The part of `html` between section `id` and the next section.
fn section<'a>(html: &'a str, id: &str) -> &'a str {
    let start = html.find(&format!("<section id=\"{id}\">")).unwrap();
    let rest = &html[start..];
    let end = rest[1..].find("<section id=").map_or(rest.len(), |e| e + 1);
    &rest[..end]
}

#[test]
fn the_html_shows_the_json_s_model_plateaus_and_drift() {
    let f = fixture();
    let again = f.dir.join("again.html");
    ok(mwd_calib(&[
        "certificate".as_ref(),
        f.dir.join("cert.json").as_os_str(),
        "-o".as_ref(),
        again.as_os_str(),
    ]));
    let html = std::fs::read_to_string(f.dir.join("cert.html")).unwrap();
    assert_eq!(html, std::fs::read_to_string(&again).unwrap());
    let t = &f.cert["thermal"];
    // The plateau table is the JSON's plateaus, as printed.
    let cells = html_cells(section(&html, "plateaus"));
    for p in t["plateaus"].as_array().unwrap() {
        for key in [
            "before_max_inc_deg",
            "own_max_azi_deg",
            "max_inc_deg",
            "max_azi_deg",
        ] {
            let s = format!("{:.4}", p[key].as_f64().unwrap());
            assert!(cells.contains(&s), "plateau {key} {s} not in the table");
        }
    }
    // The cross-validation table is the JSON's held-out errors.
    let cells = html_cells(section(&html, "cross-validation"));
    for cv in t["cross_validation"].as_array().unwrap() {
        for h in cv["held_out"].as_array().unwrap() {
            let s = format!("{:.4}", h["rms_pointing_deg"].as_f64().unwrap());
            assert!(cells.contains(&s), "held-out {s} not in the table");
        }
    }
    // The drift terms: τ⁰ ± σ of the first accelerometer coefficient.
    let model = section(&html, "temperature-model");
    let k = &t["triads"][0]["coefficients"][0];
    let sigma = k["sigmas"][0].as_f64().unwrap();
    assert!(
        model.contains(&format!("{:.4e}", sigma)),
        "σ {sigma:.4e} not shown"
    );
    // One drift picture per triad and group (order 1: offsets, scales,
    // non-orthogonality, misalignment), three panels each, one point per plateau.
    let drift = section(&html, "drift");
    assert_eq!(drift.matches("<svg").count(), 8);
    assert_eq!(drift.matches("<polyline").count(), 24);
    assert_eq!(drift.matches("<circle").count(), 24 * 4);
    // The verdict says which plateau sets it.
    let verdict = section(&html, "verdict");
    let k = t["max_inc_plateau"].as_u64().unwrap() as usize;
    let temp = t["plateaus"][k]["temp_c"].as_f64().unwrap();
    assert!(
        verdict.contains(&format!("|ΔINC|: plateau {temp:.1} °C")),
        "the verdict does not name plateau {temp:.1} °C"
    );
}

/// `chromium` or `chromium-browser` on the PATH.
fn chromium() -> Option<&'static str> {
    ["chromium", "chromium-browser"].into_iter().find(|c| {
        Command::new(c)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success())
    })
}

/// Keeps a picture in `$MWD_SCREENSHOT_DIR`, when set, for a look.
fn keep(p: &Path, name: &str) {
    if let Some(d) = std::env::var_os("MWD_SCREENSHOT_DIR") {
        std::fs::copy(p, Path::new(&d).join(name)).unwrap();
    }
}

fn notice(what: &str) {
    let _ = std::io::stderr().write_all(format!("\nNOTICE: {what}\n").as_bytes());
}

#[test]
fn chromium_renders_the_thermal_certificate() {
    let Some(browser) = chromium() else {
        assert!(
            !std::env::var("MWD_REQUIRE_CHROMIUM").is_ok_and(|v| v == "1"),
            "MWD_REQUIRE_CHROMIUM=1 but chromium is not installed (apt-get install chromium)"
        );
        notice("chromium_renders_the_thermal_certificate SKIPPED: chromium is not installed");
        return;
    };
    let f = fixture();
    let url = format!("file://{}", f.dir.join("cert.html").display());
    let shot = f.dir.join("thermal-shot.png");
    let common = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--hide-scrollbars",
        "--window-size=1240,3000",
    ];
    let st = Command::new(browser)
        .args(common)
        .arg(format!("--screenshot={}", shot.display()))
        .arg(&url)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let png = std::fs::read(&shot).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert!(
        png.len() > 100_000,
        "screenshot is {} bytes: blank?",
        png.len()
    );
    keep(&shot, "thermal-certificate.png");
    let dom = Command::new(browser)
        .args(common)
        .arg("--dump-dom")
        .arg(&url)
        .output()
        .unwrap();
    assert!(dom.status.success());
    let dom = String::from_utf8_lossy(&dom.stdout);
    for id in [
        "identity",
        "verdict",
        "temperature-model",
        "plateaus",
        "cross-validation",
        "drift",
        "positions",
        "plots",
        "coefficients",
        "error-terms",
    ] {
        assert!(
            dom.contains(&format!("<section id=\"{id}\">")),
            "section {id} missing"
        );
    }
    assert_eq!(
        dom.matches("<svg").count(),
        4 + 8,
        "four error plots, eight drift pictures"
    );
}

#[test]
fn the_thermal_pdf_has_the_html_s_numbers_and_drift_pictures() {
    let f = fixture();
    let pdf = f.dir.join("cert.pdf");
    ok(mwd_calib(&[
        "certificate".as_ref(),
        f.dir.join("cert.json").as_os_str(),
        "-o".as_ref(),
        pdf.as_os_str(),
    ]));
    assert!(std::fs::read(&pdf).unwrap().starts_with(b"%PDF-"));
    let Ok(text) = Command::new("pdftotext").arg(&pdf).arg("-").output() else {
        assert!(
            !std::env::var("MWD_REQUIRE_POPPLER").is_ok_and(|v| v == "1"),
            "MWD_REQUIRE_POPPLER=1 but pdftotext is not installed"
        );
        notice("thermal PDF check SKIPPED: poppler-utils is not installed");
        return;
    };
    let text = String::from_utf8(text.stdout).unwrap();
    for s in [
        "Temperature model",
        "Before and after, per plateau",
        "Leave-one-plateau-out cross-validation",
        "Drift curves",
        "accelerometer scales against temperature",
        "magnetometer misalignment against temperature",
    ] {
        assert!(text.contains(s), "{s:?} not in the PDF's text");
    }
    // Every number of the HTML's tables is in the PDF's text.
    let html = std::fs::read_to_string(f.dir.join("cert.html")).unwrap();
    let numbers: Vec<String> = html_cells(&html)
        .into_iter()
        .filter(|c| !c.is_empty() && c.parse::<f64>().is_ok())
        .collect();
    assert!(numbers.len() > 96 * 12, "{} numeric cells", numbers.len());
    let tokens: std::collections::HashSet<&str> = text.split_whitespace().collect();
    let missing: Vec<&String> = numbers
        .iter()
        .filter(|n| !tokens.contains(n.as_str()))
        .collect();
    assert!(
        missing.is_empty(),
        "numbers of the HTML not in the PDF: {missing:?}"
    );
    // The pages as pictures: none blank.
    let prefix = f.dir.join("page");
    let st = Command::new("pdftoppm")
        .args(["-r", "60", "-png"])
        .arg(&pdf)
        .arg(&prefix)
        .status()
        .unwrap();
    assert!(st.success());
    let mut pages: Vec<PathBuf> = std::fs::read_dir(&f.dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("page-")
        })
        .collect();
    pages.sort();
    assert!(pages.len() >= 5, "{} pages", pages.len());
    for p in &pages {
        let png = std::fs::read(p).unwrap();
        assert!(
            png.len() > 15_000,
            "{} is {} bytes: blank?",
            p.display(),
            png.len()
        );
        keep(
            p,
            &format!("thermal-{}", p.file_name().unwrap().to_string_lossy()),
        );
    }
}

#[test]
fn records_trend_a_thermal_calibration_by_its_reference_coefficients_and_find_damage() {
    let f = fixture();
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("r.sqlite");
    std::fs::copy(f.dir.join("records.sqlite"), &db).unwrap();
    let dbs = db.as_os_str();
    // The same certificate with its blob: already recorded by `fit --record`.
    let o = ok(mwd_calib(&[
        "records".as_ref(),
        "--db".as_ref(),
        dbs,
        "add".as_ref(),
        f.dir.join("cert.json").as_os_str(),
        "--blob".as_ref(),
        f.dir.join("oven.cal").as_os_str(),
    ]));
    assert!(String::from_utf8_lossy(&o.stderr).contains("already recorded as #1"));
    // A single-temperature certificate of another probe beside it.
    let plain = d.path().join("plain.json");
    ok(mwd_calib(&[
        "fit".as_ref(),
        fixtures().join("stand.csv").as_os_str(),
        "-o".as_ref(),
        d.path().join("p.cal").as_os_str(),
        "--certificate-json".as_ref(),
        plain.as_os_str(),
        "--record".as_ref(),
        dbs,
    ]));
    let o = ok(mwd_calib(&[
        "records".as_ref(),
        "--db".as_ref(),
        dbs,
        "trend".as_ref(),
        "--probe".as_ref(),
        "OVEN-PROBE".as_ref(),
        "-o".as_ref(),
        d.path().join("t.svg").as_os_str(),
        "--json".as_ref(),
    ]));
    let said = String::from_utf8_lossy(&o.stderr);
    assert!(
        said.contains("their τ⁰ coefficients are compared"),
        "{said}"
    );
    let trend: Value = serde_json::from_slice(&o.stdout).unwrap();
    let t = &f.cert["thermal"];
    assert_eq!(trend["reference_temps_c"][0], t["reference_temp_c"]);
    // The trend's x.c1 is the τ⁰ term per raw unit.
    let s = trend["series"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["triad"] == "accelerometer" && s["name"] == "x.c1")
        .unwrap();
    let k = t["triads"][0]["coefficients"]
        .as_array()
        .unwrap()
        .iter()
        .find(|k| k["name"] == "x.c1")
        .unwrap();
    let fs = t["triads"][0]["full_scale"][0].as_f64().unwrap();
    let want = k["terms"][0].as_f64().unwrap() / fs;
    assert!((s["points"][0]["value"].as_f64().unwrap() - want).abs() < 1e-15 * want.abs());

    let verify = || mwd_calib(&["records".as_ref(), "--db".as_ref(), dbs, "verify".as_ref()]);
    let o = verify();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("2 records checked, 0 damaged"));
    // A hand edit of a column the list shows (the operator and stand
    // columns are compared too), then put back.
    {
        let conn = rusqlite::Connection::open(&db).unwrap();
        for column in ["operator", "stand_id"] {
            let was: Option<String> = conn
                .query_row(
                    &format!("SELECT {column} FROM calibration WHERE id = 2"),
                    [],
                    |r| r.get(0),
                )
                .unwrap();
            conn.execute(
                &format!("UPDATE calibration SET {column} = 'mallory' WHERE id = 2"),
                [],
            )
            .unwrap();
            let o = verify();
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(1), "{column}");
            assert!(
                err.contains(&format!(
                    "#2 (column {column} does not match the stored certificate"
                )),
                "{err}"
            );
            conn.execute(
                &format!("UPDATE calibration SET {column} = ?1 WHERE id = 2"),
                [&was],
            )
            .unwrap();
            assert!(verify().status.success(), "{column} put back");
        }
    }
    // Bit rot in the thermal record's kept blob, a hand edit of the other's
    // certificate text.
    {
        let conn = rusqlite::Connection::open(&db).unwrap();
        let mut blob: Vec<u8> = conn
            .query_row("SELECT blob FROM calibration WHERE id = 1", [], |r| {
                r.get(0)
            })
            .unwrap();
        blob[100] ^= 0x04;
        conn.execute("UPDATE calibration SET blob = ?1 WHERE id = 1", [&blob])
            .unwrap();
        conn.execute(
            "UPDATE calibration SET certificate = replace(certificate, '\"pass\": true', '\"pass\": false') WHERE id = 2",
            [],
        )
        .unwrap();
    }
    let o = verify();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("2 damaged record(s): #1 (the kept blob"),
        "{err}"
    );
    assert!(err.contains("#2 (the stored certificate"), "{err}");
    let list = ok(mwd_calib(&[
        "records".as_ref(),
        "--db".as_ref(),
        dbs,
        "list".as_ref(),
    ]));
    let list = String::from_utf8_lossy(&list.stdout);
    assert_eq!(list.matches("DAMAGED:").count(), 2, "{list}");
    assert!(list.contains("DAMAGED records: #1, #2"), "{list}");
    for id in ["1", "2"] {
        let o = mwd_calib(&[
            "records".as_ref(),
            "--db".as_ref(),
            dbs,
            "show".as_ref(),
            id.as_ref(),
        ]);
        assert_eq!(o.status.code(), Some(1));
        assert!(String::from_utf8_lossy(&o.stderr).contains(&format!("record #{id} is DAMAGED")));
    }
}

#[test]
fn a_thermal_fit_that_misses_the_spec_writes_a_fail_certificate_and_no_blob() {
    let f = fixture();
    let d = tempfile::tempdir().unwrap();
    let (cal, json, pdf) = (
        d.path().join("x.cal"),
        d.path().join("x.json"),
        d.path().join("x.pdf"),
    );
    let mut args: Vec<&std::ffi::OsStr> = vec!["fit".as_ref()];
    let files: Vec<PathBuf> = PLATEAUS
        .iter()
        .map(|(n, _, _)| f.dir.join(format!("{n}.csv")))
        .collect();
    args.extend(files.iter().map(|p| p.as_os_str()));
    args.extend::<[&std::ffi::OsStr; 8]>([
        "--spec-azi".as_ref(),
        "0.01".as_ref(),
        "-o".as_ref(),
        cal.as_os_str(),
        "--certificate-json".as_ref(),
        json.as_os_str(),
        "--certificate".as_ref(),
        pdf.as_os_str(),
    ]);
    let o = mwd_calib(&args);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("misses the spec"));
    assert!(!cal.exists(), "no blob for a failed fit");
    let c: Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(c["verdict"]["pass"], false);
    assert_eq!(c["identity"]["blob_written"], false);
    assert!(c["verdict"]["max_azi_deg"].as_f64().unwrap() > 0.01);
    assert!(std::fs::read(&pdf).unwrap().starts_with(b"%PDF-"));
}
