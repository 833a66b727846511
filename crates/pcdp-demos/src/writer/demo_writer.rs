//! [`DemoWriter`]: episodes into rotating files of one folder, or into one named file; a
//! failed write ends the file.

use std::collections::BTreeMap;
use std::fs::OpenOptions;
use std::path::{Path, PathBuf};

use super::encoded::EncodedEpisode;
use super::mcap_file::{OpenFile, io_cause};
use super::names::{create_file, rename_new};
use crate::DemoError;

/// Default rotation size of a file in MB (`pcdp demos --rotate-mb`, Python's
/// `pcdp.constants.DEFAULT_ROTATE_MB`).
pub const DEFAULT_ROTATE_MB: u64 = 64;
/// Default rotation size of a file in bytes (64 MiB).
pub const DEFAULT_ROTATE_BYTES: u64 = DEFAULT_ROTATE_MB << 20;

/// Writes episodes into rotating MCAP files of one folder.
pub struct DemoWriter {
    dir: PathBuf,
    prefix: String,
    next_part: u32,
    rotate_bytes: u64,
    metadata: BTreeMap<String, String>,
    current: Option<OpenFile>,
    closed: Vec<PathBuf>,
    /// A single-file writer's (temporary, final) paths.
    single: Option<(PathBuf, PathBuf)>,
}

impl DemoWriter {
    /// A writer into `dir` (created if missing) with file prefix `prefix`; `metadata` goes into
    /// every file's metadata record beside the schema version. Part numbers continue after any
    /// file of the same prefix already in the folder.
    pub fn new(
        dir: &Path,
        prefix: &str,
        rotate_bytes: u64,
        metadata: BTreeMap<String, String>,
    ) -> Result<Self, DemoError> {
        std::fs::create_dir_all(dir).map_err(|e| DemoError::io(dir, e))?;
        let mut next_part = 0;
        let start = format!("{prefix}-part");
        for entry in std::fs::read_dir(dir).map_err(|e| DemoError::io(dir, e))? {
            let name = entry
                .map_err(|e| DemoError::io(dir, e))?
                .file_name()
                .to_string_lossy()
                .into_owned();
            if let Some(rest) = name.strip_prefix(&start)
                && let Some(num) = rest.split('.').next()
                && let Ok(n) = num.parse::<u32>()
            {
                next_part = next_part.max(n + 1);
            }
        }
        Ok(Self {
            dir: dir.into(),
            prefix: prefix.into(),
            next_part,
            rotate_bytes: rotate_bytes.max(1),
            metadata,
            current: None,
            closed: Vec::new(),
            single: None,
        })
    }

    /// A writer of the one file `done` (no rotation), written as `done` + `temp_suffix` until
    /// finished; `temp_suffix` is the part of the name after `.mcap`, e.g. `.mcap.repairing`.
    /// The finished file replaces any file at `done`.
    pub fn single(
        done: &Path,
        temp_suffix: &str,
        metadata: BTreeMap<String, String>,
    ) -> Result<Self, DemoError> {
        let s = done.to_string_lossy();
        let temp = PathBuf::from(format!(
            "{}{temp_suffix}",
            s.strip_suffix(".mcap").unwrap_or(&s)
        ));
        Ok(Self {
            dir: done.parent().map(Path::to_path_buf).unwrap_or_default(),
            prefix: String::new(),
            next_part: 0,
            rotate_bytes: u64::MAX,
            metadata,
            current: None,
            closed: Vec::new(),
            single: Some((temp, done.to_path_buf())),
        })
    }

    /// Writes one episode as one chunk and flushes it; rotates the file when it is full. On a
    /// failed write the file is ended (see the module docs) and the error names it.
    pub fn write(&mut self, episode: &EncodedEpisode) -> Result<(), DemoError> {
        if self.current.is_none() {
            self.current = Some(self.open()?);
        }
        let f = self.current.as_mut().expect("opened above");
        match f.append(episode) {
            Ok(size) => {
                f.good_len = size;
                f.episodes += 1;
                if size >= self.rotate_bytes {
                    self.close_current()?;
                }
                Ok(())
            }
            Err(error) => Err(self.abandon(
                format!("cannot write episode {}", episode.header.index),
                error,
            )),
        }
    }

    /// Ends the open file after a failed write (see [`Self::end`]).
    fn abandon(&mut self, what: String, error: std::io::Error) -> DemoError {
        match self.current.take() {
            Some(f) => {
                let OpenFile {
                    writer,
                    partial,
                    good_len,
                    episodes,
                    ..
                } = f;
                // Dropping the MCAP writer tries to finish the file; what it writes is cut off.
                drop(writer);
                self.end(partial, good_len, episodes, what, error)
            }
            None => DemoError::WriteFailed {
                path: self.dir.clone(),
                what,
                error,
                kept: String::new(),
            },
        }
    }

    /// Ends the file `partial` (its writer dropped) after a failed write: cuts it back to its
    /// `good_len` bytes of complete episodes (a rotating writer's `.partial` file, which readers
    /// read and a resume closes) or removes it (no complete episode, or a single-file writer's
    /// temporary file); the error says which.
    fn end(
        &self,
        partial: PathBuf,
        good_len: u64,
        episodes: u64,
        what: String,
        error: std::io::Error,
    ) -> DemoError {
        let kept = if self.single.is_none() && episodes > 0 {
            let cut = OpenOptions::new()
                .write(true)
                .open(&partial)
                .and_then(|file| file.set_len(good_len));
            match cut {
                Ok(()) => format!(
                    "; the file keeps its {episodes} complete episode(s) under its temporary \
                     name, which readers read and a resume (--resume) closes"
                ),
                Err(e) => format!(
                    "; cutting it back to its {episodes} complete episode(s) failed too ({e})"
                ),
            }
        } else {
            match std::fs::remove_file(&partial) {
                Ok(()) => "; the unfinished file was removed".to_string(),
                Err(e) => format!("; removing the unfinished file failed too ({e})"),
            }
        };
        DemoError::WriteFailed {
            path: partial,
            what,
            error,
            kept,
        }
    }

    /// Closes the open file, if any, and returns every file closed by this writer.
    pub fn finish(mut self) -> Result<Vec<PathBuf>, DemoError> {
        self.close_current()?;
        Ok(std::mem::take(&mut self.closed))
    }

    fn close_current(&mut self) -> Result<(), DemoError> {
        let Some(f) = self.current.as_mut() else {
            return Ok(());
        };
        if let Err(e) = f.writer.finish() {
            return Err(self.abandon("cannot close the file".into(), io_cause(e)));
        }
        let OpenFile {
            writer,
            partial,
            done,
            good_len,
            episodes,
            ..
        } = self.current.take().expect("checked above");
        // The summary and footer are in the buffer still: flush it, and say if that fails.
        let flushed = writer
            .into_inner()
            .into_inner()
            .map_err(|e| e.into_error())
            .and_then(|file| file.sync_all());
        if let Err(e) = flushed {
            return Err(self.end(
                partial,
                good_len,
                episodes,
                "cannot close the file".into(),
                e,
            ));
        }
        if self.single.is_some() {
            // The caller named this file: it replaces what was there, whole.
            std::fs::rename(&partial, &done).map_err(|e| DemoError::io(&partial, e))?;
        } else {
            rename_new(&partial, &done)?;
        }
        self.closed.push(done);
        Ok(())
    }

    /// Creates the next file and starts it; a file that cannot be started is removed.
    fn open(&mut self) -> Result<OpenFile, DemoError> {
        let (file, partial, done) = create_file(
            &self.dir,
            &self.prefix,
            &mut self.next_part,
            self.single.as_ref(),
        )?;
        match OpenFile::start(file, &partial, &self.metadata) {
            Ok(f) => Ok(OpenFile { done, ..f }),
            Err(error) => {
                let _ = std::fs::remove_file(&partial);
                Err(DemoError::WriteFailed {
                    path: partial,
                    what: "cannot start the file".into(),
                    error,
                    kept: "; the unfinished file was removed".into(),
                })
            }
        }
    }
}
