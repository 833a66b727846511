//! One writer per output folder: an exclusive OS advisory lock (`flock`) on a lock file in the
//! folder, held while a run writes and released by the OS when the run ends or dies. The lock
//! file holds the holder's process id, so a second writer's error can name it. Python writers
//! (`pcdp-train`) take this same lock through the binding (`pcdp._core.OutputLock`), so Rust and
//! Python writers exclude each other. A lock taken with [`OnRelease::Remove`] deletes its file
//! when released.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

/// The lock file of a folder's single writer (evaluations).
pub const LOCK_FILE: &str = ".pcdp.lock";

/// Errors of taking a folder's lock.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another process writes into the folder.
    #[error(
        "{dir}: another run writes into this folder (process {pid}, lock file {lock}); wait for it to finish or choose another folder"
    )]
    Held {
        /// The folder.
        dir: PathBuf,
        /// The lock file.
        lock: PathBuf,
        /// The holder's process id as its lock file says (`unknown` if unreadable).
        pid: String,
    },
    /// The lock file could not be opened, locked or written.
    #[error("{path}: cannot take the lock: {error}")]
    Io {
        /// The lock file.
        path: PathBuf,
        /// The cause.
        error: std::io::Error,
    },
}

/// What becomes of the lock file when its lock is released.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OnRelease {
    /// The file stays, holding the last holder's pid.
    #[default]
    Keep,
    /// The file is deleted (while the lock is still held, so a writer waiting on the old file
    /// sees, when it re-checks, that the file it locked is gone).
    Remove,
}

/// A held lock; dropping it releases the lock (and, with [`OnRelease::Remove`], deletes its file
/// first).
#[derive(Debug)]
pub struct OutputLock {
    _file: File,
    path: PathBuf,
    on_release: OnRelease,
}

impl OutputLock {
    /// Takes the exclusive lock on `dir/name` (the folder must exist) without waiting, and
    /// writes this process's id into it; the file stays when the lock is released.
    pub fn acquire(dir: &Path, name: &str) -> Result<Self, LockError> {
        Self::acquire_with(dir, name, OnRelease::Keep)
    }

    /// [`Self::acquire`], with `on_release` saying whether the file is deleted on release. A
    /// holder that removes its file may do so between our open and our lock: then the file we
    /// locked is no longer `dir/name` (gone, or a newer file, empty or holding another holder's
    /// id), and the lock is taken again on the file that is there now.
    pub fn acquire_with(dir: &Path, name: &str, on_release: OnRelease) -> Result<Self, LockError> {
        let pid = std::process::id().to_string();
        loop {
            let (file, path) = Self::lock_file(dir, name)?;
            if still_current(&path, &pid) {
                return Ok(Self {
                    _file: file,
                    path,
                    on_release,
                });
            }
        }
    }

    /// Opens `dir/name`, locks it without waiting and writes this process's id into it.
    fn lock_file(dir: &Path, name: &str) -> Result<(File, PathBuf), LockError> {
        let path = dir.join(name);
        let io = |error| LockError::Io {
            path: path.clone(),
            error,
        };
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(io)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let mut pid = String::new();
                let _ = file.read_to_string(&mut pid);
                let pid = pid.trim();
                return Err(LockError::Held {
                    dir: dir.to_path_buf(),
                    lock: path.clone(),
                    pid: if pid.is_empty() { "unknown" } else { pid }.to_string(),
                });
            }
            Err(TryLockError::Error(e)) => return Err(io(e)),
        }
        file.set_len(0).map_err(io)?;
        file.rewind().map_err(io)?;
        writeln!(file, "{}", std::process::id()).map_err(io)?;
        file.flush().map_err(io)?;
        Ok((file, path))
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for OutputLock {
    /// Deletes the file of a lock taken with [`OnRelease::Remove`] while still holding it; the
    /// file handle (and with it the lock) goes after.
    fn drop(&mut self) {
        if self.on_release == OnRelease::Remove {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// Whether the lock file at `path` is still the one `pid` locked and wrote its id into.
fn still_current(path: &Path, pid: &str) -> bool {
    std::fs::read_to_string(path).is_ok_and(|text| text.trim() == pid)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_holder_is_refused_with_the_first_ones_pid_until_it_lets_go() {
        let dir = tempfile::tempdir().unwrap();
        let first = OutputLock::acquire(dir.path(), LOCK_FILE).unwrap();
        let e = OutputLock::acquire(dir.path(), LOCK_FILE).unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains(&dir.path().display().to_string())
                && text.contains(&format!("process {}", std::process::id())),
            "{text}"
        );
        drop(first);
        OutputLock::acquire(dir.path(), LOCK_FILE).unwrap();
        assert!(dir.path().join(LOCK_FILE).exists(), "a kept file stays");
    }

    #[test]
    fn a_removing_lock_deletes_its_file_on_release_and_excludes_until_then() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join(".m.lock");
        let held = OutputLock::acquire_with(dir.path(), ".m.lock", OnRelease::Remove).unwrap();
        assert_eq!(held.path(), file);
        let pid = std::fs::read_to_string(&file).unwrap();
        assert_eq!(pid.trim(), std::process::id().to_string());
        let e = OutputLock::acquire_with(dir.path(), ".m.lock", OnRelease::Remove).unwrap_err();
        assert!(matches!(e, LockError::Held { .. }), "{e}");
        drop(held);
        assert!(!file.exists(), "the file goes on release");
        let again = OutputLock::acquire_with(dir.path(), ".m.lock", OnRelease::Remove).unwrap();
        drop(again);
        assert!(!file.exists());
    }

    #[test]
    fn a_lock_whose_file_was_replaced_is_not_current() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join(LOCK_FILE);
        let pid = std::process::id().to_string();
        assert!(!still_current(&file, &pid), "a missing file");
        std::fs::write(&file, "").unwrap();
        assert!(!still_current(&file, &pid), "a newer, empty file");
        std::fs::write(&file, "1\n").unwrap();
        assert!(!still_current(&file, &pid), "another holder's file");
        std::fs::write(&file, format!("{pid}\n")).unwrap();
        assert!(still_current(&file, &pid));
    }
}
