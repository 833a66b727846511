//! Resuming a run in a folder that already holds its files: the settings the files recorded
//! must be this run's, every episode found must be the plan's, cut files are repaired and the
//! leftovers of an interrupted repair removed.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::DemoError;
use crate::config::{GenerateConfig, Labels};
use crate::plan::{EpisodePlan, MapSet};
use crate::reader::{Detail, EpisodeRecord, Filter, read_file};
use crate::schema::{EpisodeHeader, MapRef};
use crate::writer::{DemoWriter, EncodedEpisode, PARTIAL_SUFFIX};

/// Metadata keys of the settings that shape an episode; a resume refuses files that recorded
/// other values. (`episodes_per_planner` only says how many, `shard` which; `maps` describes.)
pub(crate) const SHAPING_KEYS: [&str; 6] = [
    "seed",
    "planners",
    "agents",
    "max_steps",
    "map_set",
    "labels",
];

/// The metadata record of the run's files: every setting, `map_set` the maps' fingerprint.
pub(crate) fn run_metadata(
    config: &GenerateConfig,
    plan: &EpisodePlan,
    map_set: &str,
) -> BTreeMap<String, String> {
    let mut metadata = BTreeMap::new();
    metadata.insert("seed".into(), config.seed.to_string());
    let names: Vec<&str> = plan
        .planners
        .iter()
        .map(|&c| config.classes.name(c))
        .collect();
    metadata.insert("planners".into(), names.join(","));
    metadata.insert("planner_classes".into(), config.classes.names().join(","));
    metadata.insert(
        "episodes_per_planner".into(),
        config.episodes_per_planner.to_string(),
    );
    metadata.insert("maps".into(), describe_maps(&config.maps));
    metadata.insert("map_set".into(), map_set.to_string());
    metadata.insert("agents".into(), config.agents.to_string());
    metadata.insert(
        "max_steps".into(),
        config
            .max_steps
            .map_or("default".to_string(), |n| n.to_string()),
    );
    metadata.insert("labels".into(), config.labels.name().to_string());
    metadata.insert(
        "shard".into(),
        format!("{}/{}", config.shard.index, config.shard.count),
    );
    metadata
}

/// A file's recorded settings must equal this run's (keys a file lacks, written by an older
/// version, are not compared, except `labels`: such a file holds executed labels; its episodes
/// are still checked one by one).
pub(crate) fn check_settings(
    path: &Path,
    found: &BTreeMap<String, String>,
    run: &BTreeMap<String, String>,
) -> Result<(), DemoError> {
    let executed = Labels::Executed.name().to_string();
    for key in SHAPING_KEYS {
        let was = found
            .get(key)
            .or_else(|| (key == "labels").then_some(&executed));
        if let (Some(was), Some(now)) = (was, run.get(key))
            && was != now
        {
            return Err(DemoError::Config(format!(
                "{}: written with {key} = {was}, this run has {key} = {now}; resume with the \
                 original settings or use another folder",
                path.display()
            )));
        }
    }
    Ok(())
}

pub(crate) fn describe_maps(maps: &MapSet) -> String {
    match maps {
        MapSet::Files { dir, names } => format!("{} ({} files)", dir.display(), names.len()),
        MapSet::Generated {
            count,
            size_m,
            first_seed,
        } => format!("generated {count} x {size_m} m from seed {first_seed}"),
    }
}

/// An episode found in the folder must be the one the plan puts at its index.
pub(crate) fn check_against_plan(
    path: &Path,
    h: &EpisodeHeader,
    plan: &EpisodePlan,
    config: &GenerateConfig,
) -> Result<(), DemoError> {
    if h.index >= plan.len() {
        return Ok(());
    }
    let spec = plan.spec(h.index);
    let (map_matches, size_matches) = match (&config.maps, &h.map) {
        (MapSet::Files { names, .. }, MapRef::File(name)) => (&names[spec.map] == name, true),
        (
            MapSet::Generated {
                first_seed, size_m, ..
            },
            MapRef::Generated { seed, size_m: s },
        ) => (
            first_seed.checked_add(spec.map as u64) == Some(*seed),
            *size_m as f32 == *s,
        ),
        _ => (false, true),
    };
    let limit_matches = config
        .max_steps
        .is_none_or(|n| n as u64 == u64::from(h.step_limit));
    let differs = [
        (spec.planner != h.planner, "planner"),
        (spec.seed != h.seed, "seed"),
        (!map_matches, "map"),
        (!size_matches, "map size"),
        (h.agents() != config.agents, "agents"),
        (!limit_matches, "step limit"),
    ];
    if let Some((_, setting)) = differs.iter().find(|(d, _)| *d) {
        return Err(DemoError::Config(format!(
            "{}: episode {} was made with another {setting} than this run; resume with the \
             original settings or use another folder",
            path.display(),
            h.index
        )));
    }
    Ok(())
}

/// Deletes what a run of this shard killed during a repair left behind.
pub(crate) fn remove_leftovers(dir: &Path, prefix: &str) -> Result<(), DemoError> {
    for entry in std::fs::read_dir(dir).map_err(|e| DemoError::io(dir, e))? {
        let path = entry.map_err(|e| DemoError::io(dir, e))?.path();
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
        if name.is_some_and(|n| n.starts_with(&format!("{prefix}-")) && n.ends_with(REPAIR_SUFFIX))
        {
            std::fs::remove_file(&path).map_err(|e| DemoError::io(&path, e))?;
        }
    }
    Ok(())
}

pub(crate) const REPAIR_SUFFIX: &str = ".mcap.repairing";

/// Rewrites the complete episodes of a cut `NAME.mcap.partial` as a closed `NAME.mcap`
/// (written as `NAME.mcap.repairing`, renamed, then the cut file deleted); a cut file with no
/// complete episode is deleted. Returns whether a file was rewritten.
pub(crate) fn repair_partial(
    path: &Path,
    found: &BTreeMap<String, String>,
) -> Result<bool, DemoError> {
    let s = path.to_string_lossy();
    let done = PathBuf::from(s.trim_end_matches(PARTIAL_SUFFIX).to_string());
    if done.exists() {
        // A repair finished its rename but was killed before deleting the cut file.
        std::fs::remove_file(path).map_err(|e| DemoError::io(path, e))?;
        return Ok(false);
    }
    let mut episodes: Vec<EpisodeRecord> = Vec::new();
    read_file(path, Detail::Full, &Filter::default(), |e| episodes.push(e))?;
    if !episodes.is_empty() {
        // The settings the cut file recorded, so a later resume still compares them.
        let mut metadata = found.clone();
        metadata.insert("repaired_from".into(), s.to_string());
        let mut w = DemoWriter::single(&done, REPAIR_SUFFIX, metadata)?;
        for e in &episodes {
            w.write(&EncodedEpisode::new(e.header.clone(), &e.steps))?;
        }
        w.finish()?;
    }
    std::fs::remove_file(path).map_err(|e| DemoError::io(path, e))?;
    Ok(!episodes.is_empty())
}
