//! Output files that appear whole or not at all.
//!
//! An [`OutputFile`] is written to a temporary file in the target's own
//! folder (`.NAME.PID-N.tmp`, so the rename stays on one file system) and
//! renamed over the target once complete ([`OutputFile::persist`]): a
//! reader never sees a partial file, and a run that fails or is killed
//! leaves the previous file (if any) untouched. Dropping an `OutputFile`
//! that was not persisted removes its temporary file.
//!
//! A symbolic link is followed (the file it names is replaced, the link
//! stays). A process killed outright (SIGKILL, power loss) can leave its
//! hidden temporary file behind, never a partial target.
//!
//! A target that exists and is not a regular file (`/dev/null`,
//! `/dev/full`, a named pipe) is written in place: it cannot be replaced by
//! a rename, and it holds no previous content to protect.

#[cfg(test)]
mod tests;

use std::fs::{File, OpenOptions};
use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Distinguishes the temporary files of one process.
static COUNTER: AtomicU64 = AtomicU64::new(0);

/// A file being written under a temporary name (module doc).
#[derive(Debug)]
pub struct OutputFile {
    target: PathBuf,
    /// The temporary file; `None` for a target written in place, or once
    /// persisted or discarded.
    temp: Option<PathBuf>,
}

/// Whether `path` exists and is something other than a regular file or a
/// symbolic link to one (a device, a named pipe, a socket).
pub fn is_special(path: &Path) -> bool {
    std::fs::metadata(path).is_ok_and(|m| !m.is_file() && !m.is_dir())
}

/// The temporary name used for `target`: `.NAME.PID-N.tmp` beside it.
fn temp_name(target: &Path) -> PathBuf {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    target.with_file_name(format!(".{name}.{}-{n}.tmp", std::process::id()))
}

impl OutputFile {
    /// Creates the temporary file for `target` (empty), which fails at once
    /// where the folder cannot be written or `target` is a folder; a special target
    /// ([`is_special`]) is not opened yet (opening a named pipe waits for
    /// its reader).
    pub fn reserve(target: impl AsRef<Path>) -> io::Result<Self> {
        let mut target = target.as_ref().to_path_buf();
        // A symbolic link is followed: its target is replaced, the link kept.
        if std::fs::symlink_metadata(&target).is_ok_and(|m| m.file_type().is_symlink()) {
            if let Ok(resolved) = std::fs::canonicalize(&target) {
                target = resolved;
            }
        }
        if target.is_dir() {
            return Err(io::Error::new(io::ErrorKind::IsADirectory, "is a folder"));
        }
        if is_special(&target) {
            return Ok(Self { target, temp: None });
        }
        let temp = temp_name(&target);
        OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temp)?;
        Ok(Self {
            target,
            temp: Some(temp),
        })
    }

    /// The final path.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// The path being written: the temporary file, or the target itself
    /// when it is written in place.
    pub fn writing_path(&self) -> &Path {
        self.temp.as_deref().unwrap_or(&self.target)
    }

    /// Opens the path being written, truncated.
    pub fn open(&self) -> io::Result<File> {
        match &self.temp {
            Some(t) => OpenOptions::new().write(true).truncate(true).open(t),
            None => File::create(&self.target),
        }
    }

    /// Flushes the temporary file to disk and renames it over the target.
    /// On error the temporary file is removed and the target left as it
    /// was.
    pub fn persist(mut self) -> io::Result<()> {
        let Some(temp) = self.temp.take() else {
            return Ok(());
        };
        let done = File::open(&temp)
            .and_then(|f| f.sync_all())
            .and_then(|()| std::fs::rename(&temp, &self.target));
        if done.is_err() {
            let _ = std::fs::remove_file(&temp);
        }
        done
    }

    /// Writes `bytes` as the whole file and persists it.
    pub fn commit(self, bytes: &[u8]) -> io::Result<()> {
        use io::Write as _;
        let mut f = self.open()?;
        f.write_all(bytes)?;
        f.flush()?;
        drop(f);
        self.persist()
    }

    /// Removes the temporary file (the target is left as it was).
    pub fn discard(mut self) {
        self.remove_temp();
    }

    fn remove_temp(&mut self) {
        if let Some(t) = self.temp.take() {
            let _ = std::fs::remove_file(t);
        }
    }
}

impl Drop for OutputFile {
    fn drop(&mut self) {
        self.remove_temp();
    }
}
