//! Signed calibrations through the CLI: `mwd-calib sign` against the
//! blobs Python's `cryptography` signed (fixtures/sign_blob.py), generated keys
//! read by Python, `fit --sign`, `inspect` and the survey's `cal_digest`.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Command;

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures")
}

/// Runs `mwd-calib`; (status ok, stdout, stderr).
fn run(args: &[&OsStr]) -> (bool, String, String) {
    let out = Command::new(mwd_acceptance::binary("mwd-calib"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn ok(args: &[&OsStr]) -> (String, String) {
    let (success, out, err) = run(args);
    assert!(success, "mwd-calib {args:?}: {err}");
    (out, err)
}

fn os(s: &str) -> &OsStr {
    OsStr::new(s)
}

#[test]
fn sign_makes_the_python_signed_blobs_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    for (src, python) in [
        ("probe.cal", "probe-signed.cal"),
        ("probe-thermal.cal", "probe-thermal-signed.cal"),
    ] {
        let out = dir.path().join(python);
        ok(&[
            os("sign"),
            fixtures().join(src).as_os_str(),
            os("--key"),
            fixtures().join("test-shop.key").as_os_str(),
            os("-o"),
            out.as_os_str(),
        ]);
        assert_eq!(
            std::fs::read(&out).unwrap(),
            std::fs::read(fixtures().join(python)).unwrap(),
            "{src}"
        );
        // --replace re-signs a signed blob to the same bytes (deterministic Ed25519).
        ok(&[
            os("sign"),
            out.as_os_str(),
            os("--key"),
            fixtures().join("test-shop.key").as_os_str(),
            os("--replace"),
        ]);
        assert_eq!(
            std::fs::read(&out).unwrap(),
            std::fs::read(fixtures().join(python)).unwrap()
        );
    }
}

/// A generated key is PKCS#8 that Python's `cryptography` reads, and it signs as
/// Python does with it. The Python half needs python3 with cryptography (`pip
/// install cryptography`); without it that half is skipped with a notice.
#[test]
fn generated_keys_are_standard_pem_with_private_mode_0600() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let key = dir.path().join("shop.key");
    let public = dir.path().join("shop.pub");
    ok(&[
        os("key"),
        os("generate"),
        os("-o"),
        key.as_os_str(),
        os("--public"),
        public.as_os_str(),
    ]);
    let mode = std::fs::metadata(&key).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o600);
    assert!(std::fs::read_to_string(&key)
        .unwrap()
        .starts_with("-----BEGIN PRIVATE KEY-----\n"));
    assert!(std::fs::read_to_string(&public)
        .unwrap()
        .starts_with("-----BEGIN PUBLIC KEY-----\n"));
    let ours = dir.path().join("ours.cal");
    ok(&[
        os("sign"),
        fixtures().join("probe.cal").as_os_str(),
        os("--key"),
        key.as_os_str(),
        os("-o"),
        ours.as_os_str(),
    ]);
    let theirs = dir.path().join("theirs.cal");
    // The independent signer needs Python's cryptography package; a machine
    // without it skips this half, loudly (MWD_REQUIRE_PYTHON_CRYPTOGRAPHY=1, set
    // by CI, makes that a failure).
    let has_crypto = Command::new("python3")
        .args(["-c", "import cryptography"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !has_crypto {
        assert!(
            std::env::var_os("MWD_REQUIRE_PYTHON_CRYPTOGRAPHY").is_none(),
            "MWD_REQUIRE_PYTHON_CRYPTOGRAPHY=1 but python3 cannot import cryptography (pip install cryptography)"
        );
        let notice = "NOTICE: generated_keys_are_standard_pem_with_private_mode_0600: the check against Python's cryptography SKIPPED: python3 cannot import it (pip install cryptography)\n";
        let _ = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/tty")
            .and_then(|mut t| std::io::Write::write_all(&mut t, notice.as_bytes()));
        eprint!("{notice}");
        return;
    }
    let py = Command::new("python3")
        .arg(fixtures().join("sign_blob.py"))
        .arg(&key)
        .arg(fixtures().join("probe.cal"))
        .arg(&theirs)
        .output()
        .expect("python3 (with `pip install cryptography`) runs fixtures/sign_blob.py");
    assert!(
        py.status.success(),
        "{}",
        String::from_utf8_lossy(&py.stderr)
    );
    assert_eq!(
        std::fs::read(&ours).unwrap(),
        std::fs::read(&theirs).unwrap()
    );
    // The public key verifies it; the test shop's does not know it.
    let (text, _) = ok(&[
        os("inspect"),
        ours.as_os_str(),
        os("--key-pub"),
        public.as_os_str(),
    ]);
    assert!(text.contains("verified against"), "{text}");
    let (text, _) = ok(&[
        os("inspect"),
        ours.as_os_str(),
        os("--key-pub"),
        fixtures().join("test-shop.pub").as_os_str(),
    ]);
    assert!(
        text.contains("which is none of the given keys: not verified"),
        "{text}"
    );
}

#[test]
fn fit_sign_writes_the_fit_signed() {
    let dir = tempfile::tempdir().unwrap();
    let plain = dir.path().join("plain.cal");
    let signed = dir.path().join("signed.cal");
    let fit = |out: &Path, sign: bool| {
        let mut a: Vec<&OsStr> = vec![
            os("fit"),
            fixtures().join("stand.csv").into_os_string().leak(),
            os("--fit-time"),
            os("2024-01-01T00:00:00Z"),
            os("-o"),
            out.as_os_str(),
        ];
        if sign {
            a.extend([
                os("--sign"),
                fixtures().join("test-shop.key").into_os_string().leak(),
            ]);
        }
        ok(&a)
    };
    fit(&plain, false);
    fit(&signed, true);
    let p = std::fs::read(&plain).unwrap();
    let s = std::fs::read(&signed).unwrap();
    assert_eq!(s.len(), p.len() + 78);
    assert_eq!(
        &s[..p.len()],
        p.as_slice(),
        "signing leaves the unsigned blob as it was"
    );
    let (text, _) = ok(&[
        os("inspect"),
        signed.as_os_str(),
        os("--key-pub"),
        fixtures().join("test-shop.pub").as_os_str(),
    ]);
    assert!(
        text.contains("signed by key 907f511218300225, verified"),
        "{text}"
    );
    // Checked outside the code under test too: the Python verifier, written from
    // DESIGN.md, against the public key.
    if let Some(said) = python_verify("blob", &signed) {
        assert_eq!(said, Ok("verified".into()));
        assert!(
            python_verify("blob", &plain).unwrap().is_err(),
            "an unsigned blob"
        );
    }
}

/// `fixtures/verify_signed.py KIND test-shop.pub FILE`: `Some(Ok(stdout))` when it
/// verifies, `Some(Err(why))` when not, `None` (with a notice) when python3 lacks
/// `cryptography` and CI did not require it.
fn python_verify(kind: &str, file: &Path) -> Option<Result<String, String>> {
    let has_crypto = Command::new("python3")
        .args(["-c", "import cryptography"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !has_crypto {
        assert!(
            std::env::var_os("MWD_REQUIRE_PYTHON_CRYPTOGRAPHY").is_none(),
            "MWD_REQUIRE_PYTHON_CRYPTOGRAPHY=1 but python3 cannot import cryptography"
        );
        eprintln!(
            "NOTICE: the check against Python's cryptography SKIPPED: python3 cannot import it"
        );
        return None;
    }
    let o = Command::new("python3")
        .arg(fixtures().join("verify_signed.py"))
        .arg(kind)
        .arg(fixtures().join("test-shop.pub"))
        .arg(file)
        .output()
        .unwrap();
    Some(if o.status.success() {
        Ok(String::from_utf8_lossy(&o.stdout).trim().to_string())
    } else {
        Err(String::from_utf8_lossy(&o.stderr).trim().to_string())
    })
}

/// A signed fit's certificate verifies outside the code under test (the Python
/// verifier rebuilds the canonical JSON from the schema's description); one edited
/// number does not.
#[test]
fn fit_sign_signs_the_certificate_as_python_verifies_it() {
    let dir = tempfile::tempdir().unwrap();
    let cert = dir.path().join("c.json");
    ok(&[
        os("fit"),
        fixtures().join("stand.csv").as_os_str(),
        os("--fit-time"),
        os("2024-01-01T00:00:00Z"),
        os("-o"),
        dir.path().join("p.cal").as_os_str(),
        os("--sign"),
        fixtures().join("test-shop.key").as_os_str(),
        os("--certificate-json"),
        cert.as_os_str(),
    ]);
    let Some(said) = python_verify("certificate", &cert) else {
        return;
    };
    assert_eq!(said, Ok("verified".into()));
    let mut c: serde_json::Value = serde_json::from_slice(&std::fs::read(&cert).unwrap()).unwrap();
    assert_eq!(c["signature"]["key_id"], "907f511218300225");
    let v = c["verdict"]["spec_inc_deg"].as_f64().unwrap();
    c["verdict"]["spec_inc_deg"] = (v * 2.0).into();
    let edited = dir.path().join("edited.json");
    std::fs::write(&edited, serde_json::to_vec_pretty(&c).unwrap()).unwrap();
    assert_eq!(
        python_verify("certificate", &edited).unwrap(),
        Err("the signature does not verify".into())
    );
}

/// The survey names its calibration: the digest Python's hashlib gives for
/// probe.cal (fixtures/sign_blob.py prints it), the same signed or not; an unsigned
/// blob is warned about, a verified one is not.
#[test]
fn surveys_carry_the_calibration_digest() {
    let dir = tempfile::tempdir().unwrap();
    for (cal, warned) in [("probe.cal", true), ("probe-signed.cal", false)] {
        let out = dir.path().join("s.csv");
        let (_, err) = ok(&[
            os("survey"),
            fixtures().join("survey-raw.csv").as_os_str(),
            os("--cal"),
            fixtures().join(cal).as_os_str(),
            os("--trusted-key"),
            fixtures().join("test-shop.pub").as_os_str(),
            os("-o"),
            out.as_os_str(),
        ]);
        assert_eq!(
            err.contains("warning: ") && err.contains("is unsigned"),
            warned,
            "{err}"
        );
        let text = std::fs::read_to_string(&out).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = header.iter().position(|h| *h == "cal_digest").unwrap();
        for l in lines {
            assert_eq!(l.split(',').nth(col), Some("f4e80dec0da69d99"), "{l}");
        }
        let (json, _) = ok(&[
            os("survey"),
            fixtures().join("survey-raw.csv").as_os_str(),
            os("--cal"),
            fixtures().join(cal).as_os_str(),
            os("--json"),
        ]);
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(v[0]["cal_digest"], "f4e80dec0da69d99");
    }
    // Without a trusted key a signed blob is warned about, not refused.
    let (_, _, err) = run(&[
        os("survey"),
        fixtures().join("survey-raw.csv").as_os_str(),
        os("--cal"),
        fixtures().join("probe-signed.cal").as_os_str(),
    ]);
    assert!(err.contains("no --trusted-key was given"), "{err}");
}
