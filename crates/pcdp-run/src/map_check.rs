//! Checking the map files of a run before its first episode: every file read, hashed, decoded
//! and tried as an episode start (in parallel), so a bad file fails the run at once, named,
//! instead of hours later when its turn comes. `pcdp eval` does the same with its plan's maps.

use std::path::{Path, PathBuf};

use pcdp_map::MapFile;
use pcdp_map::hash::fnv1a64;
use rayon::prelude::*;

use pcdp_sim::{Episode, EpisodeConfig};

/// A map file that failed its check.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct BadMap {
    /// The file.
    pub path: PathBuf,
    /// One line naming the file and what is wrong with it.
    pub message: String,
}

/// Reads, decodes and starts an episode (`config`) on every file of `paths`, in parallel;
/// returns the FNV-1a hash of each file's bytes, or the first bad file in `paths` order.
pub fn check_map_files(paths: &[PathBuf], config: &EpisodeConfig) -> Result<Vec<u64>, BadMap> {
    let checked: Vec<Result<u64, BadMap>> = paths
        .par_iter()
        .map(|path| check_one(path, config))
        .collect();
    checked.into_iter().collect()
}

fn check_one(path: &Path, config: &EpisodeConfig) -> Result<u64, BadMap> {
    let bad = |message: String| BadMap {
        path: path.to_path_buf(),
        message,
    };
    let bytes = std::fs::read(path).map_err(|e| bad(format!("{}: {e}", path.display())))?;
    // Map errors name the file themselves.
    let map = MapFile::decode(&bytes, path).map_err(|e| bad(e.to_string()))?;
    Episode::new(map, config)
        .map_err(|e| bad(format!("{}: no episode can start: {e}", path.display())))?;
    Ok(fnv1a64(&bytes))
}
