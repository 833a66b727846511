//! Why an evaluation cannot run or finish.

use std::path::PathBuf;

use pcdp_map::{GeneratorError, MapError};

use pcdp_sim::episode::EpisodeError;

/// An evaluation error; each variant says what to change.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// `methods` is empty.
    #[error("give at least one method; known: {known}")]
    NoMethods {
        /// Comma-separated registered planner names.
        known: String,
    },
    /// A method name is not a registered planner.
    #[error("unknown method {name:?}; known: {known}")]
    UnknownMethod {
        /// The name given.
        name: String,
        /// Comma-separated registered planner names.
        known: String,
    },
    /// `--first` / `--count` select no map file.
    #[error("map folder {folder}: --first {first} leaves no map of its {total} PNG files")]
    EmptyMapRange {
        /// The folder.
        folder: PathBuf,
        /// Files skipped.
        first: usize,
        /// PNG files in the folder.
        total: usize,
    },
    /// A method is run by the caller, not by the Rust evaluation.
    #[error("method {0:?} is not a classical planner; it is run and recorded by the caller")]
    ExternalMethod(String),
    /// A recorded episode does not belong to the evaluation.
    #[error("cannot record {method:?} on map index {map_index}: {reason}")]
    BadRecord {
        /// Method.
        method: String,
        /// Map index.
        map_index: usize,
        /// What is wrong.
        reason: String,
    },
    /// A method to re-run is not one of the evaluation's methods.
    #[error("--rerun {0:?}: not one of --methods")]
    RerunNotInMethods(String),
    /// A method was named twice.
    #[error("method {0:?} is named twice")]
    DuplicateMethod(String),
    /// Zero agents.
    #[error("an evaluation needs at least 1 agent, got 0")]
    NoAgents,
    /// Zero worker threads.
    #[error("--threads must be at least 1")]
    ZeroThreads,
    /// Zero generated maps.
    #[error("--generate needs at least 1 map, got 0")]
    NoGeneratedMaps,
    /// The map folder cannot be listed.
    #[error("map folder {path}: {source}")]
    MapFolder {
        /// The folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The map folder path is not a folder.
    #[error("map folder {0}: not a folder")]
    NotAFolder(PathBuf),
    /// The map folder holds no `*.png` file.
    #[error("map folder {0}: no *.png map files in it")]
    NoPngMaps(PathBuf),
    /// A map file could not be read.
    #[error(transparent)]
    Map(#[from] MapError),
    /// A map could not be generated.
    #[error("cannot generate maps: {0}")]
    Generator(#[from] GeneratorError),
    /// An episode could not start on a map.
    #[error("map {map} (index {map_index}): {source}")]
    Episode {
        /// Map name.
        map: String,
        /// Map index.
        map_index: usize,
        /// Why the episode could not start.
        source: EpisodeError,
    },
    /// Another run holds the output folder's lock.
    #[error(transparent)]
    Lock(#[from] pcdp_run::out_lock::LockError),
    /// A file of the output folder could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The results CSV could not be read or written.
    #[error("{path}: {source}")]
    Csv {
        /// The CSV file.
        path: PathBuf,
        /// The underlying error.
        source: csv::Error,
    },
    /// A complete line of the results CSV is not a valid row.
    #[error("{path}, line {line}: {reason}")]
    BadRow {
        /// The CSV file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// What is wrong with it.
        reason: String,
    },
    /// `eval.json` could not be parsed or written.
    #[error("{path}: {source}")]
    Json {
        /// The JSON file.
        path: PathBuf,
        /// The underlying error.
        source: serde_json::Error,
    },
    /// The output folder holds results of an evaluation with other arguments.
    #[error(
        "{path} holds results of an evaluation with other arguments ({what}); \
         use another --out folder or delete it"
    )]
    ConfigMismatch {
        /// The `eval.json` file.
        path: PathBuf,
        /// What differs.
        what: String,
    },
    /// The results CSV has rows but no `eval.json` says which arguments produced them.
    #[error(
        "{csv} has results but {manifest} is missing, so they cannot be matched to these \
         arguments; use another --out folder or delete it"
    )]
    MissingManifest {
        /// The CSV file.
        csv: PathBuf,
        /// The expected `eval.json`.
        manifest: PathBuf,
    },
    /// The worker thread pool could not be built.
    #[error("cannot start worker threads: {0}")]
    ThreadPool(#[from] rayon::ThreadPoolBuildError),
}
