//! One open demonstration file: its MCAP writer, the header records (metadata, schemas,
//! channels) and the appending of one episode as one chunk.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};

use super::encoded::EncodedEpisode;
use crate::schema::{
    EPISODE_SCHEMA, EPISODE_TOPIC, MESSAGE_ENCODING, METADATA_NAME, PLANNER_CLASSES,
    SCHEMA_ENCODING, SCHEMA_VERSION, STEP_SCHEMA, STEP_TOPIC, VERSION_KEY, schema_text,
};

/// zstd level of the chunks.
pub const ZSTD_LEVEL: u32 = 3;

/// A file being written: its MCAP writer, its temporary and final names, its channels.
pub(super) struct OpenFile {
    pub(super) writer: Writer<BufWriter<File>>,
    pub(super) partial: PathBuf,
    pub(super) done: PathBuf,
    pub(super) episode_channel: u16,
    pub(super) step_channel: u16,
    pub(super) sequence: u32,
    /// Bytes on disk up to the end of the last complete episode (or of the file's header).
    pub(super) good_len: u64,
    /// Complete episodes in the file.
    pub(super) episodes: u64,
}

/// The I/O error inside an MCAP error (the MCAP library's own message names no cause).
pub(super) fn io_cause(e: mcap::McapError) -> std::io::Error {
    match e {
        mcap::McapError::Io(e) => e,
        other => std::io::Error::other(other.to_string()),
    }
}

impl OpenFile {
    /// Appends one episode as one chunk and flushes it; returns the file's size.
    pub(super) fn append(&mut self, episode: &EncodedEpisode) -> Result<u64, std::io::Error> {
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

    /// Writes the file's header records (metadata, schemas, channels) and flushes them.
    pub(super) fn start(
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::DemoError;
    use std::fs::OpenOptions;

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
        let e = OpenFile::start(full, &name, &BTreeMap::new())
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
