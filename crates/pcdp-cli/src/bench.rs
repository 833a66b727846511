//! `pcdp bench`: speed figures (step, physics, rerank).

use anyhow::Result;
use clap::Subcommand;
use pcdp_map::MapFile;
use pcdp_sim::physics::PhysicsConfig;
use pcdp_sim::{Episode, EpisodeConfig};

use crate::bench_decide::DecideResult;
use crate::bench_rerank::{RerankBench, StageResult, bench_rerank};
use crate::bench_step::{StageTimes, StepBench, bench_step};
use crate::bounds::{MAX_CANDIDATES, MAX_GROUP, MAX_REPEATS, MAX_STEPS, in_range_usize};
use crate::episode_args::TeamArg;
use crate::map_arg::MapArg;
use crate::output::outln;

#[derive(Subcommand)]
pub enum BenchCommand {
    /// A learned policy's decision time: K candidates for every agent of an episode (real
    /// observations, the frame cache as in a live episode), median and p95 over decisions.
    Decide {
        #[command(flatten)]
        source: MapArg,
        /// Agents.
        #[arg(long, default_value_t = 4, value_parser = in_range_usize::<1, 64>)]
        agents: usize,
        /// Candidates per agent.
        #[arg(long, default_value_t = 8, value_parser = in_range_usize::<1, 64>)]
        k: usize,
        /// ddim:N or ddpm:N.
        #[arg(long, default_value = "ddim:10")]
        sampler: String,
        /// Decisions timed.
        #[arg(long, default_value_t = 30, value_parser = in_range_usize::<1, MAX_REPEATS>)]
        decisions: usize,
        /// Threads of the sampler.
        #[arg(long, default_value_t = 1, value_parser = in_range_usize::<1, 256>)]
        threads: usize,
        /// Model: a models-index name or a .safetensors path.
        #[arg(long, default_value = "pcdp")]
        model: String,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Time sense + graph update + observation per step of one guidepost-following agent.
    Step {
        #[command(flatten)]
        source: MapArg,
        /// Decision limit.
        #[arg(long, default_value_t = 1000, value_parser = in_range_usize::<1, MAX_STEPS>)]
        max_steps: usize,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Physics speed: one episode of `--agents` mecanum robots following `--planner`, simulated
    /// seconds per wall second spent driving them (`real_time_factor`).
    Physics {
        #[command(flatten)]
        source: MapArg,
        // The planner whose hops the robots drive, and the robots.
        #[command(flatten)]
        team: TeamArg,
        /// Decision limit.
        #[arg(long, default_value_t = 60, value_parser = in_range_usize::<1, MAX_STEPS>)]
        max_steps: usize,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Time joint candidate selection for one coordination group on realistic candidates.
    Rerank {
        /// Agents in the group.
        #[arg(long, default_value_t = 4, value_parser = in_range_usize::<1, MAX_GROUP>)]
        agents: usize,
        /// Candidates per agent.
        #[arg(long, default_value_t = 8, value_parser = in_range_usize::<1, MAX_CANDIDATES>)]
        k: usize,
        /// Seed of the map and the candidates.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Timings per stage (median reported).
        #[arg(long, default_value_t = 51, value_parser = in_range_usize::<1, MAX_REPEATS>)]
        repeats: usize,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
}

/// Runs `pcdp bench COMMAND`.
pub fn run(command: BenchCommand) -> Result<()> {
    match command {
        BenchCommand::Decide {
            source,
            agents,
            k,
            sampler,
            decisions,
            threads,
            model,
            json,
        } => {
            let sampler: pcdp_policy::Sampler = sampler.parse()?;
            let dir = pcdp_policy::learned::models_dir();
            let net = pcdp_policy::Network::load(&pcdp_policy::learned::model_file(&model, &dir)?)?;
            let ep = crate::bench_decide::episode(source.load()?, agents)?;
            let r = crate::bench_decide::bench_decide(net, ep, k, sampler, decisions, threads)?;
            report(&r, json, print_decide)
        }
        BenchCommand::Physics {
            source,
            team,
            max_steps,
            json,
        } => report(
            &bench_physics(source.load()?, &team, max_steps)?,
            json,
            print_physics,
        ),
        BenchCommand::Step {
            source,
            max_steps,
            json,
        } => report(&bench_step(source.load()?, max_steps), json, print_step),
        BenchCommand::Rerank {
            agents,
            k,
            seed,
            repeats,
            json,
        } => report(&bench_rerank(agents, k, seed, repeats)?, json, print_rerank),
    }
}

/// Prints `r` as pretty JSON with `json`, else as `text` prints it.
fn report<T: serde::Serialize>(r: &T, json: bool, text: fn(&T) -> Result<()>) -> Result<()> {
    if json {
        outln!("{}", serde_json::to_string_pretty(r)?)?;
        Ok(())
    } else {
        text(r)
    }
}

/// `pcdp bench decide`'s text: one line.
fn print_decide(r: &DecideResult) -> Result<()> {
    outln!(
        "{} x {} candidates, {}, {} threads: median {:.2} ms, p95 {:.2} ms over {} \
         decisions ({:.2} GFLOP a decision, {:.1} GFLOP/s, {:.0}% of the threads' FMA peak \
         of {:.1} GFLOP/s)",
        r.agents,
        r.k,
        r.sampler,
        r.threads,
        r.median_ms,
        r.p95_ms,
        r.decisions,
        r.gflop_per_decision,
        r.gflops,
        100.0 * r.peak_fraction,
        r.peak_gflops
    )?;
    Ok(())
}

/// `pcdp bench physics`'s text: one line.
fn print_physics(r: &PhysicsBench) -> Result<()> {
    outln!(
        "{} robots, {} steps: {:.1} simulated s in {:.3} wall s driving, real-time factor {:.0}x",
        r.robots,
        r.steps,
        r.simulated_s,
        r.wall_s,
        r.real_time_factor
    )?;
    Ok(())
}

/// `pcdp bench step`'s text: a table of the stages, then the episode's figures.
fn print_step(r: &StepBench) -> Result<()> {
    let row =
        |name: &str, t: &StageTimes| outln!("{name:<14} {:>9.1} {:>9.1}", t.median_us, t.p95_us);
    outln!("{:<14} {:>9} {:>9}", "stage (us)", "median", "p95")?;
    row("sense", &r.sense)?;
    row("graph update", &r.graph_update)?;
    row("observation", &r.observation)?;
    row("total", &r.total)?;
    outln!(
        "steps {}  travel {:.1} m  explored {:.4}  complete {}  nodes {}",
        r.steps,
        r.travel_m,
        r.explored_rate,
        r.complete,
        r.nodes
    )?;
    Ok(())
}

/// `pcdp bench rerank`'s text: one line per selector, and the plain Python comparison.
fn print_rerank(r: &RerankBench) -> Result<()> {
    outln!(
        "group of {} agents, K = {} ({:.3e} combinations)",
        r.agents,
        r.k,
        r.combinations
    )?;
    outln!("overlap table        {:>12.1} us", r.overlap_table_us)?;
    let row = |name: &str, s: &StageResult| {
        let gap = s.gap.map_or("unknown".into(), |g| format!("{g:.4}"));
        outln!(
            "{name:<20} {:>12.1} us  score {:>10.4}  gap {gap}",
            s.median_us,
            s.score
        )
    };
    row("independent", &r.independent)?;
    if let Some(s) = &r.exhaustive {
        row("exhaustive", s)?;
    }
    if let Some(s) = &r.branch_and_bound {
        row("branch and bound", s)?;
    }
    row("anytime", &r.anytime)?;
    if let (Some(p), Some(x)) = (r.python_s, r.speedup_vs_python) {
        let same = r.python_same_choice.unwrap_or(false);
        outln!(
            "plain Python         {:>12.1} us  ({x:.0}x slower than exhaustive; same choice: {same})",
            p * 1e6
        )?;
    }
    Ok(())
}

/// What `pcdp bench physics` measures.
#[derive(serde::Serialize)]
struct PhysicsBench {
    robots: usize,
    steps: usize,
    walls: usize,
    simulated_s: f64,
    wall_s: f64,
    real_time_factor: f64,
    collisions: usize,
    blocked_hops: usize,
}

fn bench_physics(map: MapFile, team: &TeamArg, max_steps: usize) -> Result<PhysicsBench> {
    let mut p = team.planner(0)?;
    let agents = team.agents;
    let config = EpisodeConfig {
        agents,
        max_steps: Some(max_steps),
        physics: Some(PhysicsConfig::default()),
        ..EpisodeConfig::default()
    };
    let mut ep = Episode::new(map, &config)?;
    while !ep.finished() {
        ep.step(p.as_mut());
    }
    let m = ep.metrics();
    let robots = ep.robots().expect("physics is on");
    let ph = m.physics.expect("physics is on");
    Ok(PhysicsBench {
        robots: agents,
        steps: m.steps,
        walls: robots.wall_count(),
        simulated_s: robots.time_s(),
        wall_s: robots.wall_s(),
        real_time_factor: robots.time_s() / robots.wall_s().max(1e-12),
        collisions: ph.collisions,
        blocked_hops: ph.blocked_hops,
    })
}
