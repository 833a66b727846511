//! One writer per output folder: an exclusive OS advisory lock (`flock`) on a lock file in the
//! folder, held while a run writes and released by the OS when the run ends or dies. The lock
//! file holds the holder's process id, so a second writer's error can name it. Python's
//! `pcdp.out_lock` takes the same lock, so Rust and Python writers exclude each other.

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

/// A held lock; dropping it releases the lock (the file stays, holding the last pid).
#[derive(Debug)]
pub struct OutputLock {
    _file: File,
    path: PathBuf,
}

impl OutputLock {
    /// Takes the exclusive lock on `dir/name` (the folder must exist) without waiting, and
    /// writes this process's id into it.
    pub fn acquire(dir: &Path, name: &str) -> Result<Self, LockError> {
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
        Ok(Self { _file: file, path })
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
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
    }
}
