//! Calibration records: a fleet's certificates in one SQLite file (rusqlite with
//! SQLite compiled in, so no system library), and the trend of one probe's
//! parameters over its calibrations.
//!
//! Layout (`SCHEMA_VERSION` 1, `PRAGMA application_id` [`APPLICATION_ID`]):
//! `schema_version(version)`; `calibration` (one row per certificate: identity
//! columns, the blob's SHA-256 — unique —, the certificate's canonical SHA-256 and
//! its JSON text, the blob's bytes when they were given); `parameter` (every
//! coefficient with σ and every ISCWSA term, one row each, for SQL queries across
//! the fleet). `show` and `trend` read the stored certificates, each checked
//! against its recorded digest, so a damaged record is an error rather than a wrong
//! number (SQLite's own check sees structure, not content). Every write is one
//! transaction: a failure leaves the file as it was.
//! A file from a newer schema is refused untouched; an older one is migrated in one
//! transaction ([`MIGRATIONS`]).

use crate::certificate::{sha256_hex, Certificate};
use rusqlite::{params, Connection, OpenFlags, OptionalExtension, TransactionBehavior};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The layout this code reads and writes.
pub const SCHEMA_VERSION: i64 = 1;

/// `PRAGMA application_id` of a records file ("MWDC"): another program's SQLite
/// file is told apart from ours before anything is read or written.
pub const APPLICATION_ID: i64 = 0x4d57_4443;

/// How long a write waits for another writer's lock before giving up.
pub const BUSY_TIMEOUT: Duration = Duration::from_secs(2);

/// `MIGRATIONS[k]` takes schema `k` to `k + 1`; schema 0 is an empty file.
pub const MIGRATIONS: [&str; 1] = [r#"
CREATE TABLE schema_version (version INTEGER NOT NULL) STRICT;
CREATE TABLE calibration (
    id INTEGER PRIMARY KEY,
    probe_id TEXT NOT NULL,
    stand_id TEXT,
    operator TEXT,
    fit_time TEXT NOT NULL,
    fit_time_unix INTEGER NOT NULL,
    pass INTEGER NOT NULL CHECK (pass IN (0, 1)),
    blob_sha256 TEXT NOT NULL UNIQUE CHECK (length(blob_sha256) = 64),
    certificate_sha256 TEXT NOT NULL CHECK (length(certificate_sha256) = 64),
    certificate_version INTEGER NOT NULL,
    certificate TEXT NOT NULL,
    blob BLOB,
    added_unix INTEGER NOT NULL DEFAULT (unixepoch())
) STRICT;
CREATE INDEX calibration_by_probe ON calibration (probe_id, fit_time_unix, id);
CREATE TABLE parameter (
    calibration_id INTEGER NOT NULL REFERENCES calibration (id),
    kind TEXT NOT NULL CHECK (kind IN ('coefficient', 'term')),
    triad TEXT NOT NULL,
    name TEXT NOT NULL,
    value REAL NOT NULL,
    sigma REAL,
    unit TEXT NOT NULL,
    PRIMARY KEY (calibration_id, triad, name)
) STRICT;
INSERT INTO schema_version (version) VALUES (0);
"#];

/// What went wrong with a records file; every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum RecordsError {
    /// SQLite refused (not a database, damaged, locked, read-only …).
    #[error("{path}: {what}: {reason}")]
    Sqlite {
        /// The file.
        path: PathBuf,
        /// What was being done.
        what: &'static str,
        /// SQLite's reason.
        reason: String,
    },
    /// A valid SQLite file that is not a records file.
    #[error("{path}: not an mwd calibration records file ({why})")]
    NotRecords {
        /// The file.
        path: PathBuf,
        /// Why.
        why: String,
    },
    /// Written by a newer mwd-calib.
    #[error(
        "{path}: records schema {found} is newer than this mwd-calib's ({SCHEMA_VERSION}): \
         use a newer mwd-calib (the file was not changed)"
    )]
    Newer {
        /// The file.
        path: PathBuf,
        /// Its schema version.
        found: i64,
    },
    /// A records file that fails SQLite's integrity check.
    #[error("{path}: the database is damaged ({why}); restore it from a backup")]
    Damaged {
        /// The file.
        path: PathBuf,
        /// The check's first complaint.
        why: String,
    },
    /// `list`/`trend` on a file that is not there.
    #[error("{path}: no records file (`mwd-calib records add` creates one)")]
    Missing {
        /// The file.
        path: PathBuf,
    },
    /// Another certificate with the same blob digest is recorded.
    #[error(
        "{path}: a different certificate for the same blob (SHA-256 {blob}) is already \
         recorded as #{id} (probe {probe}, fit {fit_time}); records are never overwritten"
    )]
    Conflict {
        /// The file.
        path: PathBuf,
        /// The blob's digest.
        blob: String,
        /// The recorded one's id.
        id: i64,
        /// Its probe.
        probe: String,
        /// Its fit time.
        fit_time: String,
    },
    /// A certificate that disagrees with its own data is never recorded.
    #[error("the certificate is inconsistent: {0}")]
    Inconsistent(crate::certificate::CheckError),
    /// A certificate that cannot be written as JSON.
    #[error("cannot write the certificate as JSON: {0}")]
    Encode(String),
    /// A stored certificate that no longer reads.
    #[error("{path}: record #{id}: {why}")]
    BadRecord {
        /// The file.
        path: PathBuf,
        /// The record.
        id: i64,
        /// Why.
        why: String,
    },
}

/// One recorded calibration, as `records list` shows it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Summary {
    /// Its id in the file.
    pub id: i64,
    /// Probe.
    pub probe_id: String,
    /// Stand.
    pub stand_id: Option<String>,
    /// Operator.
    pub operator: Option<String>,
    /// Fit time, RFC 3339.
    pub fit_time: String,
    /// Fit time, Unix seconds.
    pub fit_time_unix: i64,
    /// The verdict.
    pub pass: bool,
    /// The blob's SHA-256.
    pub blob_sha256: String,
    /// Whether the blob's bytes are kept (they were given and verified).
    pub blob_kept: bool,
    /// Why the record no longer matches its digests or its own columns (bit rot,
    /// a hand edit), when it does not: [`Records::damage`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damaged: Option<String>,
}

/// What `add` did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Added {
    /// A new record with this id.
    New(i64),
    /// The same certificate was already recorded under this id: nothing changed.
    AlreadyRecorded(i64),
}

/// An open records file.
pub struct Records {
    conn: Connection,
    path: PathBuf,
}

impl std::fmt::Debug for Records {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Records").field("path", &self.path).finish()
    }
}

/// The digest records compare certificates by: of its canonical JSON (field
/// order fixed by the structure), so whitespace or key order in a file does not
/// make the same certificate a different one.
pub fn canonical_digest(c: &Certificate) -> String {
    sha256_hex(serde_json::to_string(c).unwrap_or_default().as_bytes())
}

/// SQLite's reason, once (rusqlite's own text repeats it).
fn reason(e: &rusqlite::Error) -> String {
    match e {
        rusqlite::Error::SqliteFailure(_, Some(m)) => m.clone(),
        rusqlite::Error::SqliteFailure(f, None) => f.to_string(),
        e => e.to_string(),
    }
}

/// Whether `e` is a value that does not convert (invalid UTF-8, a wrong type):
/// the content of one record, not the file, is damaged.
fn is_content_error(e: &rusqlite::Error) -> bool {
    matches!(
        e,
        rusqlite::Error::FromSqlConversionFailure(..)
            | rusqlite::Error::InvalidColumnType(..)
            | rusqlite::Error::Utf8Error(..)
    )
}

/// A text column's value, lossily when it is not UTF-8 (then `false`); `None`
/// for NULL.
fn lossy_text(v: rusqlite::types::ValueRef<'_>) -> Option<(String, bool)> {
    use rusqlite::types::ValueRef;
    match v {
        ValueRef::Null => None,
        ValueRef::Text(b) => Some(match std::str::from_utf8(b) {
            Ok(t) => (t.to_string(), true),
            Err(_) => (String::from_utf8_lossy(b).into_owned(), false),
        }),
        ValueRef::Integer(n) => Some((n.to_string(), false)),
        ValueRef::Real(x) => Some((x.to_string(), false)),
        ValueRef::Blob(b) => Some((String::from_utf8_lossy(b).into_owned(), false)),
    }
}

/// Maps SQLite's error to one naming the file and what was being done.
fn sqlite_error(path: &Path, what: &'static str) -> impl FnOnce(rusqlite::Error) -> RecordsError {
    let path = path.to_path_buf();
    move |e| RecordsError::Sqlite {
        path,
        what,
        reason: reason(&e),
    }
}

impl Records {
    fn err(&self, what: &'static str) -> impl FnOnce(rusqlite::Error) -> RecordsError + '_ {
        sqlite_error(&self.path, what)
    }

    /// Opens `path` for writing, creating it (and migrating an older schema).
    pub fn open(path: &Path) -> Result<Self, RecordsError> {
        Self::open_with(path, false)
    }

    /// Opens an existing `path` read-only (`list`, `show`, `trend`).
    pub fn open_read_only(path: &Path) -> Result<Self, RecordsError> {
        if !path.exists() {
            return Err(RecordsError::Missing { path: path.into() });
        }
        Self::open_with(path, true)
    }

    fn open_with(path: &Path, read_only: bool) -> Result<Self, RecordsError> {
        let sq = |what| sqlite_error(path, what);
        let flags = if read_only {
            OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX
        } else {
            OpenFlags::SQLITE_OPEN_READ_WRITE
                | OpenFlags::SQLITE_OPEN_CREATE
                | OpenFlags::SQLITE_OPEN_NO_MUTEX
        };
        let conn = Connection::open_with_flags(path, flags).map_err(sq("cannot open"))?;
        conn.busy_timeout(BUSY_TIMEOUT)
            .map_err(sq("cannot set the lock timeout"))?;
        let mut r = Self {
            conn,
            path: path.into(),
        };
        // Reading the schema is the first access: a file that is not SQLite fails here.
        let tables: i64 = r
            .conn
            .query_row("SELECT count(*) FROM sqlite_master", [], |row| row.get(0))
            .map_err(sq("cannot read"))?;
        let app: i64 = r
            .conn
            .query_row("PRAGMA application_id", [], |row| row.get(0))
            .map_err(sq("cannot read"))?;
        if tables == 0 && app == 0 {
            if read_only {
                return Err(RecordsError::NotRecords {
                    path: path.into(),
                    why: "the file is empty".into(),
                });
            }
        } else {
            if app != APPLICATION_ID {
                return Err(RecordsError::NotRecords {
                    path: path.into(),
                    why: format!("SQLite application_id {app:#x}, not {APPLICATION_ID:#x}"),
                });
            }
            r.integrity()?;
        }
        let version = r.schema_version(tables == 0)?;
        if version > SCHEMA_VERSION {
            return Err(RecordsError::Newer {
                path: path.into(),
                found: version,
            });
        }
        if version < SCHEMA_VERSION {
            if read_only {
                return Err(RecordsError::NotRecords {
                    path: path.into(),
                    why: format!(
                        "schema {version} needs migrating to {SCHEMA_VERSION}: `records add` does it"
                    ),
                });
            }
            r.migrate(version)?;
        }
        r.conn
            .execute_batch("PRAGMA foreign_keys = ON")
            .map_err(sq("cannot set up"))?;
        Ok(r)
    }

    /// SQLite's quick integrity check: a torn or overwritten page is found here,
    /// before anything is written next to it.
    fn integrity(&self) -> Result<(), RecordsError> {
        let first: String = self
            .conn
            .query_row("PRAGMA quick_check(1)", [], |row| row.get(0))
            .map_err(self.err("cannot check"))?;
        if first == "ok" {
            Ok(())
        } else {
            Err(RecordsError::Damaged {
                path: self.path.clone(),
                why: first,
            })
        }
    }

    fn schema_version(&self, empty: bool) -> Result<i64, RecordsError> {
        if empty {
            return Ok(0);
        }
        let v: Option<i64> = self
            .conn
            .query_row("SELECT max(version) FROM schema_version", [], |row| {
                row.get(0)
            })
            .optional()
            .map_err(|e| RecordsError::NotRecords {
                path: self.path.clone(),
                why: format!("no schema_version table ({e})"),
            })?
            .flatten();
        v.ok_or_else(|| RecordsError::NotRecords {
            path: self.path.clone(),
            why: "schema_version is empty".into(),
        })
    }

    /// Brings schema `from` up to [`SCHEMA_VERSION`] in one transaction.
    fn migrate(&mut self, from: i64) -> Result<(), RecordsError> {
        let path = self.path.clone();
        let sq = |what| sqlite_error(&path, what);
        let tx = self
            .conn
            .transaction_with_behavior(TransactionBehavior::Immediate)
            .map_err(sq("cannot lock for writing"))?;
        for (k, sql) in MIGRATIONS.iter().enumerate().skip(from.max(0) as usize) {
            tx.execute_batch(sql).map_err(sq("cannot migrate"))?;
            tx.execute("UPDATE schema_version SET version = ?1", [k as i64 + 1])
                .map_err(sq("cannot migrate"))?;
        }
        tx.execute_batch(&format!("PRAGMA application_id = {APPLICATION_ID}"))
            .map_err(sq("cannot migrate"))?;
        tx.commit().map_err(sq("cannot commit"))
    }

    /// Checks the certificate `c` (its JSON `text`) and adds it, with the blob's
    /// bytes when verified against it, to the records file `db`, creating the
    /// file (not its folder). A file this call created is removed again when the
    /// add fails, so no half-made records file is left behind.
    pub fn record(
        db: &Path,
        c: &Certificate,
        text: &str,
        blob: Option<&[u8]>,
    ) -> Result<Added, RecordsError> {
        crate::certificate::check(c).map_err(RecordsError::Inconsistent)?;
        let existed = db.exists();
        let result = Self::open(db).and_then(|mut r| r.add(c, text, blob));
        if result.is_err() && !existed {
            let _ = std::fs::remove_file(db);
        }
        result
    }

    /// Records a certificate (already checked: [`crate::certificate::check`]), with
    /// its JSON as given and the blob's bytes when verified against it. The same
    /// certificate twice is recorded once; another one for the same blob is refused.
    pub fn add(
        &mut self,
        c: &Certificate,
        json: &str,
        blob: Option<&[u8]>,
    ) -> Result<Added, RecordsError> {
        let path = self.path.clone();
        let sq = |what| sqlite_error(&path, what);
        let digest = canonical_digest(c);
        let id = &c.identity;
        let tx = self
            .conn
            .transaction_with_behavior(TransactionBehavior::Immediate)
            .map_err(sq("cannot lock for writing"))?;
        let existing: Option<(i64, String, String, String)> = tx
            .query_row(
                "SELECT id, certificate_sha256, probe_id, fit_time FROM calibration WHERE blob_sha256 = ?1",
                [&id.blob.sha256],
                |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?)),
            )
            .optional()
            .map_err(sq("cannot read"))?;
        if let Some((rid, d, probe, fit_time)) = existing {
            return if d == digest {
                Ok(Added::AlreadyRecorded(rid))
            } else {
                Err(RecordsError::Conflict {
                    path: self.path.clone(),
                    blob: id.blob.sha256.clone(),
                    id: rid,
                    probe,
                    fit_time,
                })
            };
        }
        tx.execute(
            "INSERT INTO calibration (probe_id, stand_id, operator, fit_time, fit_time_unix, pass, \
             blob_sha256, certificate_sha256, certificate_version, certificate, blob) \
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)",
            params![
                id.probe_id,
                id.stand_id,
                id.operator,
                id.fit_time,
                i64::try_from(id.fit_time_unix).unwrap_or(i64::MAX),
                c.verdict.pass,
                id.blob.sha256,
                digest,
                c.version,
                json,
                blob
            ],
        )
        .map_err(sq("cannot add the calibration"))?;
        let rid = tx.last_insert_rowid();
        {
            let mut ins = tx
                .prepare(
                    "INSERT INTO parameter (calibration_id, kind, triad, name, value, sigma, unit) \
                     VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
                )
                .map_err(sq("cannot add the parameters"))?;
            for t in &c.triads {
                for k in &t.coefficients {
                    ins.execute(params![
                        rid,
                        "coefficient",
                        t.sensor,
                        k.name,
                        k.value,
                        k.sigma,
                        k.unit
                    ])
                    .map_err(sq("cannot add the parameters"))?;
                }
            }
            for e in &c.error_terms {
                if let Some(v) = e.predicted {
                    ins.execute(params![
                        rid,
                        "term",
                        "iscwsa",
                        e.name,
                        v,
                        None::<f64>,
                        e.unit
                    ])
                    .map_err(sq("cannot add the ISCWSA terms"))?;
                }
            }
        }
        tx.commit().map_err(sq("cannot commit"))?;
        Ok(Added::New(rid))
    }

    /// The recorded calibrations, oldest fit first, of one probe or all.
    pub fn list(&self, probe: Option<&str>) -> Result<Vec<Summary>, RecordsError> {
        let mut st = self
            .conn
            .prepare(
                "SELECT id, probe_id, stand_id, operator, fit_time, fit_time_unix, pass, blob_sha256, \
                 blob IS NOT NULL FROM calibration WHERE ?1 IS NULL OR probe_id = ?1 \
                 ORDER BY fit_time_unix, id",
            )
            .map_err(self.err("cannot read"))?;
        // Each column is read as whatever it holds now: a flipped bit that makes
        // one record's text invalid marks that record, not the whole list.
        let rows = st
            .query_map([probe], |r| {
                let mut unreadable: Vec<&str> = Vec::new();
                let mut text = |i: usize, column: &'static str| {
                    let v = lossy_text(r.get_ref(i)?);
                    if v.as_ref().is_some_and(|(_, whole)| !whole) {
                        unreadable.push(column);
                    }
                    Ok::<_, rusqlite::Error>(v.map(|(t, _)| t))
                };
                let probe_id = text(1, "probe_id")?.unwrap_or_default();
                let stand_id = text(2, "stand_id")?;
                let operator = text(3, "operator")?;
                let fit_time = text(4, "fit_time")?.unwrap_or_default();
                let blob_sha256 = text(7, "blob_sha256")?.unwrap_or_default();
                let int = |i: usize| match r.get_ref(i) {
                    Ok(rusqlite::types::ValueRef::Integer(n)) => Some(n),
                    _ => None,
                };
                let (fit_time_unix, pass) = (int(5), int(6));
                if fit_time_unix.is_none() {
                    unreadable.push("fit_time_unix");
                }
                if !matches!(pass, Some(0 | 1)) {
                    unreadable.push("pass");
                }
                Ok(Summary {
                    id: r.get(0)?,
                    probe_id,
                    stand_id,
                    operator,
                    fit_time,
                    fit_time_unix: fit_time_unix.unwrap_or_default(),
                    pass: pass == Some(1),
                    blob_sha256,
                    blob_kept: int(8) == Some(1),
                    damaged: (!unreadable.is_empty()).then(|| {
                        format!("column {} does not read (damaged)", unreadable.join(", "))
                    }),
                })
            })
            .map_err(self.err("cannot read"))?;
        let mut rows: Vec<Summary> = rows
            .collect::<Result<_, _>>()
            .map_err(self.err("cannot read"))?;
        for row in &mut rows {
            if row.damaged.is_none() {
                row.damaged = self.damage(row.id)?;
            }
        }
        Ok(rows)
    }

    /// Why record `id` is damaged, or `None` when it is whole: its certificate must
    /// read and match its recorded SHA-256, agree with its own consistency checks
    /// and with the row's identity columns; a kept blob must match the blob
    /// SHA-256; the `parameter` rows must be the certificate's coefficients and
    /// ISCWSA terms. SQLite's own check sees pages, not content: this sees a
    /// flipped bit or a hand edit in any of them. `Err` only when the file cannot
    /// be read.
    pub fn damage(&self, id: i64) -> Result<Option<String>, RecordsError> {
        type Row = (
            String,
            String,
            String,
            i64,
            bool,
            String,
            String,
            i64,
            Option<Vec<u8>>,
        );
        /// The stand and operator columns.
        type Who = (Option<String>, Option<String>);
        let row: rusqlite::Result<Option<(Row, Who)>> = self
            .conn
            .query_row(
                "SELECT certificate, certificate_sha256, probe_id, fit_time_unix, pass, fit_time, \
                 blob_sha256, certificate_version, blob, stand_id, operator \
                 FROM calibration WHERE id = ?1",
                [id],
                |r| {
                    Ok((
                        (
                            r.get(0)?,
                            r.get(1)?,
                            r.get(2)?,
                            r.get(3)?,
                            r.get(4)?,
                            r.get(5)?,
                            r.get(6)?,
                            r.get(7)?,
                            r.get(8)?,
                        ),
                        (r.get(9)?, r.get(10)?),
                    ))
                },
            )
            .optional();
        let row = match row {
            Err(e) if is_content_error(&e) => {
                return Ok(Some(format!(
                    "a column does not read ({}): damaged",
                    reason(&e)
                )))
            }
            r => r.map_err(self.err("cannot read"))?,
        };
        let Some((
            (text, digest, probe, unix, pass, fit_time, blob_sha, version, blob),
            (stand, operator),
        )) = row
        else {
            return Ok(Some("no such record".into()));
        };
        let c = match self.verified(id, &text, &digest) {
            Ok(c) => c,
            Err(RecordsError::BadRecord { why, .. }) => return Ok(Some(why)),
            Err(e) => return Err(e),
        };
        if let Err(why) = crate::certificate::check(&c) {
            return Ok(Some(format!(
                "the stored certificate is inconsistent: {why}"
            )));
        }
        let ident = &c.identity;
        let columns = [
            ("probe_id", ident.probe_id == probe),
            ("fit_time", ident.fit_time == fit_time),
            (
                "fit_time_unix",
                i64::try_from(ident.fit_time_unix).ok() == Some(unix),
            ),
            ("pass", c.verdict.pass == pass),
            ("blob_sha256", ident.blob.sha256 == blob_sha),
            ("certificate_version", i64::from(c.version) == version),
            ("stand_id", ident.stand_id == stand),
            ("operator", ident.operator == operator),
        ];
        if let Some((column, _)) = columns.iter().find(|(_, ok)| !ok) {
            return Ok(Some(format!(
                "column {column} does not match the stored certificate"
            )));
        }
        if let Some(b) = &blob {
            if sha256_hex(b) != blob_sha || b.len() as u64 != ident.blob.bytes {
                return Ok(Some(
                    "the kept blob does not match its recorded SHA-256 (damaged or edited)".into(),
                ));
            }
        }
        let mut st = self
            .conn
            .prepare(
                "SELECT kind, triad, name, value, sigma, unit FROM parameter \
                 WHERE calibration_id = ?1 ORDER BY triad, name",
            )
            .map_err(self.err("cannot read"))?;
        type Param = (String, String, String, f64, Option<f64>, String);
        let stored: rusqlite::Result<Vec<Param>> = st
            .query_map([id], |r| {
                Ok((
                    r.get(0)?,
                    r.get(1)?,
                    r.get(2)?,
                    r.get(3)?,
                    r.get(4)?,
                    r.get(5)?,
                ))
            })
            .map_err(self.err("cannot read"))?
            .collect::<Result<_, _>>();
        let stored = match stored {
            Err(e) if is_content_error(&e) => {
                return Ok(Some(format!(
                    "a parameter row does not read ({}): damaged",
                    reason(&e)
                )))
            }
            r => r.map_err(self.err("cannot read"))?,
        };
        let mut expected: Vec<Param> = c
            .triads
            .iter()
            .flat_map(|t| {
                t.coefficients.iter().map(|k| {
                    (
                        "coefficient".to_string(),
                        t.sensor.clone(),
                        k.name.clone(),
                        k.value,
                        k.sigma,
                        k.unit.clone(),
                    )
                })
            })
            .chain(c.error_terms.iter().filter_map(|e| {
                e.predicted.map(|v| {
                    (
                        "term".to_string(),
                        "iscwsa".to_string(),
                        e.name.clone(),
                        v,
                        None,
                        e.unit.clone(),
                    )
                })
            }))
            .collect();
        expected.sort_by(|a, b| (&a.1, &a.2).cmp(&(&b.1, &b.2)));
        if stored != expected {
            let first = stored
                .iter()
                .zip(&expected)
                .find(|(a, b)| a != b)
                .map_or_else(
                    || {
                        format!(
                            "{} parameter rows, the certificate has {}",
                            stored.len(),
                            expected.len()
                        )
                    },
                    |(a, _)| format!("parameter row {} {} differs from the certificate", a.1, a.2),
                );
            return Ok(Some(first));
        }
        Ok(None)
    }

    /// Whether record `id` exists.
    pub fn exists(&self, id: i64) -> bool {
        self.conn
            .query_row("SELECT 1 FROM calibration WHERE id = ?1", [id], |_| Ok(()))
            .is_ok()
    }

    /// Every record that [`Records::damage`] finds damaged, with why, in id order.
    pub fn verify(&self) -> Result<(usize, Vec<(i64, String)>), RecordsError> {
        let mut st = self
            .conn
            .prepare("SELECT id FROM calibration ORDER BY id")
            .map_err(self.err("cannot read"))?;
        let ids: Vec<i64> = st
            .query_map([], |r| r.get(0))
            .map_err(self.err("cannot read"))?
            .collect::<Result<_, _>>()
            .map_err(self.err("cannot read"))?;
        let mut damaged = Vec::new();
        for id in &ids {
            if let Some(why) = self.damage(*id)? {
                damaged.push((*id, why));
            }
        }
        Ok((ids.len(), damaged))
    }

    /// One record's certificate JSON, as it was added, checked against the digest
    /// recorded with it.
    pub fn certificate_json(&self, id: i64) -> Result<Option<String>, RecordsError> {
        let row: Option<(String, String)> = self
            .conn
            .query_row(
                "SELECT certificate, certificate_sha256 FROM calibration WHERE id = ?1",
                [id],
                |r| Ok((r.get(0)?, r.get(1)?)),
            )
            .optional()
            .map_err(|e| self.row_error(id, e))?;
        row.map(|(text, digest)| self.verified(id, &text, &digest).map(|_| text))
            .transpose()
    }

    /// A read error of record `id`: one that names the record when its content
    /// does not convert (a flipped bit), else SQLite's.
    fn row_error(&self, id: i64, e: rusqlite::Error) -> RecordsError {
        if is_content_error(&e) {
            RecordsError::BadRecord {
                path: self.path.clone(),
                id,
                why: format!("a column does not read ({}): damaged", reason(&e)),
            }
        } else {
            sqlite_error(&self.path, "cannot read")(e)
        }
    }

    /// A stored certificate, parsed and checked against its recorded digest: a
    /// damaged or edited record is an error, never a wrong number.
    fn verified(&self, id: i64, text: &str, digest: &str) -> Result<Certificate, RecordsError> {
        let bad = |why: String| RecordsError::BadRecord {
            path: self.path.clone(),
            id,
            why,
        };
        let c: Certificate = serde_json::from_str(text)
            .map_err(|e| bad(format!("the stored certificate does not read: {e}")))?;
        if canonical_digest(&c) != digest {
            return Err(bad(
                "the stored certificate does not match its recorded SHA-256 (damaged or edited)"
                    .into(),
            ));
        }
        Ok(c)
    }

    /// Every coefficient and ISCWSA term of `probe`'s calibrations as series over
    /// its calibrations (oldest first), from the stored certificates, each checked
    /// against its recorded digest.
    pub fn trend(&self, probe: &str) -> Result<Trend, RecordsError> {
        let calibrations = self.list(Some(probe))?;
        // A record `verify` flags (a flipped bit, a hand-edited column such as its
        // probe id) is never drawn as if it were this probe's calibration.
        let damaged: Vec<String> = calibrations
            .iter()
            .filter_map(|c| c.damaged.as_ref().map(|why| format!("#{} ({why})", c.id)))
            .collect();
        if let (Some(first), false) = (calibrations.first(), damaged.is_empty()) {
            return Err(RecordsError::BadRecord {
                path: self.path.clone(),
                id: first.id,
                why: format!(
                    "the trend of probe {probe} takes in DAMAGED records: {}; restore them \
                     (`records verify` lists them) before drawing it",
                    damaged.join(", ")
                ),
            });
        }
        let mut series: Vec<Series> = Vec::new();
        let mut reference_temps = Vec::with_capacity(calibrations.len());
        let mut temps = Vec::with_capacity(calibrations.len());
        for (index, cal) in calibrations.iter().enumerate() {
            let (text, digest): (String, String) = self
                .conn
                .query_row(
                    "SELECT certificate, certificate_sha256 FROM calibration WHERE id = ?1",
                    [cal.id],
                    |r| Ok((r.get(0)?, r.get(1)?)),
                )
                .map_err(self.err("cannot read"))?;
            let c = self.verified(cal.id, &text, &digest)?;
            reference_temps.push(c.thermal.as_ref().map(|t| t.reference_temp_c));
            temps.push(coefficients_temp(&c));
            // A fit normalizes raw readings by its own full scale (the largest
            // reading), which moves from run to run: c_k is compared as
            // c_k / full_scale^k, the coefficient per raw unit, or a healthy
            // probe's c1 would jump by the full scale's change.
            let coefficients = c.triads.iter().flat_map(|t| {
                t.coefficients.iter().map(move |k| {
                    let power = per_raw_power(&k.name);
                    let per_raw = power
                        .and_then(|(axis, power)| t.full_scale.get(axis).map(|fs| fs.powi(power)))
                        .filter(|d| d.is_finite() && *d != 0.0)
                        .unwrap_or(1.0);
                    // The unit says what is drawn: per raw unit, not per full scale.
                    let unit = match power {
                        Some((_, 1)) => format!("{} per raw unit", k.unit),
                        Some((_, 2)) => format!("{} per raw unit²", k.unit),
                        Some((_, _)) => format!("{} per raw unit³", k.unit),
                        None => k.unit.clone(),
                    };
                    (
                        false,
                        t.sensor.as_str(),
                        k.name.as_str(),
                        unit,
                        k.value / per_raw,
                        k.sigma.map(|s| s / per_raw),
                    )
                })
            });
            let terms = c.error_terms.iter().filter_map(|e| {
                e.predicted
                    .map(|v| (true, "iscwsa", e.name.as_str(), e.unit.clone(), v, None))
            });
            for (term, triad, name, unit, value, sigma) in coefficients.chain(terms) {
                if !value.is_finite() || sigma.is_some_and(|s| !s.is_finite()) {
                    return Err(RecordsError::BadRecord {
                        path: self.path.clone(),
                        id: cal.id,
                        why: format!("{triad} {name} is not a finite number"),
                    });
                }
                let point = Point {
                    calibration: index,
                    value,
                    sigma,
                };
                match series
                    .iter_mut()
                    .find(|s| s.triad == triad && s.name == name)
                {
                    Some(s) => s.points.push(point),
                    None => series.push(Series {
                        term,
                        triad: triad.into(),
                        name: name.into(),
                        unit,
                        points: vec![point],
                    }),
                }
            }
        }
        let thermal: Vec<String> = reference_temps
            .iter()
            .flatten()
            .map(|t| format!("{t:.2} °C"))
            .collect();
        let mut notes = Vec::new();
        if !thermal.is_empty() {
            notes.push(format!(
                "{} of {} calibrations are temperature models: their τ⁰ coefficients are compared, \
                 the model at each one's reference temperature (the middle of its calibrated range: {})",
                thermal.len(),
                reference_temps.len(),
                thermal.join(", ")
            ));
        }
        if temps.iter().any(Option::is_some) && temps.iter().any(Option::is_none) {
            notes.push(
                "calibrations without a recorded stand temperature are compared only with each other"
                    .into(),
            );
        }
        if temps.iter().flatten().any(|t| {
            temps
                .iter()
                .flatten()
                .any(|u| (t - u).abs() > SAME_TEMPERATURE_C)
        }) {
            notes.push(format!(
                "calibrations are compared only with the last one at the same temperature \
                 (within {SAME_TEMPERATURE_C} °C)"
            ));
        }
        let note = (!notes.is_empty()).then(|| notes.join("; "));
        Ok(Trend {
            probe_id: probe.into(),
            calibrations,
            reference_temps_c: reference_temps,
            temps_c: temps,
            note,
            series,
            jumps: Vec::new(),
        })
    }
}

/// Two calibrations whose coefficients hold at temperatures this close (°C) are
/// compared; a probe's coefficients drift with temperature (a thermal model's
/// reference temperature is often tens of degrees from a room-temperature stand).
pub const SAME_TEMPERATURE_C: f64 = 5.0;

/// The temperature a certificate's coefficients hold at: a temperature model's
/// reference temperature, else the mean of its positions' temperatures when every
/// position has one (a single-temperature certificate from a stand with a
/// temperature column).
fn coefficients_temp(c: &Certificate) -> Option<f64> {
    if let Some(t) = &c.thermal {
        return Some(t.reference_temp_c);
    }
    let temps: Option<Vec<f64>> = c.positions.iter().map(|p| p.temp_c).collect();
    let temps = temps.filter(|t| !t.is_empty())?;
    Some(temps.iter().sum::<f64>() / temps.len() as f64).filter(|t| t.is_finite())
}

/// Whether calibrations at temperatures `a` and `b` are compared: both known and
/// within [`SAME_TEMPERATURE_C`], or both unknown.
fn comparable(a: Option<f64>, b: Option<f64>) -> bool {
    match (a, b) {
        (Some(a), Some(b)) => (a - b).abs() <= SAME_TEMPERATURE_C,
        (None, None) => true,
        _ => false,
    }
}

/// The axis (0, 1, 2) and power `k` of a linearization coefficient named `x.c1`
/// etc., whose value scales with the fit's full scale to the power `k`.
fn per_raw_power(name: &str) -> Option<(usize, i32)> {
    let (axis, coeff) = name.split_once(".c")?;
    let axis = ["x", "y", "z"].iter().position(|a| *a == axis)?;
    let k: i32 = coeff.parse().ok()?;
    (1..=3).contains(&k).then_some((axis, k))
}

/// One calibration's value of a parameter.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Point {
    /// Index into [`Trend::calibrations`].
    pub calibration: usize,
    /// Value.
    pub value: f64,
    /// 1σ (coefficients of refined fits; `None` for the ISCWSA terms, which are σ).
    pub sigma: Option<f64>,
}

/// A parameter over successive calibrations.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Series {
    /// An ISCWSA term (else a coefficient).
    pub term: bool,
    /// `accelerometer`, `magnetometer` or `iscwsa`.
    pub triad: String,
    /// Its name (`x.c0`, `ABXY` …).
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Its values, oldest calibration first.
    pub points: Vec<Point>,
}

/// A parameter that moved more between two successive calibrations than their σ
/// allow: `|v₂ − v₁| > k·√(σ₁² + σ₂²)`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Jump {
    /// Index into [`Trend::series`].
    pub series: usize,
    /// `triad name`, for reading.
    pub parameter: String,
    /// The earlier calibration (index into [`Trend::calibrations`]).
    pub from: usize,
    /// The later one.
    pub to: usize,
    /// `v₂ − v₁`.
    pub change: f64,
    /// The change in units of `√(σ₁² + σ₂²)`.
    pub sigmas: f64,
}

/// One probe's trend.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Trend {
    /// The probe.
    pub probe_id: String,
    /// Its calibrations, oldest first.
    pub calibrations: Vec<Summary>,
    /// Per calibration, a temperature model's reference temperature (τ = 0), °C:
    /// its coefficients in the trend are the τ⁰ terms, the model there. `None`
    /// for a single-temperature calibration.
    pub reference_temps_c: Vec<Option<f64>>,
    /// Per calibration, the temperature its coefficients hold at, °C (a model's
    /// reference temperature, a single-temperature stand's mean temperature), when
    /// known: only calibrations at the same temperature are compared.
    pub temps_c: Vec<Option<f64>>,
    /// What the trend compares when temperature models are among the calibrations.
    pub note: Option<String>,
    /// Each parameter and term.
    pub series: Vec<Series>,
    /// The jumps [`Trend::flag_jumps`] found.
    pub jumps: Vec<Jump>,
}

impl Trend {
    /// Flags every coefficient whose change from the last earlier calibration at
    /// the same temperature ([`SAME_TEMPERATURE_C`]) exceeds `k` times the σ of the
    /// difference. Both σ are needed: a paper-method fit (no σ) and the ISCWSA
    /// terms (themselves σ) are drawn, not flagged.
    pub fn flag_jumps(&mut self, k: f64) {
        self.jumps.clear();
        let temp = |i: usize| self.temps_c.get(i).copied().flatten();
        for (si, s) in self.series.iter().enumerate() {
            for (bi, b) in s.points.iter().enumerate() {
                let earlier = s.points.get(..bi).unwrap_or_default();
                let Some(a) = earlier
                    .iter()
                    .rev()
                    .find(|a| comparable(temp(a.calibration), temp(b.calibration)))
                else {
                    continue;
                };
                let (Some(sa), Some(sb)) = (a.sigma, b.sigma) else {
                    continue;
                };
                let d = b.value - a.value;
                let sd = (sa * sa + sb * sb).sqrt();
                if sd > 0.0 && d.abs() > k * sd {
                    self.jumps.push(Jump {
                        series: si,
                        parameter: format!("{} {}", s.triad, s.name),
                        from: a.calibration,
                        to: b.calibration,
                        change: d,
                        sigmas: d / sd,
                    });
                }
            }
        }
    }
}
