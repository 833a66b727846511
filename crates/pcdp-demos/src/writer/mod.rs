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

mod demo_writer;
mod encoded;
mod mcap_file;
mod names;

pub use demo_writer::{DEFAULT_ROTATE_BYTES, DEFAULT_ROTATE_MB, DemoWriter};
pub use encoded::EncodedEpisode;
pub use mcap_file::ZSTD_LEVEL;
pub use names::PARTIAL_SUFFIX;
