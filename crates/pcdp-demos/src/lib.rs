//! Demonstration datasets: planner episodes recorded as MCAP files, read back as training
//! windows.
//!
//! # Files
//!
//! A dataset is a folder of MCAP files named `shard{K}of{N}-part{NNNN}.mcap` (see
//! [`writer`]). A file being written is named `….mcap.partial` and renamed when it is closed
//! (rotated at [`writer::DEFAULT_ROTATE_BYTES`] or at the end of a run). Every finished episode
//! is written as one zstd-compressed chunk (its header message, then all its step messages) and
//! flushed to the OS before the next one, so a run killed at any moment loses only the episodes
//! in flight, and a file cut at any byte reads back up to its last complete episode.
//!
//! # Schema, version [`schema::SCHEMA_VERSION`]
//!
//! Two channels, message encoding [`schema::MESSAGE_ENCODING`] (hand-packed little-endian, see
//! [`schema`] for the byte layout), each with channel metadata `schema_version`; the file also
//! holds a metadata record [`schema::METADATA_NAME`] with `schema_version`, the planner classes
//! and the generation settings. A reader reads versions [`schema::READABLE_VERSIONS`] (version 1
//! steps have no plan) and refuses an unknown version with [`DemoError::UnknownSchemaVersion`].
//!
//! - [`schema::EPISODE_TOPIC`]: one [`schema::EpisodeHeader`] per episode (index, seed, map, start
//!   cells, planner class, agents, step limit, outcome).
//! - [`schema::STEP_TOPIC`]: one [`schema::StepRecord`] per agent and decision step (the
//!   observation before the step: 5 node features as f32, sparse directed edges with self loops
//!   as u16 pairs (u32 above 65 536 nodes), the current node index; the executed lattice action
//!   `(di, dj)` in `-2..=2` (4 m per unit); the planner class; with `--labels plan` the
//!   demonstrator's next 6 moves as it planned them on that step's belief, [`config::Labels`]).
//!
//! Planner classes ([`schema::PLANNER_CLASSES`], ids 0..7): 0 nearest, 1 info_gain,
//! 2 directional_+x, 3 directional_-x, 4 directional_+y, 5 directional_-y, 6 tare,
//! 7 ground_truth.
//!
//! # Which episodes
//!
//! [`plan::EpisodePlan`]: episode `i` uses planner `planners[i mod P]` (interleaved), map
//! `perm[i mod M]` (a seeded permutation of the map set), and episode seed
//! `episode_seed(seed, i)` for the random start and the planner. So the episodes follow from the
//! seed and the index alone; shard `K/N` runs the indices `i` with `i mod N == K - 1`.
//!
//! Shards: run each shard into its own folder (or start the later ones with `resume` in a
//! shared folder); readers take the files of all shards together and keep each episode once.
//! `resume` rewrites only its own shard's cut files.
//!
//! # Figures (2-core machine, release build)
//!
//! 8000 episodes (1000 per class) on the first 3900 `dare-train` maps: 294 s (27 episodes/s),
//! 907 MB, about 1010 bytes per agent step (113 KB per episode); windows of 1000 episodes
//! (`pcdp demos windows DIR --count-only`) in 0.4 s, 2.3 s with every observation decoded.
//!
//! # Training windows
//!
//! [`windows`]: `T_o = 2` observations `[o_{t-1}, o_t]` (at `t = 0` the first observation is
//! repeated, as DARE pads) and `T_p = 8` actions `[a_{t-1}, …, a_{t+6}]`: the current action is
//! at index `T_o - 1 = 1`, `a_{-1}` is the zero move and actions past the episode end are zero
//! moves (stay); a step with a plan takes `a_{t+1} …` from its plan. Failed episodes (step limit
//! reached) are kept in the files and skipped by default.

pub mod classes;
pub mod config;
mod dataset;
pub mod mcap_scan;
pub mod plan;
pub mod reader;
mod resume;
pub mod run;
pub mod schema;
pub mod stats;
pub mod windows;
pub mod writer;

use std::path::PathBuf;

pub use config::{GenerateConfig, Labels};
pub use plan::{EpisodePlan, MapSet, Shard};
pub use reader::{Dataset, Detail, EpisodeRecord, Filter, OnDamage, read_file, read_file_with};
pub use run::{GenerateReport, generate};
pub use schema::{EpisodeHeader, MapRef, PLANNER_CLASSES, SCHEMA_VERSION, StepRecord};
pub use stats::DatasetStats;
pub use windows::{Window, build_windows};

/// Errors of demonstration datasets; each names the file or folder concerned.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    /// A file or folder could not be read or written.
    #[error("{path}: {error}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        error: std::io::Error,
    },
    /// The file does not start with the MCAP magic.
    #[error("{path}: not an MCAP file")]
    NotMcap {
        /// The file.
        path: PathBuf,
    },
    /// A demonstration file could not be written (a full disk, a file size limit); `kept` says
    /// what is left of it.
    #[error("{path}: {what}: {error}{kept}")]
    WriteFailed {
        /// The file being written.
        path: PathBuf,
        /// What failed.
        what: String,
        /// The operating system's reason.
        error: std::io::Error,
        /// What is left of the file (a clause starting with "; ", or empty).
        kept: String,
    },
    /// The MCAP library failed on the file.
    #[error("{path}: MCAP error: {error}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The cause.
        error: mcap::McapError,
    },
    /// The file was written with a schema version this reader does not know.
    #[error(
        "{path}: demonstration schema version {found} is not supported (this reader knows versions 1 to {supported})"
    )]
    UnknownSchemaVersion {
        /// The file.
        path: PathBuf,
        /// The version found in the file.
        found: String,
        /// The newest version this reader reads.
        supported: u32,
    },
    /// The file is MCAP but not a demonstration file, or a record is malformed.
    #[error("{path}: {problem}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// A map could not be read or generated.
    #[error("{path}: {problem}")]
    Map {
        /// The map file or folder (or `generated:SEED`).
        path: PathBuf,
        /// What went wrong.
        problem: String,
    },
    /// An episode could not start.
    #[error("episode {index}: {error}")]
    Episode {
        /// The episode index.
        index: u64,
        /// The cause.
        error: pcdp_sim::EpisodeError,
    },
    /// A finished file is damaged: reading it stopped at `offset`.
    #[error(
        "{path}: damaged at byte {offset}: {problem} (--skip-damaged reads the episodes before it)"
    )]
    Damaged {
        /// The file.
        path: PathBuf,
        /// Byte offset of the damaged record.
        offset: u64,
        /// What is wrong.
        problem: String,
    },
    /// A valid MCAP file without the demonstration channels.
    #[error(
        "{path}: an MCAP file, but not a demonstration file (no channel on the pcdp demos topics)"
    )]
    Foreign {
        /// The file.
        path: PathBuf,
    },
    /// Two files hold different episodes under one index.
    #[error(
        "episode {index} differs between {first} and {second}: two datasets in one folder? keep them in separate folders"
    )]
    Collision {
        /// The episode index.
        index: u64,
        /// The file read first.
        first: PathBuf,
        /// The other file.
        second: PathBuf,
    },
    /// Another run of the same shard holds the output folder's lock.
    #[error(transparent)]
    Lock(#[from] pcdp_run::out_lock::LockError),
    /// A bad setting.
    #[error("{0}")]
    Config(String),
    /// The output folder already holds demonstrations and `resume` is off.
    #[error("{path}: already holds demonstration files; resume or choose another folder")]
    OutputNotEmpty {
        /// The folder.
        path: PathBuf,
    },
    /// A planner failed an episode (a user's planner raised or returned a bad path).
    #[error("episode {index}: {message}")]
    Planner {
        /// The episode index.
        index: u64,
        /// What the planner reported.
        message: String,
    },
    /// The writer thread stopped (after an earlier error).
    #[error("the writer thread stopped early")]
    WriterGone,
}

impl DemoError {
    pub(crate) fn io(path: impl Into<PathBuf>, error: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            error,
        }
    }

    pub(crate) fn malformed(path: impl Into<PathBuf>, problem: impl Into<String>) -> Self {
        Self::Malformed {
            path: path.into(),
            problem: problem.into(),
        }
    }
}
