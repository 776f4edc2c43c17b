//! The files one command reads and writes, checked against each other before any
//! work: an output never replaces one of the command's inputs, two outputs never
//! land on the same file, and a records database is only ever opened as one.
//!
//! Files are compared as files, not as names: an existing file by its device and
//! inode (so a symbolic link, a hard link or `dir/../file` is the file it leads
//! to), a path that does not exist yet by its directory's canonical path and its
//! name (after its symbolic links). Every command declares its files in a
//! [`Files`] and calls [`Files::check`] first; each output is also checked by
//! [`check_output`] (regular file or new name, never a private key or a records
//! database).

use crate::atomic::check_output;
use anyhow::{bail, Context, Result};
use std::ffi::OsString;
use std::fs;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

/// How a command uses a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Use {
    /// Read only.
    Input,
    /// Replaced whole (atomically).
    Output,
    /// A records database: read and changed in place by SQLite.
    Database,
}

/// Which file a path names.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Identity {
    /// An existing file: device and inode.
    Inode(u64, u64),
    /// A file to be created: its directory (canonical) and name.
    Name(PathBuf, OsString),
}

/// One declared file.
#[derive(Debug, Clone)]
struct Entry<'a> {
    what: String,
    path: &'a Path,
    used: Use,
}

/// A command's inputs and outputs (see the module docs).
#[derive(Debug, Clone, Default)]
pub struct Files<'a> {
    entries: Vec<Entry<'a>>,
}

/// Standard input or output (`-`): no file to compare.
fn is_stdio(p: &Path) -> bool {
    p == Path::new("-")
}

impl<'a> Files<'a> {
    /// No files yet.
    pub fn new() -> Self {
        Self::default()
    }

    fn push(mut self, what: &str, path: Option<&'a Path>, used: Use) -> Self {
        if let Some(path) = path.filter(|p| !is_stdio(p)) {
            self.entries.push(Entry {
                what: what.to_string(),
                path,
                used,
            });
        }
        self
    }

    /// A file the command reads (`what` names it in messages: the flag or argument).
    pub fn input(self, what: &str, path: &'a Path) -> Self {
        self.push(what, Some(path), Use::Input)
    }

    /// An optional input.
    pub fn input_opt(self, what: &str, path: Option<&'a Path>) -> Self {
        self.push(what, path, Use::Input)
    }

    /// Several inputs of one kind.
    pub fn inputs<I>(mut self, what: &str, paths: I) -> Self
    where
        I: IntoIterator<Item = &'a PathBuf>,
    {
        for p in paths {
            self = self.push(what, Some(p.as_path()), Use::Input);
        }
        self
    }

    /// A file the command writes (replaced whole).
    pub fn output(self, what: &str, path: &'a Path) -> Self {
        self.push(what, Some(path), Use::Output)
    }

    /// An optional output.
    pub fn output_opt(self, what: &str, path: Option<&'a Path>) -> Self {
        self.push(what, path, Use::Output)
    }

    /// A records database the command opens (and may change in place).
    pub fn database(self, what: &str, path: &'a Path) -> Self {
        self.push(what, Some(path), Use::Database)
    }

    /// An optional records database.
    pub fn database_opt(self, what: &str, path: Option<&'a Path>) -> Self {
        self.push(what, path, Use::Database)
    }

    /// Checks every pair of files that involves an output or a database (the first
    /// collision is refused, naming both), then each output and database on its own.
    pub fn check(&self) -> Result<()> {
        let ids: Vec<Option<Identity>> = self.entries.iter().map(|e| identity(e.path)).collect();
        for (i, (a, ia)) in self.entries.iter().zip(&ids).enumerate() {
            for (b, ib) in self.entries.iter().zip(&ids).skip(i + 1) {
                if a.used == Use::Input && b.used == Use::Input {
                    continue;
                }
                if let (Some(ia), Some(ib)) = (ia, ib) {
                    if ia == ib {
                        bail!("{}", collision(a, b));
                    }
                }
            }
        }
        for e in &self.entries {
            match e.used {
                Use::Output => check_output(e.path)?,
                Use::Database => check_database(e.path)?,
                Use::Input => {}
            }
        }
        Ok(())
    }
}

/// The refusal for two declarations of one file.
fn collision(a: &Entry<'_>, b: &Entry<'_>) -> String {
    let (first, second) = match (a.used, b.used) {
        // The one written is named first.
        (Use::Input, _) => (b, a),
        _ => (a, b),
    };
    let why = match (first.used, second.used) {
        (Use::Output, Use::Input) => "an output never replaces an input",
        (Use::Output, Use::Output) => "two outputs would overwrite each other",
        (Use::Output, Use::Database) | (Use::Database, Use::Output) => {
            "an output never replaces a records database"
        }
        (Use::Database, Use::Input) => "a records database is never written over an input",
        _ => "one file cannot be both",
    };
    format!(
        "{} {} and {} {} are the same file: {why} (choose another name)",
        first.what,
        first.path.display(),
        second.what,
        second.path.display()
    )
}

/// The file `path` names: its inode when it exists (through its symbolic links),
/// else its directory's canonical path and its name; `None` when neither can be
/// found (a missing directory: the command's own check names it).
fn identity(path: &Path) -> Option<Identity> {
    if let Ok(m) = fs::metadata(path) {
        return Some(Identity::Inode(m.dev(), m.ino()));
    }
    let target = crate::atomic::resolve(path).ok()?;
    let name = target.file_name()?.to_os_string();
    let dir = match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let dir = fs::canonicalize(dir).ok()?;
    Some(Identity::Name(dir, name))
}

/// What an existing regular file at `path` holds that no output may replace: a
/// private key or an SQLite database, by their first bytes.
pub(crate) fn precious_kind(path: &Path) -> Option<&'static str> {
    use std::io::Read;
    let mut head = [0u8; 128];
    let n = fs::File::open(path)
        .and_then(|f| {
            let mut f = f.take(head.len() as u64);
            let mut n = 0;
            loop {
                let k = f.read(head.get_mut(n..).unwrap_or_default())?;
                if k == 0 {
                    break Ok(n);
                }
                n += k;
            }
        })
        .ok()?;
    let head = head.get(..n)?;
    if head.starts_with(b"SQLite format 3\0") {
        return Some("an SQLite database (a records file?)");
    }
    let text = String::from_utf8_lossy(head);
    let text = text.trim_start();
    if text.starts_with("-----BEGIN") && text.contains("PRIVATE KEY-----") {
        return Some("a private key");
    }
    None
}

/// Checks, before SQLite opens it, that a records file is a regular file (through
/// its symbolic links) or a new name in an existing directory: a FIFO would block
/// the open forever, and a device (`/dev/null`) would have SQLite create its
/// journal beside it.
pub fn check_database(path: &Path) -> Result<()> {
    match fs::metadata(path) {
        Ok(m) if m.is_file() => Ok(()),
        Ok(m) => {
            let ft = m.file_type();
            let kind = crate::atomic::not_regular(ft).unwrap_or("not a regular file");
            bail!(
                "{}: is {kind}; a records file must be a regular file (or a new name)",
                path.display()
            )
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            if fs::symlink_metadata(path).is_ok() {
                bail!(
                    "{}: a symbolic link to nothing; a records file must be a regular file (or a new name)",
                    path.display()
                );
            }
            Ok(())
        }
        Err(e) => Err(e).with_context(|| format!("{}: cannot open", path.display())),
    }
}

/// Whether `a` and `b` name the same file (see the module docs).
pub fn same_file(a: &Path, b: &Path) -> bool {
    matches!((identity(a), identity(b)), (Some(x), Some(y)) if x == y)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(f: &Files<'_>) -> String {
        f.check().unwrap_err().to_string()
    }

    #[test]
    fn a_symlink_hard_link_and_dotdot_are_the_input() {
        let d = tempfile::tempdir().unwrap();
        let input = d.path().join("s3.csv");
        fs::write(&input, b"data").unwrap();
        let sym = d.path().join("sym.csv");
        std::os::unix::fs::symlink("s3.csv", &sym).unwrap();
        let hard = d.path().join("hard.csv");
        fs::hard_link(&input, &hard).unwrap();
        fs::create_dir(d.path().join("sub")).unwrap();
        let dotdot = d.path().join("sub/../s3.csv");
        for out in [&input, &sym, &hard, &dotdot] {
            let e = err(&Files::new().input("STAND", &input).output("-o", out));
            assert!(e.contains("an output never replaces an input"), "{e}");
            assert!(e.contains("STAND") && e.contains("-o"), "{e}");
        }
        assert!(Files::new()
            .input("STAND", &input)
            .output("-o", &d.path().join("s3.cal"))
            .check()
            .is_ok());
    }

    #[test]
    fn two_new_outputs_by_different_spellings_collide() {
        let d = tempfile::tempdir().unwrap();
        fs::create_dir(d.path().join("sub")).unwrap();
        let a = d.path().join("new.json");
        let b = d.path().join("sub/../new.json");
        let e = err(&Files::new().output("--a", &a).output("--b", &b));
        assert!(e.contains("two outputs would overwrite each other"), "{e}");
        // A dangling link leads to the new file it would create.
        let link = d.path().join("link.json");
        std::os::unix::fs::symlink("new.json", &link).unwrap();
        let e = err(&Files::new().output("--a", &a).output("--b", &link));
        assert!(e.contains("two outputs"), "{e}");
    }

    #[test]
    fn a_key_or_a_database_is_never_an_output() {
        let d = tempfile::tempdir().unwrap();
        let key = d.path().join("k.key");
        fs::write(&key, "-----BEGIN PRIVATE KEY-----\nMC4CAQ...\n").unwrap();
        let e = check_output(&key).unwrap_err().to_string();
        assert!(e.contains("a private key"), "{e}");
        let db = d.path().join("fleet.sqlite");
        fs::write(&db, b"SQLite format 3\0rest").unwrap();
        let e = check_output(&db).unwrap_err().to_string();
        assert!(e.contains("SQLite database"), "{e}");
    }

    #[test]
    fn a_database_must_be_a_regular_file_or_new() {
        let d = tempfile::tempdir().unwrap();
        let link = d.path().join("null.sqlite");
        std::os::unix::fs::symlink("/dev/null", &link).unwrap();
        let e = check_database(&link).unwrap_err().to_string();
        assert!(e.contains("a device node"), "{e}");
        assert!(check_database(&d.path().join("new.sqlite")).is_ok());
        let e = check_database(d.path()).unwrap_err().to_string();
        assert!(e.contains("a directory"), "{e}");
    }
}
