//! Which episodes a run holds: planner, map and seed of every global episode index.
//!
//! Index `i` of a plan with planner list `planners` (length P) and a map set of M maps:
//! planner `planners[i mod P]` (interleaved, so any prefix or shard holds every planner about
//! equally), repetition `i div P`, map `perm[i mod M]` with `perm` a permutation of the maps
//! seeded by the run seed (every map used about equally often), and episode seed
//! [`episode_seed`]`(seed, i)`, which draws the random start and seeds the planner. Nothing
//! depends on the thread count, the shard or what was generated before.

use std::path::{Path, PathBuf};

use pcdp_map::MapFile;
use pcdp_map::hash::{GOLDEN_GAMMA, splitmix64};
use pcdp_map::source::{MapSource, numeric_range, png_files};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use crate::DemoError;
use crate::schema::MapRef;

/// The maps episodes are drawn from.
#[derive(Clone, Debug, PartialEq)]
pub enum MapSet {
    /// PNG map files of a folder, in string order of their names.
    Files {
        /// The folder.
        dir: PathBuf,
        /// File names, sorted as strings.
        names: Vec<String>,
    },
    /// Generated maps: map `k` uses generator seed `first_seed + k`.
    Generated {
        /// Number of maps.
        count: u64,
        /// Side in metres.
        size_m: f64,
        /// Generator seed of map 0.
        first_seed: u64,
    },
}

impl MapSet {
    /// The maps of `source`: [`Self::from_dir`] for a folder (with `count`), or generated maps
    /// from generator seed `first_seed` on.
    pub fn from_source(
        source: &MapSource,
        count: Option<usize>,
        first_seed: u64,
    ) -> Result<Self, DemoError> {
        match source {
            MapSource::Folder(dir) => Self::from_dir(dir, count),
            &MapSource::Generated { count, size_m } => Ok(Self::Generated {
                count: count as u64,
                size_m,
                first_seed,
            }),
        }
    }

    /// The map files of `dir` ([`pcdp_map::source::png_files`]: `.png` in any case) in string
    /// order of their names (DARE's order: `1.png, 10.png, 100.png, …`). With `count`, only the
    /// first `count` files in numeric order of their names are kept
    /// ([`pcdp_map::source::numeric_range`]): for `dare-train`, 3900 keeps `1.png ..= 3900.png`
    /// and leaves out `3901.png ..= 4000.png`, the validation set.
    pub fn from_dir(dir: &Path, count: Option<usize>) -> Result<Self, DemoError> {
        let paths = png_files(dir).map_err(|e| DemoError::io(dir, e))?;
        if let Some(n) = count
            && n > paths.len()
        {
            return Err(DemoError::Map {
                path: dir.into(),
                problem: format!("asked for {n} maps but the folder has {}", paths.len()),
            });
        }
        let names: Vec<String> = numeric_range(paths, 0, count)
            .iter()
            .filter_map(|p| p.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .collect();
        if names.is_empty() {
            return Err(DemoError::Map {
                path: dir.into(),
                problem: "no .png map files".into(),
            });
        }
        Ok(Self::Files {
            dir: dir.into(),
            names,
        })
    }

    /// Checks every map before a run: each file is read, decoded and tried as the start of an
    /// episode of `config` (a bad file is an error naming it); generated maps check their
    /// size. Returns a fingerprint of the set (file names and contents, or the generator
    /// settings), which the run's files record so a resume can compare it.
    pub fn check(&self, config: &pcdp_sim::EpisodeConfig) -> Result<String, DemoError> {
        use pcdp_map::hash::fnv1a64;
        use pcdp_run::map_check::check_map_files;
        match self {
            Self::Files { dir, names } => {
                let paths: Vec<PathBuf> = names.iter().map(|n| dir.join(n)).collect();
                // The message names the file.
                let hashes = check_map_files(&paths, config)
                    .map_err(|e| DemoError::Config(e.to_string()))?;
                let listing: String = names
                    .iter()
                    .zip(&hashes)
                    .map(|(n, h)| format!("{n}={h:016x};"))
                    .collect();
                Ok(format!("files:{:016x}", fnv1a64(listing.as_bytes())))
            }
            Self::Generated {
                count,
                size_m,
                first_seed,
            } => {
                pcdp_map::generator::GeneratorParams::for_size(*size_m).map_err(|e| {
                    DemoError::Map {
                        path: format!("generated:{first_seed}").into(),
                        problem: e.to_string(),
                    }
                })?;
                Ok(format!("generated:{count}x{size_m}m:seed={first_seed}"))
            }
        }
    }

    /// Number of maps.
    pub fn len(&self) -> usize {
        match self {
            Self::Files { names, .. } => names.len(),
            Self::Generated { count, .. } => *count as usize,
        }
    }

    /// Whether the set is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Loads (or generates) map `k`.
    pub fn load(&self, k: usize) -> Result<(MapFile, MapRef), DemoError> {
        match self {
            Self::Files { dir, names } => {
                let path = dir.join(&names[k]);
                let map = MapFile::read(&path).map_err(|e| DemoError::Map {
                    path: path.clone(),
                    problem: e.to_string(),
                })?;
                Ok((map, MapRef::File(names[k].clone())))
            }
            Self::Generated {
                size_m, first_seed, ..
            } => {
                let seed = first_seed + k as u64;
                let fail = |e: pcdp_map::generator::GeneratorError| DemoError::Map {
                    path: format!("generated:{seed}").into(),
                    problem: e.to_string(),
                };
                let params =
                    pcdp_map::generator::GeneratorParams::for_size(*size_m).map_err(fail)?;
                let map = pcdp_map::generator::generate(&params, seed).map_err(fail)?;
                Ok((
                    map,
                    MapRef::Generated {
                        seed,
                        size_m: *size_m as f32,
                    },
                ))
            }
        }
    }
}

/// Shard `index` (1-based) of `count`: the episode indices `i` with `i mod count == index - 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// 1-based shard number.
    pub index: u64,
    /// Number of shards.
    pub count: u64,
}

impl Default for Shard {
    fn default() -> Self {
        Self { index: 1, count: 1 }
    }
}

impl Shard {
    /// Parses `K/N` with `1 <= K <= N`.
    pub fn parse(s: &str) -> Result<Self, DemoError> {
        let bad = || DemoError::Config(format!("shard {s:?}: expected K/N with 1 <= K <= N"));
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let index: u64 = k.trim().parse().map_err(|_| bad())?;
        let count: u64 = n.trim().parse().map_err(|_| bad())?;
        if index == 0 || index > count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }

    /// Whether episode `i` belongs to this shard.
    pub fn holds(&self, i: u64) -> bool {
        i % self.count == self.index - 1
    }
}

/// One planned episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EpisodeSpec {
    /// Global index.
    pub index: u64,
    /// Planner class id.
    pub planner: u8,
    /// Index into the map set.
    pub map: usize,
    /// Episode seed.
    pub seed: u64,
}

/// The episodes of a run.
#[derive(Clone, Debug)]
pub struct EpisodePlan {
    /// Run seed.
    pub seed: u64,
    /// Planner class ids, in the order of the command line.
    pub planners: Vec<u8>,
    /// Episodes per planner.
    pub episodes_per_planner: u64,
    perm: Vec<u32>,
}

impl EpisodePlan {
    /// A plan over `maps` maps.
    pub fn new(seed: u64, planners: Vec<u8>, episodes_per_planner: u64, maps: usize) -> Self {
        let mut perm: Vec<u32> = (0..maps as u32).collect();
        perm.shuffle(&mut ChaCha8Rng::seed_from_u64(splitmix64(
            seed ^ 0x6d61_7073_5f70_6572,
        )));
        Self {
            seed,
            planners,
            episodes_per_planner,
            perm,
        }
    }

    /// Total number of episodes.
    pub fn len(&self) -> u64 {
        self.planners.len() as u64 * self.episodes_per_planner
    }

    /// Whether the plan holds no episode.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The episode of global index `i`.
    pub fn spec(&self, i: u64) -> EpisodeSpec {
        let p = self.planners.len() as u64;
        EpisodeSpec {
            index: i,
            planner: self.planners[(i % p) as usize],
            map: self.perm[(i % self.perm.len() as u64) as usize] as usize,
            seed: episode_seed(self.seed, i),
        }
    }
}

/// The seed of episode `i` of a run with seed `seed`.
pub fn episode_seed(seed: u64, i: u64) -> u64 {
    splitmix64(splitmix64(seed) ^ i.wrapping_mul(GOLDEN_GAMMA))
}
