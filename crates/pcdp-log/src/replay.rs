//! One demonstration episode replayed into a Foxglove episode log (`pcdp demos log`).
//!
//! Demonstrations are deterministic: the episode's header (map, seed, planner class, step
//! limit) rebuilds it exactly, so the replay reruns the planner with an
//! [`crate::episode_log::EpisodeLog`] and checks every step's moves against the file's.

use std::path::Path;

use crate::clock::{LogStart, episode_time_s};
use crate::episode_log::EpisodeLog;
use pcdp_demos::DemoError;
use pcdp_demos::reader::{Dataset, Detail, Filter};
use pcdp_demos::run::lattice_move;
use pcdp_demos::schema::{EpisodeHeader, MapRef, class_name};
use pcdp_map::MapFile;
use pcdp_map::generator::{GeneratorParams, generate};
use pcdp_sim::physics::PhysicsConfig;
use pcdp_sim::planners::planner_by_name;
use pcdp_sim::{Episode, EpisodeConfig, StartRule};

/// What a replay wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Replay {
    /// Decision steps logged.
    pub steps: usize,
    /// The planner class of the episode.
    pub planner: &'static str,
}

/// Replays episode `index` of the demonstrations in `dir` into the log `out`; `maps` is the
/// folder of the episode's map file (generated maps need none); message times count from
/// `start`.
pub fn replay_to_log(
    dir: &Path,
    index: u64,
    maps: Option<&Path>,
    out: &Path,
    start: LogStart,
) -> Result<Replay, DemoError> {
    let mut inputs = vec![dir];
    inputs.extend(maps);
    crate::refuse_inputs(out, &inputs).map_err(|e| DemoError::Config(e.to_string()))?;
    let data = Dataset::load(dir, Detail::Actions, &Filter::default())?;
    let record = data
        .episodes
        .iter()
        .find(|e| e.header.index == index)
        .ok_or_else(|| {
            DemoError::Config(format!(
                "{}: no complete episode {index} ({} episodes)",
                dir.display(),
                data.episodes.len()
            ))
        })?;
    let h = &record.header;
    let map = episode_map(index, &h.map, maps)?;
    let agents = h.agents();
    let config = replay_config(h);
    let mut ep = Episode::new(map, &config).map_err(|error| DemoError::Episode { index, error })?;
    let differs = |what: String| {
        DemoError::Config(format!(
            "episode {index}: the replay differs from the file ({what}); was it written by \
             another version?"
        ))
    };
    let lattice = *ep.world.graph.lattice();
    let cells: Vec<[i32; 2]> = ep
        .agents
        .iter()
        .map(|&id| {
            let c = lattice.cell(id);
            [c.x, c.y]
        })
        .collect();
    if cells != h.start_cells {
        return Err(differs(format!(
            "start cells {cells:?} vs {:?}",
            h.start_cells
        )));
    }
    let name = class_name(h.planner);
    let mut planner = planner_by_name(name, h.seed)
        .ok_or_else(|| DemoError::Config(format!("planner class {name} is not available")))?;
    let log = EpisodeLog::create(out, agents, PhysicsConfig::default().footprint_m, start)
        .map_err(|e| DemoError::Config(e.to_string()))?;
    log.record(&ep, episode_time_s(&ep));
    while !ep.finished() {
        let t = ep.steps();
        let from = ep.step(planner.as_mut());
        for (a, (&before, &now)) in from.iter().zip(&ep.agents).enumerate() {
            let moved = lattice_move(&lattice, before, now);
            let want = record.step(t as u32, a as u16).map(|s| s.action);
            if want != Some(moved) {
                return Err(differs(format!(
                    "step {t}, agent {a}: {moved:?} vs {want:?}"
                )));
            }
        }
        log.record(&ep, episode_time_s(&ep));
    }
    if ep.steps() != h.steps as usize {
        return Err(differs(format!("{} steps vs {}", ep.steps(), h.steps)));
    }
    log.finish(&ep.metrics())
        .map_err(|e| DemoError::Config(e.to_string()))?;
    Ok(Replay {
        steps: ep.steps(),
        planner: name,
    })
}

/// The map of episode `index` (`map`, from its header): a plain file name inside `maps`, or a
/// generated map.
fn episode_map(index: u64, map: &MapRef, maps: Option<&Path>) -> Result<MapFile, DemoError> {
    Ok(match map {
        MapRef::File(name) => {
            let folder = maps.ok_or_else(|| {
                DemoError::Config(format!(
                    "episode {index} ran on map file {name}: give --maps DIR"
                ))
            })?;
            // A name from the file's header: one plain file name, confined to --maps.
            let plain = matches!(
                Path::new(name).components().collect::<Vec<_>>()[..],
                [std::path::Component::Normal(_)]
            );
            if !plain {
                return Err(DemoError::Config(format!(
                    "episode {index} names map {name:?}, which is not a file name inside --maps"
                )));
            }
            let path = folder.join(name);
            MapFile::read(&path).map_err(|e| DemoError::Map {
                path: path.clone(),
                problem: e.to_string(),
            })?
        }
        MapRef::Generated { seed, size_m } => GeneratorParams::for_size(f64::from(*size_m))
            .and_then(|p| generate(&p, *seed))
            .map_err(|e| DemoError::Map {
                path: format!("generated:{seed}").into(),
                problem: e.to_string(),
            })?,
    })
}

/// The episode settings of the recorded episode `h`: its agents, seed and step limit, one agent
/// starting at a random node, a team near the start.
fn replay_config(h: &EpisodeHeader) -> EpisodeConfig {
    let agents = h.agents();
    EpisodeConfig {
        agents,
        seed: h.seed,
        max_steps: Some(h.step_limit as usize),
        start: if agents == 1 {
            StartRule::RandomNode
        } else {
            StartRule::NearStart
        },
        ..EpisodeConfig::default()
    }
}
