//! Bounded fuzzing of the CSV reader and the stand reader (`Table::parse`,
//! `stand::parse`), run by `cargo test`: the seed corpus `fixtures/fuzz/stand/`
//! (made by `fixtures/fuzz/make_corpus.py`) first, then 256 random mutations of it.
//! Every input is refused with an error naming the file, or accepted: the table
//! written back out as CSV reads back to the same cells, and the stand data counts
//! every row once with finite readings.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mwd_calib::read::csv::Table;
use mwd_calib::read::stand::{self, FieldOverrides, STAND_COLUMNS};
use proptest::prelude::*;
use std::path::Path;

include!("../../../fixtures/fuzz/mutate.rs");

fn cells(t: &Table) -> Vec<Vec<String>> {
    t.rows()
        .map(|r| r.cells().map(String::from).collect())
        .collect()
}

/// Checks one input's outcome; true when the stand reader accepted it.
fn check(bytes: &[u8]) -> Result<bool, TestCaseError> {
    let path = Path::new("fuzz.csv");
    let table = match Table::parse(path, bytes, &STAND_COLUMNS) {
        Err(e) => {
            prop_assert!(e.to_string().contains("fuzz.csv"), "{}", e);
            return Ok(false);
        }
        Ok(t) => t,
    };
    // Written back (every cell quoted) and read again: the same header and cells.
    let mut w = csv::WriterBuilder::new()
        .quote_style(csv::QuoteStyle::Always)
        .from_writer(Vec::new());
    w.write_record(table.columns()).unwrap();
    for r in table.rows() {
        w.write_record(r.cells()).unwrap();
    }
    let again = Table::parse(path, &w.into_inner().unwrap(), &STAND_COLUMNS)
        .map_err(|e| TestCaseError::fail(format!("accepted table does not read back: {e}")))?;
    prop_assert_eq!(again.columns(), table.columns());
    prop_assert_eq!(cells(&again), cells(&table));
    match stand::parse(&table, FieldOverrides::default()) {
        Err(e) => {
            prop_assert!(!e.to_string().is_empty());
            Ok(false)
        }
        Ok(data) => {
            prop_assert_eq!(data.rows, table.len());
            prop_assert_eq!(
                data.positions.iter().map(|p| p.samples).sum::<usize>(),
                table.len()
            );
            for p in &data.positions {
                let v = [p.g_raw, p.b_raw];
                prop_assert!(v.iter().all(|x| x.is_finite()));
                prop_assert!(p.inc.is_finite() && p.azi.is_finite() && p.hs.is_finite());
            }
            Ok(true)
        }
    }
}

#[test]
fn the_stand_corpus_is_refused_except_its_valid_files() {
    let wrong: Vec<String> = corpus("stand")
        .into_iter()
        .filter_map(|(name, bytes)| {
            let accepted = check(&bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
            (accepted != name.starts_with("valid-")).then(|| format!("{name}: accepted {accepted}"))
        })
        .collect();
    assert!(wrong.is_empty(), "{wrong:?}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(fuzz_cases()))]

    #[test]
    fn mutated_stand_files_are_refused_or_read_consistently(
        pick in any::<usize>(),
        edits in proptest::collection::vec(mutation(), 1..6),
    ) {
        check(&mutated("stand", pick, &edits))?;
    }
}
