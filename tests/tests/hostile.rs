//! Hostile input, class by class: every case runs `mwd-calib` in a fresh folder
//! holding its input files and a sentinel output (`out`, content `sentinel`), and
//! asserts the exit status, a message naming the cause, that the sentinel is
//! untouched and that no other file appeared. Each class is one test that reports
//! every failing case at once.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use mwd_acceptance::{binary, fixtures};
use std::collections::BTreeSet;
use std::fs;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

/// One hostile case.
struct Case {
    name: &'static str,
    /// Arguments; `{d}` is the case's folder, `{f}` the fixtures folder.
    args: &'static str,
    /// Files to create in the folder: (name, content).
    files: Vec<(&'static str, Vec<u8>)>,
    /// Sparse files of zero bytes to create: (name, length).
    sparse: Vec<(&'static str, u64)>,
    /// Endless inputs (`/dev/zero`, char device 1,5) to create with `mknod`.
    devices: Vec<&'static str>,
    /// Expected exit status.
    code: i32,
    /// Text stderr must contain (case-sensitive).
    says: &'static str,
}

fn case(name: &'static str, args: &'static str, code: i32, says: &'static str) -> Case {
    Case {
        name,
        args,
        files: vec![],
        sparse: vec![],
        devices: vec![],
        code,
        says,
    }
}

impl Case {
    fn file(mut self, name: &'static str, content: impl Into<Vec<u8>>) -> Self {
        self.files.push((name, content.into()));
        self
    }
    fn sparse(mut self, name: &'static str, len: u64) -> Self {
        self.sparse.push((name, len));
        self
    }
    fn device(mut self, name: &'static str) -> Self {
        self.devices.push(name);
        self
    }
}

/// Runs `cases`; returns a description of each failure.
fn run(cases: Vec<Case>) -> Vec<String> {
    run_on(cases, "")
}

/// True when running as root (`mknod` needs it).
fn is_root() -> bool {
    fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("Uid:"))
                .map(|l| l.split_whitespace().nth(2) == Some("0"))
        })
        .unwrap_or(false)
}

/// Runs `cases` with `{p}` standing for `port`.
fn run_on(cases: Vec<Case>, port: &str) -> Vec<String> {
    run_on_bin("mwd-calib", cases, port)
}

/// Runs `cases` of the workspace binary `bin` with `{p}` standing for `port`.
fn run_on_bin(bin: &str, cases: Vec<Case>, port: &str) -> Vec<String> {
    let mut failures = vec![];
    for c in cases {
        let d = tempfile::tempdir().unwrap();
        fs::write(d.path().join("out"), b"sentinel").unwrap();
        for (n, content) in &c.files {
            fs::write(d.path().join(n), content).unwrap();
        }
        for (n, len) in &c.sparse {
            fs::File::create(d.path().join(n))
                .unwrap()
                .set_len(*len)
                .unwrap();
        }
        if !c.devices.is_empty() && !is_root() {
            use std::io::Write as _;
            let _ = std::io::stderr().write_all(
                format!(
                    "NOTICE: hostile case '{}' SKIPPED: mknod of an endless input needs root\n",
                    c.name
                )
                .as_bytes(),
            );
            continue;
        }
        for n in &c.devices {
            let st = Command::new("mknod")
                .arg(d.path().join(n))
                .args(["c", "1", "5"])
                .status()
                .unwrap();
            assert!(st.success(), "mknod failed");
        }
        let before: BTreeSet<_> = listing(d.path());
        let args: Vec<String> = shell_words(c.args)
            .into_iter()
            .map(|a| {
                a.replace("{d}", &d.path().display().to_string())
                    .replace("{f}", &fixtures().display().to_string())
                    .replace("{p}", port)
            })
            .collect();
        let out = run_binary_with_timeout(bin, &args, Duration::from_secs(60));
        let Some(out) = out else {
            failures.push(format!("{}: did not finish within 60 s", c.name));
            continue;
        };
        let err = String::from_utf8_lossy(&out.stderr);
        let mut why = vec![];
        if out.status.code() != Some(c.code) {
            why.push(format!("exit {:?}, want {}", out.status.code(), c.code));
        }
        if !err.contains(c.says) {
            why.push(format!("stderr lacks {:?}", c.says));
        }
        if err.contains("panicked") {
            why.push("panicked".into());
        }
        if err.len() > 4000 {
            why.push(format!("stderr is {} bytes (echoes its input?)", err.len()));
        }
        if fs::read(d.path().join("out")).ok().as_deref() != Some(b"sentinel".as_slice()) {
            why.push("the existing output was changed".into());
        }
        let after = listing(d.path());
        let new: Vec<_> = after.difference(&before).collect();
        if !new.is_empty() {
            why.push(format!("left files behind: {new:?}"));
        }
        if !why.is_empty() {
            let short: String = err.chars().take(300).collect();
            failures.push(format!(
                "{}: {} [stderr: {}]",
                c.name,
                why.join("; "),
                short.trim()
            ));
        }
    }
    failures
}

fn listing(dir: &Path) -> BTreeSet<String> {
    fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect()
}

/// Splits on spaces; `'…'` groups words.
fn shell_words(s: &str) -> Vec<String> {
    let mut out = vec![];
    let mut cur = String::new();
    let mut quoted = false;
    for ch in s.chars() {
        match ch {
            '\'' => quoted = !quoted,
            ' ' if !quoted => {
                if !cur.is_empty() {
                    out.push(std::mem::take(&mut cur));
                }
            }
            c => cur.push(c),
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

fn run_binary_with_timeout(
    bin: &str,
    args: &[String],
    limit: Duration,
) -> Option<std::process::Output> {
    // Output to files, not pipes: a child writing more than a pipe holds would
    // otherwise wait for a reader that is waiting for it.
    let logs = tempfile::tempdir().unwrap();
    let (o, e) = (logs.path().join("stdout"), logs.path().join("stderr"));
    let mut child = Command::new(binary(bin))
        .args(args)
        .stdin(std::process::Stdio::null())
        .stdout(fs::File::create(&o).unwrap())
        .stderr(fs::File::create(&e).unwrap())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    Some(std::process::Output {
        status,
        stdout: fs::read(&o).unwrap_or_default(),
        stderr: fs::read(&e).unwrap_or_default(),
    })
}

fn report(class: &str, n: usize, failures: Vec<String>) {
    assert!(
        failures.is_empty(),
        "{class}: {} of {n} cases failed:\n  {}",
        failures.len(),
        failures.join("\n  ")
    );
}

const HEADER: &str = "gx,gy,gz,bx,by,bz\n";
const ROW: &str = "-0.1227878,0.1227878,0.9848078,-1502.169,-10590.069,48842.542\n";

fn raw(rows: &str) -> Vec<u8> {
    format!("{HEADER}{rows}").into_bytes()
}

#[test]
fn survey_csv() {
    let big_cell = format!("{HEADER}{}x,0,1,0,0,1\n", "9".repeat(10_000_000));
    let cases = vec![
        case("missing column", "survey {d}/in.csv -o {d}/out", 1, "gy")
            .file("in.csv", "gx,gz,bx,by,bz\n0,1,0,0,1\n"),
        case(
            "not a number",
            "survey {d}/in.csv -o {d}/out",
            1,
            "in.csv:2",
        )
        .file("in.csv", raw("0,abc,1,0,0,1\n")),
        case("NaN cell", "survey {d}/in.csv -o {d}/out", 1, "in.csv:2")
            .file("in.csv", raw("0,NaN,1,0,0,1\n")),
        case("inf cell", "survey {d}/in.csv -o {d}/out", 1, "in.csv:2")
            .file("in.csv", raw("0,inf,1,0,0,1\n")),
        case(
            "overflowing cell",
            "survey {d}/in.csv -o {d}/out",
            1,
            "in.csv:2",
        )
        .file("in.csv", raw("0,1e999,1,0,0,1\n")),
        case("empty file", "survey {d}/in.csv -o {d}/out", 1, "in.csv").file("in.csv", ""),
        case(
            "header only",
            "survey {d}/in.csv -o {d}/out",
            1,
            "no data rows",
        )
        .file("in.csv", HEADER),
        case("ragged row", "survey {d}/in.csv -o {d}/out", 1, "in.csv:2")
            .file("in.csv", raw("0,0,1\n")),
        case("duplicate column", "survey {d}/in.csv -o {d}/out", 1, "gx")
            .file("in.csv", "gx,gx,gy,gz,bx,by,bz\n0,0,0,1,0,0,1\n"),
        case(
            "binary garbage",
            "survey {d}/in.csv -o {d}/out",
            1,
            "in.csv",
        )
        .file("in.csv", (0u8..=255).cycle().take(5000).collect::<Vec<_>>()),
        case(
            "10 MB cell is not echoed",
            "survey {d}/in.csv -o {d}/out",
            1,
            "in.csv:2",
        )
        .file("in.csv", big_cell),
        case(
            "zero gravity row",
            "survey {d}/in.csv -o {d}/out",
            1,
            "in.csv:2",
        )
        .file("in.csv", raw("0,0,0,0,0,1\n")),
        case(
            "missing input",
            "survey {d}/nope.csv -o {d}/out",
            1,
            "nope.csv",
        ),
        case(
            "input is a directory",
            "survey {d} -o {d}/out",
            1,
            "directory",
        ),
        case(
            "dip 95",
            "survey {d}/in.csv --field-total 53650 --dip 95 -o {d}/out",
            1,
            "dip",
        )
        .file("in.csv", raw(ROW)),
        case(
            "dip -91",
            "survey {d}/in.csv --field-total 53650 --dip -91 -o {d}/out",
            1,
            "dip",
        )
        .file("in.csv", raw(ROW)),
        case(
            "field 0",
            "survey {d}/in.csv --field-total 0 --dip 60 -o {d}/out",
            1,
            "field-total",
        )
        .file("in.csv", raw(ROW)),
        case(
            "field negative",
            "survey {d}/in.csv --field-total -5 --dip 60 -o {d}/out",
            1,
            "field-total",
        )
        .file("in.csv", raw(ROW)),
        case(
            "field NaN",
            "survey {d}/in.csv --field-total NaN --dip 60 -o {d}/out",
            1,
            "field-total",
        )
        .file("in.csv", raw(ROW)),
        case(
            "negative g tolerance",
            "survey {d}/in.csv --g-tol-mg -1 -o {d}/out",
            1,
            "g-tol-mg",
        )
        .file("in.csv", raw(ROW)),
        case(
            "negative b tolerance",
            "survey {d}/in.csv --field-total 53650 --dip 60 --b-tol -1 -o {d}/out",
            1,
            "b-tol",
        )
        .file("in.csv", raw(ROW)),
        case(
            "NaN dip tolerance",
            "survey {d}/in.csv --field-total 53650 --dip 60 --dip-tol NaN -o {d}/out",
            1,
            "dip-tol",
        )
        .file("in.csv", raw(ROW)),
        case(
            "gravity 0",
            "survey {d}/in.csv --gravity 0 -o {d}/out",
            1,
            "gravity",
        )
        .file("in.csv", raw(ROW)),
        case(
            "toolface switch 100",
            "survey {d}/in.csv --toolface-switch 100 -o {d}/out",
            1,
            "toolface-switch",
        )
        .file("in.csv", raw(ROW)),
        case(
            "declination NaN",
            "survey {d}/in.csv --declination NaN -o {d}/out",
            1,
            "declination",
        )
        .file("in.csv", raw(ROW)),
        case(
            "declination 1e6",
            "survey {d}/in.csv --declination 1e6 -o {d}/out",
            1,
            "declination",
        )
        .file("in.csv", raw(ROW)),
        case(
            "output in a missing folder",
            "survey {d}/in.csv -o {d}/no/such/out.csv",
            1,
            "does not exist",
        )
        .file("in.csv", raw(ROW)),
        case(
            "output is a directory",
            "survey {d}/in.csv -o {d}",
            1,
            "is a directory",
        )
        .file("in.csv", raw(ROW)),
        case(
            "cal is not a blob",
            "survey {d}/in.csv --cal {d}/in.csv -o {d}/out",
            1,
            "in.csv",
        )
        .file("in.csv", raw(ROW)),
        case(
            "line of 100 kB",
            "survey {d}/in.csv -o {d}/out",
            1,
            "in.csv:2",
        )
        .file(
            "in.csv",
            format!("{HEADER}{},0,1,0,0,1\n", " ".repeat(100_000)),
        ),
        case(
            "convergence 1e6",
            "survey {d}/in.csv --declination 0 --convergence 1e6 -o {d}/out",
            1,
            "convergence",
        )
        .file("in.csv", raw(ROW)),
        case(
            "toolface switch negative",
            "survey {d}/in.csv --toolface-switch -1 -o {d}/out",
            1,
            "toolface-switch",
        )
        .file("in.csv", raw(ROW)),
        case(
            "negative dip tolerance",
            "survey {d}/in.csv --field-total 53650 --dip 60 --dip-tol -0.1 -o {d}/out",
            1,
            "dip-tol",
        )
        .file("in.csv", raw(ROW)),
        case(
            "gravity negative",
            "survey {d}/in.csv --gravity -1 -o {d}/out",
            1,
            "gravity",
        )
        .file("in.csv", raw(ROW)),
        case(
            "field infinite",
            "survey {d}/in.csv --field-total inf --dip 60 -o {d}/out",
            1,
            "field-total",
        )
        .file("in.csv", raw(ROW)),
        case(
            "JSON into a missing folder",
            "survey {d}/in.csv --json -o {d}/no/out.json",
            1,
            "does not exist",
        )
        .file("in.csv", raw(ROW)),
        case(
            "bad row after good rows",
            "survey {d}/in.csv -o {d}/out",
            1,
            "in.csv:4",
        )
        .file("in.csv", raw(&format!("{ROW}{ROW}0,x,1,0,0,1\n"))),
        case(
            "BOM then a header",
            "survey {d}/in.csv -o {d}/out",
            1,
            "no data rows",
        )
        .file(
            "in.csv",
            [b"\xEF\xBB\xBF".as_slice(), HEADER.as_bytes()].concat(),
        ),
        case(
            "NUL bytes, no newline",
            "survey {d}/in.csv -o {d}/out",
            1,
            "in.csv:1",
        )
        .sparse("in.csv", 1_000_000),
        case(
            "gravity that overflows",
            "survey {d}/in.csv -o {d}/out",
            1,
            "gravity vector is too large",
        )
        .file("in.csv", raw("1e200,0,1e200,20000,0,40000\n")),
        case(
            "field that overflows",
            "survey {d}/in.csv -o {d}/out",
            1,
            "magnetic field vector is too large",
        )
        .file("in.csv", raw("0,0,1,1e200,1e200,1\n")),
    ];
    let n = cases.len();
    report("survey CSV", n, run(cases));
}

/// A stand file: the bundled fixture with its metadata lines replaced.
fn stand_with(meta: &str) -> Vec<u8> {
    let text = fs::read_to_string(fixtures().join("stand.csv")).unwrap();
    let body: String = text
        .lines()
        .filter(|l| !l.starts_with("# field_total_nt") && !l.starts_with("# dip_deg"))
        .map(|l| format!("{l}\n"))
        .collect();
    format!("{meta}{body}").into_bytes()
}

fn stand_rows(rows: &str) -> Vec<u8> {
    format!("# field_total_nt = 53650\n# dip_deg = 57.16\npos,inc,azi,hs,gx,gy,gz,bx,by,bz\n{rows}")
        .into_bytes()
}

#[test]
fn stand_csv() {
    let cases = vec![
        case("contradicting metadata", "fit {d}/s.csv -o {d}/out", 1, "field_total_nt")
            .file("s.csv", stand_with("# field_total_nt = 53650\n# field_total_nt = 48000\n# dip_deg = 57.16\n")),
        case("repeated metadata", "fit {d}/s.csv -o {d}/out", 1, "dip_deg")
            .file("s.csv", stand_with("# field_total_nt = 53650\n# dip_deg = 57.16\n# dip_deg = 57.16\n")),
        case("dip 17 degrees off the data", "fit {d}/s.csv -o {d}/out", 1, "dip")
            .file("s.csv", stand_with("# field_total_nt = 53650\n# dip_deg = 40.16\n")),
        case("field 0", "fit {d}/s.csv -o {d}/out", 1, "field")
            .file("s.csv", stand_with("# field_total_nt = 0\n# dip_deg = 57.16\n")),
        case("field NaN", "fit {d}/s.csv -o {d}/out", 1, "field")
            .file("s.csv", stand_with("# field_total_nt = NaN\n# dip_deg = 57.16\n")),
        case("dip 95", "fit {d}/s.csv -o {d}/out", 1, "dip")
            .file("s.csv", stand_with("# field_total_nt = 53650\n# dip_deg = 95\n")),
        case("dip flag 95", "fit {f}/stand.csv --dip 95 -o {d}/out", 1, "dip"),
        case("field flag -1", "fit {f}/stand.csv --field-total -1 -o {d}/out", 1, "field"),
        case("no field at all", "fit {d}/s.csv -o {d}/out", 1, "field")
            .file("s.csv", stand_with("")),
        case("too few positions", "fit {d}/s.csv -o {d}/out", 1, "positions")
            .file("s.csv", stand_rows("P1,10,0,0,0,-0.17,0.98,0,20000,50000\n")),
        case("inclination 200", "fit {d}/s.csv -o {d}/out", 1, "inc")
            .file("s.csv", stand_rows("P1,200,0,0,0,-0.17,0.98,0,20000,50000\n")),
        case("azimuth NaN", "fit {d}/s.csv -o {d}/out", 1, "azi")
            .file("s.csv", stand_rows("P1,10,NaN,0,0,-0.17,0.98,0,20000,50000\n")),
        case("position with two references", "fit {d}/s.csv -o {d}/out", 1, "P1")
            .file("s.csv", stand_rows("P1,10,0,0,0,-0.17,0.98,0,20000,50000\nP1,20,0,0,0,-0.17,0.98,0,20000,50000\n")),
        case("empty inc cell", "fit {d}/s.csv -o {d}/out", 1, "inc")
            .file("s.csv", stand_rows("P1,,0,0,0,-0.17,0.98,0,20000,50000\n")),
        case("order 4", "fit {f}/stand.csv --order 4 -o {d}/out", 1, "order 4"),
        case("order 0", "fit {f}/stand.csv --order 0 -o {d}/out", 1, "order 0"),
        case("spec NaN", "fit {f}/stand.csv --spec-inc NaN -o {d}/out", 1, "spec-inc"),
        case("spec negative", "fit {f}/stand.csv --spec-azi -1 -o {d}/out", 1, "spec-azi"),
        case("bad fit time", "fit {f}/stand.csv --fit-time yesterday -o {d}/out", 1, "fit-time"),
        case("probe id too long", "fit {f}/stand.csv --probe-id 'AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA' -o {d}/out", 1, "probe"),
        case("output in a missing folder", "fit {f}/stand.csv -o {d}/no/out.cal", 1, "does not exist"),
        case("plot in a missing folder", "fit {f}/stand.csv -o {d}/new.cal --plot {d}/no/plot.svg", 1, "does not exist"),
        case("header only", "fit {d}/s.csv -o {d}/out", 1, "no data rows")
            .file("s.csv", stand_rows("")),
        case("BOM before comments", "fit {d}/s.csv -o {d}/out", 1, "no data rows")
            .file("s.csv", [b"\xEF\xBB\xBF".as_slice(), &stand_rows("")].concat()),
        case("dip flag -91", "fit {f}/stand.csv --dip -91 -o {d}/out", 1, "dip"),
        case("field flag NaN", "fit {f}/stand.csv --field-total NaN -o {d}/out", 1, "field"),
        case("declination flag 1e6", "fit {f}/stand.csv --declination 1e6 -o {d}/out", 1, "declination"),
        case("contradicting probe ids", "fit {d}/s.csv -o {d}/out", 1, "probe")
            .file("s.csv", [b"# probe = A\n# probe = B\n".as_slice(), &stand_with("# field_total_nt = 53650\n# dip_deg = 57.16\n")].concat()),
        case("line of 100 kB", "fit {d}/s.csv -o {d}/out", 1, "s.csv:4")
            .file("s.csv", stand_rows(&format!("P1,{},0,0,0,-0.17,0.98,0,20000,50000\n", "1".repeat(100_000)))),
        case("field 20 percent off the data", "fit {d}/s.csv -o {d}/out", 1, "dip")
            .file("s.csv", stand_with("# field_total_nt = 53650\n# dip_deg = 58.5\n")),
        case("thermal fit of files without temperatures", "fit {f}/stand.csv {d}/b.csv -o {d}/out", 1, "has no temperature: a thermal fit needs a temp column")
            .file("b.csv", fs::read(fixtures().join("stand.csv")).unwrap()),
        case("thermal fit asked for a plot", "fit {f}/stand.csv --temp-degree 1 --plot {d}/p.svg", 1, "--plot: a fit over temperature plateaus"),
        case("temperature degree without temperatures", "fit {f}/stand.csv --temp-degree 1", 1, "has no temperature: a thermal fit needs a temp column"),
        case("temp missing in one row", "fit {d}/s.csv", 1, "s.csv:5: column 'temp': empty cell")
            .file("s.csv", "# field_total_nt = 53650\n# dip_deg = 57.16\npos,inc,azi,hs,gx,gy,gz,bx,by,bz,temp\nP1,10,0,0,0,-0.17,0.98,0,20000,50000,25\nP1,10,0,0,0,-0.17,0.98,0,20000,50000,\n"),
        // Samples at −4.9, 0 and 4.9 °C of one position must not be split
        // silently into two positions of one name on one plateau.
        case("one position drifting over 9.8 °C", "fit {d}/s.csv", 1, "s.csv:6: column 'temp': position 'P1' (from line 4) has samples at -4.90…4.90 °C")
            .file("s.csv", "# field_total_nt = 53650\n# dip_deg = 57.16\npos,inc,azi,hs,gx,gy,gz,bx,by,bz,temp\nP1,10,0,0,0,-0.17,0.98,0,20000,50000,-4.9\nP1,10,0,0,0,-0.17,0.98,0,20000,50000,0\nP1,10,0,0,0,-0.17,0.98,0,20000,50000,4.9\n"),
        // Temperatures no probe has are refused, not read.
        case("temp below absolute zero", "fit {d}/s.csv", 1, "s.csv:4: column 'temp': temperature -300 °C is not a probe's")
            .file("s.csv", "# field_total_nt = 53650\n# dip_deg = 57.16\npos,inc,azi,hs,gx,gy,gz,bx,by,bz,temp\nP1,10,0,0,0,-0.17,0.98,0,20000,50000,-300\n"),
        case("temp of 1e300", "fit {d}/s.csv", 1, "s.csv:4: column 'temp': temperature 1e300 °C is not a probe's")
            .file("s.csv", "# field_total_nt = 53650\n# dip_deg = 57.16\npos,inc,azi,hs,gx,gy,gz,bx,by,bz,temp\nP1,10,0,0,0,-0.17,0.98,0,20000,50000,1e300\n"),
    ];
    let n = cases.len();
    report("stand CSV", n, run(cases));
}

/// A raw survey log in the thermal fixture's units (g, nT: the thermal truth's
/// sensors read near them), with a `temp` column.
fn thermal_raw(rows: &str) -> Vec<u8> {
    format!("id,gx,gy,gz,bx,by,bz,temp\n{rows}").into_bytes()
}

/// Temperature models: blob version 2 in `survey`, `pack`, `inspect` and the
/// thermal fit's blob.
#[test]
fn temperature_models() {
    let json = fs::read_to_string(fixtures().join("probe-thermal-model.json")).unwrap();
    let no_range = {
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        let mut v = v;
        v.as_object_mut().unwrap().remove("temperature_range");
        serde_json::to_string(&v).unwrap()
    };
    let swapped = {
        let mut v: serde_json::Value = serde_json::from_str(&json).unwrap();
        v["temperature_range"] = serde_json::json!({"min_c": 150.0, "max_c": 0.0});
        serde_json::to_string(&v).unwrap()
    };
    let nan_drift = json.replacen(
        "\"coefficients\": [\n          [\n            ",
        "\"coefficients\": [\n          [\n            1e400, ",
        1,
    );
    assert_ne!(nan_drift, json, "fixture layout changed: fix the case");
    let sign_flip = {
        let mut v: serde_json::Value = serde_json::from_str(&json).unwrap();
        v["accelerometer"]["axes"][0]["coefficients"][1] =
            serde_json::json!([0.5, -16.0, 64.0, 0.0]);
        serde_json::to_string(&v).unwrap()
    };
    let cold_range = {
        let mut v: serde_json::Value = serde_json::from_str(&json).unwrap();
        v["temperature_range"] = serde_json::json!({"min_c": -300.0, "max_c": 150.0});
        serde_json::to_string(&v).unwrap()
    };
    let thermal = fs::read(fixtures().join("probe-thermal.cal")).unwrap();
    let row = "R1,0.1,0.2,0.98,20000,1000,50000";
    let cases = vec![
        case(
            "thermal blob, a row without temp",
            "survey {d}/r.csv --cal {f}/probe-thermal.cal -o {d}/out",
            1,
            "r.csv:3: no temperature for this row",
        )
        .file("r.csv", thermal_raw(&format!("{row},25\n{row},\n"))),
        case(
            "thermal blob, no temp column",
            "survey {f}/survey-raw.csv --cal {f}/probe-thermal.cal -o {d}/out",
            1,
            "is a temperature model (calibrated",
        ),
        case(
            "thermal blob, temp not a number",
            "survey {d}/r.csv --cal {f}/probe-thermal.cal -o {d}/out",
            1,
            "column 'temp'",
        )
        .file("r.csv", thermal_raw(&format!("{row},hot\n"))),
        case(
            "thermal blob, temp NaN",
            "survey {d}/r.csv --cal {f}/probe-thermal.cal -o {d}/out",
            1,
            "column 'temp'",
        )
        .file("r.csv", thermal_raw(&format!("{row},NaN\n"))),
        case(
            "--temp NaN",
            "survey {d}/r.csv --cal {f}/probe-thermal.cal --temp NaN -o {d}/out",
            1,
            "--temp NaN",
        )
        .file("r.csv", thermal_raw(&format!("{row},25\n"))),
        case(
            "--temp below absolute zero",
            "survey {d}/r.csv --cal {f}/probe-thermal.cal --temp -300 -o {d}/out",
            1,
            "above absolute zero",
        )
        .file("r.csv", thermal_raw(&format!("{row},25\n"))),
        case(
            "--temp with a single-temperature blob",
            "survey {f}/survey-raw.csv --cal {f}/probe.cal --temp 40 -o {d}/out",
            1,
            "single-temperature calibration",
        ),
        case(
            "--temp without a blob",
            "survey {f}/survey-raw.csv --temp 40 -o {d}/out",
            1,
            "--temp needs --cal",
        ),
        case(
            "--temp over a file's own temp column",
            "survey {d}/r.csv --cal {f}/probe-thermal.cal --temp 40 -o {d}/out",
            1,
            "has a 'temp' column; --temp is for a file without one",
        )
        .file("r.csv", thermal_raw(&format!("{row},25\n"))),
        case(
            "--plateau-gap NaN",
            "fit {f}/stand.csv --plateau-gap NaN -o {d}/out",
            1,
            "--plateau-gap",
        ),
        case(
            "--plateau-gap 0",
            "fit {f}/stand.csv --plateau-gap 0 -o {d}/out",
            1,
            "--plateau-gap",
        ),
        case(
            "a scale that changes sign inside the range",
            "pack {d}/t.json -o {d}/out",
            1,
            "axes.x",
        )
        .file("t.json", sign_flip.clone()),
        case(
            "a calibrated range below absolute zero",
            "pack {d}/t.json -o {d}/out",
            1,
            "implausible",
        )
        .file("t.json", cold_range.clone()),
        case(
            "pack: drifts without temperature_range",
            "pack {d}/t.json -o {d}/out",
            1,
            "need a \"temperature_range\"",
        )
        .file("t.json", no_range),
        case(
            "pack: reversed temperature range",
            "pack {d}/t.json -o {d}/out",
            1,
            "temperature_range",
        )
        .file("t.json", swapped),
        case(
            "pack: drift term out of range",
            "pack {d}/t.json -o {d}/out",
            1,
            "t.json",
        )
        .file("t.json", nan_drift),
        case(
            "inspect: truncated thermal blob",
            "inspect {d}/t.cal",
            1,
            "truncated",
        )
        .file("t.cal", thermal[..thermal.len() - 40].to_vec()),
        case(
            "upload of a truncated thermal blob refused before sending",
            "probe --port {d}/none upload {d}/t.cal",
            1,
            "t.cal",
        )
        .file("t.cal", thermal[..thermal.len() - 40].to_vec()),
        case(
            "thermal fit that misses the spec writes no blob",
            "fit {d}/s.csv --spec-inc 0.00001 -o {d}/out",
            1,
            "misses the spec",
        )
        .file("s.csv", thermal_stand()),
        case(
            "thermal fit asked for a plot",
            "fit {d}/s.csv --plot {d}/out",
            1,
            "--plot: a fit over temperature plateaus",
        )
        .file("s.csv", thermal_stand()),
    ];
    let n = cases.len();
    report("temperature models", n, run(cases));
}

/// A small two-plateau stand run made by `mwd-calib simulate` from the thermal truth.
fn thermal_stand() -> Vec<u8> {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.csv");
    let st = std::process::Command::new(binary("mwd-calib"))
        .args(["simulate", "--truth"])
        .arg(fixtures().join("thermal-truth.toml"))
        .args(["--temps", "20,80", "--samples", "2", "-o"])
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success());
    fs::read(out).unwrap()
}

fn blob() -> Vec<u8> {
    fs::read(fixtures().join("probe.cal")).unwrap()
}

/// The fixture blob with `f` applied and its CRC recomputed (a deliberate edit,
/// which the CRC cannot catch).
fn edited_blob(f: impl Fn(&mut Vec<u8>)) -> Vec<u8> {
    let mut b = blob();
    b.truncate(b.len() - 4);
    f(&mut b);
    let crc = mwd_core::crc32::Crc32::checksum(&b);
    b.extend_from_slice(&crc.to_le_bytes());
    b
}

/// The offset of the first `f64` equal to `v` in `b`.
fn f64_at(b: &[u8], v: f64) -> usize {
    b.windows(8).position(|w| w == v.to_le_bytes()).unwrap()
}

#[test]
fn blobs_and_json() {
    let good = blob();
    let json = fs::read_to_string(fixtures().join("probe-model.json")).unwrap();
    let huge_angle = json.replace("\"alpha_deg\": 0.35", "\"alpha_deg\": 1000000.0");
    assert_ne!(huge_angle, json, "fixture changed: fix the case");
    let huge_scale = json.replacen("\"full_scale\": 8388608.0", "\"full_scale\": 1e300", 1);
    let angle_blob = edited_blob(|b| {
        let i = f64_at(b, 0.35);
        b[i..i + 8].copy_from_slice(&1.0e6_f64.to_le_bytes());
    });
    let scale_blob = edited_blob(|b| {
        let i = f64_at(b, 8_388_608.0);
        b[i..i + 8].copy_from_slice(&1.0e300_f64.to_le_bytes());
    });
    let mut flipped = good.clone();
    flipped[20] ^= 0x40;
    let cases = vec![
        case("truncated", "inspect {d}/p.cal", 1, "p.cal")
            .file("p.cal", good[..good.len() - 9].to_vec()),
        case("empty", "inspect {d}/p.cal", 1, "p.cal").file("p.cal", ""),
        case("bad magic", "inspect {d}/p.cal", 1, "magic")
            .file("p.cal", [b"XXXX".as_slice(), &good[4..]].concat()),
        case("bad CRC", "inspect {d}/p.cal", 1, "CRC").file("p.cal", flipped.clone()),
        case("trailing bytes", "inspect {d}/p.cal", 1, "p.cal")
            .file("p.cal", [good.as_slice(), b"xx"].concat()),
        case("oversized", "inspect {d}/p.cal", 1, "p.cal").file("p.cal", vec![0u8; 100_000]),
        case("angle of 1e6 degrees", "inspect {d}/p.cal", 1, "alpha")
            .file("p.cal", angle_blob.clone()),
        case("full scale 1e300", "inspect {d}/p.cal", 1, "full_scale")
            .file("p.cal", scale_blob.clone()),
        case(
            "survey with a 1e6-degree blob",
            "survey {f}/survey-raw.csv --cal {d}/p.cal -o {d}/out",
            1,
            "alpha",
        )
        .file("p.cal", angle_blob),
        case(
            "survey with a bad-CRC blob",
            "survey {f}/survey-raw.csv --cal {d}/p.cal -o {d}/out",
            1,
            "CRC",
        )
        .file("p.cal", flipped),
        case(
            "pack a 1e6-degree angle",
            "pack {d}/c.json -o {d}/out",
            1,
            "alpha",
        )
        .file("c.json", huge_angle),
        case(
            "pack full scale 1e300",
            "pack {d}/c.json -o {d}/out",
            1,
            "full_scale",
        )
        .file("c.json", huge_scale),
        case(
            "pack malformed JSON",
            "pack {d}/c.json -o {d}/out",
            1,
            "c.json",
        )
        .file("c.json", "{\"probe_id\": "),
        case(
            "pack a missing field",
            "pack {d}/c.json -o {d}/out",
            1,
            "magnetometer",
        )
        .file(
            "c.json",
            json.replace("\"magnetometer\"", "\"magnetometerX\""),
        ),
        case("pack NaN", "pack {d}/c.json -o {d}/out", 1, "c.json")
            .file("c.json", json.replacen("2.5", "NaN", 1)),
        case(
            "pack a 20 MB file",
            "pack {d}/c.json -o {d}/out",
            1,
            "c.json",
        )
        .file("c.json", format!("{json}{}", " ".repeat(20_000_000))),
        case(
            "pack into a missing folder",
            "pack {f}/probe-model.json -o {d}/no/p.cal",
            1,
            "does not exist",
        ),
        case("pack w_xy 0.5", "pack {d}/c.json -o {d}/out", 1, "w_xy").file(
            "c.json",
            json.replacen("\"w_xy\": 0.0021", "\"w_xy\": 0.5", 1),
        ),
        case(
            "pack a negative scale c1",
            "pack {d}/c.json -o {d}/out",
            1,
            "c1",
        )
        .file("c.json", json.replacen("2.5,", "-2.5,", 1)),
        case(
            "pack a bias of 1e6 scales",
            "pack {d}/c.json -o {d}/out",
            1,
            "c0",
        )
        .file("c.json", json.replacen("0.012,", "2500000.0,", 1)),
        case(
            "pack full scale 1e-300",
            "pack {d}/c.json -o {d}/out",
            1,
            "full_scale",
        )
        .file(
            "c.json",
            json.replacen("\"full_scale\": 8388608.0", "\"full_scale\": 1e-300", 1),
        ),
        case("inspect a 100 MB file", "inspect {d}/p.cal", 1, "p.cal").sparse("p.cal", 100_000_000),
        case(
            "pack a 100 MB file",
            "pack {d}/c.json -o {d}/out",
            1,
            "c.json",
        )
        .sparse("c.json", 100_000_000),
        case(
            "survey --cal a 100 MB file",
            "survey {f}/survey-raw.csv --cal {d}/p.cal -o {d}/out",
            1,
            "p.cal",
        )
        .sparse("p.cal", 100_000_000),
        case(
            "inspect a missing blob",
            "inspect {d}/nope.cal",
            1,
            "nope.cal",
        ),
        case("inspect a directory", "inspect {d}", 1, "directory"),
        case(
            "pack into a directory",
            "pack {f}/probe-model.json -o {d}",
            1,
            "is a directory",
        ),
    ];
    let n = cases.len();
    report("blobs and JSON", n, run(cases));
}

#[test]
fn filters() {
    let cases = vec![
        case(
            "kaiser beta that overflows",
            "filter design --taps 101 --cutoff 1 --window kaiser --beta 1000",
            1,
            "beta",
        ),
        case("zero taps", "filter design --taps 0 --cutoff 1", 1, "taps"),
        case(
            "even taps",
            "filter design --taps 100 --cutoff 1",
            1,
            "taps",
        ),
        case(
            "cutoff at Nyquist",
            "filter design --taps 101 --cutoff 10",
            1,
            "cutoff",
        ),
        case(
            "cutoff negative",
            "filter design --taps 101 --cutoff -1",
            1,
            "cutoff",
        ),
        case("negative n", "filter design --f0 0.5 --n -2", 1, "n must"),
        case("f0 zero", "filter design --f0 0", 1, "f0"),
        case(
            "unknown window",
            "filter design --taps 101 --cutoff 1 --window triangle",
            1,
            "unknown window 'triangle'",
        ),
        case(
            "attenuation 1e9",
            "filter design --f0 0.5 --window kaiser --attenuation 1e9",
            1,
            "attenuation",
        ),
        case(
            "fs NaN",
            "filter design --taps 101 --cutoff 1 --fs NaN",
            1,
            "sample rate",
        ),
        case(
            "apply: leading NaN row",
            "filter apply {d}/in.csv -o {d}/out --taps 11 --cutoff 1",
            1,
            "in.csv:2",
        )
        .file("in.csv", raw("NaN,0,1,0,0,1\n0,0,1,0,0,1\n")),
        case(
            "apply: missing column",
            "filter apply {d}/in.csv -o {d}/out --taps 11 --cutoff 1 --columns gx,qq",
            1,
            "qq",
        )
        .file("in.csv", raw(ROW)),
        case(
            "apply: negative max step",
            "filter apply {d}/in.csv -o {d}/out --taps 11 --cutoff 1 --max-step -1",
            1,
            "max-step",
        )
        .file("in.csv", raw(ROW)),
        case(
            "negative beta",
            "filter design --taps 101 --cutoff 1 --window kaiser --beta -1",
            1,
            "beta",
        ),
        case(
            "NaN beta",
            "filter design --taps 101 --cutoff 1 --window kaiser --beta NaN",
            1,
            "beta",
        ),
        case(
            "taps CSV in a missing folder",
            "filter design --taps 11 --cutoff 1 --taps-csv {d}/no/t.csv",
            1,
            "does not exist",
        ),
        case(
            "plot in a missing folder",
            "filter design --taps 11 --cutoff 1 --plot {d}/no/p.svg",
            1,
            "does not exist",
        ),
        case(
            "apply: output in a missing folder",
            "filter apply {d}/in.csv -o {d}/no/o.csv --taps 11 --cutoff 1",
            1,
            "does not exist",
        )
        .file("in.csv", raw(ROW)),
        case(
            "apply: NaN max step",
            "filter apply {d}/in.csv -o {d}/out --taps 11 --cutoff 1 --max-step-g NaN",
            1,
            "max-step-g",
        )
        .file("in.csv", raw(ROW)),
        case("negative Ct", "filter design --f0 0.5 --ct -1", 1, "Ct"),
        case(
            "negative sample rate",
            "filter design --taps 11 --cutoff 1 --fs -20",
            1,
            "sample rate",
        ),
        case(
            "tiny transition, huge order",
            "filter design --f0 0.5 --ct 1e-12",
            1,
            "taps",
        ),
        case(
            "apply: a column named twice",
            "filter apply {d}/in.csv -o {d}/out --taps 11 --cutoff 1 --columns gx,gx",
            1,
            "--columns names 'gx' twice",
        )
        .file("in.csv", raw(ROW)),
        case(
            "attenuation the taps do not reach",
            "filter design --f0 0.5 --attenuation 52",
            1,
            "the designed taps reach 50.59 dB",
        ),
        case(
            "attenuation with no stopband",
            "filter design --taps 3 --cutoff 1 --attenuation 50",
            1,
            "no stopband below Nyquist",
        ),
    ];
    let n = cases.len();
    report("filters", n, run(cases));
}

#[test]
fn simulate() {
    let truth = fs::read_to_string(fixtures().join("table1-truth.toml")).unwrap();
    let cases = vec![
        case(
            "a billion samples",
            "simulate --truth {f}/table1-truth.toml --samples 1000000000 -o {d}/out",
            1,
            "samples",
        ),
        case(
            "NaN noise",
            "simulate --truth {f}/table1-truth.toml --accel-noise NaN -o {d}/out",
            1,
            "accelerometer noise",
        ),
        case(
            "negative noise",
            "simulate --truth {f}/table1-truth.toml --mag-noise -1 -o {d}/out",
            1,
            "mag-noise",
        ),
        case(
            "unknown design",
            "simulate --truth {f}/table1-truth.toml --design nope -o {d}/out",
            1,
            "nope",
        ),
        case(
            "truth with NaN",
            "simulate --truth {d}/t.toml -o {d}/out",
            1,
            "t.toml",
        )
        .file("t.toml", truth.replacen("1.0077814787382877", "nan", 1)),
        case(
            "truth that cannot be sensed",
            "simulate --truth {d}/t.toml -o {d}/out",
            1,
            "t.toml",
        )
        .file("t.toml", truth.replacen("1.0077814787382877", "0.0", 1)),
        case(
            "truth malformed",
            "simulate --truth {d}/t.toml -o {d}/out",
            1,
            "t.toml",
        )
        .file("t.toml", "[field"),
        case(
            "output in a missing folder",
            "simulate --truth {f}/table1-truth.toml -o {d}/no/s.csv",
            1,
            "does not exist",
        ),
        case(
            "negative dial noise",
            "simulate --truth {f}/table1-truth.toml --dial-noise -1 -o {d}/out",
            1,
            "dial-noise",
        ),
        case(
            "zero samples",
            "simulate --truth {f}/table1-truth.toml --samples 0 -o {d}/out",
            1,
            "samples",
        ),
        case(
            "truth of 100 MB",
            "simulate --truth {d}/t.toml -o {d}/out",
            1,
            "t.toml",
        )
        .sparse("t.toml", 100_000_000),
        case(
            "design name with a comma",
            "simulate --truth {f}/table1-truth.toml --design {d}/d.csv -o {d}/out",
            1,
            "d.csv:2",
        )
        .file("d.csv", "pos,inc,azi,hs\n\"a,b\",10,10,10\nB,30,30,30\n"),
        case(
            "design names clash",
            "simulate --truth {f}/table1-truth.toml --design {d}/d.csv -o {d}/out",
            1,
            "position 'P02' is named twice",
        )
        .file("d.csv", "pos,inc,azi,hs\nP02,10,10,10\n,30,30,30\n"),
        case(
            "design name repeated",
            "simulate --truth {f}/table1-truth.toml --design {d}/d.csv -o {d}/out",
            1,
            "position 'A' is named twice",
        )
        .file("d.csv", "pos,inc,azi,hs\nA,10,10,10\nA,20,20,20\n"),
        case(
            "--temps with NaN",
            "simulate --truth {f}/thermal-truth.toml --temps 0,NaN -o {d}/out",
            1,
            "--temps: NaN",
        ),
        case(
            "--temps, too many rows",
            "simulate --truth {f}/thermal-truth.toml --temps 0,50 --samples 1000000 -o {d}/out",
            1,
            "more than 10000000",
        ),
        case(
            "--temps with NaN noise",
            "simulate --truth {f}/thermal-truth.toml --temps 0,50 --accel-noise NaN -o {d}/out",
            1,
            "accel-noise",
        ),
        case(
            "--temps, negative jitter",
            "simulate --truth {f}/thermal-truth.toml --temps 0,50 --temp-jitter -1 -o {d}/out",
            1,
            "--temp-jitter",
        ),
        case(
            "--temps into a missing folder",
            "simulate --truth {f}/thermal-truth.toml --temps 0,50 -o {d}/no/s.csv",
            1,
            "does not exist",
        ),
        case(
            "--temps, a 100 MB truth",
            "simulate --truth {d}/t.toml --temps 0,50 -o {d}/out",
            1,
            "too large",
        )
        .sparse("t.toml", 100_000_000),
        case(
            "simulate-well --stations 0",
            "simulate-well --stations 0 -o {d}/out",
            1,
            "--stations must be within 1…100000, got 0",
        ),
        case(
            "simulate-well, a hundred million stations",
            "simulate-well --stations 100000000 -o {d}/out",
            1,
            "--stations must be within",
        ),
        case(
            "simulate-well into a missing folder",
            "simulate-well -o {d}/no/w.csv",
            1,
            "does not exist",
        ),
        case(
            "simulate-well, truth into a missing folder",
            "simulate-well -o {d}/out --truth {d}/no/t.json",
            1,
            "does not exist",
        ),
        case(
            "simulate-well onto a directory",
            "simulate-well -o {d}",
            1,
            "is a directory",
        ),
    ];
    let n = cases.len();
    report("simulate", n, run(cases));
}

/// The bundled rotation-table profile with `from` replaced by `to`.
fn profile_with(from: &str, to: &str) -> Vec<u8> {
    let text = fs::read_to_string(fixtures().join("profiles/rotation-table.toml")).unwrap();
    assert!(text.contains(from), "{from}");
    text.replacen(from, to, 1).into_bytes()
}

#[test]
fn profiles() {
    let fit = "fit {f}/profile-stand.csv --profile {d}/p.toml -o {d}/out";
    let cases = vec![
        case("two tool axes on one sensor axis", fit, 1, "p.toml: field 'accelerometer.tool_z': sensor axis Y is also tool_x")
            .file("p.toml", profile_with("tool_z = \"-X\"", "tool_z = \"Y\"")),
        case("not an axis", fit, 1, "field 'magnetometer.tool_y': 'W' is not a sensor axis")
            .file("p.toml", profile_with("tool_y = \"-X\"", "tool_y = \"W\"")),
        case("unknown unit", fit, 1, "unknown variant `furlongs`")
            .file("p.toml", profile_with("unit = \"uT\"", "unit = \"furlongs\"")),
        case("an accelerometer in nT", fit, 1, "unknown variant `nT`")
            .file("p.toml", profile_with("unit = \"counts\"", "unit = \"nT\"")),
        case("unknown key", fit, 1, "unknown field `tool_w`")
            .file("p.toml", profile_with("[magnetometer]", "[magnetometer]\ntool_w = \"X\"")),
        case("unknown table", fit, 1, "unknown field `gyro`")
            .file("p.toml", profile_with("[temperature]", "[gyro]\nunit = \"dph\"\n\n[temperature]")),
        case("NaN offset", fit, 1, "field 'accelerometer.offset': NaN is not a finite number")
            .file("p.toml", profile_with("offset = 32768", "offset = nan")),
        case("infinite toolface zero", fit, 1, "field 'angles.toolface_zero': inf is not a finite number")
            .file("p.toml", profile_with("toolface_zero = 90.0", "toolface_zero = inf")),
        case("zero per_unit", fit, 1, "field 'accelerometer.per_unit': 0 counts per g")
            .file("p.toml", profile_with("per_unit = 8100", "per_unit = 0")),
        case("counts without per_unit", fit, 1, "field 'accelerometer.per_unit': unit \"counts\" needs per_unit")
            .file("p.toml", profile_with("per_unit = 8100", "")),
        case("offset on a unit that is not counts", fit, 1, "field 'magnetometer.offset'")
            .file("p.toml", profile_with("unit = \"uT\"", "unit = \"uT\"\noffset = 3")),
        case("one column for two channels", fit, 1, "field 'columns.gy': column 'accx' is also columns.gx")
            .file("p.toml", profile_with("gy = \"AccY\"", "gy = \"AccX\"")),
        case("stand column missing", fit, 1, "missing column accw")
            .file("p.toml", profile_with("gz = \"AccZ\"", "gz = \"AccW\"")),
        case("stand column missing names the profile and the file", fit, 1, "profile-stand.csv:5: missing column accw (header has: station,")
            .file("p.toml", profile_with("gz = \"AccZ\"", "gz = \"AccW\"")),
        case("stand column missing names the profile", fit, 1, "(the columns are named by profile ")
            .file("p.toml", profile_with("gz = \"AccZ\"", "gz = \"AccW\"")),
        case("survey column missing names the profile and the file", "survey {f}/profile-holdout.csv --profile {d}/p.toml -o {d}/out", 1, "profile-holdout.csv:2: missing column magq")
            .file("p.toml", profile_with("bz = \"MagZ\"", "bz = \"MagQ\"")),
        case("elevation beyond 90", "fit {d}/s.csv --profile {f}/profiles/rotation-table.toml -o {d}/out", 1, "s.csv:2: column 'elev': elevation 120 is outside")
            .file("s.csv", "Station,Elev,Azim,Roll,AccX,AccY,AccZ,MagX,MagY,MagZ\nP1,120,0,0,1,2,3,4,5,6\n"),
        case("profile of 100 MB", fit, 1, "too large: more than 65536 bytes").sparse("p.toml", 100_000_000),
        case("profile not UTF-8", fit, 1, "not valid UTF-8").file("p.toml", b"\xff\xfe[columns]\n".to_vec()),
        case("profile missing", "fit {f}/profile-stand.csv --profile {d}/none.toml -o {d}/out", 1, "none.toml: cannot read the profile"),
        case("one stand file twice with a profile", "fit {f}/profile-stand.csv {f}/profile-stand.csv --profile {f}/profiles/rotation-table.toml -o {d}/out", 1, "profile-stand.csv: the same file as"),
        case("profile is an endless input", fit, 1, "p.toml: cannot read the profile").device("p.toml"),
    ];
    let n = cases.len();
    report("profiles", n, run(cases));
}

/// The bundled index-and-counts rig profile with `from` replaced by `to`.
fn rig_profile_with(from: &str, to: &str) -> Vec<u8> {
    let text = fs::read_to_string(fixtures().join("profiles/rig-index-counts.toml")).unwrap();
    assert!(text.contains(from), "{from}");
    text.replacen(from, to, 1).into_bytes()
}

#[test]
fn rig_profiles() {
    let fit = "fit {f}/rig-plateau-m5.xlsx {f}/rig-plateau-28.xlsx {f}/rig-plateau-60.xlsx --schedule {f}/rig-schedule.csv --profile {d}/p.toml -o {d}/out";
    let cases = vec![
        case("an inclination sign of 2", fit, 1, "p.toml: field 'angles.inclination_sign': 2: a sign is 1 or -1")
            .file("p.toml", rig_profile_with("inclination_sign = 1", "inclination_sign = 2")),
        case("an infinite inclination offset", fit, 1, "field 'angles.inclination_offset': inf is not a finite number")
            .file("p.toml", rig_profile_with("inclination_offset = 90", "inclination_offset = inf")),
        case("elevation and an inclination offset", fit, 1, "field 'angles.inclination_offset': angles.inclination says the same thing another way")
            .file("p.toml", rig_profile_with("inclination_offset = 90", "inclination_offset = 90\ninclination = \"elevation\"")),
        case("a toolface sign of 0", fit, 1, "field 'angles.toolface_sign': 0: a sign is 1 or -1")
            .file("p.toml", rig_profile_with("toolface_sign = 1", "toolface_sign = 0")),
        case("toolface zero and offset", fit, 1, "field 'angles.toolface_offset': angles.toolface_zero says the same thing")
            .file("p.toml", rig_profile_with("toolface_offset = 0", "toolface_offset = 0\ntoolface_zero = 5")),
        case("a converted inclination beyond 180", fit, 1, "rig-schedule.csv:2: column 'inc': inclination -80 (by the profile's inclination_offset and inclination_sign, 190) is outside 0…180°")
            .file("p.toml", rig_profile_with("inclination_offset = 90", "inclination_offset = 270")),
        case("a rate of 0 Hz", fit, 1, "field 'time.rate_hz': 0 must be a positive finite number")
            .file("p.toml", rig_profile_with("rate_hz = 10", "rate_hz = 0")),
        case("a rate and a unit", fit, 1, "field 'time.rate_hz': a time column has a unit or is a sample index")
            .file("p.toml", rig_profile_with("rate_hz = 10", "rate_hz = 10\nunit = \"s\"")),
        case("a NaN origin", fit, 1, "field 'time.origin': NaN is not a finite number")
            .file("p.toml", rig_profile_with("origin = 0", "origin = nan")),
        case("temperature counts without a scale", fit, 1, "field 'temperature.per_degree': unit \"counts\" needs per_degree")
            .file("p.toml", rig_profile_with("per_degree = 10", "")),
        case("temperature counts per degree 0", fit, 1, "field 'temperature.per_degree': 0 counts per °C")
            .file("p.toml", rig_profile_with("per_degree = 10", "per_degree = 0")),
        case("a temperature table going back", fit, 1, "field 'temperature.table': points 1 and 2: counts must increase")
            .file("p.toml", rig_profile_with("offset = 1542\nper_degree = 10", "table = [[2000, 40], [1000, 0]]")),
        case("a temperature table of one point", fit, 1, "field 'temperature.table': 1 point(s)")
            .file("p.toml", rig_profile_with("offset = 1542\nper_degree = 10", "table = [[2000, 40]]")),
        case("temperature counts read as °C", fit, 1, "column E 'tempcounts'): temperature 14")
            .file("p.toml", rig_profile_with("unit = \"counts\"\noffset = 1542\nper_degree = 10", "unit = \"C\"")),
        case("a temperature column the log lacks", fit, 1, "missing column tempc (header has: sample,accx,accy,accz,tempcounts)")
            .file("p.toml", rig_profile_with("temp = \"TempCounts\"", "temp = \"TempC\"")),
        case("a log sheet without the index column", fit, 1, "missing column index (header has: sample,accx,accy,accz,tempcounts); read sheet 'Log', expected columns index,accx,accy,accz")
            .file("p.toml", rig_profile_with("column = \"Sample\"", "column = \"Index\"")),
        case("the first sheet lacks the columns", "fit {d}/two.xlsx --schedule {f}/rig-schedule.csv --profile {d}/p.toml -o {d}/out", 1, "read sheet 'Notes' (the first of 'Notes', 'Log': choose another with --sheet or the profile's sheet key)")
            .file("p.toml", rig_profile_with("sheet = \"Log\"", ""))
            .file("two.xlsx", two_sheet_workbook()),
        case("two schedules for three logs", "fit {f}/rig-plateau-m5.xlsx {f}/rig-plateau-28.xlsx {f}/rig-plateau-60.xlsx --schedule {f}/rig-schedule.csv --schedule {f}/rig-schedule.csv --profile {f}/profiles/rig-index-counts.toml -o {d}/out", 1, "--schedule: 2 schedules for 3 logs"),
        case("a plateau log twice", "fit {f}/rig-plateau-m5.xlsx {f}/rig-plateau-m5.xlsx --schedule {f}/rig-schedule.csv --profile {f}/profiles/rig-index-counts.toml -o {d}/out", 1, "rig-plateau-m5.xlsx: the same file as"),
        case("survey: a window of 0 s", "survey {f}/rig-control-28.xlsx --schedule {f}/rig-control-schedule.csv --profile {f}/profiles/rig-index-counts.toml -o {d}/out --window 0", 1, "--window"),
        case("survey: a window without a schedule", "survey {f}/rig-control-28.xlsx --window 4 --profile {f}/profiles/rig-index-counts.toml", 2, "--schedule"),
        case("survey: a sheet of a CSV file", "survey {f}/survey-raw.csv --sheet Log", 1, "--sheet: "),
        case("survey: a schedule window past the log", "survey {f}/rig-control-28.xlsx --schedule {f}/rig-schedule.csv --profile {f}/profiles/rig-index-counts.toml -o {d}/out", 1, "rig-schedule.csv:12: position 'P11'"),
    ];
    let n = cases.len();
    report("rig profiles", n, run(cases));
}

/// A workbook whose first sheet is notes and whose second is the rig's log.
fn two_sheet_workbook() -> Vec<u8> {
    use std::io::Write as _;
    let sheet = |rows: &str| {
        format!(
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?><worksheet xmlns=\"http://schemas.openxmlformats.org/spreadsheetml/2006/main\"><sheetData>{rows}</sheetData></worksheet>"
        )
    };
    let text = |r: &str, v: &str| format!("<c r=\"{r}\" t=\"inlineStr\"><is><t>{v}</t></is></c>");
    let mut log = format!(
        "<row r=\"1\">{}{}{}{}{}</row>",
        text("A1", "Sample"),
        text("B1", "AccX"),
        text("C1", "AccY"),
        text("D1", "AccZ"),
        text("E1", "TempCounts")
    );
    log.push_str("<row r=\"2\"><c r=\"A2\"><v>0</v></c><c r=\"B2\"><v>32768</v></c><c r=\"C2\"><v>32790</v></c><c r=\"D2\"><v>40841</v></c><c r=\"E2\"><v>1822</v></c></row>");
    let members = [
        ("[Content_Types].xml", "<?xml version=\"1.0\" encoding=\"UTF-8\"?><Types xmlns=\"http://schemas.openxmlformats.org/package/2006/content-types\"><Default Extension=\"rels\" ContentType=\"application/vnd.openxmlformats-package.relationships+xml\"/><Default Extension=\"xml\" ContentType=\"application/xml\"/><Override PartName=\"/xl/workbook.xml\" ContentType=\"application/vnd.openxmlformats-officedocument.spreadsheetml.sheet.main+xml\"/><Override PartName=\"/xl/worksheets/sheet1.xml\" ContentType=\"application/vnd.openxmlformats-officedocument.spreadsheetml.worksheet+xml\"/><Override PartName=\"/xl/worksheets/sheet2.xml\" ContentType=\"application/vnd.openxmlformats-officedocument.spreadsheetml.worksheet+xml\"/></Types>".to_string()),
        ("_rels/.rels", "<?xml version=\"1.0\" encoding=\"UTF-8\"?><Relationships xmlns=\"http://schemas.openxmlformats.org/package/2006/relationships\"><Relationship Id=\"rId1\" Type=\"http://schemas.openxmlformats.org/officeDocument/2006/relationships/officeDocument\" Target=\"xl/workbook.xml\"/></Relationships>".to_string()),
        ("xl/workbook.xml", "<?xml version=\"1.0\" encoding=\"UTF-8\"?><workbook xmlns=\"http://schemas.openxmlformats.org/spreadsheetml/2006/main\" xmlns:r=\"http://schemas.openxmlformats.org/officeDocument/2006/relationships\"><sheets><sheet name=\"Notes\" sheetId=\"1\" r:id=\"rId1\"/><sheet name=\"Log\" sheetId=\"2\" r:id=\"rId2\"/></sheets></workbook>".to_string()),
        ("xl/_rels/workbook.xml.rels", "<?xml version=\"1.0\" encoding=\"UTF-8\"?><Relationships xmlns=\"http://schemas.openxmlformats.org/package/2006/relationships\"><Relationship Id=\"rId1\" Type=\"http://schemas.openxmlformats.org/officeDocument/2006/relationships/worksheet\" Target=\"worksheets/sheet1.xml\"/><Relationship Id=\"rId2\" Type=\"http://schemas.openxmlformats.org/officeDocument/2006/relationships/worksheet\" Target=\"worksheets/sheet2.xml\"/></Relationships>".to_string()),
        ("xl/worksheets/sheet1.xml", sheet(&format!("<row r=\"1\">{}</row>", text("A1", "pk")))),
        ("xl/worksheets/sheet2.xml", sheet(&log)),
    ];
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    for (name, body) in members {
        zip.start_file(
            name,
            zip::write::SimpleFileOptions::default()
                .compression_method(zip::CompressionMethod::Stored),
        )
        .unwrap();
        zip.write_all(body.as_bytes()).unwrap();
    }
    zip.finish().unwrap().into_inner()
}

#[test]
fn endless_inputs() {
    // A FIFO fed without end by a writer thread: every reader must stop at its
    // bound, not at the end of the input (there is none), and say which bound.
    let cases: &[(&str, &str)] = &[
        ("inspect {z}", "z: too large: more than 1024 bytes"),
        ("pack {z} -o {d}/out", "z: too large: more than 65536 bytes"),
        ("survey {z} -o {d}/out", "z:1: line longer than 65536 bytes"),
        (
            "survey {f}/survey-raw.csv --cal {z} -o {d}/out",
            "z: too large: more than 1024 bytes",
        ),
        ("fit {z} -o {d}/out", "z:1: line longer than 65536 bytes"),
        (
            "filter apply {z} -o {d}/out --taps 11 --cutoff 1",
            "z:1: line longer than 65536 bytes",
        ),
        (
            "simulate --truth {z} -o {d}/out",
            "z: cannot read: too large: more than 1048576 bytes",
        ),
        (
            "simulate --truth {f}/table1-truth.toml --design {z} -o {d}/out",
            "z:1: line longer than 65536 bytes",
        ),
    ];
    let mut failures = vec![];
    let mut ran = 0;
    for (args, says) in cases {
        let d = tempfile::tempdir().unwrap();
        fs::write(d.path().join("out"), b"sentinel").unwrap();
        let z = d.path().join("z");
        assert!(Command::new("mkfifo").arg(&z).status().unwrap().success());
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let writer = {
            let (z, stop) = (z.clone(), stop.clone());
            std::thread::spawn(move || feed_endlessly(&z, &stop))
        };
        let argv: Vec<String> = shell_words(args)
            .into_iter()
            .map(|a| {
                a.replace("{z}", &z.display().to_string())
                    .replace("{d}", &d.path().display().to_string())
                    .replace("{f}", &fixtures().display().to_string())
            })
            .collect();
        let out = run_binary_with_timeout("mwd-calib", &argv, Duration::from_secs(60));
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        let fed = writer.join().unwrap();
        ran += 1;
        let Some(out) = out else {
            failures.push(format!("{args}: did not stop within 60 s"));
            continue;
        };
        let err = String::from_utf8_lossy(&out.stderr);
        let mut why = vec![];
        if out.status.code() != Some(1) {
            why.push(format!("exit {:?}", out.status.code()));
        }
        if !err.contains(says) {
            why.push(format!("stderr lacks {says:?}"));
        }
        if fed == 0 {
            why.push("the FIFO was never read".into());
        }
        if fs::read(d.path().join("out")).unwrap() != b"sentinel" {
            why.push("the output was changed".into());
        }
        if listing(d.path()).len() != 2 {
            why.push("left files behind".into());
        }
        if !why.is_empty() {
            failures.push(format!("{args}: {} [{}]", why.join("; "), err.trim()));
        }
    }
    assert_eq!(ran, cases.len(), "every endless-input case ran");
    report("endless inputs", ran, failures);
}

/// Writes `0` characters into the FIFO `z` until its reader goes away or `stop`;
/// returns how many bytes went in. Opened without blocking, so a command that
/// never opens `z` does not leave the thread waiting.
fn feed_endlessly(z: &Path, stop: &std::sync::atomic::AtomicBool) -> u64 {
    use std::io::Write as _;
    use std::os::unix::fs::OpenOptionsExt;
    const O_NONBLOCK: i32 = 0o4000;
    let mut f = loop {
        if stop.load(std::sync::atomic::Ordering::Relaxed) {
            return 0;
        }
        match fs::OpenOptions::new()
            .write(true)
            .custom_flags(O_NONBLOCK)
            .open(z)
        {
            Ok(f) => break f,
            Err(_) => std::thread::sleep(Duration::from_millis(2)),
        }
    };
    let chunk = [b'0'; 8192];
    let mut fed = 0u64;
    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
        match f.write(&chunk) {
            Ok(n) => fed += n as u64,
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(1))
            }
            Err(_) => break,
        }
    }
    fed
}

#[test]
fn probe() {
    // A pseudo-terminal with nothing on the other end: every case must be
    // refused before the tool talks to the probe (it would time out otherwise).
    use serialport::SerialPort as _;
    let (_master, slave) = serialport::TTYPort::pair().expect("a PTY pair");
    let port = slave.name().expect("the PTY's name");
    let cases = vec![
        case("capture --dip 95", "probe --port {p} --timeout-ms 200 --attempts 1 capture --auto-stand --field-total 53650 --dip 95 -o {d}/s.csv", 1, "dip"),
        case("capture --dip -91", "probe --port {p} --timeout-ms 200 --attempts 1 capture --auto-stand --field-total 53650 --dip -91 -o {d}/s.csv", 1, "dip"),
        case("capture --field-total 0", "probe --port {p} --timeout-ms 200 --attempts 1 capture --auto-stand --field-total 0 --dip 57 -o {d}/s.csv", 1, "field-total"),
        case("capture --field-total -5", "probe --port {p} --timeout-ms 200 --attempts 1 capture --auto-stand --field-total -5 --dip 57 -o {d}/s.csv", 1, "field-total"),
        case("capture --field-total NaN", "probe --port {p} --timeout-ms 200 --attempts 1 capture --auto-stand --field-total NaN --dip 57 -o {d}/s.csv", 1, "field-total"),
        case("capture --declination 1e6", "probe --port {p} --timeout-ms 200 --attempts 1 capture --auto-stand --field-total 53650 --dip 57 --declination 1e6 -o {d}/s.csv", 1, "declination"),
        case("capture --samples 0", "probe --port {p} --timeout-ms 200 --attempts 1 capture --auto-stand --field-total 53650 --dip 57 --samples 0 -o {d}/s.csv", 1, "samples"),
        case("capture --design nope", "probe --port {p} --timeout-ms 200 --attempts 1 capture --auto-stand --field-total 53650 --dip 57 --design nope -o {d}/s.csv", 1, "nope"),
        case("capture into a missing folder", "probe --port {p} --timeout-ms 200 --attempts 1 capture --auto-stand --field-total 53650 --dip 57 -o {d}/missing/dir/x.csv", 1, "does not exist"),
        case("capture into a directory", "probe --port {p} --timeout-ms 200 --attempts 1 capture --auto-stand --field-total 53650 --dip 57 -o {d}", 1, "is a directory"),
        case("stream --field-total 0", "probe --port {p} --timeout-ms 200 --attempts 1 stream --field-total 0 --dip 60", 1, "field-total"),
        case("stream --dip 95", "probe --port {p} --timeout-ms 200 --attempts 1 stream --field-total 53650 --dip 95", 1, "dip"),
        case("stream --csv into a missing folder", "probe --port {p} --timeout-ms 200 --attempts 1 stream --csv -o {d}/no/s.csv", 1, "does not exist"),
        case("download into a missing folder", "probe --port {p} --timeout-ms 200 --attempts 1 download -o {d}/no/p.cal", 1, "does not exist"),
        case("download into a directory", "probe --port {p} --timeout-ms 200 --attempts 1 download -o {d}", 1, "is a directory"),
        case("upload a bad-CRC blob", "probe --port {p} --timeout-ms 200 --attempts 1 upload {d}/p.cal", 1, "CRC")
            .file("p.cal", {
                let mut b = blob();
                b[20] ^= 0x40;
                b
            }),
        case("upload a 1e6-degree blob", "probe --port {p} --timeout-ms 200 --attempts 1 upload {d}/p.cal", 1, "alpha")
            .file("p.cal", edited_blob(|b| {
                let i = f64_at(b, 0.35);
                b[i..i + 8].copy_from_slice(&1.0e6_f64.to_le_bytes());
            })),
        case("upload a 100 MB file", "probe --port {p} --timeout-ms 200 --attempts 1 upload {d}/p.cal", 1, "p.cal")
            .sparse("p.cal", 100_000_000),
        case("upload a missing file", "probe --port {p} --timeout-ms 200 --attempts 1 upload {d}/nope.cal", 1, "nope.cal"),
        case("orient --inc NaN", "probe --port {p} --timeout-ms 200 --attempts 1 orient --inc NaN --azi 0 --hs 0", 1, "inc"),
        case("orient --azi 1e9", "probe --port {p} --timeout-ms 200 --attempts 1 orient --inc 10 --azi 1e9 --hs 0", 1, "azi"),
        case("stream --count 0", "probe --port {p} --timeout-ms 200 --attempts 1 stream --count 0", 1, "--count 0"),
        case("stream --decimation 0", "probe --port {p} --timeout-ms 200 --attempts 1 stream --decimation 0", 1, "--decimation 0"),
        case("a timeout of 584 million years", "probe --port {p} --timeout-ms 18446744073709551615 --attempts 1 info", 1, "--timeout-ms"),
    ];
    let n = cases.len();
    report("probe", n, run_on(cases, &port));
}

#[test]
fn certificates() {
    let cases = vec![
        case(
            "fit: HTML certificate into a missing folder",
            "fit {f}/stand.csv -o {d}/new.cal --certificate {d}/no/c.html",
            1,
            "does not exist",
        ),
        case(
            "fit: JSON certificate into a missing folder",
            "fit {f}/stand.csv -o {d}/new.cal --certificate-json {d}/no/c.json",
            1,
            "does not exist",
        ),
        case(
            "fit: certificate onto a directory",
            "fit {f}/stand.csv -o {d}/new.cal --certificate {d}",
            1,
            "a directory",
        ),
        case(
            "fit: certificate from an endless stand input",
            "fit {d}/z -o {d}/new.cal --certificate-json {d}/c.json",
            1,
            "too large",
        )
        .device("z"),
        case(
            "fit: certificate of a bad stand file",
            "fit {d}/s.csv -o {d}/new.cal --certificate {d}/c.html",
            1,
            "s.csv:",
        )
        .file("s.csv", "pos,inc\nP1,abc\n"),
        case(
            "certificate: missing JSON",
            "certificate {d}/none.json -o {d}/out",
            1,
            "cannot read",
        ),
        case(
            "certificate: malformed JSON",
            "certificate {d}/c.json -o {d}/out",
            1,
            "c.json:1:",
        )
        .file("c.json", r#"{"version": 1, "identity": "#),
        case(
            "certificate: JSON that is no certificate",
            "certificate {d}/c.json -o {d}/out",
            1,
            "not a certificate",
        )
        .file("c.json", r#"{"version": 1}"#),
        case(
            "certificate: a newer version",
            "certificate {d}/c.json -o {d}/out",
            1,
            "certificate version 4, this mwd-calib reads versions 1…3",
        )
        .file("c.json", r#"{"version": 4}"#),
        case(
            "certificate: not UTF-8",
            "certificate {d}/c.json -o {d}/out",
            1,
            "not valid UTF-8",
        )
        .file("c.json", b"{\"version\": \xff}".to_vec()),
        case(
            "certificate: oversized JSON",
            "certificate {d}/c.json -o {d}/out",
            1,
            "too large",
        )
        .sparse("c.json", 5 * 1024 * 1024),
        case(
            "certificate: endless input",
            "certificate {d}/z -o {d}/out",
            1,
            "too large",
        )
        .device("z"),
        case(
            "certificate: HTML into a missing folder",
            "certificate {d}/none.json -o {d}/no/c.html",
            1,
            "does not exist",
        ),
        case(
            "fit over plateaus: no error plot",
            "fit {f}/stand.csv {f}/stand.csv -o {d}/new.cal --plot {d}/p.svg",
            1,
            "--plot: a fit over temperature plateaus draws no error plot",
        ),
    ];
    let n = cases.len();
    report("certificates", n, run(cases));
}

/// A probe id, stand id and operator with markup come out as text.
#[test]
fn certificate_escapes_user_text() {
    let d = tempfile::tempdir().unwrap();
    let html = d.path().join("c.html");
    let out = Command::new(binary("mwd-calib"))
        .arg("fit")
        .arg(fixtures().join("stand.csv"))
        .args(["--probe-id", "<script>alert(1)</script>"])
        .args([
            "--stand-id",
            "\"><img src=x onerror=alert(2)>",
            "--operator",
            "O'Brien & <b>Co</b>",
        ])
        .arg("-o")
        .arg(d.path().join("p.cal"))
        .arg("--certificate")
        .arg(&html)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let h = fs::read_to_string(&html).unwrap();
    assert!(
        !h.contains("<script"),
        "a script element came from the probe id"
    );
    assert!(!h.contains("<img"), "an element came from the stand id");
    assert!(!h.contains("<b>Co"), "an element came from the operator");
    assert!(h.contains("&lt;script&gt;alert(1)&lt;/script&gt;"));
    assert!(h.contains("&quot;&gt;&lt;img src=x onerror=alert(2)&gt;"));
    assert!(h.contains("O&#39;Brien &amp; &lt;b&gt;Co&lt;/b&gt;"));
}

/// A simulated well's survey CSV for the `msa` cases.
fn well_csv() -> Vec<u8> {
    mwd_calib::sim::well::simulate(&mwd_calib::sim::well::WellSpec::default())
        .unwrap()
        .to_csv()
        .into_bytes()
}

#[test]
fn msa_inputs() {
    let cases = vec![
        case(
            "missing column",
            "msa {d}/in.csv --field-total 53650 --dip 57.16 -o {d}/out",
            1,
            "gy",
        )
        .file("in.csv", "gx,gz,bx,by,bz\n0,1,0,0,1\n"),
        case(
            "NaN cell",
            "msa {d}/in.csv --field-total 53650 --dip 57.16 -o {d}/out",
            1,
            "in.csv:2",
        )
        .file("in.csv", raw("0,NaN,1,0,0,1\n")),
        case(
            "dip 95",
            "msa {d}/in.csv --field-total 53650 --dip 95 -o {d}/out",
            1,
            "--dip 95",
        )
        .file("in.csv", well_csv()),
        case(
            "one station",
            "msa {d}/in.csv --field-total 53650 --dip 57.16 -o {d}/out",
            1,
            "1 station(s)",
        )
        .file("in.csv", raw("0,0,1,20000,0,45000\n")),
        case(
            "output into a missing folder",
            "msa {d}/in.csv --field-total 53650 --dip 57.16 -o {d}/nope/out.csv",
            1,
            "does not exist",
        )
        .file("in.csv", well_csv()),
        case(
            "zero field",
            "msa {d}/in.csv --field-total 0 --dip 57.16 -o {d}/out",
            1,
            "--field-total",
        )
        .file("in.csv", well_csv()),
        case(
            "duplicate station id",
            "msa {d}/in.csv --field-total 53650 --dip 57.16 -o {d}/out",
            1,
            "in.csv:62: column 'id': station id 'S1' is used twice (first on line 2)",
        )
        .file(
            "in.csv",
            well_csv_edited(|t| {
                let first = t.lines().nth(1).unwrap_or_default().to_string();
                t.push_str(&first);
                t.push('\n');
            }),
        ),
        case(
            "no reference anywhere",
            "msa {d}/in.csv --dip 57.16 -o {d}/out",
            1,
            "no reference total field: give --field-total or a `# field_total_nt = …` line",
        )
        .file("in.csv", well_csv()),
        case(
            "metadata dip out of range",
            "msa {d}/in.csv -o {d}/out",
            1,
            "in.csv:2: reference dip",
        )
        .file(
            "in.csv",
            well_csv_edited(|t| t.insert_str(0, "# field_total_nt = 53650\n# dip_deg = 95\n")),
        ),
        case(
            "wrong dip in the metadata, the flag wins and is refused",
            "msa {d}/in.csv --dip 60.16 -o {d}/out",
            1,
            "the reference dip 60.16° is probably wrong, about 3.0° too high",
        )
        .file(
            "in.csv",
            well_csv_edited(|t| t.insert_str(0, "# field_total_nt = 53650\n# dip_deg = 57.16\n")),
        ),
    ];
    let n = cases.len();
    report("msa", n, run(cases));
}

/// [`well_csv`] as text, edited.
fn well_csv_edited(edit: impl Fn(&mut String)) -> Vec<u8> {
    let mut t = String::from_utf8(well_csv()).unwrap();
    edit(&mut t);
    t.into_bytes()
}

// ---- field-cal and simulate-shots (field calibration) ----

/// A simulated 24-shot set (fixtures/field-cal-truth.toml, 8 directions and two
/// 8-shot roll runs) as a shots CSV, with `edit` applied to the shots first.
fn shots_csv_with(
    edit: impl Fn(&mut Vec<mwd_calib::field_cal::simulate::SimulatedShot>),
) -> Vec<u8> {
    use mwd_calib::field_cal::simulate::{simulate, to_csv, ShotDesign};
    let truth =
        mwd_calib::sim::truth::Truth::read(&fixtures().join("field-cal-truth.toml")).unwrap();
    let mut sim = simulate(&truth, &ShotDesign::default()).unwrap();
    edit(&mut sim);
    to_csv(&truth, &sim, &[], true).into_bytes()
}

const SHOTS_HEADER: &str = "id,run,gx,gy,gz,bx,by,bz\n";

#[test]
fn field_cal_inputs() {
    let fc = "field-cal {d}/in.csv -o {d}/out";
    let good = shots_csv_with(|_| {});
    let identical = format!(
        "{SHOTS_HEADER}{}",
        ",,0.1,0.2,0.97,20000,3000,45000\n".repeat(24)
    );
    let cases = vec![
        case("empty file", fc, 1, "in.csv: empty: expected a header row").file("in.csv", ""),
        case("header only", fc, 1, "in.csv: no data rows").file("in.csv", SHOTS_HEADER),
        case("missing column", fc, 1, "missing column gy")
            .file("in.csv", "gx,gz,bx,by,bz\n0,1,0,0,1\n"),
        case(
            "one shot",
            fc,
            1,
            "1 shot(s): a field calibration needs at least 12",
        )
        .file("in.csv", format!("{SHOTS_HEADER}A,,0,0,1,20000,0,45000\n")),
        case(
            "a run with one shot",
            fc,
            1,
            "run 'R9' (first shot S01) has 1 shot(s)",
        )
        .file(
            "in.csv",
            shots_csv_with(|s| s[0].shot.run = Some("R9".into())),
        ),
        case(
            "NaN reading",
            fc,
            1,
            "in.csv:2: column 'gy': 'NaN' is not a finite number",
        )
        .file(
            "in.csv",
            format!("{SHOTS_HEADER}A,,0,NaN,1,20000,0,45000\n"),
        ),
        case(
            "infinite reading",
            fc,
            1,
            "in.csv:2: column 'bz': 'inf' is not a finite number",
        )
        .file("in.csv", format!("{SHOTS_HEADER}A,,0,0,1,20000,0,inf\n")),
        case(
            "text for a number",
            fc,
            1,
            "in.csv:2: column 'bx': 'abc' is not a number",
        )
        .file("in.csv", format!("{SHOTS_HEADER}A,,0,0,1,abc,0,45000\n")),
        case(
            "zero magnetometer reading",
            fc,
            1,
            "in.csv:3: zero or non-finite magnetometer reading",
        )
        .file(
            "in.csv",
            format!("{SHOTS_HEADER}A,,0,0,1,1,0,0\nB,,0,0,1,0,0,0\n"),
        ),
        case(
            "duplicate shot id",
            fc,
            1,
            "in.csv:3: column 'id': shot id 'A' is used twice (first on line 2)",
        )
        .file(
            "in.csv",
            format!("{SHOTS_HEADER}A,,0,0,1,1,0,0\nA,,0,1,0,1,0,0\n"),
        ),
        case(
            "every shot the same",
            fc,
            1,
            "every shot has the same accelerometer reading",
        )
        .file("in.csv", identical),
        case(
            "no roll run",
            fc,
            1,
            "no roll run: the alignment of the triads to the tool axis",
        )
        .file(
            "in.csv",
            shots_csv_with(|s| s.iter_mut().for_each(|x| x.shot.run = None)),
        ),
        case(
            "NaN --field-total",
            "field-cal {d}/in.csv -o {d}/out --field-total NaN",
            1,
            "--field-total NaN",
        )
        .file("in.csv", good.clone()),
        case(
            "NaN --dip",
            "field-cal {d}/in.csv -o {d}/out --dip nan",
            1,
            "--dip NaN",
        )
        .file("in.csv", good.clone()),
        case(
            "dip beyond 90",
            "field-cal {d}/in.csv -o {d}/out --dip 95",
            1,
            "--dip 95",
        )
        .file("in.csv", good.clone()),
        case(
            "negative --field-total",
            "field-cal {d}/in.csv -o {d}/out --field-total -5",
            1,
            "--field-total -5",
        )
        .file("in.csv", good.clone()),
        case(
            "NaN field metadata",
            fc,
            1,
            "in.csv:1: metadata 'field_total_nt': 'NaN' is not a finite number",
        )
        .file(
            "in.csv",
            format!("# field_total_nt = NaN\n{SHOTS_HEADER}A,,0,0,1,1,0,0\n"),
        ),
        case(
            "dip metadata beyond 90",
            fc,
            1,
            "in.csv:1: dip_deg 95° is outside",
        )
        .file(
            "in.csv",
            format!("# dip_deg = 95\n{SHOTS_HEADER}A,,0,0,1,1,0,0\n"),
        ),
        case(
            "zero field metadata",
            fc,
            1,
            "in.csv:1: field_total_nt 0 nT must be positive",
        )
        .file(
            "in.csv",
            format!("# field_total_nt = 0\n{SHOTS_HEADER}A,,0,0,1,1,0,0\n"),
        ),
        case(
            "a disturbed shot: implausible",
            fc,
            1,
            "the fit is not plausible: shot(s) R1-03 fail QC",
        )
        .file("in.csv", shots_csv_with(|s| s[10].shot.b_raw.x += 1500.0)),
        case(
            "order 4",
            "field-cal {d}/in.csv -o {d}/out --order 4",
            1,
            "--order 4",
        )
        .file("in.csv", good.clone()),
        case(
            "zero accelerometer noise",
            "field-cal {d}/in.csv -o {d}/out --accel-sigma 0",
            1,
            "--accel-sigma",
        )
        .file("in.csv", good.clone()),
        case(
            "NaN spread limit",
            "field-cal {d}/in.csv -o {d}/out --max-spread NaN",
            1,
            "--max-spread",
        )
        .file("in.csv", good.clone()),
        case(
            "bad fit time",
            "field-cal {d}/in.csv -o {d}/out --fit-time yesterday",
            1,
            "--fit-time 'yesterday'",
        )
        .file("in.csv", good.clone()),
        case(
            "missing profile",
            "field-cal {d}/in.csv -o {d}/out --profile {d}/p.toml",
            1,
            "p.toml",
        )
        .file("in.csv", good.clone()),
        case(
            "column named by a profile missing",
            "field-cal {d}/in.csv -o {d}/out --profile {f}/profiles/rotation-table.toml",
            1,
            "the columns are named by profile",
        )
        .file("in.csv", good.clone()),
        case("not UTF-8", fc, 1, "in.csv").file("in.csv", b"id,gx\xff\xfe\n".to_vec()),
        case(
            "output into a missing folder",
            "field-cal {d}/in.csv -o {d}/nope/x.cal",
            1,
            "does not exist",
        )
        .file("in.csv", good.clone()),
        case(
            "output onto a directory",
            "field-cal {d}/in.csv -o {d}",
            1,
            "is a directory",
        )
        .file("in.csv", good.clone()),
        case("endless input", "field-cal {d}/z -o {d}/out", 1, "z:1").device("z"),
    ];
    let n = cases.len();
    report("field-cal", n, run(cases));
}

#[test]
fn simulate_shots_flags() {
    let cases = vec![
        case("missing truth", "simulate-shots --truth {d}/t.toml -o {d}/out", 1, "t.toml: cannot read"),
        case("truth not TOML", "simulate-shots --truth {d}/t.toml -o {d}/out", 1, "t.toml:1")
            .file("t.toml", "[[["),
        case("negative accelerometer noise", "simulate-shots --truth {f}/field-cal-truth.toml --noise-accel -1 -o {d}/out", 1, "--noise-accel -1"),
        case("NaN magnetometer noise", "simulate-shots --truth {f}/field-cal-truth.toml --noise-mag NaN -o {d}/out", 1, "--noise-mag NaN"),
        case("runs without shots", "simulate-shots --truth {f}/field-cal-truth.toml --shots-per-run 0 -o {d}/out", 1, "--shots-per-run must be at least 1"),
        case("no shots", "simulate-shots --truth {f}/field-cal-truth.toml --directions 0 --roll-runs 0 -o {d}/out", 1, "must make 1…1000000 shots, not 0"),
        case("a billion shots", "simulate-shots --truth {f}/field-cal-truth.toml --roll-runs 1000 --shots-per-run 1000000 -o {d}/out", 1, "must make 1…1000000 shots"),
        case("not a number", "simulate-shots --truth {f}/field-cal-truth.toml --directions many", 2, "invalid value 'many'"),
        case("into a missing folder", "simulate-shots --truth {f}/field-cal-truth.toml -o {d}/no/s.csv", 1, "does not exist"),
        case("onto a directory", "simulate-shots --truth {f}/field-cal-truth.toml -o {d}", 1, "is a directory"),
        case("endless truth", "simulate-shots --truth {d}/z -o {d}/out", 1, "z").device("z"),
    ];
    let n = cases.len();
    report("simulate-shots", n, run(cases));
}

// ---- Calibration records and the PDF certificate ----

/// A good certificate, its blob and a records file holding it, made by `fit` and
/// `records add` in a scratch folder.
struct RecordsFixture {
    cert: serde_json::Value,
    blob: Vec<u8>,
    db: Vec<u8>,
}

fn records_fixture() -> RecordsFixture {
    let d = tempfile::tempdir().unwrap();
    let p = |n: &str| d.path().join(n).display().to_string();
    let run = |args: &[String]| {
        let o = Command::new(binary("mwd-calib"))
            .args(args)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run(&[
        "fit".into(),
        fixtures().join("stand.csv").display().to_string(),
        "--fit-time".into(),
        "2024-05-01T10:00:00Z".into(),
        "-o".into(),
        p("p.cal"),
        "--certificate-json".into(),
        p("c.json"),
    ]);
    run(&[
        "records".into(),
        "--db".into(),
        p("f.sqlite"),
        "add".into(),
        p("c.json"),
    ]);
    RecordsFixture {
        cert: serde_json::from_slice(&fs::read(d.path().join("c.json")).unwrap()).unwrap(),
        blob: fs::read(d.path().join("p.cal")).unwrap(),
        db: fs::read(d.path().join("f.sqlite")).unwrap(),
    }
}

/// The certificate with `f` applied, as JSON bytes.
fn cert_with(c: &serde_json::Value, f: impl Fn(&mut serde_json::Value)) -> Vec<u8> {
    let mut c = c.clone();
    f(&mut c);
    serde_json::to_vec_pretty(&c).unwrap()
}

/// The records file with `sql` run on it.
fn db_with(db: &[u8], sql: &str) -> Vec<u8> {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("x.sqlite");
    fs::write(&p, db).unwrap();
    rusqlite::Connection::open(&p)
        .unwrap()
        .execute_batch(sql)
        .unwrap();
    fs::read(&p).unwrap()
}

#[test]
fn records_and_pdf() {
    let fx = records_fixture();
    let good = serde_json::to_vec_pretty(&fx.cert).unwrap();
    let half = fx.db.get(..fx.db.len() / 2).unwrap().to_vec();
    // The PDF's layout time grows faster than the text (60 000 characters
    // took 55 s), so such a field is refused at once.
    let long_operator = {
        let mut c = fx.cert.clone();
        c["identity"]["operator"] = serde_json::Value::String("W".repeat(200_000));
        serde_json::to_vec(&c).unwrap()
    };
    let cases = vec![
        case(
            "certificate to a name that is neither .html nor .pdf",
            "certificate {d}/c.json -o {d}/c.txt",
            1,
            "name the certificate .html or .pdf, or give --format html|pdf",
        )
        .file("c.json", good.clone()),
        case(
            "PDF of a certificate with a 200 000-character operator",
            "certificate {d}/c.json -o {d}/out.pdf",
            1,
            "certificate field identity.operator is 200000 characters long",
        )
        .file("c.json", long_operator),
        case(
            "records add: the records file is not SQLite",
            "records --db {d}/out add {d}/c.json",
            1,
            "file is not a database",
        )
        .file("c.json", good.clone()),
        case(
            "records add: a truncated records file",
            "records --db {d}/f.sqlite add {d}/c.json",
            1,
            "malformed",
        )
        .file("c.json", good.clone())
        .file("f.sqlite", half.clone()),
        case(
            "records list: a truncated records file",
            "records --db {d}/f.sqlite list",
            1,
            "f.sqlite: cannot read",
        )
        .file("f.sqlite", half),
        case(
            "records add: a newer schema",
            "records --db {d}/f.sqlite add {d}/c.json",
            1,
            "records schema 2 is newer than this mwd-calib's (1)",
        )
        .file("c.json", good.clone())
        .file("f.sqlite", db_with(&fx.db, "UPDATE schema_version SET version = 2")),
        case(
            "records trend: a newer schema",
            "records --db {d}/f.sqlite trend --probe TABLE1-TRUTH -o {d}/t.svg",
            1,
            "is newer than this mwd-calib's",
        )
        .file("f.sqlite", db_with(&fx.db, "UPDATE schema_version SET version = 2")),
        case(
            "records list: another program's SQLite file",
            "records --db {d}/o.sqlite list",
            1,
            "not an mwd calibration records file (SQLite application_id 0x0",
        )
        .file("o.sqlite", db_with(&[], "CREATE TABLE t (x)")),
        case(
            "records list: a records file without its schema_version",
            "records --db {d}/f.sqlite list",
            1,
            "no schema_version table",
        )
        .file("f.sqlite", db_with(&fx.db, "DROP TABLE schema_version")),
        case(
            "records show: a stored certificate edited in the file",
            "records --db {d}/f.sqlite show 1",
            1,
            "record #1 is DAMAGED: the stored certificate does not match its recorded SHA-256",
        )
        .file(
            "f.sqlite",
            db_with(
                &fx.db,
                "UPDATE calibration SET certificate = replace(certificate, '\"order\": 1', '\"order\": 2')",
            ),
        ),
        case(
            "records trend: a stored certificate edited in the file",
            "records --db {d}/f.sqlite trend --probe TABLE1-TRUTH -o {d}/t.svg",
            1,
            "does not match its recorded SHA-256",
        )
        .file(
            "f.sqlite",
            db_with(
                &fx.db,
                "UPDATE calibration SET certificate = replace(certificate, '\"order\": 1', '\"order\": 2')",
            ),
        ),
        case(
            "records list: no records file",
            "records --db {d}/none.sqlite list",
            1,
            "no records file (`mwd-calib records add` creates one)",
        ),
        case(
            "records add: a records file in a missing folder",
            "records --db {d}/no/f.sqlite add {d}/c.json",
            1,
            "unable to open database file",
        )
        .file("c.json", good.clone()),
        case(
            "records add: a folder as the records file",
            "records --db {d} add {d}/c.json",
            1,
            "is a directory; a records file must be a regular file",
        )
        .file("c.json", good.clone()),
        case(
            "records add: the blob's digest is not the certificate's",
            "records --db {d}/new.sqlite add {d}/c.json --blob {d}/p.cal",
            1,
            "not the blob this certificate was made with",
        )
        .file(
            "c.json",
            cert_with(&fx.cert, |c| {
                c["identity"]["blob"]["sha256"] = "0".repeat(64).into();
            }),
        )
        .file("p.cal", fx.blob.clone()),
        case(
            "records add: another blob",
            "records --db {d}/new.sqlite add {d}/c.json --blob {f}/probe.cal",
            1,
            "not the blob this certificate was made with",
        )
        .file("c.json", good.clone()),
        case(
            "records add: a blob that is no blob",
            "records --db {d}/new.sqlite add {d}/c.json --blob {d}/p.cal",
            1,
            "p.cal",
        )
        .file("c.json", good.clone())
        .file("p.cal", b"not a blob".to_vec()),
        case(
            "records add: a digest that is not SHA-256 hex",
            "records --db {d}/new.sqlite add {d}/c.json",
            1,
            "does not match the certificate schema (docs/certificate.schema.json) at /identity/blob/sha256",
        )
        .file(
            "c.json",
            cert_with(&fx.cert, |c| {
                c["identity"]["blob"]["sha256"] = "XYZ".into();
            }),
        ),
        case(
            "records add: an unknown field",
            "records --db {d}/new.sqlite add {d}/c.json",
            1,
            "does not match the certificate schema",
        )
        .file(
            "c.json",
            cert_with(&fx.cert, |c| {
                c["verdict"]["approved_by"] = "me".into();
            }),
        ),
        case(
            "records add: an edited coefficient σ (the ISCWSA terms disagree)",
            "records --db {d}/new.sqlite add {d}/c.json",
            1,
            "error term ABXY",
        )
        .file(
            "c.json",
            cert_with(&fx.cert, |c| {
                c["triads"][0]["coefficients"][0]["sigma"] = 1e-9.into();
            }),
        ),
        case(
            "records add: an edited verdict",
            "records --db {d}/new.sqlite add {d}/c.json",
            1,
            "verdict.max_azi_deg is 0.01",
        )
        .file(
            "c.json",
            cert_with(&fx.cert, |c| {
                c["verdict"]["max_azi_deg"] = 0.01.into();
            }),
        ),
        case(
            "records add: a FAIL turned into a PASS",
            "records --db {d}/new.sqlite add {d}/c.json",
            1,
            "verdict.pass is true",
        )
        .file(
            "c.json",
            cert_with(&fx.cert, |c| {
                c["verdict"]["spec_azi_deg"] = 0.01.into();
            }),
        ),
        case(
            "records add: fit time and Unix time disagree",
            "records --db {d}/new.sqlite add {d}/c.json",
            1,
            "identity.fit_time_unix is 1",
        )
        .file(
            "c.json",
            cert_with(&fx.cert, |c| {
                c["identity"]["fit_time_unix"] = 1.into();
            }),
        ),
        case(
            "records add: a newer certificate version",
            "records --db {d}/new.sqlite add {d}/c.json",
            1,
            "certificate version 4",
        )
        .file(
            "c.json",
            cert_with(&fx.cert, |c| {
                c["version"] = 4.into();
            }),
        ),
        case(
            "records add: an endless certificate",
            "records --db {d}/new.sqlite add {d}/z",
            1,
            "too large",
        )
        .device("z"),
        case(
            "records trend: output into a missing folder",
            "records --db {d}/f.sqlite trend --probe TABLE1-TRUTH -o {d}/no/t.svg",
            1,
            "does not exist",
        )
        .file("f.sqlite", fx.db.clone()),
        case(
            "records trend: output onto a folder",
            "records --db {d}/f.sqlite trend --probe TABLE1-TRUTH -o {d}",
            1,
            "a directory",
        )
        .file("f.sqlite", fx.db.clone()),
        case(
            "records trend: an output that is neither .svg nor .html",
            "records --db {d}/f.sqlite trend --probe TABLE1-TRUTH -o {d}/out",
            1,
            "as .svg or .html",
        )
        .file("f.sqlite", fx.db.clone()),
        case(
            "records trend: a probe without calibrations",
            "records --db {d}/f.sqlite trend --probe NOBODY -o {d}/t.svg",
            1,
            "no calibrations of probe NOBODY",
        )
        .file("f.sqlite", fx.db.clone()),
        case(
            "records trend: --k-sigma 0",
            "records --db {d}/f.sqlite trend --probe TABLE1-TRUTH -o {d}/t.svg --k-sigma 0",
            1,
            "--k-sigma must be a positive finite number",
        )
        .file("f.sqlite", fx.db.clone()),
        case(
            "records show: no such record",
            "records --db {d}/f.sqlite show 99",
            1,
            "no record #99",
        )
        .file("f.sqlite", fx.db.clone()),
        case(
            "certificate: PDF into a missing folder",
            "certificate {d}/c.json -o {d}/no/c.pdf",
            1,
            "does not exist",
        )
        .file("c.json", good.clone()),
        case(
            "certificate: PDF onto a folder",
            "certificate {d}/c.json --format pdf -o {d}",
            1,
            "a directory",
        )
        .file("c.json", good.clone()),
        case(
            "fit --record: a records file that is not SQLite (refused before the fit)",
            "fit {f}/stand.csv -o {d}/new.cal --record {d}/out",
            1,
            "file is not a database",
        ),
        case(
            "fit: PDF certificate into a missing folder",
            "fit {f}/stand.csv -o {d}/new.cal --certificate {d}/no/c.pdf",
            1,
            "does not exist",
        ),
    ];
    let n = cases.len();
    report("records and PDF", n, run(cases));
}

/// A refused write leaves the records file byte for byte as it was.
#[test]
fn refused_records_writes_leave_the_file_unchanged() {
    let fx = records_fixture();
    let d = tempfile::tempdir().unwrap();
    let (db, cert) = (d.path().join("f.sqlite"), d.path().join("c.json"));
    for (name, bytes, json) in [
        (
            "newer schema",
            db_with(&fx.db, "UPDATE schema_version SET version = 2"),
            serde_json::to_vec(&fx.cert).unwrap(),
        ),
        (
            "another certificate for the same blob",
            fx.db.clone(),
            cert_with(&fx.cert, |c| c["identity"]["operator"] = "X".into()),
        ),
    ] {
        fs::write(&db, &bytes).unwrap();
        fs::write(&cert, &json).unwrap();
        let o = Command::new(binary("mwd-calib"))
            .args(["records", "--db"])
            .arg(&db)
            .arg("add")
            .arg(&cert)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(1), "{name}");
        assert_eq!(fs::read(&db).unwrap(), bytes, "{name}: the file changed");
    }
}

// ---- Time-series logs, schedules and workbooks ----

/// `n` pseudo-random bytes (xorshift64; the same every run).
fn noise(n: usize) -> Vec<u8> {
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    (0..n)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 24) as u8
        })
        .collect()
}

/// A schedule in the series profile's layout: `rows` of Station,Elev,Azim,Roll,Time.
fn schedule(rows: &str) -> Vec<u8> {
    format!("Station,Elev,Azim,Roll,Time\n{rows}").into_bytes()
}

/// A log in the series profile's layout, 10 Hz from `t0` for `n` rows, still.
fn series_log(t0: f64, n: usize) -> String {
    let mut s = String::from(
        "# field_total_nt = 53650\n# dip_deg = 57.16\nTime,AccX,AccY,AccZ,MagX,MagY,MagZ\n",
    );
    for i in 0..n {
        let t = t0 + i as f64 / 10.0;
        s.push_str(&format!(
            "{t:.1},24707,32628,31370,-20.283,-49.496,{}\n",
            6.163 + 1e-3 * (i % 3) as f64
        ));
    }
    s
}

#[test]
fn series_and_workbooks() {
    let prof = "--profile {f}/profiles/rotation-table.toml";
    let book = |name: &'static str| -> &'static str {
        Box::leak(format!("fit {{f}}/hostile/{name} {prof} -o {{d}}/out").into_boxed_str())
    };
    let series = "fit {f}/series-log.csv --schedule {d}/s.csv --profile {f}/profiles/rotation-table-series.toml -o {d}/out";
    let own_log = "fit {d}/log.csv --schedule {d}/s.csv --profile {f}/profiles/rotation-table-series.toml -o {d}/out";
    let cases = vec![
        // Workbooks.
        case("random bytes named .xlsx", "fit {d}/r.xlsx -o {d}/out", 1, "r.xlsx: not a readable .xlsx workbook: invalid Zip archive")
            .file("r.xlsx", noise(4096)),
        case("random bytes named .ods", "fit {d}/r.ods -o {d}/out", 1, "r.ods: not a readable .ods workbook")
            .file("r.ods", noise(4096)),
        case("an empty file named .xlsx", "fit {d}/r.xlsx -o {d}/out", 1, "r.xlsx: not a readable .xlsx workbook")
            .file("r.xlsx", ""),
        case("a .ods that is an .xlsx", "fit {d}/s.ods -o {d}/out", 1, "s.ods: not a readable .ods workbook")
            .file("s.ods", fs::read(fixtures().join("profile-stand.xlsx")).unwrap()),
        case("an .xls workbook", "fit {d}/r.xls -o {d}/out", 1, "r.xls: .xls workbooks are not read: save the sheet as .xlsx, .ods or CSV")
            .file("r.xls", noise(512)),
        case("missing sheet", "fit {f}/profile-stand.xlsx --sheet Data --profile {f}/profiles/rotation-table.toml -o {d}/out", 1, "profile-stand.xlsx: no sheet 'Data' (the workbook has: Stand)"),
        case("sheet number beyond the last", "fit {f}/profile-stand.ods --sheet 2 --profile {f}/profiles/rotation-table.toml -o {d}/out", 1, "no sheet '2' (the workbook has: Stand)"),
        case("the profile's sheet missing", "fit {f}/profile-stand.xlsx --profile {f}/profiles/rotation-table-series.toml -o {d}/out", 1, "no sheet 'Log' (the workbook has: Stand)"),
        case("--sheet on a CSV file", "fit {f}/profile-stand.csv --sheet Stand --profile {f}/profiles/rotation-table.toml -o {d}/out", 1, "profile-stand.csv is not a workbook (.xlsx, .ods): a CSV file has no sheets"),
        case("empty sheet", "fit {f}/hostile/empty-sheet.xlsx --sheet Empty --profile {f}/profiles/rotation-table.toml -o {d}/out", 1, "empty-sheet.xlsx: sheet 'Empty': empty: expected a header row with columns station,"),
        case("text in a number cell", book("text-cell.xlsx"), 1, "text-cell.xlsx: Stand!F7 (row 7, column F 'accx'): 'abc' is not a number"),
        case("empty number cell", book("empty-cell.xlsx"), 1, "empty-cell.xlsx: Stand!G8 (row 8, column G 'accy'): empty cell, expected a number"),
        case("date in a number cell", book("date-cell.xlsx"), 1, "Stand!H9 (row 9, column H 'accz'): 'date/time 46370.4375' is not a number"),
        case("formula error in a number cell", book("error-cell.xlsx"), 1, "Stand!I10 (row 10, column I 'magx'): 'formula error #DIV/0!' is not a number"),
        case("merged cells", book("merged.xlsx"), 1, "merged.xlsx: Stand!B6 (row 6, column B): cells B6:B8 are merged"),
        case("merged cells in an .ods", book("merged.ods"), 1, "merged.ods: Stand!B7 (row 7, column B 'elev'): empty cell, expected a number"),
        case("a cell at XFD1048576", book("far-cell.xlsx"), 1, "Stand!XFD1048576 (row 1048576, column XFD): sheet too large"),
        case("a zip bomb", book("bomb.xlsx"), 1, "bomb.xlsx: too large: the workbook decompresses to more than 268435456 bytes"),
        case("workbook of 300 MB", "fit {d}/big.xlsx -o {d}/out", 1, "big.xlsx: too large").sparse("big.xlsx", 300_000_000),
        case("workbook is an endless input", "fit {d}/z.xlsx -o {d}/out", 1, "z.xlsx: too large").device("z.xlsx"),
        // Schedules (the fixture's log, windows of 8 s, at least 40 samples).
        case("overlapping windows", series, 1, "s.csv:3: position 'P02': window 5…13 s overlaps position 'P01' (line 2, 2.05…10.05 s)")
            .file("s.csv", schedule("P01,80,356,90,6.05\nP02,80,33,345,9\n")),
        case("a window outside the log", series, 1, "s.csv:2: position 'P01': window 996…1004 s is outside the log ")
            .file("s.csv", schedule("P01,80,356,90,1000\n")),
        case("a window starting before the log", series, 1, "s.csv:2: position 'P01': window -2…6 s is outside the log ")
            .file("s.csv", schedule("P01,80,356,90,2\n")),
        case("motion in a window", series, 1, "s.csv:3: position 'P02': the accelerometer moves in window 11.05…19.05 s")
            .file("s.csv", schedule("P01,80,356,90,6.05\nP02,80,33,345,15.05\n")),
        case("a position scheduled twice", series, 1, "s.csv:3: column 'station': position 'P01' is scheduled twice (first on line 2)")
            .file("s.csv", schedule("P01,80,356,90,6.05\nP01,80,356,90,24.05\n")),
        case("a window ending before it starts", series, 1, "s.csv:2: position 'P01': window 8…4 s ends before it starts")
            .file("s.csv", b"Station,Elev,Azim,Roll,Start,End\nP01,80,356,90,8,4\n".to_vec()),
        case("a schedule without times", series, 1, "s.csv:1: the schedule needs a centre time column 'time' or columns 'start' and 'end'")
            .file("s.csv", b"Station,Elev,Azim,Roll\nP01,80,356,90\n".to_vec()),
        case("text in a schedule time", series, 1, "s.csv:2: column 'time': 'soon' is not a number")
            .file("s.csv", schedule("P01,80,356,90,soon\n")),
        case("an elevation beyond 90 in the schedule", series, 1, "s.csv:2: column 'elev': elevation 95 is outside")
            .file("s.csv", schedule("P01,95,356,90,6.05\n")),
        case("the schedule misses a column", series, 1, "s.csv:1: missing column roll")
            .file("s.csv", b"Station,Elev,Azim,Time\nP01,80,356,6.05\n".to_vec()),
        case("schedule missing", "fit {f}/series-log.csv --schedule {d}/none.csv --profile {f}/profiles/rotation-table-series.toml -o {d}/out", 1, "none.csv: cannot read"),
        case("schedule of 300 MB", series, 1, "s.csv: too large").sparse("s.csv", 300_000_000),
        case("schedule is an endless input", series, 1, "s.csv: too large").device("s.csv"),
        case("the log's time goes backwards", own_log, 1, "log.csv:9: column 'time': time 0.35 s is before the previous row's 0.4 s (line 8): the log must be in time order")
            .file("log.csv", series_log(0.0, 50).replacen("\n0.5,", "\n0.35,", 1))
            .file("s.csv", schedule("P01,80,356,90,2.5\n")),
        case("a window in a gap of the log", own_log, 1, "s.csv:2: position 'P01': window 6…14 s holds 0 samples of ")
            .file("log.csv", series_log(0.0, 20) + &series_log(30.0, 20).lines().skip(3).map(|l| format!("{l}\n")).collect::<String>())
            .file("s.csv", schedule("P01,80,356,90,10\n")),
        case("too few samples in a window", own_log, 1, "fewer than 40 ([schedule] min_samples)")
            .file("log.csv", series_log(0.0, 300).lines().enumerate().filter(|(i, _)| *i < 3 || i % 4 == 0).map(|(_, l)| format!("{l}\n")).collect::<String>())
            .file("s.csv", schedule("P01,80,356,90,10\n")),
        case("a log without its time column", own_log, 1, "log.csv:1: missing column time")
            .file("log.csv", "AccX,AccY,AccZ,MagX,MagY,MagZ\n1,2,3,4,5,6\n")
            .file("s.csv", schedule("P01,80,356,90,10\n")),
        case("text in a log cell inside a window", own_log, 1, "log.csv:24: column 'accy': 'abc' is not a number")
            .file("log.csv", series_log(0.0, 100).replacen("\n2.0,24707,32628,", "\n2.0,24707,abc,", 1))
            .file("s.csv", schedule("P01,80,356,90,4\n")),
        case("a schedule sheet missing", "fit {f}/series-log.xlsx --schedule {f}/series-log.xlsx --schedule-sheet Nope --profile {f}/profiles/rotation-table-series.toml -o {d}/out", 1, "series-log.xlsx: no sheet 'Nope' (the workbook has: Log, Positions)"),
        case("--schedule-sheet on a CSV schedule", "fit {f}/series-log.csv --schedule {f}/series-schedule.csv --schedule-sheet Positions -o {d}/out", 1, "series-schedule.csv is not a workbook (.xlsx, .ods)"),
        case("a log without its schedule", "fit {f}/series-log.csv --profile {f}/profiles/rotation-table-series.toml -o {d}/out", 1, "it has the time column 'time': a time-series log needs its schedule, --schedule S.csv"),
        case("--schedule-sheet without a schedule", "fit {f}/series-log.xlsx --schedule-sheet Positions -o {d}/out", 1, "--schedule-sheet: there is no --schedule"),
        case("--window without a schedule", "fit {f}/profile-stand.csv --window 5 --profile {f}/profiles/rotation-table.toml -o {d}/out", 1, "--window: a window width needs --schedule"),
        case("--window 0", "fit {f}/series-log.csv --schedule {f}/series-schedule.csv --window 0 -o {d}/out", 1, "--window must be a positive finite number, got 0"),
        case("--window NaN", "fit {f}/series-log.csv --schedule {f}/series-schedule.csv --window NaN -o {d}/out", 1, "--window must be a positive finite number, got NaN"),
        case("one log twice with its schedule", "fit {f}/series-log.csv {f}/series-log.csv --schedule {f}/series-schedule.csv --profile {f}/profiles/rotation-table-series.toml -o {d}/out", 1, "series-log.csv: the same file as"),
        // Profile keys of this block.
        case("offset of two values", prof_fit(), 1, "field 'accelerometer.offset': 2 values: expected one number or three, [x, y, z]")
            .file("p.toml", series_profile_with("offset = [32768, 32702, 32851]", "offset = [32768, 32702]")),
        case("offset with text", prof_fit(), 1, "field 'accelerometer.offset': expected a number or [x, y, z]")
            .file("p.toml", series_profile_with("offset = [32768, 32702, 32851]", "offset = [32768, \"a\", 32851]")),
        case("window_s of 0", prof_fit(), 1, "field 'schedule.window_s': 0 must be a positive finite number")
            .file("p.toml", series_profile_with("window_s = 8.0", "window_s = 0")),
        case("min_samples of 1", prof_fit(), 1, "field 'schedule.min_samples': 1: a window needs at least 2 samples")
            .file("p.toml", series_profile_with("min_samples = 40", "min_samples = 1")),
        case("unknown time unit", prof_fit(), 1, "unknown variant `fortnight`")
            .file("p.toml", series_profile_with("unit = \"s\"", "unit = \"fortnight\"")),
        case("unknown schedule key", prof_fit(), 1, "unknown field `window`")
            .file("p.toml", series_profile_with("window_s = 8.0", "window = 8.0")),
    ];
    let n = cases.len();
    report("series and workbooks", n, run(cases));
}

fn prof_fit() -> &'static str {
    "fit {f}/series-log.csv --schedule {f}/series-schedule.csv --profile {d}/p.toml -o {d}/out"
}

/// The bundled series profile with `from` replaced by `to`.
fn series_profile_with(from: &str, to: &str) -> Vec<u8> {
    let text = fs::read_to_string(fixtures().join("profiles/rotation-table-series.toml")).unwrap();
    assert!(text.contains(from), "{from}");
    text.replacen(from, to, 1).into_bytes()
}

/// `mwd-probe-sim`'s acquisition flags (ADC rate, vibration, pulsation): each bad
/// value is refused at start-up, naming the flag, before any port is opened
/// (nothing on stdout), without a panic.
#[test]
fn probe_sim_acquisition_flags() {
    let cases: &[(&str, &str)] = &[
        ("--adc-rate 250", "--rate 20 --adc-rate 250: the anti-alias decimator cannot be designed: the ADC rate 250 Hz is not a whole multiple of the pipeline rate 20 Hz"),
        ("--adc-rate NaN", "--adc-rate NaN: the anti-alias decimator cannot be designed: ADC rate must be a finite number"),
        ("--adc-rate -1000", "--adc-rate -1000: the anti-alias decimator cannot be designed: ADC rate must be greater than 0"),
        ("--adc-rate 0", "ADC rate must be greater than 0"),
        ("--adc-rate 1e12", "times the pipeline rate, at most 4096"),
        ("--adc-rate 16000", "the anti-alias decimator: the decimator needs"),
        ("--adc-rate 1000.5", "is not a whole multiple of the pipeline rate 20 Hz"),
        ("--vibration 37", "--vibration '37': expected HZ:G"),
        ("--vibration 37:0.2:1", "--vibration '37:0.2:1': expected HZ:G"),
        ("--vibration abc:0.2", "--vibration 'abc:0.2': expected HZ:G"),
        ("--vibration 600:0.2", "--vibration (at --adc-rate 1000): accelerometer tone 600 Hz must lie between 0 and half the ADC rate (500 Hz)"),
        ("--vibration 0:0.2", "accelerometer tone 0 Hz must lie between 0"),
        ("--vibration 37:NaN", "accelerometer tone amplitude NaN must be a finite number ≥ 0"),
        ("--vibration 37:-0.2", "accelerometer tone amplitude -0.2 must be a finite number ≥ 0"),
        ("--vibration 37:-1", "--vibration: accelerometer tone amplitude -1 must be a finite number ≥ 0"),
        ("--random-pulsation 10:200:-1", "--random-pulsation: magnetometer random RMS -1 must be"),
        ("--vibration 1:1 --vibration 2:1 --vibration 3:1 --vibration 4:1 --vibration 5:1", "--vibration: at most 4 tones"),
        ("--random-vibration 200:10:0.1", "accelerometer random band: low edge 200 Hz must be below the high edge 10 Hz"),
        ("--random-vibration 10:2000:0.1", "accelerometer random band high edge 2000 Hz must lie between 0 and half the ADC rate"),
        ("--random-vibration 10:200:inf", "accelerometer random RMS inf must be a finite number ≥ 0"),
        ("--pulsation inf:100", "magnetometer tone inf Hz must lie between 0"),
        ("--pulsation 17", "--pulsation '17': expected HZ:NT"),
        ("--random-pulsation 10:200", "--random-pulsation '10:200': expected LOW_HZ:HIGH_HZ:RMS"),
        ("--adc-rate 20 --vibration 37:0.2", "--vibration (at --adc-rate 20): accelerometer tone 37 Hz must lie between 0 and half the ADC rate (10 Hz)"),
    ];
    let mut failures = vec![];
    for (args, says) in cases {
        let mut argv = shell_words(args);
        argv.extend(["--max-seconds".into(), "2".into()]);
        let Some(out) = run_binary_with_timeout("mwd-probe-sim", &argv, Duration::from_secs(30))
        else {
            failures.push(format!("{args}: did not finish within 30 s"));
            continue;
        };
        let err = String::from_utf8_lossy(&out.stderr);
        let mut why = vec![];
        if out.status.code() != Some(1) {
            why.push(format!("exit {:?}, want 1", out.status.code()));
        }
        if !err.contains(says) {
            why.push(format!("stderr lacks {says:?}"));
        }
        if err.contains("panicked") {
            why.push("panicked".into());
        }
        if !out.stdout.is_empty() {
            why.push("it opened a port".into());
        }
        if !why.is_empty() {
            failures.push(format!(
                "{args}: {} [stderr: {}]",
                why.join("; "),
                err.trim()
            ));
        }
    }
    report("mwd-probe-sim acquisition", cases.len(), failures);
}

// ---- The ADC's clock: an ADC rate the ADS131M06 cannot make from
// its 8.192 MHz master clock (f_CLKIN / (2·OSR)) is refused naming the
// achievable rates, at start-up, before any port is opened.

#[test]
fn probe_sim_adc_clock() {
    let cases: &[(&str, &str)] = &[
        ("--adc-rate 1200", "--rate 20 --adc-rate 1200: no ADS131M06 oversampling ratio gives 1200 SPS on a master clock of 8192000 Hz (f_DATA = f_CLKIN / (2·OSR)); the nearest are 1000 and 2000 SPS; achievable: 251.969, 500, 1000, 2000, 4000, 8000, 16000, 32000 SPS"),
        ("--rate 10 --adc-rate 600", "--rate 10 --adc-rate 600: no ADS131M06 oversampling ratio gives 600 SPS on a master clock of 8192000 Hz (f_DATA = f_CLKIN / (2·OSR)); the nearest are 500 and 1000 SPS"),
        ("--rate 5", "--rate 5: no ADS131M06 oversampling ratio gives 250 SPS on a master clock of 8192000 Hz (f_DATA = f_CLKIN / (2·OSR)); the nearest is 251.969 SPS"),
    ];
    let mut failures = vec![];
    for (args, says) in cases {
        let mut argv = shell_words(args);
        argv.extend(["--max-seconds".into(), "2".into()]);
        let Some(out) = run_binary_with_timeout("mwd-probe-sim", &argv, Duration::from_secs(30))
        else {
            failures.push(format!("{args}: did not finish within 30 s"));
            continue;
        };
        let err = String::from_utf8_lossy(&out.stderr);
        let mut why = vec![];
        if out.status.code() != Some(1) {
            why.push(format!("exit {:?}, want 1", out.status.code()));
        }
        if !err.contains(says) {
            why.push(format!("stderr lacks {says:?}"));
        }
        if err.contains("panicked") {
            why.push("panicked".into());
        }
        if !out.stdout.is_empty() {
            why.push("it opened a port".into());
        }
        if !why.is_empty() {
            failures.push(format!(
                "{args}: {} [stderr: {}]",
                why.join("; "),
                err.trim()
            ));
        }
    }
    report("mwd-probe-sim ADC clock", cases.len(), failures);
}

// ---- Signed calibrations: key files, sign, inspect --key-pub,
// survey --trusted-key / --require-signature.

fn signed_blob() -> Vec<u8> {
    fs::read(fixtures().join("probe-signed.cal")).unwrap()
}

fn test_key(name: &str) -> Vec<u8> {
    fs::read(fixtures().join(name)).unwrap()
}

#[test]
fn signed_calibrations() {
    let signed = signed_blob();
    let n = blob().len();
    let public = test_key("test-shop.pub");
    let private = test_key("test-shop.key");
    // Another key (RFC 8032 TEST 1's public key, SPKI PEM by Python's cryptography).
    let other_pub = "-----BEGIN PUBLIC KEY-----\nMCowBQYDK2VwAyEA11qYAYKxCrfVS/7TyWQHOg7hcvPapiMlrwIaaPcHURo=\n-----END PUBLIC KEY-----\n";
    // The signed fixture with one coefficient byte changed and its CRC recomputed.
    let mut tampered = signed.clone();
    tampered[40] ^= 1;
    let crc = mwd_core::crc32::Crc32::checksum(&tampered[..n - 4]);
    tampered[n - 4..n].copy_from_slice(&crc.to_le_bytes());
    let mut bad_sig = signed.clone();
    let last = bad_sig.len() - 1;
    bad_sig[last] ^= 0x80;
    let two_blocks = [signed.as_slice(), &signed[n..]].concat();
    let truncated_block = signed[..signed.len() - 10].to_vec();
    let garbled_pem = String::from_utf8(private.clone())
        .unwrap()
        .replacen("MC4C", "MC4D", 1);
    let survey = "survey {f}/survey-raw.csv --cal {d}/p.cal -o {d}/out";
    let cases = vec![
        // Key files.
        case("key generate over an existing file", "key generate -o {d}/out", 1, "out: exists; a key file is never overwritten"),
        case("key generate --public over an existing file", "key generate -o {d}/k.key --public {d}/out", 1, "out: exists"),
        case("key generate into a missing folder", "key generate -o {d}/no/k.key", 1, "does not exist"),
        case("key generate with --public the same file", "key generate -o {d}/k.key --public {d}/k.key", 1, "two outputs would overwrite each other"),
        case("sign with a public key", "sign {f}/probe.cal --key {d}/k.pub -o {d}/out", 1, "k.pub: is a public key; signing needs the private key")
            .file("k.pub", public.clone()),
        case("sign with a garbled PEM", "sign {f}/probe.cal --key {d}/k.key -o {d}/out", 1, "k.key: not an Ed25519 private key")
            .file("k.key", garbled_pem),
        case("sign with an empty key file", "sign {f}/probe.cal --key {d}/k.key -o {d}/out", 1, "k.key: not an Ed25519 private key")
            .file("k.key", ""),
        case("sign with a binary key file", "sign {f}/probe.cal --key {d}/k.key -o {d}/out", 1, "k.key: not a PEM key file (not UTF-8 text)")
            .file("k.key", vec![0xff, 0xfe, 0x00]),
        case("sign with a huge key file", "sign {f}/probe.cal --key {d}/k.key -o {d}/out", 1, "k.key: too large")
            .sparse("k.key", 1 << 20),
        case("sign with a missing key", "sign {f}/probe.cal --key {d}/nokey -o {d}/out", 1, "nokey: cannot read"),
        case("sign with an endless key", "sign {f}/probe.cal --key {d}/zero -o {d}/out", 1, "zero: too large")
            .device("zero"),
        // What is signed.
        case("sign a non-blob", "sign {d}/x.cal --key {f}/test-shop.key -o {d}/out", 1, "x.cal: not a calibration blob")
            .file("x.cal", "gx,gy,gz\n1,2,3\n"),
        case("sign a blob with a bad CRC", "sign {d}/p.cal --key {f}/test-shop.key -o {d}/out", 1, "CRC")
            .file("p.cal", [&signed[..20], &[signed[20] ^ 1][..], &signed[21..n]].concat()),
        case("sign an already-signed blob", "sign {f}/probe-signed.cal --key {f}/test-shop.key -o {d}/out", 1, "already signed (by key 907f511218300225); --replace"),
        case("sign into a directory", "sign {f}/probe.cal --key {f}/test-shop.key -o {d}", 1, "is a directory"),
        case("sign into a missing folder", "sign {f}/probe.cal --key {f}/test-shop.key -o {d}/no/p.cal", 1, "does not exist"),
        case("fit --sign with a public key", "fit {f}/stand.csv --sign {d}/k.pub -o {d}/out", 1, "k.pub: is a public key")
            .file("k.pub", public.clone()),
        // Malformed blocks.
        case("inspect a truncated block", "inspect {d}/p.cal", 1, "signature block truncated: 68 bytes after the CRC, a block is 78")
            .file("p.cal", truncated_block.clone()),
        case("inspect two blocks", "inspect {d}/p.cal", 1, "more than one signature block")
            .file("p.cal", two_blocks.clone()),
        case("survey with two blocks", survey, 1, "more than one signature block")
            .file("p.cal", two_blocks),
        case("inspect a block of another algorithm", "inspect {d}/p.cal", 1, "unknown algorithm 2")
            .file("p.cal", { let mut b = signed.clone(); b[n + 4] = 2; b }),
        case("inspect garbage after the block", "inspect {d}/p.cal", 1, "blob length mismatch")
            .file("p.cal", [signed.as_slice(), b"x"].concat()),
        // Verification.
        case("inspect a tampered coefficient", "inspect {d}/p.cal --key-pub {f}/test-shop.pub", 1, "does NOT verify against")
            .file("p.cal", tampered.clone()),
        case("inspect a flipped signature bit", "inspect {d}/p.cal --key-pub {f}/test-shop.pub", 1, "does NOT verify")
            .file("p.cal", bad_sig.clone()),
        case("inspect with a private key as --key-pub", "inspect {f}/probe-signed.cal --key-pub {f}/test-shop.key", 1, "test-shop.key: is a private key"),
        case("inspect with a garbled public key", "inspect {f}/probe-signed.cal --key-pub {d}/k.pub", 1, "k.pub: not an Ed25519 public key")
            .file("k.pub", "-----BEGIN PUBLIC KEY-----\nMCowBQYDK2VwAyEA\n-----END PUBLIC KEY-----\n"),
        case("survey with a tampered coefficient", "survey {f}/survey-raw.csv --cal {d}/p.cal --trusted-key {f}/test-shop.pub -o {d}/out", 1, "does NOT verify")
            .file("p.cal", tampered),
        case("survey with a flipped signature bit", "survey {f}/survey-raw.csv --cal {d}/p.cal --trusted-key {f}/test-shop.pub -o {d}/out", 1, "does NOT verify")
            .file("p.cal", bad_sig),
        case("--require-signature on an unsigned blob", "survey {f}/survey-raw.csv --cal {f}/probe.cal --trusted-key {f}/test-shop.pub --require-signature -o {d}/out", 1, "probe.cal is unsigned; --require-signature needs a blob signed by a --trusted-key"),
        case("--require-signature with the wrong key", "survey {f}/survey-raw.csv --cal {f}/probe-signed.cal --trusted-key {d}/other.pub --require-signature -o {d}/out", 1, "is signed by key 907f511218300225, which is none of the --trusted-key files")
            .file("other.pub", other_pub),
        case("--require-signature without a trusted key", "survey {f}/survey-raw.csv --cal {f}/probe-signed.cal --require-signature -o {d}/out", 1, "no --trusted-key was given"),
        case("--require-signature without --cal", "survey {f}/survey-raw.csv --require-signature -o {d}/out", 2, "--cal"),
        case("survey with a missing trusted key", "survey {f}/survey-raw.csv --cal {f}/probe-signed.cal --trusted-key {d}/none.pub -o {d}/out", 1, "none.pub: cannot read"),
    ];
    let n = cases.len();
    report("signed calibrations", n, run(cases));
}

// ---- Thermal certificates (the certificate of a temperature model) ----

/// The committed thermal certificate (fixtures/make_certificate_thermal.sh: three
/// plateau files, 0, 75 and 150 °C, degree 2) as JSON.
fn thermal_certificate() -> serde_json::Value {
    serde_json::from_slice(&fs::read(fixtures().join("certificate-thermal.json")).unwrap()).unwrap()
}

/// A records file holding the thermal certificate with its blob.
fn thermal_records() -> Vec<u8> {
    let d = tempfile::tempdir().unwrap();
    let db = d.path().join("t.sqlite");
    let o = Command::new(binary("mwd-calib"))
        .arg("records")
        .arg("--db")
        .arg(&db)
        .arg("add")
        .arg(fixtures().join("certificate-thermal.json"))
        .arg("--blob")
        .arg(fixtures().join("certificate-thermal.cal"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    fs::read(&db).unwrap()
}

/// The fixture stand file as if captured on probe `id`.
fn stand_of_probe(id: &str) -> Vec<u8> {
    fs::read_to_string(fixtures().join("stand.csv"))
        .unwrap()
        .replace("# probe = TABLE1-TRUTH", &format!("# probe = {id}"))
        .into_bytes()
}

#[test]
fn thermal_certificates() {
    let t = thermal_certificate();
    assert!(
        t["thermal"].is_object(),
        "the fixture is a thermal certificate"
    );
    let edit = |f: &dyn Fn(&mut serde_json::Value)| cert_with(&t, f);
    // Each drift of a group raised to degree 3 (a fourth term), as a hand edit would.
    let degree3 = edit(&|c| {
        c["thermal"]["degrees"]["scales"] = 3.into();
        for triad in c["thermal"]["triads"].as_array_mut().unwrap() {
            for k in triad["coefficients"].as_array_mut().unwrap() {
                if k["name"].as_str().unwrap().ends_with(".c1") {
                    k["degree"] = 3.into();
                    k["terms"].as_array_mut().unwrap().push(0.0.into());
                    k["sigmas"].as_array_mut().unwrap().push(0.0.into());
                }
            }
        }
    });
    let db = thermal_records();
    let cases = vec![
        case(
            "certificate: a drift degree beyond the plateaus",
            "certificate {d}/c.json -o {d}/out.html",
            1,
            "a degree-3 drift needs at least 4 temperature plateaus, the certificate has 3",
        )
        .file("c.json", degree3.clone()),
        case(
            "records add: a drift degree beyond the plateaus",
            "records --db {d}/new.sqlite add {d}/c.json",
            1,
            "a degree-3 drift needs at least 4 temperature plateaus",
        )
        .file("c.json", degree3),
        case(
            "certificate: a degree beyond the largest",
            "certificate {d}/c.json -o {d}/out.pdf",
            1,
            "at /thermal/degrees/offsets: 4 is greater than the maximum of 3",
        )
        .file("c.json", edit(&|c| c["thermal"]["degrees"]["offsets"] = 4.into())),
        case(
            "records add: a degree beyond the largest fails the schema",
            "records --db {d}/new.sqlite add {d}/c.json",
            1,
            "does not match the certificate schema (docs/certificate.schema.json) at /thermal/degrees/offsets",
        )
        .file("c.json", edit(&|c| c["thermal"]["degrees"]["offsets"] = 4.into())),
        case(
            "certificate: a drift with a term missing",
            "certificate {d}/c.json -o {d}/out.html",
            1,
            "2 terms and 3 σ for degree 2",
        )
        .file(
            "c.json",
            edit(&|c| {
                c["thermal"]["triads"][0]["coefficients"][0]["terms"]
                    .as_array_mut()
                    .unwrap()
                    .pop();
            }),
        ),
        case(
            "certificate: a τ⁰ term that is not the coefficient",
            "certificate {d}/c.json -o {d}/out.html",
            1,
            "is not the triad's coefficient",
        )
        .file(
            "c.json",
            edit(&|c| c["thermal"]["triads"][1]["coefficients"][2]["terms"][0] = 1.5.into()),
        ),
        case(
            "certificate: a non-finite drift σ",
            "certificate {d}/c.json -o {d}/out.html",
            1,
            "is less than the minimum of 0",
        )
        .file(
            "c.json",
            edit(&|c| c["thermal"]["triads"][0]["coefficients"][3]["sigmas"][1] = (-1.0).into()),
        ),
        case(
            "certificate: a reversed calibrated range",
            "certificate {d}/c.json -o {d}/out.html",
            1,
            "is not a temperature range",
        )
        .file(
            "c.json",
            edit(&|c| {
                let r = c["thermal"]["range_c"].clone();
                c["thermal"]["range_c"] = serde_json::json!([r[1], r[0]]);
            }),
        ),
        case(
            "certificate: a position naming a plateau that is not there",
            "certificate {d}/c.json -o {d}/out.html",
            1,
            "plateau 7, the certificate has 3",
        )
        .file("c.json", edit(&|c| c["positions"][5]["plateau"] = 7.into())),
        case(
            "certificate: a position outside its plateau's temperatures",
            "certificate {d}/c.json -o {d}/out.html",
            1,
            "is outside its plateau's",
        )
        .file("c.json", edit(&|c| c["positions"][0]["temp_c"] = 60.0.into())),
        case(
            "certificate: a thermal position without its temperature",
            "certificate {d}/c.json -o {d}/out.html",
            1,
            "a thermal certificate's position needs temp_c and plateau",
        )
        .file(
            "c.json",
            edit(&|c| {
                c["positions"][0].as_object_mut().unwrap().remove("temp_c");
            }),
        ),
        case(
            "certificate: the verdict's plateau edited",
            "certificate {d}/c.json -o {d}/out.html",
            1,
            "are not the plateaus of the largest errors",
        )
        .file(
            "c.json",
            edit(&|c| {
                let k = c["thermal"]["max_inc_plateau"].as_u64().unwrap();
                c["thermal"]["max_inc_plateau"] = ((k + 1) % 3).into();
            }),
        ),
        case(
            "certificate: a plateau's maximum edited",
            "certificate {d}/c.json -o {d}/out.html",
            1,
            "thermal.plateaus[1].max_inc_deg is 0.001 but its positions give",
        )
        .file("c.json", edit(&|c| c["thermal"]["plateaus"][1]["max_inc_deg"] = 0.001.into())),
        case(
            "certificate: cross-validation of a degree three plateaus cannot test",
            "certificate {d}/c.json -o {d}/out.html",
            1,
            "degree 2 cannot be tested by 3 plateaus (it needs 4)",
        )
        .file(
            "c.json",
            edit(&|c| {
                let mut cv = c["thermal"]["cross_validation"][0].clone();
                cv["degree"] = 2.into();
                c["thermal"]["cross_validation"].as_array_mut().unwrap().push(cv);
            }),
        ),
        case(
            "certificate: a thermal section in a version-1 certificate",
            "certificate {d}/c.json -o {d}/out.html",
            1,
            "at /version: 1 is not one of 2 or 3",
        )
        .file("c.json", edit(&|c| c["version"] = 1.into())),
        case(
            "certificate: a thermal section missing its range",
            "certificate {d}/c.json -o {d}/out.html",
            1,
            "missing field `range_c`",
        )
        .file(
            "c.json",
            edit(&|c| {
                c["thermal"].as_object_mut().unwrap().remove("range_c");
            }),
        ),
        case(
            "certificate: a thermal section that is a string",
            "certificate {d}/c.json -o {d}/out.html",
            1,
            "not a certificate: invalid type: string",
        )
        .file("c.json", edit(&|c| c["thermal"] = "hot".into())),
        case(
            "records add: a drift term that is not the blob's",
            "records --db {d}/new.sqlite add {d}/c.json --blob {f}/certificate-thermal.cal",
            1,
            "τ^1 is 0.5 in the certificate",
        )
        .file(
            "c.json",
            edit(&|c| c["thermal"]["triads"][0]["coefficients"][0]["terms"][1] = 0.5.into()),
        ),
        case(
            "records add: a thermal certificate for a single-temperature blob",
            "records --db {d}/new.sqlite add {f}/certificate-thermal.json --blob {f}/probe.cal",
            1,
            "not the blob this certificate was made with",
        ),
        case(
            "records verify: a stored thermal certificate edited in the file",
            "records --db {d}/t.sqlite verify",
            1,
            "1 damaged record(s): #1",
        )
        .file(
            "t.sqlite",
            db_with(
                &db,
                "UPDATE calibration SET certificate = replace(certificate, 'OVEN-1', 'OVEN-9')",
            ),
        ),
        case(
            "records verify: a kept blob with a flipped byte",
            "records --db {d}/t.sqlite verify",
            1,
            "#1 (the kept blob does not match its recorded SHA-256",
        )
        .file(
            "t.sqlite",
            db_with(
                &db,
                "UPDATE calibration SET blob = CAST(substr(blob, 1, 40) || 'X' || substr(blob, 42) AS BLOB)",
            ),
        ),
        case(
            "records verify: a parameter row edited",
            "records --db {d}/t.sqlite verify",
            1,
            "#1 (parameter row accelerometer x.c0 differs from the certificate)",
        )
        .file(
            "t.sqlite",
            db_with(
                &db,
                "UPDATE parameter SET value = value + 1e-9 WHERE triad = 'accelerometer' AND name = 'x.c0'",
            ),
        ),
        case(
            "records verify: a verdict column edited",
            "records --db {d}/t.sqlite verify",
            1,
            "#1 (column pass does not match the stored certificate)",
        )
        .file("t.sqlite", db_with(&db, "UPDATE calibration SET pass = 1 - pass")),
        case(
            "records show: a damaged thermal record",
            "records --db {d}/t.sqlite show 1 -o {d}/out",
            1,
            "record #1 is DAMAGED",
        )
        .file("t.sqlite", db_with(&db, "UPDATE calibration SET pass = 1 - pass")),
        case(
            "fit over plateaus: a certificate into a missing folder",
            "fit {f}/stand.csv {f}/stand.csv -o {d}/new.cal --certificate {d}/no/c.html",
            1,
            "does not exist",
        ),
        case(
            "fit over plateaus: a second stand file that is not there",
            "fit {d}/a.csv {d}/none.csv -o {d}/new.cal --certificate-json {d}/c.json",
            1,
            "none.csv",
        )
        .file("a.csv", fs::read(fixtures().join("stand.csv")).unwrap()),
        // The same plateau file twice, and plateau files of two probes, must
        // not be merged without a word.
        case(
            "fit over plateaus: the same file twice",
            "fit {d}/a.csv {d}/b.csv {d}/./a.csv -o {d}/new.cal",
            1,
            "a.csv: the same file as",
        )
        .file("a.csv", fs::read(fixtures().join("stand.csv")).unwrap())
        .file("b.csv", stand_of_probe("B")),
        case(
            "fit over plateaus: files of two probes",
            "fit {d}/a.csv {d}/b.csv -o {d}/new.cal",
            1,
            "`# probe = B`, but",
        )
        .file("a.csv", fs::read(fixtures().join("stand.csv")).unwrap())
        .file("b.csv", stand_of_probe("B")),
    ];
    let n = cases.len();
    report("thermal certificates", n, run(cases));
}

// ---- The probe side of temperature compensation and probe identity (link
// protocol 3): another probe's blob, chunked-upload sequence errors, the oven's
// and mwd-probe-sim's temperature profiles, the emulator's serial. ----

/// The fixture blob's model under probe id `id` (a valid blob for that probe).
fn blob_for(id: &str) -> Vec<u8> {
    let path = fixtures().join("probe-model.json");
    let doc = mwd_calib_cli::calfile::CalibrationDoc::read(&path).unwrap();
    let mut cal = doc.to_calibration(&path).unwrap();
    cal.probe_id.clear();
    cal.probe_id.push_str(id).unwrap();
    cal.to_bytes().unwrap().to_vec()
}

#[test]
fn probe_identity_and_oven() {
    let emu = mwd_acceptance::Emulator::start(&[
        "--serial",
        "HOSTILE-1",
        "--speed",
        "20",
        "--max-seconds",
        "300",
    ]);
    let cases = vec![
        case(
            "upload another probe's blob",
            "probe --port {p} upload {f}/probe.cal",
            1,
            "probe.cal: fitted for probe 'FIXTURE-001', but this probe is 'HOSTILE-1'; nothing was loaded",
        ),
        case(
            "upload another probe's temperature model",
            "probe --port {p} upload {f}/probe-thermal.cal",
            1,
            "fitted for probe 'THERMAL-001', but this probe is 'HOSTILE-1'",
        ),
        case(
            "upload a signed format-1 blob (the format-2 rewrite would drop its signature)",
            "probe --port {p} upload {d}/v1-signed.cal",
            1,
            "v1-signed.cal: a signed format-1 blob: the probe reads format 2, and rewriting it would drop the signature; nothing was sent",
        )
        .file("v1-signed.cal", {
            let key = mwd_calib_cli::signing::read_signing_key(&fixtures().join("test-shop.key"))
                .unwrap();
            let v1 = std::fs::read(fixtures().join("probe-v1.cal")).unwrap();
            mwd_calib::sign::sign_blob(&v1, &key, false).unwrap()
        }),
        case(
            "upload a magnetometer-only blob (no inclination without an accelerometer)",
            "probe --port {p} upload {f}/probe-mag-only.cal",
            1,
            "probe-mag-only.cal: blob holds a magnetometer only; the probe surveys with an accelerometer (alone, or with a magnetometer for azimuth); nothing was sent",
        ),
        case(
            "download without a calibration",
            "probe --port {p} download -o {d}/x.cal",
            1,
            "no calibration is loaded",
        ),
        case(
            "oven --temp NaN",
            "probe --port {p} oven --temp NaN",
            1,
            "--temp NaN",
        ),
        case(
            "orient to a negative inclination (the probe refuses it without naming it)",
            "probe --port {p} orient --inc -10 --azi 0 --hs 0",
            1,
            "--inc -10: an inclination is 0…180°",
        ),
        case(
            "oven beyond what the link carries",
            "probe --port {p} oven --temp 400",
            1,
            "--temp 400: must be a temperature from -273.15 to 327.67 °C",
        ),
        case(
            "oven below absolute zero",
            "probe --port {p} oven --temp -300",
            1,
            "--temp -300",
        ),
        case(
            "oven rate 100 °C/min",
            "probe --port {p} oven --temp 20 --rate 100",
            1,
            "--rate 100: must be a finite number of at most ±60",
        ),
        case(
            "oven rate NaN",
            "probe --port {p} oven --temp 20 --rate NaN",
            1,
            "--rate NaN",
        ),
    ];
    let n = cases.len();
    report("probe identity and oven", n, run_on(cases, &emu.port));
    // None of it loaded anything.
    let info = Command::new(binary("mwd-calib"))
        .args(["probe", "--port", &emu.port, "info"])
        .output()
        .unwrap();
    let info = String::from_utf8_lossy(&info.stdout);
    assert!(
        info.contains("calibrated    no") && info.contains("temperature   25.00 °C"),
        "{info}"
    );
}

/// The chunked upload's sequence errors, each from a fresh begin against the
/// emulator: every one is refused with its fault, and afterwards the probe reads
/// back the calibration it had, byte for byte, and still names it in `Info`.
#[test]
fn chunked_upload_sequence_errors_keep_the_old_calibration() {
    use mwd_calib_cli::probe::link::HostLink;
    use mwd_hal::link::{Chunk, NackReason, Request, Response, UploadFault};
    let emu = mwd_acceptance::Emulator::start(&[
        "--serial",
        "HOSTILE-2",
        "--speed",
        "20",
        "--max-seconds",
        "300",
    ]);
    let mut link = HostLink::open(&emu.port, 115_200, Duration::from_millis(1000), 3).unwrap();
    let a = blob_for("HOSTILE-2");
    assert!(matches!(
        link.upload_blob(&a, false).unwrap(),
        Response::Ack(_)
    ));
    let b = blob_for("HOSTILE-2-B");
    let total = b.len() as u16;
    let begin = |t: u16| Request::BeginCalibration { total: t };
    let chunk = |from: usize, len: usize| Request::CalibrationChunk {
        offset: from as u16,
        bytes: Chunk::from_slice(&b[from..from + len]).unwrap(),
    };
    let commit = Request::CommitCalibration {
        commission: false,
        upload_time: 0,
    };
    let up = NackReason::Upload;
    let mut corrupt = blob_for("HOSTILE-2");
    corrupt[50] ^= 0x20;
    let cases: Vec<(&str, Vec<Request>, NackReason)> = vec![
        (
            "a gap",
            vec![begin(total), chunk(0, 64), chunk(100, 28)],
            up(UploadFault::Offset { expected: 64 }),
        ),
        (
            "an overlap",
            vec![begin(total), chunk(0, 64), chunk(32, 64)],
            up(UploadFault::Offset { expected: 64 }),
        ),
        (
            "a total over the probe's capacity",
            vec![begin(929)],
            up(UploadFault::TooLarge { capacity: 928 }),
        ),
        (
            "a total of 1 KiB (the format's limit, not the probe's)",
            vec![begin(1024)],
            up(UploadFault::TooLarge { capacity: 928 }),
        ),
        (
            "a total of zero",
            vec![begin(0)],
            up(UploadFault::TooLarge { capacity: 928 }),
        ),
        (
            "a chunk past the announced total",
            vec![begin(100), chunk(0, 64), chunk(64, 64)],
            up(UploadFault::Overrun { total: 100 }),
        ),
        (
            "a chunk without a begin",
            vec![Request::AbortCalibration, chunk(0, 64)],
            up(UploadFault::NotStarted),
        ),
        (
            "a commit without a begin",
            vec![Request::AbortCalibration, commit.clone()],
            up(UploadFault::NotStarted),
        ),
        (
            "a commit half-way",
            vec![begin(total), chunk(0, 128), commit.clone()],
            up(UploadFault::Incomplete {
                received: 128,
                total,
            }),
        ),
        (
            "an abort half-way, then the commit",
            vec![
                begin(total),
                chunk(0, 128),
                chunk(128, 128),
                Request::AbortCalibration,
                commit.clone(),
            ],
            up(UploadFault::NotStarted),
        ),
        (
            "a new begin half-way, then the next chunk",
            vec![begin(total), chunk(0, 128), begin(total), chunk(128, 64)],
            up(UploadFault::Offset { expected: 0 }),
        ),
    ];
    let mut failures = vec![];
    let n = cases.len() + 2;
    let check_old = |link: &mut HostLink, name: &str, failures: &mut Vec<String>| {
        if link.download_blob().ok().as_deref() != Some(a.as_slice()) {
            failures.push(format!("{name}: the old calibration does not read back"));
        }
        match link.request(&Request::GetInfo) {
            Ok(Response::Info(i))
                if i.calibration
                    .as_ref()
                    .is_some_and(|c| c.probe_id == "HOSTILE-2" && !c.commissioned) => {}
            other => failures.push(format!("{name}: Info {other:?}")),
        }
    };
    for (name, steps, want) in cases {
        let (last, rest) = steps.split_last().unwrap();
        for s in rest {
            match link.request(s) {
                Ok(Response::Ack(_)) => {}
                other => failures.push(format!("{name}: {:?} answered {other:?}", s.command())),
            }
        }
        match link.request(last) {
            Ok(Response::Nack { reason, .. }) if reason == want => {}
            other => failures.push(format!("{name}: {other:?}, want {want:?}")),
        }
        check_old(&mut link, name, &mut failures);
    }
    // Complete uploads the probe refuses whole.
    for (name, bytes, want) in [
        (
            "another probe's blob",
            blob_for("SOMEONE-ELSE"),
            NackReason::ProbeMismatch,
        ),
        (
            "a corrupt blob",
            corrupt,
            NackReason::BadBlob(mwd_hal::link::BlobFault::Crc),
        ),
    ] {
        match link.upload_blob(&bytes, false) {
            Ok(Response::Nack { reason, .. }) if reason == want => {}
            other => failures.push(format!("{name}: {other:?}, want {want:?}")),
        }
        check_old(&mut link, name, &mut failures);
    }
    report("chunked upload", n, failures);
}

/// A logged temperature series for `mwd-probe-sim --temp-profile series:…`.
fn series(rows: &str) -> Vec<u8> {
    format!("t,temp\n{rows}").into_bytes()
}

#[test]
fn probe_sim_temperature_profiles_and_serials() {
    let sim = |profile: &'static str| -> &'static str {
        Box::leak(format!("--temp-profile {profile} --max-seconds 2").into_boxed_str())
    };
    let cases = vec![
        case("NaN", sim("NaN"), 1, "--temp-profile 'NaN': temperature NaN °C: must be a finite number from -273.15 to 327.67 °C"),
        case("infinite", sim("inf"), 1, "--temp-profile 'inf': temperature inf °C"),
        case("below absolute zero", sim("-300"), 1, "temperature -300 °C"),
        case("beyond the link's centi-°C", sim("1e6"), 1, "temperature 1000000 °C"),
        case("not a number", sim("hot"), 1, "expected a temperature in °C, ramp:FROM:TO:RATE or series:FILE"),
        case("ramp at rate 0", sim("ramp:150:25:0"), 1, "rate 0 °C/min: must be a finite number > 0"),
        case("ramp at a negative rate", sim("ramp:150:25:-2"), 1, "rate -2 °C/min"),
        case("ramp to NaN", sim("ramp:150:NaN:2"), 1, "temperature NaN °C"),
        case("ramp without a rate", sim("ramp:150:25"), 1, "expected ramp:FROM:TO:RATE"),
        case("ramp of words", sim("ramp:a:b:c"), 1, "expected ramp:FROM:TO:RATE"),
        case("series: a missing file", sim("series:{d}/nope.csv"), 1, "nope.csv"),
        case("series: time going back", sim("series:{d}/s.csv"), 1, "s.csv:4")
            .file("s.csv", series("0,20\n10,30\n10,40\n")),
        case("series: time going back, named", sim("series:{d}/s.csv"), 1, "column 't': 10 s is not after the previous row's 10 s")
            .file("s.csv", series("0,20\n10,30\n10,40\n")),
        case("series: a NaN temperature", sim("series:{d}/s.csv"), 1, "s.csv:3")
            .file("s.csv", series("0,20\n5,NaN\n")),
        case("series: an oven at 500 °C", sim("series:{d}/s.csv"), 1, "column 'temp': 500 °C is not a temperature")
            .file("s.csv", series("0,20\n5,500\n")),
        case("series: not a number", sim("series:{d}/s.csv"), 1, "s.csv:2")
            .file("s.csv", series("0,warm\n")),
        case("series: no temp column", sim("series:{d}/s.csv"), 1, "temp")
            .file("s.csv", "t,celsius\n0,20\n"),
        case("series: no rows", sim("series:{d}/s.csv"), 1, "no data rows")
            .file("s.csv", series("")),
        case("series: 100 MB", sim("series:{d}/s.csv"), 1, "too large")
            .sparse("s.csv", 100_000_000),
        case("series: endless", sim("series:{d}/z"), 1, "z")
            .device("z"),
        case("a serial longer than a blob's probe id", "--serial ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456 --max-seconds 2", 1, "--serial 'ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456': the serial number is 33 bytes, at most 32"),
        case("--cal of another probe", "--serial SIM-7 --cal {f}/probe.cal --max-seconds 2", 1, "probe.cal: the blob was fitted for probe 'FIXTURE-001', this probe is 'SIM-7' (commission it to load it anyway)"),
        case("--commission without --cal", "--commission --max-seconds 2", 2, "--cal"),
        // The trusted key: every bad key file is refused at start,
        // naming the flag and the file; a keyed probe refuses an unsigned --cal.
        case("--trusted-key: a missing file", "--trusted-key {d}/nope.pub --max-seconds 2", 1, "nope.pub"),
        case("--trusted-key: the private key", "--trusted-key {f}/test-shop.key --max-seconds 2", 1, "is a private key; give the public key"),
        case("--trusted-key: not PEM", "--trusted-key {d}/k.pub --max-seconds 2", 1, "not an Ed25519 public key (SubjectPublicKeyInfo PEM, BEGIN PUBLIC KEY)")
            .file("k.pub", "hello\n"),
        case("--trusted-key: empty", "--trusted-key {d}/k.pub --max-seconds 2", 1, "not an Ed25519 public key")
            .file("k.pub", ""),
        case("--trusted-key: binary", "--trusted-key {d}/k.pub --max-seconds 2", 1, "not a PEM key file (not UTF-8 text)")
            .file("k.pub", vec![0xFFu8, 0xFE, 0x00, 0x80]),
        case("--trusted-key: a small-order key", "--trusted-key {d}/k.pub --max-seconds 2", 1, "not a usable Ed25519 public key")
            .file("k.pub", "-----BEGIN PUBLIC KEY-----\nMCowBQYDK2VwAyEAAQAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA=\n-----END PUBLIC KEY-----\n"),
        case("--trusted-key: 100 MB", "--trusted-key {d}/k.pub --max-seconds 2", 1, "too large")
            .sparse("k.pub", 100_000_000),
        case("--trusted-key: endless", "--trusted-key {d}/z --max-seconds 2", 1, "z")
            .device("z"),
        case("--cal unsigned on a keyed probe", "--serial FIXTURE-001 --trusted-key {f}/test-shop.pub --cal {f}/probe.cal --max-seconds 2", 1, "probe.cal: the blob is unsigned; this probe accepts only blobs signed by key 907f511218300225"),
    ];
    let n = cases.len();
    report(
        "mwd-probe-sim profiles and serials",
        n,
        run_on_bin("mwd-probe-sim", cases, ""),
    );
}

// ---- Sensor sets: accelerometer-only probes ----

/// `b` with `f` applied and its CRC recomputed.
fn resealed(mut b: Vec<u8>, f: impl Fn(&mut Vec<u8>)) -> Vec<u8> {
    b.truncate(b.len() - 4);
    f(&mut b);
    let crc = mwd_core::crc32::Crc32::checksum(&b);
    b.extend_from_slice(&crc.to_le_bytes());
    b
}

/// Offset of a version-2 payload's flags byte.
fn flags_at(b: &[u8]) -> usize {
    8 + 1 + usize::from(b[8]) + 8
}

/// A stand file with the magnetometer columns but every other row's cells empty.
fn half_filled_stand() -> Vec<u8> {
    let text = fs::read_to_string(fixtures().join("stand.csv")).unwrap();
    let mut n = 0;
    text.lines()
        .map(|l| {
            if l.starts_with('#') || l.starts_with("pos") {
                return format!("{l}\n");
            }
            n += 1;
            let mut c: Vec<&str> = l.split(',').collect();
            if n % 2 == 0 {
                c.truncate(7);
                c.extend(["", "", ""]);
            }
            format!("{}\n", c.join(","))
        })
        .collect::<String>()
        .into_bytes()
}

/// The stand fixture without its magnetometer columns: an accelerometer-only run.
fn accel_stand(rows: usize) -> Vec<u8> {
    let text = fs::read_to_string(fixtures().join("stand.csv")).unwrap();
    let mut n = 0;
    let mut out = String::new();
    for l in text.lines() {
        if l.starts_with('#') {
            out.push_str(&format!("{l}\n"));
            continue;
        }
        if !l.starts_with("pos") {
            n += 1;
            if n > rows {
                break;
            }
        }
        let c: Vec<&str> = l.split(',').take(7).collect();
        out.push_str(&format!("{}\n", c.join(",")));
    }
    out.into_bytes()
}

#[test]
fn sensor_sets() {
    let acc = fs::read(fixtures().join("probe-accel-only.cal")).unwrap();
    let no_triad = resealed(acc.clone(), |b| {
        let at = flags_at(b);
        b.truncate(at + 1);
        b[at] = 0;
        let len = (b.len() - 8) as u16;
        b[6..8].copy_from_slice(&len.to_le_bytes());
    });
    let one_flag_two_triads = resealed(blob(), |b| {
        let at = flags_at(b);
        b[at] = 1;
    });
    let two_flags_one_triad = resealed(acc.clone(), |b| {
        let at = flags_at(b);
        b[at] = 3;
    });
    let json = fs::read_to_string(fixtures().join("probe-accel-only-model.json")).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&json).unwrap();
    let mut neither = doc.clone();
    neither.as_object_mut().unwrap().remove("accelerometer");
    let mut ranged = doc.clone();
    ranged["temperature_range"] = serde_json::json!({"min_c": 0.0, "max_c": 100.0});
    let prof = fs::read_to_string(fixtures().join("profiles/rotation-table-accel.toml")).unwrap();
    let with_mag_table = format!("{prof}\n[magnetometer]\nunit = \"uT\"\n");
    let with_mag_column = prof.replace("gz = \"AccZ\"", "gz = \"AccZ\"\nbx = \"MagX\"");
    let unknown_set = prof.replace("sensors = \"accelerometer\"", "sensors = \"gyro\"");
    let cases = vec![
        // Blobs whose flags and bytes disagree.
        case("a blob naming no triad", "inspect {d}/p.cal", 1, "blob holds no sensor triad")
            .file("p.cal", no_triad.clone()),
        case("survey with a blob naming no triad", "survey {f}/accel-holdout-converted.csv --cal {d}/p.cal -o {d}/out", 1, "blob holds no sensor triad")
            .file("p.cal", no_triad),
        case("one triad flagged, two triads of bytes", "inspect {d}/p.cal", 1, "payload does not decode")
            .file("p.cal", one_flag_two_triads),
        case("two triads flagged, one triad of bytes", "inspect {d}/p.cal", 1, "payload does not decode")
            .file("p.cal", two_flags_one_triad),
        // JSON for pack.
        case("pack a calibration of no triad", "pack {d}/c.json -o {d}/out", 1, "c.json: no triad: a calibration needs an \"accelerometer\", a \"magnetometer\" or both")
            .file("c.json", neither.to_string()),
        case("pack a plain triad with a temperature range", "pack {d}/c.json -o {d}/out", 1, "c.json:1:48: invalid type: floating point `0.012`, expected an array of length 4")
            .file("c.json", ranged.to_string()),
        // Stand files.
        case("accelerometer-only stand with half-filled magnetometer columns", "fit {d}/s.csv -o {d}/out", 1, "s.csv:8: column 'bx': empty cell, expected a number; an accelerometer-only stand leaves out the bx, by, bz columns")
            .file("s.csv", half_filled_stand()),
        case("a stand with one magnetometer column of three", "fit {d}/s.csv -o {d}/out", 1, "missing columns by, bz")
            .file("s.csv", {
                let t = String::from_utf8(accel_stand(1000)).unwrap();
                t.replace("pos,inc,azi,hs,gx,gy,gz\n", "pos,inc,azi,hs,gx,gy,gz,bx\n")
                    .lines()
                    .map(|l| if l.starts_with('#') || l.starts_with("pos") { format!("{l}\n") } else { format!("{l},1\n") })
                    .collect::<String>()
            }),
        case("accelerometer-only stand of four positions", "fit {d}/s.csv -o {d}/out", 1, "accelerometer")
            .file("s.csv", accel_stand(40)),
        case("accelerometer-only fit with a certificate", "fit {d}/s.csv --certificate {d}/c.html -o {d}/out", 1, "--certificate: ")
            .file("s.csv", accel_stand(1000)),
        // Survey against an accelerometer-only blob.
        case("magnetometer columns against an accelerometer-only blob", "survey {f}/survey-raw.csv --cal {f}/probe-accel-only.cal -o {d}/out", 1, "survey-raw.csv: has magnetometer column(s) bx, by, bz, but the blob is an accelerometer-only calibration")
            ,
        case("--field-total with an accelerometer-only blob", "survey {f}/accel-holdout-converted.csv --cal {f}/probe-accel-only.cal --field-total 50000 -o {d}/out", 1, "--field-total: ")
            ,
        case("--declination with an accelerometer-only blob", "survey {f}/accel-holdout-converted.csv --cal {f}/probe-accel-only.cal --declination 3 -o {d}/out", 1, "it measures no field")
            ,
        case("a profile mapping the magnetometer, an accelerometer-only blob", "survey {f}/series-holdout.csv --profile {f}/profiles/rotation-table-series.toml --cal {f}/probe-accel-only.cal -o {d}/out", 1, "the profile maps magnetometer channels, but")
            ,
        case("survey with a magnetometer-only blob", "survey {f}/survey-raw.csv --cal {f}/probe-mag-only.cal -o {d}/out", 1, "probe-mag-only.cal: a magnetometer-only calibration: survey needs an accelerometer")
            ,
        case("a thermal accelerometer-only blob, no temperature", "survey {f}/accel-holdout-converted.csv --cal {f}/probe-thermal-accel-only.cal -o {d}/out", 1, "no temperature for this row")
            ,
        case("an accelerometer-only profile against a two-triad blob", "survey {f}/accel-holdout.csv --profile {f}/profiles/rotation-table-accel.toml --cal {f}/probe.cal -o {d}/out", 1, "rotation-table-accel.toml: reads the accelerometer alone, but"),
        case("--dip through an accelerometer-only profile", "survey {f}/accel-holdout.csv --profile {f}/profiles/rotation-table-accel.toml --dip 60 -o {d}/out", 1, "--dip: profile"),
        case("survey through a magnetometer-only profile", "survey {f}/accel-holdout.csv --profile {d}/p.toml -o {d}/out", 1, "reads the magnetometer alone; survey needs an accelerometer")
            .file("p.toml", "sensors = \"magnetometer\"\n"),
        case("simulate --sensors against the profile's", "simulate --truth {f}/table1-truth.toml --profile {f}/profiles/rotation-table-accel.toml --sensors mag -o {d}/out", 1, "--sensors mag: "),
        // Profiles.
        case("sensors = accelerometer with a [magnetometer] table", "fit {f}/accel-series-log.csv --schedule {f}/accel-series-schedule.csv --profile {d}/p.toml -o {d}/out", 1, "sensors = \"accelerometer\" leaves the magnetometer out, but the profile describes it (an [magnetometer] table)")
            .file("p.toml", with_mag_table),
        case("sensors = accelerometer with a magnetometer column", "fit {f}/accel-series-log.csv --schedule {f}/accel-series-schedule.csv --profile {d}/p.toml -o {d}/out", 1, "describes it (columns bx, by, bz)")
            .file("p.toml", with_mag_column),
        case("an unknown sensor set", "fit {f}/accel-series-log.csv --schedule {f}/accel-series-schedule.csv --profile {d}/p.toml -o {d}/out", 1, "unknown variant `gyro`")
            .file("p.toml", unknown_set),
        // simulate.
        case("simulate --sensors with --temps", "simulate --truth {f}/thermal-truth.toml --temps 20,80 --sensors accel -o {d}/out", 2, "--sensors"),
        case("simulate --sensors gyro", "simulate --truth {f}/table1-truth.toml --sensors gyro -o {d}/out", 2, "gyro"),
    ];
    let n = cases.len();
    report("sensor sets", n, run(cases));
}

/// Every regular file under `dir` (through symbolic links) and its bytes.
fn contents(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| e.path().is_file())
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

/// An output that names one of the command's inputs or another output, through a
/// symbolic link (`sym`), a hard link (`hard`) or `sub/../out`: refused before any
/// work, naming both, every file unchanged and nothing left. `{d}/out` (content
/// `sentinel`) is the file collided with; `{o}` the other spelling of it.
#[test]
fn outputs_never_collide_with_inputs() {
    const INPUT: &str = "an output never replaces an input";
    const OUTPUTS: &str = "two outputs would overwrite each other";
    const DATABASE: &str = "an output never replaces a records database";
    let templates: &[(&str, &str)] = &[
        ("fit {d}/out -o {o}", INPUT),
        ("fit {f}/stand.csv --sign {d}/out -o {o}", INPUT),
        ("fit {f}/stand.csv {d}/out -o {o}", INPUT),
        ("fit {f}/stand.csv --profile {d}/out -o {o}", INPUT),
        ("fit {d}/out -o {d}/new.cal --certificate-json {o}", INPUT),
        ("fit {f}/stand.csv -o {d}/new.cal --plot {d}/out --certificate {o}", OUTPUTS),
        ("fit {f}/stand.csv -o {d}/new.cal --certificate-json {o} --record {d}/out", DATABASE),
        ("fit {f}/stand.csv -o {d}/new.cal --record {o} --certificate-json {d}/out", DATABASE),
        ("fit {f}/stand.csv -o {d}/new.cal --record {o} --schedule {d}/out", "a records database is never written over an input"),
        ("simulate --truth {d}/out -o {o}", INPUT),
        ("simulate --truth {f}/table1-truth.toml --design {d}/out -o {o}", INPUT),
        ("simulate-well --truth {d}/out -o {o}", OUTPUTS),
        ("simulate-shots --truth {d}/out -o {o}", INPUT),
        ("msa {d}/out --field-total 50000 --dip 60 -o {o}", INPUT),
        ("field-cal {d}/out -o {o}", INPUT),
        ("survey {d}/out -o {o}", INPUT),
        ("survey {f}/survey-raw.csv --cal {d}/out -o {o}", INPUT),
        ("filter apply {d}/out --f0 1 -o {o}", INPUT),
        ("filter design --f0 1 --taps-csv {d}/out --plot {o}", OUTPUTS),
        ("pack {d}/out -o {o}", INPUT),
        ("certificate {d}/out -o {o}", INPUT),
        ("records --db {d}/out show 1 -o {o}", DATABASE),
        ("records --db {d}/out trend --probe P -o {o}", DATABASE),
        ("records --db {o} add {d}/out", "a records database is never written over an input"),
        ("records --db {o} add {f}/certificate-thermal.json --blob {d}/out", "a records database is never written over an input"),
        ("sign {f}/probe.cal --key {d}/out -o {o}", INPUT),
        ("probe --port /nonexistent capture --design {d}/out --field-total 50000 --dip 60 -o {o}", INPUT),
    ];
    let spellings = [
        ("symlink", "{d}/sym"),
        ("hard link", "{d}/hard"),
        ("dir/../file", "{d}/sub/../out"),
    ];
    let mut failures = vec![];
    let mut n = 0;
    for (template, reason) in templates {
        for (how, spelled) in spellings {
            n += 1;
            let name = format!("{template} [{how}]");
            let d = tempfile::tempdir().unwrap();
            fs::write(d.path().join("out"), b"sentinel").unwrap();
            std::os::unix::fs::symlink("out", d.path().join("sym")).unwrap();
            fs::hard_link(d.path().join("out"), d.path().join("hard")).unwrap();
            fs::create_dir(d.path().join("sub")).unwrap();
            let before = listing(d.path());
            let kept = contents(d.path());
            let args: Vec<String> = shell_words(template)
                .into_iter()
                .map(|a| {
                    a.replace("{o}", spelled)
                        .replace("{d}", &d.path().display().to_string())
                        .replace("{f}", &fixtures().display().to_string())
                })
                .collect();
            let Some(out) = run_binary_with_timeout("mwd-calib", &args, Duration::from_secs(60))
            else {
                failures.push(format!("{name}: did not finish within 60 s"));
                continue;
            };
            let err = String::from_utf8_lossy(&out.stderr);
            let mut why = vec![];
            if out.status.code() != Some(1) {
                why.push(format!("exit {:?}, want 1", out.status.code()));
            }
            // Both names and the reason.
            let shown = spelled.replace("{d}", &d.path().display().to_string());
            let input = format!("{}/out", d.path().display());
            if !(err.contains("are the same file") && err.contains(reason)) {
                why.push(format!("stderr lacks the reason {reason:?}"));
            }
            if !(err.contains(&shown) && err.contains(&format!("{input} "))) {
                why.push("stderr does not name both files".into());
            }
            if contents(d.path()) != kept {
                why.push("a file was changed".into());
            }
            let after = listing(d.path());
            let new: Vec<_> = after.difference(&before).collect();
            if !new.is_empty() {
                why.push(format!("left files behind: {new:?}"));
            }
            if !why.is_empty() {
                let short: String = err.chars().take(300).collect();
                failures.push(format!(
                    "{name}: {} [stderr: {}]",
                    why.join("; "),
                    short.trim()
                ));
            }
        }
    }
    report("collisions", n, failures);
}

/// A private key or a records database is never replaced by another kind of
/// file, also when the command does not read it; a key pair's two names that are
/// one file are refused before either is written.
#[test]
fn keys_and_databases_are_never_outputs() {
    let key = fs::read(fixtures().join("test-shop.key")).unwrap();
    let fx = records_fixture();
    let cases = vec![
        case(
            "simulate over a private key",
            "simulate --truth {f}/table1-truth.toml -o {d}/k.key",
            1,
            "is a private key; an output never replaces one",
        )
        .file("k.key", key.clone()),
        case(
            "sign over a private key that is not its --key",
            "sign {f}/probe.cal --key {f}/test-shop.key -o {d}/k.key",
            1,
            "is a private key; an output never replaces one",
        )
        .file("k.key", key.clone()),
        case(
            "sign -o its own --key",
            "sign {f}/probe.cal --key {d}/k.key -o {d}/k.key",
            1,
            "an output never replaces an input",
        )
        .file("k.key", key.clone()),
        case(
            "simulate-well over a records file",
            "simulate-well -o {d}/f.sqlite",
            1,
            "is an SQLite database (a records file?); an output never replaces one",
        )
        .file("f.sqlite", fx.db.clone()),
        case(
            "records show -o the records file",
            "records --db {d}/f.sqlite show 1 -o {d}/f.sqlite",
            1,
            "an output never replaces a records database",
        )
        .file("f.sqlite", fx.db.clone()),
        case(
            "fit: the certificate JSON onto the --record file",
            "fit {f}/stand.csv -o {d}/new.cal --certificate-json {d}/f.sqlite --record {d}/f.sqlite",
            1,
            "an output never replaces a records database",
        )
        .file("f.sqlite", fx.db.clone()),
        case(
            "fit -o its own stand file",
            "fit {d}/s3.csv -o {d}/s3.csv",
            1,
            "an output never replaces an input",
        )
        .file("s3.csv", fs::read(fixtures().join("stand.csv")).unwrap()),
        case(
            "fit: a stand file named .cal is its own default blob",
            "fit {d}/s3.cal",
            1,
            "an output never replaces an input",
        )
        .file("s3.cal", fs::read(fixtures().join("stand.csv")).unwrap()),
        case(
            "key generate: the public key at the private key's name spelled with ./",
            "key generate --output {d}/new.key --public {d}/./new.key",
            1,
            "two outputs would overwrite each other",
        ),
    ];
    let n = cases.len();
    // The kept files are checked by their bytes, beyond the sentinel.
    let mut failures = vec![];
    for c in cases {
        let kept: Vec<(&str, Vec<u8>)> = c.files.clone();
        let name = c.name;
        let d = tempfile::tempdir().unwrap();
        for (f, bytes) in &kept {
            fs::write(d.path().join(f), bytes).unwrap();
        }
        let args: Vec<String> = shell_words(c.args)
            .into_iter()
            .map(|a| {
                a.replace("{d}", &d.path().display().to_string())
                    .replace("{f}", &fixtures().display().to_string())
            })
            .collect();
        let before = contents(d.path());
        let Some(out) = run_binary_with_timeout("mwd-calib", &args, Duration::from_secs(60)) else {
            failures.push(format!("{name}: did not finish"));
            continue;
        };
        let err = String::from_utf8_lossy(&out.stderr);
        let mut why = vec![];
        if out.status.code() != Some(c.code) {
            why.push(format!("exit {:?}", out.status.code()));
        }
        if !err.contains(c.says) {
            why.push(format!("stderr lacks {:?}", c.says));
        }
        if contents(d.path()) != before {
            why.push("a file was changed, added or removed".into());
        }
        if listing(d.path()).len() != before.len() {
            why.push("left files behind".into());
        }
        if !why.is_empty() {
            failures.push(format!("{name}: {} [{}]", why.join("; "), err.trim()));
        }
    }
    report("keys and databases", n, failures);
}

/// A signed fit's certificate, edited so that it stays consistent (every ΔINC
/// after correction ×0.1 with the verdict recomputed, the spec loosened to 5°, the
/// stand file's SHA-256 zeroed), with its signature kept or removed: `records add
/// --trusted-key` refuses it, `certificate` renders it marked UNSIGNED; the
/// unedited one is recorded and rendered as signed.
#[test]
fn an_edited_certificate_is_refused_or_marked_unsigned() {
    let d = tempfile::tempdir().unwrap();
    let p = |n: &str| d.path().join(n).display().to_string();
    let key = fixtures().join("test-shop.key").display().to_string();
    let public = fixtures().join("test-shop.pub").display().to_string();
    let run = |args: &[&str]| {
        run_binary_with_timeout(
            "mwd-calib",
            &args.iter().map(|a| a.to_string()).collect::<Vec<_>>(),
            Duration::from_secs(120),
        )
        .expect("finished")
    };
    let stand = fixtures().join("stand.csv").display().to_string();
    let o = run(&[
        "fit",
        &stand,
        "--sign",
        &key,
        "-o",
        &p("p.cal"),
        "--certificate-json",
        &p("c.json"),
        "--fit-time",
        "2024-05-01T10:00:00Z",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let signed: serde_json::Value =
        serde_json::from_slice(&fs::read(d.path().join("c.json")).unwrap()).unwrap();
    assert_eq!(signed["version"], 3);
    assert_eq!(signed["signature"]["algorithm"], "ed25519");

    let mut edited = signed.clone();
    for pos in edited["positions"].as_array_mut().unwrap() {
        if let Some(inc) = pos["after"]["inc_deg"].as_f64() {
            pos["after"]["inc_deg"] = (inc * 0.1).into();
        }
    }
    let after: Vec<(f64, String)> = edited["positions"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|p| {
            Some((
                p["after"]["inc_deg"].as_f64()?,
                p["pos"].as_str()?.to_string(),
            ))
        })
        .collect();
    let max = after.iter().map(|(x, _)| x.abs()).fold(0.0, f64::max);
    let rms = (after.iter().map(|(x, _)| x * x).sum::<f64>() / after.len() as f64).sqrt();
    let at = after
        .iter()
        .max_by(|a, b| a.0.abs().total_cmp(&b.0.abs()))
        .unwrap()
        .1
        .clone();
    let v = &mut edited["verdict"];
    v["max_inc_deg"] = max.into();
    v["rms_inc_deg"] = rms.into();
    v["max_inc_position"] = at.into();
    v["spec_inc_deg"] = 5.0.into();
    v["spec_azi_deg"] = 5.0.into();
    let pass =
        v["max_azi_deg"].as_f64().unwrap() <= 5.0 && v["field_failures"] == serde_json::json!([]);
    v["pass"] = pass.into();
    edited["identity"]["inputs"][0]["sha256"] = "0".repeat(64).into();
    let mut stripped = edited.clone();
    stripped.as_object_mut().unwrap().remove("signature");
    fs::write(
        d.path().join("edited.json"),
        serde_json::to_vec_pretty(&edited).unwrap(),
    )
    .unwrap();
    fs::write(
        d.path().join("stripped.json"),
        serde_json::to_vec_pretty(&stripped).unwrap(),
    )
    .unwrap();

    for (name, says) in [
        ("edited.json", "the signature does not verify"),
        ("stripped.json", "carries no signature"),
    ] {
        let db = p(&format!("{name}.sqlite"));
        let o = run(&[
            "records",
            "--db",
            &db,
            "add",
            &p(name),
            "--trusted-key",
            &public,
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{name}: {err}");
        assert!(
            err.contains("refused") && err.contains(says),
            "{name}: {err}"
        );
        assert!(!Path::new(&db).exists(), "{name}: a records file was made");
        // The edit is consistent: without a key it passes every other check.
        let o = run(&["records", "--db", &db, "add", &p(name)]);
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(String::from_utf8_lossy(&o.stderr).contains("recorded without a signature check"));

        let html = p(&format!("{name}.html"));
        let o = run(&[
            "certificate",
            &p(name),
            "--trusted-key",
            &public,
            "-o",
            &html,
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{name}: {err}");
        assert!(
            err.contains("UNSIGNED") && err.contains(says),
            "{name}: {err}"
        );
        let page = fs::read_to_string(&html).unwrap();
        assert!(page.contains("class=\"seal unsigned\""), "{name}");
        assert!(page.contains("UNSIGNED —"), "{name}");
        assert!(!page.contains("class=\"seal signed\""), "{name}");
        let pdf = p(&format!("{name}.pdf"));
        let o = run(&[
            "certificate",
            &p(name),
            "--trusted-key",
            &public,
            "-o",
            &pdf,
        ]);
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    // The signed one as written: recorded under the key, rendered as signed.
    let o = run(&[
        "records",
        "--db",
        &p("ok.sqlite"),
        "add",
        &p("c.json"),
        "--trusted-key",
        &public,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = run(&[
        "certificate",
        &p("c.json"),
        "--trusted-key",
        &public,
        "-o",
        &p("ok.html"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let page = fs::read_to_string(d.path().join("ok.html")).unwrap();
    assert!(page.contains("class=\"seal signed\"") && page.contains("verified against"));
    // Without a key to check it against, it is not taken as signed.
    let o = run(&["certificate", &p("c.json"), "-o", &p("nokey.html")]);
    assert!(o.status.success());
    let page = fs::read_to_string(d.path().join("nokey.html")).unwrap();
    assert!(page.contains("not checked (give --trusted-key)"));
}

/// A records file that is not a regular file, a bit flipped inside one record, a
/// record whose probe column was edited: each refused or named, the rest readable.
#[test]
fn records_survive_damage() {
    let fx = records_fixture();
    let mut failures = vec![];
    let run =
        |args: Vec<String>| run_binary_with_timeout("mwd-calib", &args, Duration::from_secs(20));
    let d = tempfile::tempdir().unwrap();
    let at = |n: &str| d.path().join(n).display().to_string();
    fs::write(
        d.path().join("c.json"),
        serde_json::to_vec(&fx.cert).unwrap(),
    )
    .unwrap();

    // A FIFO as the records file: refused at once, never opened (it would block).
    let fifo = d.path().join("fifo.sqlite");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    for sub in [vec!["list"], vec!["verify"], vec!["add", "c.json"]] {
        let mut args = vec!["records".to_string(), "--db".into(), at("fifo.sqlite")];
        args.extend(
            sub.iter()
                .map(|a| if *a == "c.json" { at(a) } else { a.to_string() }),
        );
        match run(args) {
            None => failures.push(format!("{sub:?} on a FIFO: hung")),
            Some(o) => {
                let err = String::from_utf8_lossy(&o.stderr);
                if o.status.code() != Some(1)
                    || !err.contains("is a FIFO; a records file must be a regular file")
                {
                    failures.push(format!("{sub:?} on a FIFO: {:?} {err}", o.status.code()));
                }
            }
        }
    }
    // A symbolic link to /dev/null: refused, and SQLite never makes /dev/null-journal.
    let journal = Path::new("/dev/null-journal");
    let had_journal = journal.exists();
    std::os::unix::fs::symlink("/dev/null", d.path().join("null.sqlite")).unwrap();
    for sub in [vec!["list".to_string()], vec!["add".into(), at("c.json")]] {
        let mut args = vec!["records".to_string(), "--db".into(), at("null.sqlite")];
        args.extend(sub.clone());
        let o = run(args).expect("finished");
        let err = String::from_utf8_lossy(&o.stderr);
        if o.status.code() != Some(1)
            || !err.contains("is a device node; a records file must be a regular file")
        {
            failures.push(format!("{sub:?} on /dev/null: {:?} {err}", o.status.code()));
        }
    }
    if !had_journal && journal.exists() {
        failures.push("/dev/null-journal was created".into());
    }

    // Two records; one byte of record #1's certificate made invalid UTF-8.
    fs::write(d.path().join("f.sqlite"), &fx.db).unwrap();
    let o = run(vec![
        "fit".into(),
        fixtures().join("stand.csv").display().to_string(),
        "--fit-time".into(),
        "2024-06-01T10:00:00Z".into(),
        "-o".into(),
        at("p2.cal"),
        "--certificate-json".into(),
        at("c2.json"),
        "--record".into(),
        at("f.sqlite"),
    ])
    .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let flipped = db_with(
        &fs::read(d.path().join("f.sqlite")).unwrap(),
        "UPDATE calibration SET certificate = CAST(substr(CAST(certificate AS BLOB), 1, 200) \
         || X'FF' || substr(CAST(certificate AS BLOB), 202) AS TEXT) WHERE id = 1",
    );
    fs::write(d.path().join("flip.sqlite"), &flipped).unwrap();
    let records = |sub: &[&str]| {
        let mut args = vec!["records".to_string(), "--db".into(), at("flip.sqlite")];
        args.extend(sub.iter().map(|s| s.to_string()));
        run(args).expect("finished")
    };
    let o = records(&["list"]);
    let out = String::from_utf8_lossy(&o.stdout);
    if !(o.status.success()
        && out.contains("DAMAGED records: #1")
        && out.contains("2 calibrations"))
    {
        failures.push(format!(
            "list with a flipped bit: {out} {}",
            String::from_utf8_lossy(&o.stderr)
        ));
    }
    let o = records(&["show", "2"]);
    if !(o.status.success() && o.stdout == fs::read(d.path().join("c2.json")).unwrap()) {
        failures.push(format!(
            "show 2 beside a damaged #1: {}",
            String::from_utf8_lossy(&o.stderr)
        ));
    }
    let o = records(&["show", "1"]);
    let err = String::from_utf8_lossy(&o.stderr);
    if o.status.code() != Some(1) || !err.contains("record #1 is DAMAGED") {
        failures.push(format!("show 1 damaged: {err}"));
    }
    let o = records(&["verify"]);
    let err = String::from_utf8_lossy(&o.stderr);
    if o.status.code() != Some(1) || !err.contains("1 damaged record(s): #1 (") {
        failures.push(format!("verify: {err}"));
    }
    let o = records(&["trend", "--probe", "TABLE1-TRUTH", "-o", &at("t.svg")]);
    let err = String::from_utf8_lossy(&o.stderr);
    if o.status.code() != Some(1)
        || !err.contains("takes in DAMAGED records: #1")
        || d.path().join("t.svg").exists()
    {
        failures.push(format!("trend over a damaged record: {err}"));
    }

    // Record #2 relabelled as another probe's: its trend is refused, naming #2.
    let moved = db_with(
        &fs::read(d.path().join("f.sqlite")).unwrap(),
        "UPDATE calibration SET probe_id = 'OTHER' WHERE id = 2",
    );
    fs::write(d.path().join("moved.sqlite"), &moved).unwrap();
    let o = run(vec![
        "records".into(),
        "--db".into(),
        at("moved.sqlite"),
        "trend".into(),
        "--probe".into(),
        "OTHER".into(),
        "-o".into(),
        at("o.svg"),
    ])
    .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    if o.status.code() != Some(1)
        || !err.contains("#2 (column probe_id does not match the stored certificate)")
        || d.path().join("o.svg").exists()
    {
        failures.push(format!("trend of a relabelled record: {err}"));
    }
    report("records damage", 9, failures);
}

/// `records trend` draws c_k per raw unit and says so: the value is the
/// certificate's c_k divided by its full scale to the k, the unit "… per raw unit".
#[test]
fn the_trend_draws_what_its_label_says() {
    let fx = records_fixture();
    let d = tempfile::tempdir().unwrap();
    fs::write(d.path().join("f.sqlite"), &fx.db).unwrap();
    let args: Vec<String> = [
        "records",
        "--db",
        "F",
        "trend",
        "--probe",
        "TABLE1-TRUTH",
        "-o",
        "T",
        "--json",
    ]
    .iter()
    .map(|a| match *a {
        "F" => d.path().join("f.sqlite").display().to_string(),
        "T" => d.path().join("t.svg").display().to_string(),
        a => a.to_string(),
    })
    .collect();
    let o = run_binary_with_timeout("mwd-calib", &args, Duration::from_secs(60)).unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let svg = fs::read_to_string(d.path().join("t.svg")).unwrap();
    for (triad, unit) in [(0, "g"), (1, "nT")] {
        let tr = &fx.cert["triads"][triad];
        let sensor = tr["sensor"].as_str().unwrap();
        let c1 = tr["coefficients"]
            .as_array()
            .unwrap()
            .iter()
            .find(|k| k["name"] == "x.c1")
            .unwrap();
        let fs_x = tr["full_scale"][0].as_f64().unwrap();
        let s = t["series"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["triad"] == sensor && s["name"] == "x.c1")
            .unwrap();
        assert_eq!(s["unit"], format!("{unit} per raw unit"));
        let want = c1["value"].as_f64().unwrap() / fs_x;
        let got = s["points"][0]["value"].as_f64().unwrap();
        assert!(
            (got - want).abs() <= 1e-12 * want.abs(),
            "{sensor}: {got} vs {want}"
        );
        assert!(
            svg.contains(&format!("{sensor} x.c1 ({unit} per raw unit)")),
            "{sensor}"
        );
    }
}

/// A P-256 key pair and an encrypted PKCS#8 Ed25519 key (openssl genpkey /
/// `openssl pkcs8 -topk8` of fixtures/test-shop.key, password `x`): throwaway test keys.
const P256_KEY: &str = "-----BEGIN PRIVATE KEY-----
MIGHAgEAMBMGByqGSM49AgEGCCqGSM49AwEHBG0wawIBAQQgZ+5qpzJKmjtJLYHO
HsByVAq+JoaX5XmMZO6qZu3fTiOhRANCAAQ+vS9OHGZpi2Il+vvt3I08nFA0P5Nh
9yBQMofNiFFil4rDRb52JjghaK3qTZllRbTIe0i8Siw7JZXfrdJlhOQN
-----END PRIVATE KEY-----
";
const P256_PUB: &str = "-----BEGIN PUBLIC KEY-----
MFkwEwYHKoZIzj0CAQYIKoZIzj0DAQcDQgAEPr0vThxmaYtiJfr77dyNPJxQND+T
YfcgUDKHzYhRYpeKw0W+diY4IWit6k2ZZUW0yHtIvEosOyWV363SZYTkDQ==
-----END PUBLIC KEY-----
";
const ENCRYPTED_KEY: &str = "-----BEGIN ENCRYPTED PRIVATE KEY-----
MIGbMFcGCSqGSIb3DQEFDTBKMCkGCSqGSIb3DQEFDDAcBAg8kh9okjPL1QICCAAw
DAYIKoZIhvcNAgkFADAdBglghkgBZQMEASoEEEtyW0+P3qsdcHZhh7mLuJoEQET1
rt7bCwZHZUdb2JcI8oPEPUXpCwLNjJxg4pf5RS2fNCEoxFYF/k9pNNLzA/+biwnh
Zv+OBq/n+GMmtac4u6U=
-----END ENCRYPTED PRIVATE KEY-----
";

/// Negative numbers to count flags, huge numbers in messages, a noise-free
/// simulation, keys of another algorithm or encrypted: exit 1 with the reason.
#[test]
fn smaller_refusals() {
    let cases = vec![
        case(
            "simulate-shots: a negative count",
            "simulate-shots --truth {f}/field-cal-truth.toml --directions -1 -o {d}/out",
            1,
            "--directions -1: must not be negative",
        ),
        case(
            "simulate-well: a negative count as --flag=value",
            "simulate-well --stations=-5 -o {d}/out",
            1,
            "--stations -5: must not be negative",
        ),
        case(
            "fit: a negative order",
            "fit {f}/stand.csv --order -1 -o {d}/out",
            1,
            "--order -1: must not be negative",
        ),
        case(
            "survey: --temp 1e300 shown as 1e300",
            "survey {f}/survey-raw.csv --temp 1e300 -o {d}/out",
            1,
            "--temp 1e300: the probe's temperature must be a finite number",
        ),
        case(
            "survey: --dip 1e300 shown as 1e300",
            "survey {f}/survey-raw.csv --dip 1e300 -o {d}/out",
            1,
            "--dip 1e300:",
        ),
        case(
            "simulate-shots: no magnetometer noise, as simulate-well refuses",
            "simulate-shots --truth {f}/field-cal-truth.toml --noise-mag 0 -o {d}/out",
            1,
            "--noise-mag 0: the magnetometer noise must be a positive finite number",
        ),
        case(
            "sign: a P-256 key is named as one",
            "sign {f}/probe.cal --key {d}/p256.key -o {d}/out",
            1,
            "an elliptic-curve (ECDSA, e.g. P-256) key (algorithm OID 1.2.840.10045.2.1)",
        )
        .file("p256.key", P256_KEY),
        case(
            "inspect: a P-256 public key is named as one",
            "inspect {f}/probe-signed.cal --key-pub {d}/p256.pub",
            1,
            "an elliptic-curve (ECDSA, e.g. P-256) key (algorithm OID 1.2.840.10045.2.1)",
        )
        .file("p256.pub", P256_PUB),
        case(
            "sign: an encrypted PKCS#8 key",
            "sign {f}/probe.cal --key {d}/enc.key -o {d}/out",
            1,
            "an encrypted PKCS#8 key; mwd-calib reads an unencrypted one",
        )
        .file("enc.key", ENCRYPTED_KEY),
    ];
    let n = cases.len();
    report("smaller refusals", n, run(cases));

    // A private key others can read is used, with a warning naming its mode.
    use std::os::unix::fs::PermissionsExt;
    let d = tempfile::tempdir().unwrap();
    let key = d.path().join("k.key");
    fs::copy(fixtures().join("test-shop.key"), &key).unwrap();
    for (mode, warned) in [(0o644, true), (0o600, false)] {
        fs::set_permissions(&key, fs::Permissions::from_mode(mode)).unwrap();
        let args: Vec<String> = vec![
            "sign".into(),
            fixtures().join("probe.cal").display().to_string(),
            "--key".into(),
            key.display().to_string(),
            "-o".into(),
            d.path().join("s.cal").display().to_string(),
        ];
        let o = run_binary_with_timeout("mwd-calib", &args, Duration::from_secs(30)).unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{err}");
        assert_eq!(
            err.contains("the private key's mode is 0644, readable by others; `chmod 600` it"),
            warned,
            "mode {mode:o}: {err}"
        );
    }
}
