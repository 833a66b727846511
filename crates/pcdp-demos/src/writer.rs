//! The rotating, crash-safe MCAP writer of demonstration files.
//!
//! Files are named `{prefix}-part{NNNN}.mcap` (prefix `shard{K}of{N}`), written as
//! `….mcap.partial` and renamed when closed. Each episode is one chunk: the header message,
//! then its step messages, then the chunk is finished (built in memory, written whole) and the
//! file flushed to the OS, so a process killed at any moment leaves a file that reads back up to
//! its last complete episode. A file is closed (summary, footer, rename) once it reaches the
//! rotation size, and at the end of a run.
//!
//! Names. A temporary file is created exclusively (`O_EXCL`: never through a symbolic link,
//! never over an existing file); a part number whose `.partial` name is taken (by a file that
//! appeared after the folder was listed) is skipped. A closed file of a rotating writer gets
//! its final name only if no file has it (a hard link, then the temporary name removed), so a
//! finished file is never replaced; a single-file writer's file replaces the file its caller
//! named (a rename). Readers ([`crate::reader::demo_files`]) take `*.mcap` as finished and
//! `*.mcap.partial` as cut (read up to their last complete episode); the single-file writer's
//! temporary names (`.mcap.repairing`, `.mcap.writing`) are neither.
//!
//! A failed write (a full disk, a file size limit) ends the file: the bytes after its last
//! complete episode are cut off, so the `.partial` file holds exactly its complete episodes
//! (a resume reads and closes it) and nothing torn fills the disk; a file with no complete
//! episode, and a single-file writer's temporary file, is removed. The error names the file,
//! the episode and the operating system's reason ("No space left on device").

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, ErrorKind};
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};

use crate::DemoError;
use crate::schema::{
    EPISODE_SCHEMA, EPISODE_TOPIC, EpisodeHeader, MESSAGE_ENCODING, METADATA_NAME, PLANNER_CLASSES,
    SCHEMA_ENCODING, SCHEMA_VERSION, STEP_SCHEMA, STEP_TOPIC, VERSION_KEY, schema_text,
};

/// Default rotation size of a file in bytes (64 MiB).
pub const DEFAULT_ROTATE_BYTES: u64 = 64 << 20;
/// Suffix of files being written.
pub const PARTIAL_SUFFIX: &str = ".partial";
/// zstd level of the chunks.
pub const ZSTD_LEVEL: u32 = 3;

/// A finished episode, encoded and ready to write.
#[derive(Clone, Debug)]
pub struct EncodedEpisode {
    /// The header (kept for the summary).
    pub header: EpisodeHeader,
    /// The encoded header message.
    pub header_bytes: Vec<u8>,
    /// Encoded step messages with their step number, in (step, agent) order.
    pub steps: Vec<(u32, Vec<u8>)>,
}

impl EncodedEpisode {
    /// Encodes a header and its steps.
    pub fn new(header: EpisodeHeader, steps: &[crate::schema::StepRecord]) -> Self {
        let mut header_bytes = Vec::with_capacity(128);
        header.encode(&mut header_bytes);
        let steps = steps
            .iter()
            .map(|s| {
                let mut b = Vec::new();
                s.encode(&mut b);
                (s.t, b)
            })
            .collect();
        Self {
            header,
            header_bytes,
            steps,
        }
    }

    /// Bytes of the encoded messages (before compression).
    pub fn raw_bytes(&self) -> usize {
        self.header_bytes.len() + self.steps.iter().map(|(_, b)| b.len()).sum::<usize>()
    }
}

struct OpenFile {
    writer: Writer<BufWriter<File>>,
    partial: PathBuf,
    done: PathBuf,
    episode_channel: u16,
    step_channel: u16,
    sequence: u32,
    /// Bytes on disk up to the end of the last complete episode (or of the file's header).
    good_len: u64,
    /// Complete episodes in the file.
    episodes: u64,
}

/// The I/O error inside an MCAP error (the MCAP library's own message names no cause).
fn io_cause(e: mcap::McapError) -> std::io::Error {
    match e {
        mcap::McapError::Io(e) => e,
        other => std::io::Error::other(other.to_string()),
    }
}

impl OpenFile {
    /// Appends one episode as one chunk and flushes it; returns the file's size.
    fn append(&mut self, episode: &EncodedEpisode) -> Result<u64, std::io::Error> {
        let log_time = episode.header.index;
        let mut put = |channel_id: u16, publish_time: u64, data: &[u8]| {
            self.sequence = self.sequence.wrapping_add(1);
            self.writer
                .write_to_known_channel(
                    &MessageHeader {
                        channel_id,
                        sequence: self.sequence,
                        log_time,
                        publish_time,
                    },
                    data,
                )
                .map_err(io_cause)
        };
        put(self.episode_channel, 0, &episode.header_bytes)?;
        for (t, bytes) in &episode.steps {
            put(self.step_channel, u64::from(*t), bytes)?;
        }
        self.writer.flush().map_err(io_cause)?;
        Ok(std::fs::metadata(&self.partial)?.len())
    }
}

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

    /// Creates the next temporary file, exclusively: a rotating writer skips a part number
    /// whose name is taken; a single-file writer first removes what an interrupted writer of
    /// the same file left at its temporary name (a file or a link, never what a link points
    /// to).
    fn create(&mut self) -> Result<(File, PathBuf, PathBuf), DemoError> {
        let exclusive = |p: &Path| OpenOptions::new().write(true).create_new(true).open(p);
        if let Some((partial, done)) = self.single.clone() {
            match std::fs::symlink_metadata(&partial) {
                Ok(m) if m.is_dir() => {
                    return Err(DemoError::io(
                        &partial,
                        std::io::Error::new(
                            ErrorKind::AlreadyExists,
                            "a folder has the temporary file's name",
                        ),
                    ));
                }
                Ok(_) => std::fs::remove_file(&partial).map_err(|e| DemoError::io(&partial, e))?,
                Err(_) => {}
            }
            let file = exclusive(&partial).map_err(|e| DemoError::io(&partial, e))?;
            return Ok((file, partial, done));
        }
        for _ in 0..1000 {
            let name = format!("{}-part{:04}.mcap", self.prefix, self.next_part);
            self.next_part += 1;
            let partial = self.dir.join(format!("{name}{PARTIAL_SUFFIX}"));
            let done = self.dir.join(&name);
            if done.exists() {
                continue;
            }
            match exclusive(&partial) {
                Ok(file) => return Ok((file, partial, done)),
                Err(e) if e.kind() == ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(DemoError::io(&partial, e)),
            }
        }
        Err(DemoError::Config(format!(
            "{}: no free file name after part {} of {}",
            self.dir.display(),
            self.next_part,
            self.prefix
        )))
    }

    fn open(&mut self) -> Result<OpenFile, DemoError> {
        let (file, partial, done) = self.create()?;
        match Self::start(file, &partial, &self.metadata) {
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

    /// Writes the file's header records (metadata, schemas, channels) and flushes them.
    fn start(
        file: File,
        partial: &Path,
        metadata: &BTreeMap<String, String>,
    ) -> Result<OpenFile, std::io::Error> {
        let mut writer = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .compression_level(ZSTD_LEVEL)
            .chunk_size(None)
            .disable_seeking(true)
            .profile("pcdp-demos")
            .library(concat!("pcdp-sim ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::with_capacity(1 << 20, file))
            .map_err(io_cause)?;
        let err = io_cause;
        let version: BTreeMap<String, String> =
            [(VERSION_KEY.to_string(), SCHEMA_VERSION.to_string())].into();
        let mut metadata = metadata.clone();
        metadata.extend(version.clone());
        (metadata.entry("planner_classes".into())).or_insert_with(|| PLANNER_CLASSES.join(","));
        writer
            .write_metadata(&Metadata {
                name: METADATA_NAME.into(),
                metadata,
            })
            .map_err(err)?;
        let mut channel = |schema: &str, topic: &str| -> Result<u16, std::io::Error> {
            let id = writer
                .add_schema(schema, SCHEMA_ENCODING, schema_text(schema).as_bytes())
                .map_err(err)?;
            writer
                .add_channel(id, topic, MESSAGE_ENCODING, &version)
                .map_err(err)
        };
        let episode_channel = channel(EPISODE_SCHEMA, EPISODE_TOPIC)?;
        let step_channel = channel(STEP_SCHEMA, STEP_TOPIC)?;
        writer.flush().map_err(err)?;
        let good_len = std::fs::metadata(partial)?.len();
        Ok(OpenFile {
            writer,
            partial: partial.to_path_buf(),
            done: PathBuf::new(),
            episode_channel,
            step_channel,
            sequence: 0,
            good_len,
            episodes: 0,
        })
    }
}

/// Renames `from` to `to` unless a file is at `to`: a hard link, then `from` removed (where the
/// file system has no hard links, a check, then a rename).
fn rename_new(from: &Path, to: &Path) -> Result<(), DemoError> {
    match std::fs::hard_link(from, to) {
        Ok(()) => std::fs::remove_file(from).map_err(|e| DemoError::io(from, e)),
        Err(e) if e.kind() == ErrorKind::AlreadyExists => Err(DemoError::io(
            to,
            std::io::Error::new(
                ErrorKind::AlreadyExists,
                format!(
                    "a file has this name, so the finished {} keeps its name",
                    from.display()
                ),
            ),
        )),
        Err(_) if std::fs::symlink_metadata(to).is_err() => {
            std::fs::rename(from, to).map_err(|e| DemoError::io(from, e))
        }
        Err(e) => Err(DemoError::io(to, e)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A full disk is reported as the operating system says it, not as the MCAP library's
    /// "I/O error from writing, or reading a compression stream".
    #[test]
    fn a_full_disk_is_reported_as_no_space_left() {
        let Ok(full) = OpenOptions::new().write(true).open("/dev/full") else {
            eprintln!("skipped: no /dev/full here");
            return;
        };
        let dir = tempfile::tempdir().unwrap();
        let name = dir.path().join("x.mcap.partial");
        let e = DemoWriter::start(full, &name, &BTreeMap::new())
            .err()
            .expect("/dev/full takes no byte");
        assert_eq!(e.raw_os_error(), Some(28), "{e}");
        let e = DemoError::WriteFailed {
            path: name,
            what: "cannot start the file".into(),
            error: e,
            kept: String::new(),
        };
        let text = e.to_string();
        assert!(
            text.contains("x.mcap.partial: cannot start the file: No space left on device"),
            "{text}"
        );
        assert!(!text.contains("compression stream"), "{text}");
    }
}
