//! Bounded fuzzing of the workbook reader (`spreadsheet::parse_table`, calamine
//! under it), run by `cargo test`: `fixtures/profile-stand.xlsx` and `.ods` with
//! random edits (`fixtures/fuzz/mutate.rs`) to the archive's bytes, and to one
//! member's XML re-zipped (so the edit reaches calamine's XML reader, not only the
//! zip CRC). Every input must be refused with an error naming the file, or read;
//! never a panic.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic,
    dead_code
)]

use mwd_calib::read::workbook::parse_table;
use proptest::prelude::*;
use std::io::{Read, Write};
use std::path::Path;

include!("../../../fixtures/fuzz/mutate.rs");

const COLUMNS: [&str; 4] = ["station", "elev", "accx", "magz"];

fn workbook(name: &str) -> Vec<u8> {
    std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../fixtures")
            .join(name),
    )
    .unwrap()
}

/// The archive with member `pick` (modulo the count) edited, written back stored.
fn edit_member(bytes: &[u8], pick: usize, edits: &[Mutation]) -> Vec<u8> {
    let mut z = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
    let n = z.len();
    let mut out = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let opts =
        zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    for i in 0..n {
        let mut m = z.by_index(i).unwrap();
        let name = m.name().unwrap().to_string();
        let mut data = Vec::new();
        m.read_to_end(&mut data).unwrap();
        if i == pick % n {
            for e in edits {
                apply(&mut data, e);
            }
        }
        out.start_file(name, opts).unwrap();
        out.write_all(&data).unwrap();
    }
    out.finish().unwrap().into_inner()
}

fn check(name: &str, bytes: &[u8]) -> Result<(), TestCaseError> {
    let path = Path::new(name);
    let r = std::panic::catch_unwind(|| parse_table(path, bytes, None, &COLUMNS));
    match r {
        Err(_) => prop_assert!(false, "{name}: the reader panicked"),
        Ok(Err(e)) => prop_assert!(e.to_string().contains(name), "{}", e),
        Ok(Ok(t)) => prop_assert!(t.columns().len() >= COLUMNS.len()),
    }
    Ok(())
}

#[test]
fn the_unedited_workbooks_are_read() {
    for name in ["profile-stand.xlsx", "profile-stand.ods"] {
        let t = parse_table(Path::new(name), &workbook(name), None, &COLUMNS).unwrap();
        assert_eq!(t.len(), 72, "{name}");
        // Re-zipped stored and unedited, still the same table.
        let again = edit_member(&workbook(name), 0, &[]);
        assert_eq!(
            parse_table(Path::new(name), &again, None, &COLUMNS)
                .unwrap()
                .len(),
            72
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: fuzz_cases(), ..ProptestConfig::default() })]

    #[test]
    fn edited_workbooks_are_refused_or_read_never_a_panic(
        ods in any::<bool>(),
        inside in any::<bool>(),
        pick in any::<usize>(),
        edits in proptest::collection::vec(mutation(), 1..6),
    ) {
        let name = if ods { "fuzz.ods" } else { "fuzz.xlsx" };
        let seed = workbook(if ods { "profile-stand.ods" } else { "profile-stand.xlsx" });
        let bytes = if inside {
            edit_member(&seed, pick, &edits)
        } else {
            let mut b = seed;
            for e in &edits {
                apply(&mut b, e);
            }
            b
        };
        check(name, &bytes)?;
    }
}
