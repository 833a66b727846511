//! The `pcdp` command-line tool: [`main_with`] runs it on an argument list (the binary's
//! `main`, and `python -m pcdp` through the extension).

use std::path::{Path, PathBuf};

use crate::bench_rerank::{StageResult, bench_rerank};
use crate::bench_step::{StageTimes, bench_step};
use crate::bounds::{
    MAX_AGENTS, MAX_CANDIDATES, MAX_GROUP, MAX_MAPS, MAX_REPEATS, MAX_STEPS, MAX_THREADS, in_range,
    in_range_usize,
};
use crate::episode_log::EpisodeLog;
use crate::map_info::map_info;
use crate::output::{EXIT_BROKEN_PIPE, is_broken_pipe, out, outln};
use crate::physics::PhysicsConfig;
use crate::planners::{PLANNER_NAMES, planner_by_name};
use crate::{Episode, EpisodeConfig};
use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use pcdp_map::MapFile;

#[derive(Parser)]
#[command(
    name = "pcdp",
    version,
    about = "Planner-conditioned diffusion for multi-agent exploration"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Map files: generate and inspect.
    Maps {
        #[command(subcommand)]
        command: MapsCommand,
    },
    /// One exploration episode with a planner; prints its metrics.
    Run {
        #[command(flatten)]
        source: MapSource,
        /// Planner name.
        #[arg(long, default_value = "nearest")]
        planner: String,
        /// Number of agents.
        #[arg(long, default_value_t = 4, value_parser = in_range_usize::<1, MAX_AGENTS>)]
        agents: usize,
        /// Episode seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Decision limit (default: 128 on 100 m maps, 256 on larger ones).
        #[arg(long, value_parser = in_range_usize::<1, MAX_STEPS>)]
        max_steps: Option<usize>,
        /// Execute every hop with mecanum robots under rapier physics.
        #[arg(long)]
        physics: bool,
        /// Write the run as an MCAP log that Foxglove opens (docs/foxglove_layout.json).
        #[arg(long, value_name = "RUN.mcap")]
        log: Option<PathBuf>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Speed figures.
    Bench {
        #[command(subcommand)]
        command: BenchCommand,
    },
    /// Evaluate methods on the same maps: per-episode CSV (resumable), Markdown table.
    Eval(EvalArgs),
    /// Demonstration datasets: generate (MCAP), `stats`, `windows`.
    Demos(crate::demos::cli::DemosArgs),
    /// The collision-aware selection study: planner-style candidates under physics, with and
    /// without the reranker's conflict term (one table).
    Safety(SafetyArgs),
    /// The paper's two-robot scenario: two robots starting inside and outside the 25 m range,
    /// with joint and with independent selection; do they diverge to different frontiers?
    TwoRobots(TwoRobotsArgs),
}

#[derive(Args)]
struct TwoRobotsArgs {
    #[command(flatten)]
    source: MapSource,
    /// Distances between the two starts in metres (inside and outside the 25 m range).
    #[arg(long, value_delimiter = ',', default_value = "8,40")]
    apart: Vec<f64>,
    /// Decisions per run.
    #[arg(long, default_value_t = 40)]
    steps: usize,
    /// Episode seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print JSON (with the separation after every step).
    #[arg(long)]
    json: bool,
}

fn two_robots(args: TwoRobotsArgs) -> Result<()> {
    use crate::scenario::{markdown, two_robot_run};
    if args.steps == 0 || args.steps > 100_000 {
        bail!("--steps must be in 1..=100000, got {}", args.steps);
    }
    if args.apart.iter().any(|a| !a.is_finite() || *a < 0.0) {
        bail!("--apart must be distances >= 0 m, got {:?}", args.apart);
    }
    let map = args.source.load()?;
    let mut runs = Vec::new();
    for &apart in &args.apart {
        for coordinated in [true, false] {
            runs.push(two_robot_run(
                &map,
                apart,
                coordinated,
                args.steps,
                args.seed,
            )?);
        }
    }
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&runs)?)?;
    } else {
        out!("{}", markdown(&runs))?;
    }
    Ok(())
}

#[derive(Args)]
struct SafetyArgs {
    /// Generated maps (seeds SEED, SEED+1, ...).
    #[arg(long, default_value_t = 20)]
    generate: usize,
    /// Side of the maps in metres.
    #[arg(long, default_value_t = 140.0)]
    size_m: f64,
    /// Team sizes, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "4,8")]
    agents: Vec<usize>,
    /// Seed of maps and episodes.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Weight of one conflicting sample point (frontier points weigh 1, travel 0.1 per metre).
    #[arg(long, default_value_t = 5.0)]
    conflict_weight: f64,
    /// Safety distance of the conflict term in metres.
    #[arg(long, default_value_t = 1.5)]
    safety_m: f64,
    /// Decision limit per episode (default: the episode's).
    #[arg(long, value_parser = in_range_usize::<1, MAX_STEPS>)]
    max_steps: Option<usize>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

fn safety(args: SafetyArgs) -> Result<()> {
    use crate::safety::{SafetyConfig, markdown, run_safety_study};
    if args.generate == 0 || args.generate > 100_000 {
        bail!("--generate must be in 1..=100000, got {}", args.generate);
    }
    if args.agents.is_empty() || args.agents.iter().any(|&a| a == 0 || a > 64) {
        bail!(
            "--agents must be team sizes in 1..=64, got {:?}",
            args.agents
        );
    }
    let positive = |v: f64| v.is_finite() && v > 0.0;
    if !positive(args.conflict_weight) || !positive(args.safety_m) {
        bail!("--conflict-weight and --safety-m must be positive");
    }
    let config = SafetyConfig {
        maps: args.generate,
        size_m: args.size_m,
        agents: args.agents,
        seed: args.seed,
        conflict_weight: args.conflict_weight,
        safety_m: args.safety_m,
        max_steps: args.max_steps,
    };
    let started = std::time::Instant::now();
    let rows = run_safety_study(&config)?;
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&rows)?)?;
    } else {
        out!("{}", markdown(&config, &rows))?;
    }
    eprintln!(
        "{} episodes in {:.1} s",
        rows.iter().map(|r| r.episodes).sum::<usize>(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Arguments of `pcdp eval`.
#[derive(Args)]
struct EvalArgs {
    #[command(flatten)]
    source: EvalMaps,
    /// Side in metres of generated maps (with --generate).
    #[arg(long, default_value_t = 140.0)]
    size_m: f64,
    /// Comma-separated planner names, e.g. nearest,nbvp,tare,ground_truth.
    #[arg(long, value_delimiter = ',', required = true)]
    methods: Vec<String>,
    /// Agents per episode (0 is refused by the evaluation, with its message).
    #[arg(long, default_value_t = 4, value_parser = in_range_usize::<0, MAX_AGENTS>)]
    agents: usize,
    /// Evaluation seed S: episode seeds derive from (S, map index); generated maps use S + index.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Decision limit per episode (default: the episode's).
    #[arg(long, value_parser = in_range_usize::<1, MAX_STEPS>)]
    max_steps: Option<usize>,
    /// Output folder; a re-run with the same arguments resumes what is in it.
    #[arg(long)]
    out: PathBuf,
    /// Worker threads (default: one per core).
    #[arg(long, value_parser = in_range_usize::<1, MAX_THREADS>)]
    threads: Option<usize>,
    /// Execute every hop with mecanum robots under rapier physics (adds the physics columns).
    #[arg(long)]
    physics: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// The maps of `pcdp eval`: a folder or generated ones.
#[derive(Args)]
#[group(required = true, multiple = false)]
struct EvalMaps {
    /// Folder of *.png maps, taken in string-sorted file order (1.png, 10.png, 100.png, 11.png).
    #[arg(long)]
    maps: Option<PathBuf>,
    /// Generate N maps instead, from seeds S, S+1, ..., S+N-1.
    #[arg(long, value_name = "N", value_parser = in_range_usize::<1, MAX_MAPS>)]
    generate: Option<usize>,
}

#[derive(Subcommand)]
enum MapsCommand {
    /// Generate DARE-style maps (rooms and corridors on a 5 m tile grid) as PNG files.
    Generate {
        /// Map side in metres (100 for training maps, 140 for evaluation maps).
        #[arg(long, default_value_t = 140.0)]
        size_m: f64,
        /// Number of maps.
        #[arg(long, default_value_t = 1, value_parser = in_range::<1, MAX_MAPS>)]
        count: u64,
        /// Seed of the first map; map k uses seed + k.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output folder (created if missing); files are named SEED.png.
        #[arg(long)]
        out: PathBuf,
        /// Replace map files that already exist (refused otherwise).
        #[arg(long)]
        force: bool,
    },
    /// Size, start, free space and full-knowledge graph of a map file.
    Info {
        /// The map file.
        map: PathBuf,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
}

/// Where a command's map comes from.
#[derive(Args, Clone)]
struct MapSource {
    /// A map file.
    #[arg(long, conflicts_with = "generate")]
    map: Option<PathBuf>,
    /// Generate a map from this seed instead.
    #[arg(long)]
    generate: Option<u64>,
    /// Side in metres of a generated map (140: the paper's evaluation size).
    #[arg(long, default_value_t = 140.0)]
    size_m: f64,
}

impl MapSource {
    /// What the source names: the file's path or `generated:SIZE_m:seed=SEED`.
    fn describe(&self) -> String {
        match (&self.map, self.generate) {
            (Some(path), _) => path.display().to_string(),
            (None, Some(seed)) => format!("generated:{}m:seed={seed}", self.size_m),
            (None, None) => String::new(),
        }
    }
}

impl MapSource {
    fn load(&self) -> Result<MapFile> {
        match (&self.map, self.generate) {
            (Some(path), _) => Ok(MapFile::read(path)?),
            (None, Some(seed)) => generate(self.size_m, seed),
            (None, None) => bail!("give a map: --map MAP.png or --generate SEED"),
        }
    }
}

#[derive(Subcommand)]
enum BenchCommand {
    /// Time sense + graph update + observation per step of one guidepost-following agent.
    Step {
        #[command(flatten)]
        source: MapSource,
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
        source: MapSource,
        /// Planner whose hops the robots drive.
        #[arg(long, default_value = "nearest")]
        planner: String,
        /// Robots.
        #[arg(long, default_value_t = 4, value_parser = in_range_usize::<1, MAX_AGENTS>)]
        agents: usize,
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

fn generate(size_m: f64, seed: u64) -> Result<MapFile> {
    let params = pcdp_map::generator::GeneratorParams::for_size(size_m)?;
    Ok(pcdp_map::generator::generate(&params, seed)?)
}

/// Runs `pcdp` with `args` (the program name first) and returns its exit status: 0 on
/// success and for `--help`/`--version`, 2 for a bad command line, 1 when the command fails
/// (the error is printed to stderr), [`EXIT_BROKEN_PIPE`] without a message when stdout was
/// closed before everything was written.
pub fn main_with<I, T>(args: I) -> u8
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    match run(cli) {
        Ok(()) => 0,
        // Stdout was closed (`pcdp … | head`): stop quietly, as Unix tools do.
        Err(e) if is_broken_pipe(&e) => EXIT_BROKEN_PIPE,
        Err(e) => {
            eprintln!("error: {e:#}");
            1
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Eval(args) => eval(args)?,
        Command::Safety(args) => safety(args)?,
        Command::TwoRobots(args) => two_robots(args)?,
        Command::Demos(args) => crate::demos::cli::run(args)?,
        Command::Maps {
            command:
                MapsCommand::Generate {
                    size_m,
                    count,
                    seed,
                    out,
                    force,
                },
        } => {
            if seed.checked_add(count).is_none() {
                bail!("--seed {seed} + --count {count} overflows the seed range");
            }
            std::fs::create_dir_all(&out)
                .with_context(|| format!("{}: cannot create folder", out.display()))?;
            let paths: Vec<PathBuf> = (0..count)
                .map(|k| out.join(format!("{}.png", seed + k)))
                .collect();
            if let Some(existing) = paths.iter().find(|p| p.exists()).filter(|_| !force) {
                bail!(
                    "{}: exists; refusing to overwrite maps (use --force to replace them)",
                    existing.display()
                );
            }
            for (k, path) in (0..count).zip(&paths) {
                generate(size_m, seed + k)?.write(path)?;
            }
            outln!("wrote {count} maps of {size_m} m to {}", out.display())?;
        }
        Command::Maps {
            command: MapsCommand::Info { map, json },
        } => print_info(&map, json)?,
        Command::Run {
            source,
            planner,
            agents,
            seed,
            max_steps,
            physics,
            log,
            json,
        } => {
            let mut p = planner_by_name(&planner, seed).with_context(|| {
                format!(
                    "unknown planner {planner:?}; known: {}",
                    PLANNER_NAMES.join(", ")
                )
            })?;
            let config = EpisodeConfig {
                agents,
                seed,
                max_steps,
                physics: physics.then(PhysicsConfig::default),
                ..EpisodeConfig::default()
            };
            let mut ep = Episode::new(source.load()?, &config)?;
            let log = match &log {
                Some(path) => Some(EpisodeLog::create(
                    path,
                    agents,
                    PhysicsConfig::default().footprint_m,
                )?),
                None => None,
            };
            let time = |ep: &Episode| ep.robots().map_or(ep.steps() as f64, |r| r.time_s());
            if let Some(log) = &log {
                log.record(&ep, time(&ep));
            }
            while !ep.finished() {
                ep.step(p.as_mut());
                if let Some(log) = &log {
                    log.record(&ep, time(&ep));
                }
            }
            let m = ep.metrics();
            if let Some(log) = log {
                log.finish(&m)?;
            }
            if json {
                let mut value = serde_json::to_value(&m)?;
                if let serde_json::Value::Object(fields) = &mut value {
                    fields.insert("planner".into(), planner.clone().into());
                    fields.insert("agents".into(), agents.into());
                    fields.insert("seed".into(), seed.into());
                    fields.insert("map".into(), source.describe().into());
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
                    let driven: Vec<String> =
                        ph.driven_m.iter().map(|d| format!("{d:.1}")).collect();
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
        }
        Command::Bench {
            command:
                BenchCommand::Physics {
                    source,
                    planner,
                    agents,
                    max_steps,
                    json,
                },
        } => {
            let r = bench_physics(source.load()?, &planner, agents, max_steps)?;
            if json {
                outln!("{}", serde_json::to_string_pretty(&r)?)?;
            } else {
                outln!(
                    "{} robots, {} steps: {:.1} simulated s in {:.3} wall s driving, real-time factor {:.0}x",
                    r.robots,
                    r.steps,
                    r.simulated_s,
                    r.wall_s,
                    r.real_time_factor
                )?;
            }
        }
        Command::Bench {
            command:
                BenchCommand::Step {
                    source,
                    max_steps,
                    json,
                },
        } => {
            let r = bench_step(source.load()?, max_steps);
            if json {
                outln!("{}", serde_json::to_string_pretty(&r)?)?;
            } else {
                let row = |name: &str, t: &StageTimes| {
                    outln!("{name:<14} {:>9.1} {:>9.1}", t.median_us, t.p95_us)
                };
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
            }
        }
        Command::Bench {
            command:
                BenchCommand::Rerank {
                    agents,
                    k,
                    seed,
                    repeats,
                    json,
                },
        } => {
            let r = bench_rerank(agents, k, seed, repeats)?;
            if json {
                outln!("{}", serde_json::to_string_pretty(&r)?)?;
            } else {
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
            }
        }
    }
    Ok(())
}

fn print_info(path: &Path, json: bool) -> Result<()> {
    let info = map_info(&MapFile::read(path)?);
    if json {
        outln!("{}", serde_json::to_string_pretty(&info)?)?;
    } else {
        outln!("map            {}", path.display())?;
        outln!(
            "size           {} x {} cells ({} x {} m)",
            info.width_cells,
            info.height_cells,
            info.width_m,
            info.height_m
        )?;
        outln!("start          ({}, {})", info.start[0], info.start[1])?;
        outln!(
            "free cells     {} ({:.4} of the map)",
            info.free_cells,
            info.free_fraction
        )?;
        outln!("connected free {}", info.connected_free_cells)?;
        outln!(
            "lattice        {} nodes, {} edges",
            info.lattice_nodes,
            info.lattice_edges
        )?;
    }
    Ok(())
}

fn eval(args: EvalArgs) -> Result<()> {
    use crate::eval::{EvalConfig, MapSource as EvalSource, markdown, run_eval};
    let maps = match (args.source.maps, args.source.generate) {
        (Some(folder), _) => EvalSource::Folder(folder),
        (None, Some(count)) => EvalSource::Generated {
            count,
            size_m: args.size_m,
        },
        (None, None) => bail!("give maps: --maps DIR or --generate N"),
    };
    let started = std::time::Instant::now();
    let report = run_eval(&EvalConfig {
        maps,
        methods: args.methods,
        agents: args.agents,
        seed: args.seed,
        max_steps: args.max_steps,
        out: args.out,
        threads: args.threads,
        progress: !args.quiet,
        first_map: 0,
        map_count: None,
        external_methods: Vec::new(),
        physics: args.physics,
    })?;
    out!("{}", markdown(&report.summary))?;
    eprintln!(
        "ran {} episodes ({} already done) in {:.1} s; results in {}",
        report.ran,
        report.reused,
        started.elapsed().as_secs_f64(),
        report.out.display()
    );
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

fn bench_physics(
    map: MapFile,
    planner: &str,
    agents: usize,
    max_steps: usize,
) -> Result<PhysicsBench> {
    let mut p =
        planner_by_name(planner, 0).with_context(|| format!("unknown planner {planner:?}"))?;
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
