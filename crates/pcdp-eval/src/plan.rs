//! Which episodes an evaluation runs: its maps, methods and seeds, resolved and validated.

use std::path::PathBuf;

use pcdp_map::MapFile;
use pcdp_map::generator::{GeneratorParams, generate};
use pcdp_map::hash::fnv1a64;
use pcdp_map::hash::{GOLDEN_GAMMA, splitmix64};
use serde::{Deserialize, Serialize};

use crate::error::EvalError;
use pcdp_sim::planners::{is_planner, planner_by_name, planner_names};

/// Where the evaluation maps come from: map index `i` is the `i`-th file of a folder, or the
/// map generated from seed `S + i`, where `S` is the evaluation's seed.
pub use pcdp_map::MapSource;

/// Arguments of an evaluation (what `pcdp eval` takes).
#[derive(Clone, Debug)]
pub struct EvalConfig {
    /// The maps.
    pub maps: MapSource,
    /// Planner names, each built-in or registered ([`pcdp_sim::planners::planner_names`]);
    /// the table keeps this order.
    pub methods: Vec<String>,
    /// Agents per episode.
    pub agents: usize,
    /// The evaluation seed `S` (episode seeds and generated maps derive from it).
    pub seed: u64,
    /// Decision limit per episode; `None` uses the episode default.
    pub max_steps: Option<usize>,
    /// Output folder (created if missing).
    pub out: PathBuf,
    /// Worker threads; `None` uses rayon's global pool (one per core).
    pub threads: Option<usize>,
    /// Where the run reports its progress (episodes finished).
    pub progress: pcdp_run::Progress,
    /// Folder maps: skip this many files in numeric order of their names
    /// ([`pcdp_map::source::numeric_range`]; 3900 on dare-train leaves its validation maps).
    pub first_map: usize,
    /// Folder maps: keep at most this many files after `first_map` (`None`: all).
    pub map_count: Option<usize>,
    /// Methods run by the caller (e.g. the diffusion policies of `pcdp-eval`) and recorded
    /// through [`crate::EvalSession::record`]; accepted beside the planners.
    pub external_methods: Vec<String>,
    /// Execute every hop with mecanum robots under rapier physics (see [`pcdp_sim::physics`]);
    /// the results gain the physics columns.
    pub physics: bool,
    /// Stall recovery of the methods run from proposals (see
    /// [`pcdp_sim::EpisodeConfig::recovery`]; classical planners never stall into it); the
    /// results gain the `recovery_steps` column.
    pub recovery: Option<usize>,
    /// Methods (each also in `methods`) whose earlier rows in the folder are dropped before the
    /// run, so they run again (a changed model or method); the CSV as it was is kept beside it
    /// as `results.rerun-N.csv`.
    pub rerun: Vec<String>,
    /// Learned methods (each also in `methods`) by name, run in the episode loop of
    /// [`pcdp_policy::learned`].
    pub learned: Vec<(String, pcdp_policy::ResolvedMethod)>,
    /// The reverse process of the learned methods.
    pub sampler: pcdp_policy::Sampler,
    /// Added to each episode's seed for the diffusion noise only (the same maps, starts and
    /// classical rows, other candidates).
    pub sampling_seed: u64,
}

impl EvalConfig {
    /// A configuration with every optional setting at its default.
    pub fn new(
        maps: MapSource,
        methods: Vec<String>,
        agents: usize,
        seed: u64,
        out: PathBuf,
    ) -> Self {
        Self {
            maps,
            methods,
            agents,
            seed,
            max_steps: None,
            out,
            threads: None,
            progress: pcdp_run::Progress::none(),
            first_map: 0,
            map_count: None,
            external_methods: Vec::new(),
            physics: false,
            recovery: None,
            rerun: Vec::new(),
            learned: Vec::new(),
            sampler: pcdp_policy::Sampler::DEFAULT,
            sampling_seed: 0,
        }
    }

    /// The learned method `name`, if the run has one of that name.
    pub fn learned(&self, name: &str) -> Option<&pcdp_policy::ResolvedMethod> {
        self.learned.iter().find(|(n, _)| n == name).map(|(_, m)| m)
    }
}

/// The seed of every method's episode on map `map_index` (also given to the planner): the
/// `(map_index + 1)`-th output of SplitMix64 seeded with the evaluation seed.
pub fn episode_seed(eval_seed: u64, map_index: usize) -> u64 {
    splitmix64(eval_seed.wrapping_add(GOLDEN_GAMMA.wrapping_mul(map_index as u64)))
}

/// A map file of a folder evaluation, as recorded in `eval.json`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MapFileEntry {
    /// File name.
    pub name: String,
    /// FNV-1a 64-bit hash of the file's bytes, in hex.
    pub fnv1a64: String,
}

/// The maps of an evaluation, as recorded in `eval.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum MapsManifest {
    /// Map files of a folder.
    Folder {
        /// The folder as given (informational: only the files are compared).
        folder: PathBuf,
        /// The files in map-index order.
        files: Vec<MapFileEntry>,
    },
    /// Generated maps.
    Generated {
        /// Map side in metres.
        size_m: f64,
        /// Number of maps.
        count: usize,
        /// Generator seed of map index 0.
        first_seed: u64,
    },
}

/// The resolved configuration saved as `eval.json` next to the results.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Format version of the output folder.
    pub format: u32,
    /// Agents per episode.
    pub agents: usize,
    /// The evaluation seed.
    pub seed: u64,
    /// Decision limit per episode (`null`: the episode default).
    pub max_steps: Option<usize>,
    /// The maps.
    pub maps: MapsManifest,
    /// Methods of the latest run (informational: methods may be added to a folder later).
    pub methods: Vec<String>,
    /// Hops executed under physics (absent in folders of plain evaluations).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub physics: bool,
    /// The stall recovery's window (absent in folders run without it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recovery: Option<usize>,
    /// What each learned method's rows were made with (absent in classical-only folders).
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub learned: std::collections::BTreeMap<String, LearnedEntry>,
}

/// A learned method's identity in `eval.json`: its spec, its model's content hash, the sampler
/// and the sampling seed. A resume whose entry differs is refused.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct LearnedEntry {
    /// The method spec (`pcdp methods`).
    pub spec: String,
    /// Hex SHA-256 of the model file.
    pub model_sha256: String,
    /// `ddim:N` or `ddpm:N`.
    pub sampler: String,
    /// The sampling seed.
    pub sampling_seed: u64,
}

impl Manifest {
    /// What differs from `other` in the fields that make results comparable; `None` if nothing.
    pub fn mismatch(&self, other: &Manifest) -> Option<String> {
        if self.format != other.format {
            return Some(format!("format {} vs {}", other.format, self.format));
        }
        if self.agents != other.agents {
            return Some(format!("agents {} vs {}", other.agents, self.agents));
        }
        if self.seed != other.seed {
            return Some(format!("seed {} vs {}", other.seed, self.seed));
        }
        if self.physics != other.physics {
            return Some(format!("physics {} vs {}", other.physics, self.physics));
        }
        if self.recovery != other.recovery {
            return Some(format!(
                "stall recovery {:?} vs {:?}",
                other.recovery, self.recovery
            ));
        }
        if self.max_steps != other.max_steps {
            return Some(format!(
                "max steps {:?} vs {:?}",
                other.max_steps, self.max_steps
            ));
        }
        match (&self.maps, &other.maps) {
            (MapsManifest::Folder { files: a, .. }, MapsManifest::Folder { files: b, .. }) => {
                if a.len() != b.len() {
                    return Some(format!("{} map files vs {}", b.len(), a.len()));
                }
                let diff = a.iter().zip(b).position(|(x, y)| x != y)?;
                Some(format!(
                    "map {diff} was {} (hash {}), now {} (hash {})",
                    b[diff].name, b[diff].fnv1a64, a[diff].name, a[diff].fnv1a64
                ))
            }
            (a, b) if a == b => None,
            (a, b) => Some(format!("maps {} vs {}", describe(b), describe(a))),
        }
    }
}

fn describe(maps: &MapsManifest) -> String {
    match maps {
        MapsManifest::Folder { folder, files } => {
            format!("{} files of {}", files.len(), folder.display())
        }
        MapsManifest::Generated {
            size_m,
            count,
            first_seed,
        } => format!("{count} generated {size_m} m maps from seed {first_seed}"),
    }
}

/// One map of a plan.
#[derive(Clone, Debug)]
pub struct PlannedMap {
    /// Name in the results (file name, or `gen{size}m_{seed}` for a generated map).
    pub name: String,
    source: MapOrigin,
}

#[derive(Clone, Debug)]
enum MapOrigin {
    File { path: PathBuf, bytes: Vec<u8> },
    Generated { size_m: f64, seed: u64 },
}

impl PlannedMap {
    /// The map file, for a folder map.
    pub fn file(&self) -> Option<&std::path::Path> {
        match &self.source {
            MapOrigin::File { path, .. } => Some(path),
            MapOrigin::Generated { .. } => None,
        }
    }

    /// Side in metres and generator seed, for a generated map.
    pub fn generated(&self) -> Option<(f64, u64)> {
        match self.source {
            MapOrigin::Generated { size_m, seed } => Some((size_m, seed)),
            MapOrigin::File { .. } => None,
        }
    }

    /// Decodes or generates the map.
    pub fn load(&self) -> Result<MapFile, EvalError> {
        match &self.source {
            MapOrigin::File { path, bytes } => Ok(MapFile::decode(bytes, path)?),
            MapOrigin::Generated { size_m, seed } => {
                Ok(generate(&GeneratorParams::for_size(*size_m)?, *seed)?)
            }
        }
    }
}

/// A validated evaluation: every method on every map, one seed per map.
#[derive(Clone, Debug)]
pub struct EvalPlan {
    /// Maps in map-index order.
    pub maps: Vec<PlannedMap>,
    /// Methods in table order.
    pub methods: Vec<String>,
    /// Agents per episode.
    pub agents: usize,
    /// The evaluation seed.
    pub seed: u64,
    /// Decision limit per episode.
    pub max_steps: Option<usize>,
    /// Hops executed under physics.
    pub physics: bool,
    /// The stall recovery's window of proposal-driven episodes.
    pub recovery: Option<usize>,
    /// The configuration to save as `eval.json`.
    pub manifest: Manifest,
    /// The output folder.
    pub out: PathBuf,
}

impl EvalPlan {
    /// Validates `config` and lists its maps (reading folder maps' bytes).
    pub fn resolve(config: &EvalConfig) -> Result<Self, EvalError> {
        let known = || planner_names().join(", ");
        if config.methods.is_empty() {
            return Err(EvalError::NoMethods { known: known() });
        }
        for (i, m) in config.methods.iter().enumerate() {
            let classical = is_planner(m) && planner_by_name(m, 0).is_some();
            if !classical && !config.external_methods.contains(m) && config.learned(m).is_none() {
                return Err(EvalError::UnknownMethod {
                    name: m.clone(),
                    known: known(),
                });
            }
            if config.methods[..i].contains(m) {
                return Err(EvalError::DuplicateMethod(m.clone()));
            }
        }
        if config.agents == 0 {
            return Err(EvalError::NoAgents);
        }
        if config.threads == Some(0) {
            return Err(EvalError::ZeroThreads);
        }
        let (maps, maps_manifest) = match &config.maps {
            MapSource::Folder(folder) => folder_maps(folder, config.first_map, config.map_count)?,
            &MapSource::Generated { count, size_m } => {
                if count == 0 {
                    return Err(EvalError::NoGeneratedMaps);
                }
                GeneratorParams::for_size(size_m)?;
                let maps = (0..count)
                    .map(|i| {
                        let seed = config.seed.wrapping_add(i as u64);
                        PlannedMap {
                            name: format!("gen{size_m}m_{seed}"),
                            source: MapOrigin::Generated { size_m, seed },
                        }
                    })
                    .collect();
                let manifest = MapsManifest::Generated {
                    size_m,
                    count,
                    first_seed: config.seed,
                };
                (maps, manifest)
            }
        };
        Ok(Self {
            maps,
            methods: config.methods.clone(),
            agents: config.agents,
            seed: config.seed,
            max_steps: config.max_steps,
            physics: config.physics,
            recovery: config.recovery,
            manifest: Manifest {
                format: 1,
                agents: config.agents,
                seed: config.seed,
                max_steps: config.max_steps,
                maps: maps_manifest,
                methods: config.methods.clone(),
                physics: config.physics,
                recovery: config.recovery,
                learned: (config.learned.iter())
                    .map(|(name, m)| {
                        let entry = LearnedEntry {
                            spec: m.spec.to_string(),
                            model_sha256: m.model_sha256.clone(),
                            sampler: config.sampler.to_string(),
                            sampling_seed: config.sampling_seed,
                        };
                        (name.clone(), entry)
                    })
                    .collect(),
            },
            out: config.out.clone(),
        })
    }

    /// The columns of the results CSV this version writes (older files keep theirs).
    pub fn columns(&self) -> crate::csv::Columns {
        crate::csv::Columns {
            agents: self.agents,
            physics: self.physics,
            recovery: self.recovery.is_some(),
            identity: true,
        }
    }

    /// The episode seed of map `map_index` (see [`episode_seed`]).
    pub fn episode_seed(&self, map_index: usize) -> u64 {
        episode_seed(self.seed, map_index)
    }

    /// Every episode as (map index, method index), map-major.
    pub fn episodes(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        (0..self.maps.len()).flat_map(|m| (0..self.methods.len()).map(move |k| (m, k)))
    }
}

/// The `*.png` files of `folder` at positions `first..first + count` in numeric order of their
/// names ([`pcdp_map::source::numeric_range`]), in string order (DARE's), with their bytes.
fn folder_maps(
    folder: &std::path::Path,
    first: usize,
    count: Option<usize>,
) -> Result<(Vec<PlannedMap>, MapsManifest), EvalError> {
    let folder_err = |source| EvalError::MapFolder {
        path: folder.to_path_buf(),
        source,
    };
    let meta = std::fs::metadata(folder).map_err(folder_err)?;
    if !meta.is_dir() {
        return Err(EvalError::NotAFolder(folder.to_path_buf()));
    }
    let paths = pcdp_map::source::png_files(folder).map_err(folder_err)?;
    if paths.is_empty() {
        return Err(EvalError::NoPngMaps(folder.to_path_buf()));
    }
    let total = paths.len();
    let paths = pcdp_map::source::numeric_range(paths, first, count);
    if paths.is_empty() {
        return Err(EvalError::EmptyMapRange {
            folder: folder.to_path_buf(),
            first,
            total,
        });
    }
    let mut maps = Vec::with_capacity(paths.len());
    let mut files = Vec::with_capacity(paths.len());
    for path in paths {
        let bytes = std::fs::read(&path).map_err(|source| EvalError::Io {
            path: path.clone(),
            source,
        })?;
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        files.push(MapFileEntry {
            name: name.clone(),
            fnv1a64: format!("{:016x}", fnv1a64(&bytes)),
        });
        maps.push(PlannedMap {
            name,
            source: MapOrigin::File { path, bytes },
        });
    }
    let manifest = MapsManifest::Folder {
        folder: folder.to_path_buf(),
        files,
    };
    Ok((maps, manifest))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn episode_seeds_differ_per_map_and_repeat() {
        assert_eq!(episode_seed(0, 0), episode_seed(0, 0));
        assert_ne!(episode_seed(0, 0), episode_seed(0, 1));
        assert_ne!(episode_seed(0, 1), episode_seed(1, 0));
        // SplitMix64's first output from state 0.
        assert_eq!(episode_seed(0, 0), 0xE220_A839_7B1D_CDAF);
    }

    #[test]
    fn fnv_of_known_input() {
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
    }
}
