//! A dataset: the demonstration files of a folder read together, each episode kept once.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::DemoError;
use crate::classes::{file_vocabulary, merge_vocabularies};
use crate::reader::{Detail, EpisodeRecord, FileReport, Filter, OnDamage, read_file_with};

/// The demonstration files of a folder (`*.mcap` and `*.mcap.partial`), sorted by name.
pub fn demo_files(dir: &Path) -> Result<Vec<PathBuf>, DemoError> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| DemoError::io(dir, e))? {
        let path = entry.map_err(|e| DemoError::io(dir, e))?.path();
        let name = path.to_string_lossy();
        if path.is_file() && (name.ends_with(".mcap") || name.ends_with(".mcap.partial")) {
            files.push(path);
        }
    }
    files.sort();
    Ok(files)
}

/// Complete episodes of a set of files, deduplicated and sorted by episode index.
#[derive(Clone, Debug, Default)]
pub struct Dataset {
    /// The episodes, by index.
    pub episodes: Vec<EpisodeRecord>,
    /// What each file held.
    pub files: Vec<FileReport>,
    /// The planner classes in id order: the built-in classes, then the user classes that the
    /// files' metadata name (see [`crate::classes`]).
    pub classes: Vec<String>,
}

impl Dataset {
    /// Reads every demonstration file of `dir` (files in parallel).
    pub fn load(dir: &Path, detail: Detail, filter: &Filter) -> Result<Self, DemoError> {
        Self::load_files(&demo_files(dir)?, detail, filter)
    }

    /// Reads the given files (in parallel); an episode in several files is kept once.
    pub fn load_files(
        files: &[PathBuf],
        detail: Detail,
        filter: &Filter,
    ) -> Result<Self, DemoError> {
        Self::load_files_with(files, detail, filter, OnDamage::Fail)
    }

    /// [`Self::load_files`], with `on_damage` for finished files that are damaged. Two files
    /// that hold different episodes under one index (two datasets copied into one folder) are
    /// an error naming both.
    pub fn load_files_with(
        files: &[PathBuf],
        detail: Detail,
        filter: &Filter,
        on_damage: OnDamage,
    ) -> Result<Self, DemoError> {
        let parts: Vec<(FileReport, Vec<EpisodeRecord>)> = files
            .par_iter()
            .map(|path| {
                let mut episodes = Vec::new();
                let report = read_file_with(path, detail, filter, on_damage, |e| episodes.push(e))?;
                Ok((report, episodes))
            })
            .collect::<Result<_, DemoError>>()?;
        check_collisions(parts.iter().map(|(r, _)| r))?;
        let mut seen = HashSet::new();
        let mut out = Self {
            classes: merge_vocabularies(
                (parts.iter())
                    .map(|(r, _)| Ok((r.path.as_path(), file_vocabulary(&r.path, &r.metadata)?)))
                    .collect::<Result<Vec<_>, DemoError>>()?,
            )?,
            ..Self::default()
        };
        for (report, episodes) in parts {
            out.files.push(report);
            for e in episodes {
                if seen.insert(e.header.index) {
                    out.episodes.push(e);
                }
            }
        }
        out.episodes.sort_by_key(|e| e.header.index);
        Ok(out)
    }

    /// Total agent steps of the episodes.
    pub fn steps(&self) -> usize {
        self.episodes.iter().map(|e| e.steps.len()).sum()
    }
}

/// Refuses two files that hold different episodes under one index (the same episode written
/// twice, by a resumed or repeated shard, is fine).
pub fn check_collisions<'a>(
    reports: impl IntoIterator<Item = &'a FileReport>,
) -> Result<(), DemoError> {
    let mut first: HashMap<u64, (u64, &'a Path)> = HashMap::new();
    for r in reports {
        for (&index, &print) in r.indices.iter().zip(&r.fingerprints) {
            match first.get(&index) {
                Some(&(p, other)) if p != print => {
                    return Err(DemoError::Collision {
                        index,
                        first: other.to_path_buf(),
                        second: r.path.clone(),
                    });
                }
                Some(_) => {}
                None => {
                    first.insert(index, (print, &r.path));
                }
            }
        }
    }
    Ok(())
}
