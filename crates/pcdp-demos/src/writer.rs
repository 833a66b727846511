//! The rotating, crash-safe MCAP writer of demonstration files.
//!
//! Files are named `{prefix}-part{NNNN}.mcap` (prefix `shard{K}of{N}`), written as
//! `….mcap.partial` and renamed when closed. Each episode is one chunk: the header message,
//! then its step messages, then the chunk is finished (built in memory, written whole) and the
//! file flushed to the OS, so a process killed at any moment leaves a file that reads back up to
//! its last complete episode. A file is closed (summary, footer, rename) once it reaches the
//! rotation size, and at the end of a run.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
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

    /// Writes one episode as one chunk and flushes it; rotates the file when it is full.
    pub fn write(&mut self, episode: &EncodedEpisode) -> Result<(), DemoError> {
        if self.current.is_none() {
            self.current = Some(self.open()?);
        }
        let f = self.current.as_mut().expect("opened above");
        let path = &f.partial;
        let log_time = episode.header.index;
        let mut put = |channel_id: u16, publish_time: u64, data: &[u8]| {
            f.sequence = f.sequence.wrapping_add(1);
            f.writer
                .write_to_known_channel(
                    &MessageHeader {
                        channel_id,
                        sequence: f.sequence,
                        log_time,
                        publish_time,
                    },
                    data,
                )
                .map_err(|e| DemoError::mcap(path, e))
        };
        put(f.episode_channel, 0, &episode.header_bytes)?;
        for (t, bytes) in &episode.steps {
            put(f.step_channel, u64::from(*t), bytes)?;
        }
        f.writer.flush().map_err(|e| DemoError::mcap(path, e))?;
        let size = std::fs::metadata(&f.partial)
            .map_err(|e| DemoError::io(&f.partial, e))?
            .len();
        if size >= self.rotate_bytes {
            self.close_current()?;
        }
        Ok(())
    }

    /// Closes the open file, if any, and returns every file closed by this writer.
    pub fn finish(mut self) -> Result<Vec<PathBuf>, DemoError> {
        self.close_current()?;
        Ok(std::mem::take(&mut self.closed))
    }

    fn close_current(&mut self) -> Result<(), DemoError> {
        if let Some(mut f) = self.current.take() {
            f.writer
                .finish()
                .map_err(|e| DemoError::mcap(&f.partial, e))?;
            drop(f.writer);
            std::fs::rename(&f.partial, &f.done).map_err(|e| DemoError::io(&f.partial, e))?;
            self.closed.push(f.done);
        }
        Ok(())
    }

    fn open(&mut self) -> Result<OpenFile, DemoError> {
        let (partial, done) = match &self.single {
            Some(paths) => paths.clone(),
            None => {
                let name = format!("{}-part{:04}.mcap", self.prefix, self.next_part);
                self.next_part += 1;
                (
                    self.dir.join(format!("{name}{PARTIAL_SUFFIX}")),
                    self.dir.join(&name),
                )
            }
        };
        let file = File::create(&partial).map_err(|e| DemoError::io(&partial, e))?;
        let mut writer = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .compression_level(ZSTD_LEVEL)
            .chunk_size(None)
            .disable_seeking(true)
            .profile("pcdp-demos")
            .library(concat!("pcdp-sim ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::with_capacity(1 << 20, file))
            .map_err(|e| DemoError::mcap(&partial, e))?;
        let err = |e| DemoError::mcap(&partial, e);
        let version: BTreeMap<String, String> =
            [(VERSION_KEY.to_string(), SCHEMA_VERSION.to_string())].into();
        let mut metadata = self.metadata.clone();
        metadata.extend(version.clone());
        metadata.insert("planner_classes".into(), PLANNER_CLASSES.join(","));
        writer
            .write_metadata(&Metadata {
                name: METADATA_NAME.into(),
                metadata,
            })
            .map_err(err)?;
        let mut channel = |schema: &str, topic: &str| -> Result<u16, DemoError> {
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
        Ok(OpenFile {
            writer,
            partial,
            done,
            episode_channel,
            step_channel,
            sequence: 0,
        })
    }
}
