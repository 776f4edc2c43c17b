//! The calibration certificate against independent facts: the JSON validates
//! against `docs/certificate.schema.json` (draft 2020-12), the digests equal
//! `sha256sum`'s of the fixture and of the written blob, and its numbers equal the
//! fit's own JSON report. The HTML is rendered by Chromium when it is installed.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use mwd_acceptance::{binary, fixtures};
use serde_json::Value;
use std::io::Write as _;
use std::path::Path;
use std::process::Command;

/// `sha256sum FILE`'s digest.
fn sha256sum(p: &Path) -> String {
    let out = Command::new("sha256sum").arg(p).output().unwrap();
    assert!(out.status.success());
    String::from_utf8(out.stdout).unwrap()[..64].to_string()
}

/// Fits the stand fixture, writing the JSON and HTML certificates and the blob,
/// and returns (certificate, report) as JSON.
fn fit(d: &Path, probe: &str) -> (Value, Value) {
    let out = Command::new(binary("mwd-calib"))
        .arg("fit")
        .arg(fixtures().join("stand.csv"))
        .args([
            "--json",
            "--fit-time",
            "2024-05-01T10:00:00Z",
            "--probe-id",
            probe,
        ])
        .args(["--stand-id", "STAND-7", "--operator", "A. Tester"])
        .arg("-o")
        .arg(d.join("p.cal"))
        .arg("--certificate-json")
        .arg(d.join("cert.json"))
        .arg("--certificate")
        .arg(d.join("cert.html"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    let cert: Value = serde_json::from_slice(&std::fs::read(d.join("cert.json")).unwrap()).unwrap();
    (cert, report)
}

fn close(a: &Value, b: &Value) {
    let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
    assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{a} != {b}");
}

#[test]
fn the_json_certificate_validates_and_matches_the_fit_report() {
    let d = tempfile::tempdir().unwrap();
    let (cert, report) = fit(d.path(), "TABLE1-TRUTH");
    let schema_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/certificate.schema.json");
    let schema: Value = serde_json::from_slice(&std::fs::read(schema_path).unwrap()).unwrap();
    let v = jsonschema::draft202012::new(&schema).unwrap();
    let errors: Vec<String> = v
        .iter_errors(&cert)
        .map(|e| format!("{e} at {}", e.instance_path))
        .collect();
    assert!(errors.is_empty(), "{errors:#?}");
    // The schema is strict: an unknown field fails it.
    let mut bad = cert.clone();
    bad["identity"]["extra"] = Value::Bool(true);
    assert!(!v.is_valid(&bad));

    let id = &cert["identity"];
    assert_eq!(
        id["inputs"][0]["sha256"],
        sha256sum(&fixtures().join("stand.csv"))
    );
    assert_eq!(id["blob"]["sha256"], sha256sum(&d.path().join("p.cal")));
    assert_eq!(id["fit_time_unix"], 1_714_557_600);
    assert_eq!(id["stand_id"], "STAND-7");
    assert_eq!(id["operator"], "A. Tester");
    assert_eq!(cert["reference_field"]["total_nt"], 53650.0);
    assert_eq!(cert["reference_field"]["declination_deg"], -6.46);
    assert_eq!(cert["reference_field"]["total_source"], "file");

    let s = &report["summary"];
    close(&cert["verdict"]["max_inc_deg"], &s["inc_after"]["max_abs"]);
    close(&cert["verdict"]["max_azi_deg"], &s["azi_after"]["max_abs"]);
    assert_eq!(cert["verdict"]["pass"], s["pass"]);
    // README: the worst azimuth error is at P22.
    assert_eq!(cert["verdict"]["max_azi_position"], "P22");
    let (cp, rp) = (
        cert["positions"].as_array().unwrap(),
        report["positions"].as_array().unwrap(),
    );
    assert_eq!(cp.len(), 24);
    for (c, r) in cp.iter().zip(rp) {
        assert_eq!(c["pos"], r["pos"]);
        close(&c["after"]["inc_deg"], &r["after"]["inc"]);
        close(&c["before"]["inc_deg"], &r["before"]["inc"]);
        close(&c["dg_mg"], &r["g_total_dev_mg"]);
    }
    assert_eq!(
        cert["stand_design"]["toolface_quadrants"],
        serde_json::json!([0, 1, 2, 3])
    );

    // ISCWSA terms from the report's own σ: ABXY = mean σ(x.c0, y.c0) · g0.
    let sigma = |triad: &str, name: &str| {
        report["fit"][triad]["parameters"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == name)
            .unwrap()["sigma"]
            .as_f64()
            .unwrap()
    };
    let term = |name: &str| {
        cert["error_terms"]
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["name"] == name)
            .unwrap()["predicted"]
            .as_f64()
            .unwrap()
    };
    let abxy = (sigma("accelerometer", "x.c0") + sigma("accelerometer", "y.c0")) / 2.0 * 9.80665;
    assert!((term("ABXY") - abxy).abs() < 1e-15);
    assert!((term("MBZ") - sigma("magnetometer", "z.c0")).abs() < 1e-12);
    // A well-calibrated probe's residual terms are below the model's standards.
    for t in cert["error_terms"].as_array().unwrap() {
        assert!(
            t["predicted"].as_f64().unwrap() < t["standard"].as_f64().unwrap(),
            "{t}"
        );
    }
}

#[test]
fn the_html_from_the_saved_json_is_the_html_fit_wrote() {
    let d = tempfile::tempdir().unwrap();
    fit(d.path(), "TABLE1-TRUTH");
    let out = Command::new(binary("mwd-calib"))
        .arg("certificate")
        .arg(d.path().join("cert.json"))
        .arg("-o")
        .arg(d.path().join("again.html"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let a = std::fs::read_to_string(d.path().join("cert.html")).unwrap();
    let b = std::fs::read_to_string(d.path().join("again.html")).unwrap();
    assert_eq!(a, b);
    // Self-contained: nothing fetched from anywhere.
    for r in ["src=", "href=", "@import", "url("] {
        assert!(
            !a.contains(r),
            "the HTML references an external resource: {r}"
        );
    }
    assert!(a.contains("@media print"));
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

#[test]
fn chromium_renders_every_section_and_plot() {
    let Some(browser) = chromium() else {
        assert!(
            !std::env::var("MWD_REQUIRE_CHROMIUM").is_ok_and(|v| v == "1"),
            "MWD_REQUIRE_CHROMIUM=1 but chromium is not installed (apt-get install chromium)"
        );
        let _ = std::io::stderr().write_all(
            b"\nNOTICE: chromium_renders_every_section_and_plot SKIPPED: chromium is not \
              installed (apt-get install chromium; MWD_REQUIRE_CHROMIUM=1 makes this a failure)\n",
        );
        return;
    };
    let d = tempfile::tempdir().unwrap();
    fit(d.path(), "P<script>alert('x')</script>");
    let html = d.path().join("cert.html");
    let url = format!("file://{}", html.display());
    let shot = d.path().join("shot.png");
    let common = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--window-size=1240,1754",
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
    // A blank page compresses to a few kilobytes; tables, text and plots do not.
    assert!(
        png.len() > 50_000,
        "screenshot is {} bytes: blank?",
        png.len()
    );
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
        "reference-field",
        "stand-design",
        "verdict",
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
    assert_eq!(dom.matches("<svg").count(), 4, "four plots");
    assert!(
        dom.matches("<circle").count() > 4 * 24,
        "the plots have their points"
    );
    // The probe id stayed text: no script element came from it.
    assert!(!dom.contains("<script"));
    assert!(dom.contains("P&lt;script&gt;"));
}

/// Runs a poppler tool (`pdftotext`, `pdftoppm`, `pdfinfo`), or `None` with a notice
/// when poppler-utils is not installed (`MWD_REQUIRE_POPPLER=1`, set by CI, makes
/// that a failure).
fn poppler(tool: &str, args: &[&std::ffi::OsStr]) -> Option<std::process::Output> {
    match Command::new(tool).args(args).output() {
        Ok(o) => Some(o),
        Err(_) => {
            assert!(
                !std::env::var("MWD_REQUIRE_POPPLER").is_ok_and(|v| v == "1"),
                "MWD_REQUIRE_POPPLER=1 but {tool} is not installed (apt-get install poppler-utils)"
            );
            let _ = std::io::stderr().write_all(
                format!(
                    "\nNOTICE: PDF check SKIPPED: {tool} is not installed (apt-get install \
                     poppler-utils; MWD_REQUIRE_POPPLER=1 makes this a failure)\n"
                )
                .as_bytes(),
            );
            None
        }
    }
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

#[test]
fn the_pdf_has_the_html_s_numbers_on_a4_pages() {
    let d = tempfile::tempdir().unwrap();
    fit(d.path(), "TABLE1-TRUTH");
    let pdf = d.path().join("cert.pdf");
    let out = Command::new(binary("mwd-calib"))
        .arg("certificate")
        .arg(d.path().join("cert.json"))
        .arg("-o")
        .arg(&pdf)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&pdf).unwrap();
    assert!(bytes.starts_with(b"%PDF-"));
    // --format pdf whatever the name; the same JSON gives the same bytes.
    let other = d.path().join("cert.out");
    let st = Command::new(binary("mwd-calib"))
        .arg("certificate")
        .arg(d.path().join("cert.json"))
        .args(["--format", "pdf", "-o"])
        .arg(&other)
        .status()
        .unwrap();
    assert!(st.success());
    assert_eq!(std::fs::read(&other).unwrap(), bytes);

    let Some(text) = poppler("pdftotext", &[pdf.as_os_str(), "-".as_ref()]) else {
        return;
    };
    assert!(text.status.success());
    let text = String::from_utf8(text.stdout).unwrap();
    for s in [
        "Calibration certificate — probe TABLE1-TRUTH",
        "STAND-7",
        "A. Tester",
        "PASS",
        "ISCWSA error terms",
        "ΔINC against inclination",
    ] {
        assert!(text.contains(s), "{s:?} not in the PDF's text");
    }
    // Every number in the HTML's tables (identity, positions, coefficients, ISCWSA
    // terms) is in the PDF's text, as the HTML prints it.
    let html = std::fs::read_to_string(d.path().join("cert.html")).unwrap();
    let numbers: Vec<String> = html_cells(&html)
        .into_iter()
        .filter(|c| !c.is_empty() && c.parse::<f64>().is_ok())
        .collect();
    assert!(numbers.len() > 24 * 12, "{} numeric cells", numbers.len());
    let tokens: std::collections::HashSet<&str> = text.split_whitespace().collect();
    let missing: Vec<&String> = numbers
        .iter()
        .filter(|n| !tokens.contains(n.as_str()))
        .collect();
    assert!(
        missing.is_empty(),
        "numbers of the HTML not in the PDF: {missing:?}"
    );
    let cert: Value =
        serde_json::from_slice(&std::fs::read(d.path().join("cert.json")).unwrap()).unwrap();
    assert!(text.contains(cert["identity"]["blob"]["sha256"].as_str().unwrap()));

    let info = poppler("pdfinfo", &[pdf.as_os_str()]).unwrap();
    let info = String::from_utf8_lossy(&info.stdout);
    assert!(info.contains("595.28 x 841.89 pts (A4)"), "{info}");
    let page = d.path().join("page");
    let st = poppler(
        "pdftoppm",
        &[
            "-r".as_ref(),
            "60".as_ref(),
            "-f".as_ref(),
            "1".as_ref(),
            "-l".as_ref(),
            "1".as_ref(),
            "-png".as_ref(),
            pdf.as_os_str(),
            page.as_os_str(),
        ],
    )
    .unwrap();
    assert!(st.status.success());
    let png = std::fs::read(d.path().join("page-1.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert!(png.len() > 20_000, "page 1 is {} bytes: blank?", png.len());
}

#[test]
fn fit_writes_a_pdf_certificate_by_its_extension_and_a_fail_says_so() {
    let d = tempfile::tempdir().unwrap();
    let pdf = d.path().join("fail.pdf");
    let out = Command::new(binary("mwd-calib"))
        .arg("fit")
        .arg(fixtures().join("stand.csv"))
        .args([
            "--fit-time",
            "2024-05-01T10:00:00Z",
            "--spec-azi",
            "0.01",
            "-o",
        ])
        .arg(d.path().join("p.cal"))
        .arg("--certificate")
        .arg(&pdf)
        .output()
        .unwrap();
    // The fit misses the tightened spec: no blob, but the certificate says FAIL.
    assert!(!d.path().join("p.cal").exists());
    assert!(pdf.exists(), "{}", String::from_utf8_lossy(&out.stderr));
    let bytes = std::fs::read(&pdf).unwrap();
    assert!(bytes.starts_with(b"%PDF-"));
    let Some(text) = poppler("pdftotext", &[pdf.as_os_str(), "-".as_ref()]) else {
        return;
    };
    let text = String::from_utf8(text.stdout).unwrap();
    assert!(text.contains("FAIL") && !text.contains("PASS"));
    assert!(text.contains("not written"));
}
