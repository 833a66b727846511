//! `pcdp run`: one exploration episode with a planner; prints its metrics.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use pcdp_log::{EpisodeLog, LogStart, StepCandidates, episode_time_s};
use pcdp_sim::moves::Offset;
use pcdp_sim::physics::PhysicsConfig;
use pcdp_sim::{Episode, EpisodeConfig, EpisodeMetrics};

use pcdp_policy::ResolvedMethod;

use crate::episode_args::{EpisodeLimitArg, TeamArg};
use crate::map_arg::MapArg;
use crate::output::outln;

/// Arguments of `pcdp run`.
#[derive(Args)]
pub struct RunArgs {
    #[command(flatten)]
    source: MapArg,
    #[command(flatten)]
    team: TeamArg,
    #[command(flatten)]
    limit: EpisodeLimitArg,
    /// A method instead of --planner: a planner, a learned preset (pcdp-rerank, dare-rerank,
    /// ...; `pcdp methods` lists them) or a spec (MODEL/PROPOSER/SELECTION/SCORE).
    #[arg(long, conflicts_with = "planner")]
    method: Option<String>,
    #[command(flatten)]
    learned: crate::method_args::LearnedArgs,
    /// Execute every hop with mecanum robots under rapier physics.
    #[arg(long)]
    physics: bool,
    /// Write the run as an MCAP log that Foxglove opens (docs/foxglove_layout.json).
    #[arg(long, value_name = "RUN.mcap")]
    log: Option<PathBuf>,
    /// Count the log's message times from this Unix time (whole seconds) instead of the wall
    /// clock at the start of the run: two runs of one seed then write the same bytes.
    #[arg(long, value_name = "UNIX_S", requires = "log")]
    log_start: Option<u32>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// A learned decision's candidates (per agent, lattice offsets) and chosen index per agent.
type Proposals = (Vec<Vec<Vec<Offset>>>, Vec<usize>);

/// One decision of the episode: a classical planner's (no proposals) or a learned method's.
type StepFn = dyn FnMut(&mut Episode) -> Result<Option<Proposals>>;

/// Runs `pcdp run`.
pub fn run(args: RunArgs) -> Result<()> {
    let RunArgs {
        source,
        team,
        limit: EpisodeLimitArg { seed, max_steps },
        method,
        learned,
        physics,
        log,
        log_start,
        json,
    } = args;
    let start = log_start.map_or_else(LogStart::now, LogStart::from_unix_s);
    let TeamArg { planner, agents } = team.clone();
    let planner = method.unwrap_or(planner);
    let resolved = crate::method_args::resolve(std::slice::from_ref(&planner), &learned)?;
    let config = EpisodeConfig {
        agents,
        seed,
        max_steps,
        physics: physics.then(PhysicsConfig::default),
        recovery: learned.recovery,
        ..EpisodeConfig::default()
    };
    let map = source.load()?;
    if let Some(problem) = pcdp_sim::planners::map_problem(&planner, &map) {
        anyhow::bail!("{}: {problem}", source.describe());
    }
    let mut ep = Episode::new(map, &config)?;
    if let (Some(out), Some(map)) = (&log, source.file()) {
        pcdp_log::refuse_inputs(out, &[map])?;
    }
    let log = match &log {
        Some(path) => Some(EpisodeLog::create(
            path,
            agents,
            PhysicsConfig::default().footprint_m,
            start,
        )?),
        None => None,
    };
    if let Some(log) = &log {
        log.record(&ep, episode_time_s(&ep));
    }
    let mut step = decision(
        resolved.first().map(|(_, m)| m),
        &planner,
        agents,
        seed,
        &learned,
    )?;
    run_episode(&mut ep, &mut step, log.as_ref())?;
    drop(step);
    let m = ep.metrics();
    if let Some(log) = log {
        log.finish(&m)?;
    }
    let described = source.describe();
    print_metrics(&m, json, &planner, agents, seed, &described)
}

/// The decisions of the episode: `method`'s (a learned method, sampling from the seed plus the
/// sampling seed) or the classical planner `planner`'s.
fn decision(
    method: Option<&ResolvedMethod>,
    planner: &str,
    agents: usize,
    seed: u64,
    learned: &crate::method_args::LearnedArgs,
) -> Result<Box<StepFn>> {
    Ok(match method {
        Some(method) => {
            let seed = seed.wrapping_add(learned.sampling_seed);
            let mut driver =
                pcdp_policy::LearnedDriver::new(method, agents, learned.sampler, seed)?;
            Box::new(move |ep| Ok(Some(driver.step(ep)?)))
        }
        None => {
            let mut p = TeamArg {
                planner: planner.to_string(),
                agents,
            }
            .planner(seed)?;
            Box::new(move |ep| {
                ep.step(p.as_mut());
                Ok(None)
            })
        }
    })
}

/// Runs the episode to its end with `step`, logging every step (with a learned method's
/// candidates) into `log`.
fn run_episode(ep: &mut Episode, step: &mut Box<StepFn>, log: Option<&EpisodeLog>) -> Result<()> {
    while !ep.finished() {
        let lattice = ep.world.graph.lattice();
        let from_cells: Vec<(i32, i32)> = match log {
            Some(_) => (ep.agents.iter())
                .map(|&a| (lattice.cell(a).x, lattice.cell(a).y))
                .collect(),
            None => Vec::new(),
        };
        let proposals = step(ep)?;
        if let Some(log) = log {
            let candidates = proposals.as_ref().map(|(offsets, chosen)| StepCandidates {
                from_cells: &from_cells,
                offsets,
                chosen,
            });
            log.record_step(ep, episode_time_s(ep), candidates);
        }
    }
    Ok(())
}

/// Prints the episode's metrics `m` (with the run's planner, agents, seed and `map`), as JSON
/// with `json`.
fn print_metrics(
    m: &EpisodeMetrics,
    json: bool,
    planner: &str,
    agents: usize,
    seed: u64,
    map: &str,
) -> Result<()> {
    if json {
        let mut value = serde_json::to_value(m)?;
        if let serde_json::Value::Object(fields) = &mut value {
            fields.insert("planner".into(), planner.into());
            fields.insert("agents".into(), agents.into());
            fields.insert("seed".into(), seed.into());
            fields.insert("map".into(), map.into());
        }
        outln!("{}", serde_json::to_string_pretty(&value)?)?;
    } else {
        let travel: Vec<String> = m.travel_m.iter().map(|t| format!("{t:.1}")).collect();
        outln!("planner {planner}, {agents} agents, seed {seed}")?;
        outln!(
            "success {}  explored {:.4}  steps {}",
            m.success,
            m.explored_rate,
            m.steps
        )?;
        outln!(
            "D_max {:.1} m  D_sum {:.1} m  D_imbalance {:.1} m",
            m.d_max,
            m.d_sum,
            m.d_imbalance
        )?;
        outln!("travel per agent [{}] m", travel.join(", "))?;
        let at90 = m
            .d_max_at_90
            .map_or("never".to_string(), |d| format!("{d:.1} m"));
        outln!(
            "D_max at 90% explored {at90}  overlap ratio {:.3}",
            m.overlap_ratio
        )?;
        outln!(
            "wall {:.3} s  planning {:.3} ms per step",
            m.wall_s,
            m.plan_ms_per_step
        )?;
        if let Some(ph) = &m.physics {
            let driven: Vec<String> = ph.driven_m.iter().map(|d| format!("{d:.1}")).collect();
            outln!(
                "physics: makespan {:.1} s  driven [{}] m  collisions {}  wall contacts {}  \
                         near misses {}  blocked hops {}",
                ph.makespan_s,
                driven.join(", "),
                ph.collisions,
                ph.wall_contacts,
                ph.near_misses,
                ph.blocked_hops
            )?;
        }
    }
    Ok(())
}
