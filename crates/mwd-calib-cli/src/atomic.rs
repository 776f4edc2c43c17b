//! Output files are written whole or not at all: a temporary file beside the target,
//! flushed to disk, then renamed over it. So that the rename never does harm:
//!
//! - Only a regular file is ever replaced. A directory, device node, FIFO or socket
//!   named by `-o` is refused ([`check_output`] says so before any long work starts),
//!   and so is a private key or an SQLite database (a records file): no output
//!   replaces one. [`crate::files`] also keeps an output off the command's inputs.
//! - A symbolic link is followed deliberately: its target file is replaced, in the
//!   target's own directory, and the link stays.
//! - A new file gets the mode the umask gives (`0666 & !umask`); a replaced file
//!   keeps its mode.
//! - The temporary file is removed on an error, on SIGINT, SIGTERM and SIGHUP
//!   (the handler exits with status 130), and — since SIGKILL cannot be caught — a
//!   later write beside the same target removes temporaries left by processes that
//!   no longer exist (their names carry the writer's pid).

use anyhow::{bail, Context, Result};
use std::fs::{self, Permissions};
use std::io::Write;
use std::os::unix::fs::{FileTypeExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, Once};

/// Temporary files being written now; removed by the signal handler.
static IN_PROGRESS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn install_signal_cleanup() {
    static INSTALL: Once = Once::new();
    INSTALL.call_once(|| {
        // Best effort: another handler already installed (a library user's) wins.
        let _ = ctrlc::set_handler(|| {
            remove_in_progress();
            eprintln!("mwd-calib: interrupted; no output was written");
            std::process::exit(130);
        });
    });
}

fn remove_in_progress() {
    if let Ok(list) = IN_PROGRESS.lock() {
        for p in list.iter() {
            let _ = fs::remove_file(p);
        }
    }
}

fn track(p: &Path, on: bool) {
    if let Ok(mut list) = IN_PROGRESS.lock() {
        if on {
            list.push(p.to_path_buf());
        } else {
            list.retain(|q| q != p);
        }
    }
}

/// What kind of thing a path names, in words, when it is not a regular file.
pub(crate) fn not_regular(ft: fs::FileType) -> Option<&'static str> {
    if ft.is_file() {
        None
    } else if ft.is_dir() {
        Some("a directory")
    } else if ft.is_block_device() || ft.is_char_device() {
        Some("a device node")
    } else if ft.is_fifo() {
        Some("a FIFO")
    } else if ft.is_socket() {
        Some("a socket")
    } else {
        Some("not a regular file")
    }
}

/// The file an output path will replace: `path` itself, or the file its symbolic
/// links lead to (which need not exist yet).
pub(crate) fn resolve(path: &Path) -> Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let link = fs::read_link(&p)
                    .with_context(|| format!("{}: cannot read the symbolic link", p.display()))?;
                p = match p.parent() {
                    Some(dir) if link.is_relative() => dir.join(link),
                    _ => link,
                };
            }
            _ => return Ok(p),
        }
    }
    bail!("{}: too many levels of symbolic links", path.display())
}

fn directory_of(p: &Path) -> &Path {
    match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Checks, before any long work, that `path` can be written as an output: it is a
/// regular file or does not exist yet, and its directory exists.
pub fn check_output(path: &Path) -> Result<()> {
    let target = resolve(path)?;
    match fs::metadata(&target) {
        Ok(m) => {
            if let Some(kind) = not_regular(m.file_type()) {
                bail!(
                    "{}: is {kind}; an output must be a regular file (or a new name)",
                    path.display()
                );
            }
            if let Some(kind) = crate::files::precious_kind(&target) {
                bail!(
                    "{}: is {kind}; an output never replaces one (choose another name)",
                    path.display()
                );
            }
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(e).with_context(|| format!("{}: cannot write here", path.display())),
    }
    let dir = directory_of(&target);
    match fs::metadata(dir) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => bail!("{}: {} is not a directory", path.display(), dir.display()),
        Err(_) => bail!(
            "{}: the directory {} does not exist",
            path.display(),
            dir.display()
        ),
    }
}

/// Removes temporaries beside `target` left by writers that were killed.
fn remove_stale(dir: &Path, prefix: &str) {
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(rest) = name.to_str().and_then(|n| n.strip_prefix(prefix)) else {
            continue;
        };
        let pid = rest.split('.').next().unwrap_or("");
        let alive = pid.parse::<u32>().is_ok_and(|pid| {
            pid == std::process::id() || Path::new("/proc").join(pid.to_string()).exists()
        });
        if !alive && rest.ends_with(".tmp") {
            let _ = fs::remove_file(e.path());
        }
    }
}

/// An output file being written: a temporary file beside the target that
/// [`AtomicFile::commit`] renames over it. Dropped without a commit (an error, a
/// panic) it is removed; SIGINT, SIGTERM and SIGHUP remove it too. Lets a command
/// stream its output (a row at a time) and still replace the target whole or not
/// at all.
pub struct AtomicFile {
    tmp: Option<std::io::BufWriter<tempfile::NamedTempFile>>,
    tmp_path: PathBuf,
    target: PathBuf,
    shown: PathBuf,
}

impl AtomicFile {
    /// Starts writing `path` (see the module docs for what is refused).
    pub fn create(path: &Path) -> Result<Self> {
        check_output(path)?;
        let target = resolve(path)?;
        let dir = directory_of(&target);
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let prefix = format!(".{name}.mwd-calib.");
        remove_stale(dir, &prefix);
        let mode = fs::metadata(&target)
            .map(|m| m.permissions().mode() & 0o7777)
            .unwrap_or(0o666);
        install_signal_cleanup();
        let tmp = tempfile::Builder::new()
            .prefix(&format!("{prefix}{}.", std::process::id()))
            .suffix(".tmp")
            .permissions(Permissions::from_mode(mode))
            .tempfile_in(dir)
            .with_context(|| {
                format!(
                    "{}: cannot create a temporary file in {}",
                    path.display(),
                    dir.display()
                )
            })?;
        let tmp_path = tmp.path().to_path_buf();
        track(&tmp_path, true);
        Ok(Self {
            tmp: Some(std::io::BufWriter::with_capacity(64 * 1024, tmp)),
            tmp_path,
            target,
            shown: path.to_path_buf(),
        })
    }

    /// Flushes the temporary file to disk and renames it over the target.
    pub fn commit(mut self) -> Result<()> {
        let shown = self.shown.clone();
        let target = self.target.clone();
        let tmp_path = self.tmp_path.clone();
        let Some(tmp) = self.tmp.take() else {
            bail!("{}: already written", shown.display());
        };
        let result = tmp
            .into_inner()
            .map_err(|e| e.into_error())
            .and_then(|tmp| tmp.as_file().sync_all().map(|()| tmp))
            .with_context(|| format!("{}: cannot write", shown.display()))
            .and_then(|tmp| {
                tmp.persist(&target)
                    .map(drop)
                    .map_err(|e| e.error)
                    .with_context(|| format!("{}: cannot replace", shown.display()))
            });
        track(&tmp_path, false);
        result
    }
}

impl AtomicFile {
    fn open(&mut self) -> std::io::Result<&mut std::io::BufWriter<tempfile::NamedTempFile>> {
        self.tmp
            .as_mut()
            .ok_or_else(|| std::io::Error::other("output already committed"))
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.open()?.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.open()?.flush()
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        // The NamedTempFile removes itself (unless committed); forget it here.
        track(&self.tmp_path, false);
    }
}

/// Writes `bytes` to `path` atomically (see the module docs for what is refused).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes)
        .with_context(|| format!("{}: cannot write", path.display()))?;
    f.commit()
}

/// Where a streaming command writes: an [`AtomicFile`] or standard output.
pub enum Output {
    /// A file, replaced whole on [`Output::finish`].
    File(AtomicFile),
    /// Standard output (`None` or `-`).
    Stdout(std::io::BufWriter<std::io::Stdout>),
}

impl Output {
    /// Opens `path` (or standard output for `None` or `-`).
    pub fn open(path: Option<&Path>) -> Result<Self> {
        Ok(match path {
            Some(p) if p != Path::new("-") => Output::File(AtomicFile::create(p)?),
            _ => Output::Stdout(std::io::BufWriter::new(std::io::stdout())),
        })
    }

    /// Commits the file, or flushes standard output.
    pub fn finish(self) -> Result<()> {
        match self {
            Output::File(f) => f.commit(),
            Output::Stdout(mut o) => o.flush().context("cannot write to standard output"),
        }
    }
}

impl Write for Output {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self {
            Output::File(f) => f.write(buf),
            Output::Stdout(o) => o.write(buf),
        }
    }
    fn flush(&mut self) -> std::io::Result<()> {
        match self {
            Output::File(f) => f.flush(),
            Output::Stdout(o) => o.flush(),
        }
    }
}

/// Writes to `path`, or to standard output when `path` is `None` or `-`.
pub fn write_output(path: Option<&Path>, bytes: &[u8]) -> Result<()> {
    match path {
        Some(p) if p != Path::new("-") => write_atomic(p, bytes),
        _ => {
            let mut out = std::io::stdout().lock();
            out.write_all(bytes)
                .and_then(|()| out.flush())
                .context("cannot write to standard output")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_symlink_is_followed_and_kept() {
        let d = tempfile::tempdir().unwrap();
        let real = d.path().join("real.cal");
        fs::write(&real, b"old").unwrap();
        let link = d.path().join("link.cal");
        std::os::unix::fs::symlink("real.cal", &link).unwrap();
        write_atomic(&link, b"new").unwrap();
        assert!(fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(fs::read(&real).unwrap(), b"new");
    }

    #[test]
    fn a_replaced_file_keeps_its_mode() {
        let d = tempfile::tempdir().unwrap();
        let f = d.path().join("out.csv");
        fs::write(&f, b"old").unwrap();
        fs::set_permissions(&f, Permissions::from_mode(0o640)).unwrap();
        write_atomic(&f, b"new").unwrap();
        assert_eq!(
            fs::metadata(&f).unwrap().permissions().mode() & 0o777,
            0o640
        );
    }

    #[test]
    fn a_directory_is_refused_and_left_alone() {
        let d = tempfile::tempdir().unwrap();
        let e = write_atomic(d.path(), b"x").unwrap_err().to_string();
        assert!(e.contains("is a directory"), "{e}");
        assert!(d.path().is_dir());
    }

    #[test]
    fn a_missing_directory_is_refused_before_work() {
        let d = tempfile::tempdir().unwrap();
        let e = check_output(&d.path().join("nope/out.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("does not exist"), "{e}");
    }

    #[test]
    fn a_dead_writers_temporary_is_removed() {
        let d = tempfile::tempdir().unwrap();
        // pid 0 never names a live user process in /proc.
        let stale = d.path().join(".out.csv.mwd-calib.0.abc123.tmp");
        fs::write(&stale, b"half").unwrap();
        let other = d.path().join(".other.csv.mwd-calib.0.abc123.tmp");
        fs::write(&other, b"half").unwrap();
        write_atomic(&d.path().join("out.csv"), b"whole").unwrap();
        assert!(!stale.exists());
        assert!(other.exists(), "only the same target's temporaries go");
        let names: Vec<_> = fs::read_dir(d.path()).unwrap().flatten().collect();
        assert_eq!(names.len(), 2, "{names:?}");
    }
}
