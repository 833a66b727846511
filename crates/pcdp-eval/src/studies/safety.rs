//! The collision-aware selection study (the paper names inter-robot collisions as a limitation
//! of its reranking): teams choose among planner-style candidates ([`pcdp_sim::proposals`]) with
//! the frontier-gain score, with and without the reranker's conflict term, and every hop is
//! driven under rapier physics, so collisions and near misses are counted by the physics world,
//! not by the planner's own model.
//!
//! The conflict term counts, per pair of agents in a group, the sample points at which their
//! trajectories are closer than the safety distance at the same time: every node and the middle
//! of every hop (so two robots swapping or crossing on one step conflict too).

use rayon::prelude::*;
use serde::Serialize;

use crate::plan::episode_seed;
use crate::stats::Stat;
use pcdp_map::generator::{GeneratorError, GeneratorParams, generate};
use pcdp_rerank::RerankError;
use pcdp_sim::physics::PhysicsConfig;
use pcdp_sim::proposals::PlannerProposals;
use pcdp_sim::selection::{Score, SelectionConfig};
use pcdp_sim::{Episode, EpisodeConfig, EpisodeError, EpisodeMetrics};

/// Why the study cannot run.
#[derive(Debug, thiserror::Error)]
pub enum SafetyError {
    /// A map cannot be generated.
    #[error("map {map_index}: {source}")]
    Map {
        /// Index of the map.
        map_index: usize,
        /// The generator's error.
        source: GeneratorError,
    },
    /// An episode cannot start.
    #[error("map {map_index}, {agents} agents: {source}")]
    Episode {
        /// Index of the map.
        map_index: usize,
        /// Team size.
        agents: usize,
        /// The episode's error.
        source: EpisodeError,
    },
    /// The selection rejected its input.
    #[error("map {map_index}: selection: {source}")]
    Selection {
        /// Index of the map.
        map_index: usize,
        /// The reranker's error.
        source: RerankError,
    },
}

/// Settings of the study.
#[derive(Clone, Debug)]
pub struct SafetyConfig {
    /// Generated maps (seeds `seed ..`).
    pub maps: usize,
    /// Side of the maps in metres.
    pub size_m: f64,
    /// Team sizes.
    pub agents: Vec<usize>,
    /// Seed of maps and episodes (episode seeds as `pcdp eval`'s).
    pub seed: u64,
    /// Weight of one conflicting sample point (the frontier-gain score counts frontier points
    /// at 1.0 and travel at 0.1 per metre).
    pub conflict_weight: f64,
    /// Safety distance of the conflict term in metres.
    pub safety_m: f64,
    /// Decision limit per episode (`None`: the episode default).
    pub max_steps: Option<usize>,
}

/// One row: a team size with the conflict term off or on.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SafetyRow {
    /// Agents per team.
    pub agents: usize,
    /// Whether the conflict term was on.
    pub conflict_term: bool,
    /// Episodes.
    pub episodes: usize,
    /// Fraction fully explored within the step limit.
    pub success_rate: f64,
    /// Largest single-agent lattice travel (m).
    pub d_max: Stat,
    /// Team lattice travel (m).
    pub d_sum: Stat,
    /// Robot-robot contacts per episode.
    pub collisions: Stat,
    /// Robot pairs closer than the physics safety distance, per episode.
    pub near_misses: Stat,
    /// Hops that did not reach their waypoint in time, per episode.
    pub blocked_hops: Stat,
    /// Simulated time of the episode (s).
    pub makespan_s: Stat,
}

/// Runs one episode of the study.
pub fn safety_episode(
    config: &SafetyConfig,
    agents: usize,
    map_index: usize,
    conflict_term: bool,
) -> Result<EpisodeMetrics, SafetyError> {
    let map = GeneratorParams::for_size(config.size_m)
        .and_then(|p| generate(&p, config.seed.wrapping_add(map_index as u64)))
        .map_err(|source| SafetyError::Map { map_index, source })?;
    let seed = episode_seed(config.seed, map_index);
    let mut ep = Episode::new(
        map,
        &EpisodeConfig {
            agents,
            seed,
            max_steps: config.max_steps,
            physics: Some(PhysicsConfig::default()),
            ..EpisodeConfig::default()
        },
    )
    .map_err(|source| SafetyError::Episode {
        map_index,
        agents,
        source,
    })?;
    let mut selection = SelectionConfig::with_score(Score::FrontierGain);
    if conflict_term {
        selection.weights.conflict = config.conflict_weight;
        selection.weights.conflict_distance = config.safety_m;
    }
    let mut proposals = PlannerProposals::demonstrators(seed);
    while !ep.finished() {
        let candidates = proposals.propose(&mut ep);
        ep.step_with_candidates(&candidates, &selection)
            .map_err(|source| SafetyError::Selection { map_index, source })?;
    }
    Ok(ep.metrics())
}

/// Runs every (team size, conflict term, map) episode in parallel; rows by team size, off
/// before on. Results do not depend on the thread count.
pub fn run_safety_study(config: &SafetyConfig) -> Result<Vec<SafetyRow>, SafetyError> {
    let tasks: Vec<(usize, bool, usize)> = config
        .agents
        .iter()
        .flat_map(|&a| [false, true].map(|on| (a, on)))
        .flat_map(|(a, on)| (0..config.maps).map(move |m| (a, on, m)))
        .collect();
    let metrics = tasks
        .par_iter()
        .map(|&(a, on, m)| safety_episode(config, a, m, on))
        .collect::<Result<Vec<_>, _>>()?;
    let mut rows = Vec::new();
    for (chunk, task) in metrics
        .chunks(config.maps.max(1))
        .zip(tasks.chunks(config.maps.max(1)))
    {
        let physics: Vec<_> = chunk.iter().filter_map(|m| m.physics.as_ref()).collect();
        let count = |f: fn(&pcdp_sim::PhysicsMetrics) -> usize| {
            Stat::of(physics.iter().map(|p| f(p) as f64))
        };
        rows.push(SafetyRow {
            agents: task[0].0,
            conflict_term: task[0].1,
            episodes: chunk.len(),
            success_rate: chunk.iter().filter(|m| m.success).count() as f64
                / chunk.len().max(1) as f64,
            d_max: Stat::of(chunk.iter().map(|m| m.d_max)),
            d_sum: Stat::of(chunk.iter().map(|m| m.d_sum)),
            collisions: count(|p| p.collisions),
            near_misses: count(|p| p.near_misses),
            blocked_hops: count(|p| p.blocked_hops),
            makespan_s: Stat::of(physics.iter().map(|p| p.makespan_s)),
        });
    }
    Ok(rows)
}

/// The rows as a Markdown table.
pub fn markdown(config: &SafetyConfig, rows: &[SafetyRow]) -> String {
    let pm = |s: &Stat, d: usize| format!("{:.d$} ± {:.d$}", s.mean, s.std);
    let mut t = format!(
        "{} generated {} m maps (seeds {}..), planner-style candidates, frontier-gain score, \
         every hop under physics; conflict term: weight {} per sample point closer than {} m. \
         Mean ± std per episode.\n\n",
        config.maps, config.size_m, config.seed, config.conflict_weight, config.safety_m
    );
    t.push_str(
        "| Agents | Conflict term | Episodes | Success | D_max (m) | D_sum (m) | Collisions | Near misses | Blocked hops | Makespan (s) |\n",
    );
    t.push_str("|---|---|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        t.push_str(&format!(
            "| {} | {} | {} | {:.0}% | {} | {} | {} | {} | {} | {} |\n",
            r.agents,
            if r.conflict_term { "on" } else { "off" },
            r.episodes,
            100.0 * r.success_rate,
            pm(&r.d_max, 1),
            pm(&r.d_sum, 1),
            pm(&r.collisions, 2),
            pm(&r.near_misses, 2),
            pm(&r.blocked_hops, 1),
            pm(&r.makespan_s, 1),
        ));
    }
    t
}
