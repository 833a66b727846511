//! `pcdp eval`: every method on the same maps ([`pcdp_eval::run_eval`]).

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;

use crate::bounds::{MAX_AGENTS, MAX_MAPS, MAX_THREADS, in_range_usize};
use crate::episode_args::EpisodeLimitArg;
use crate::output::out;
use crate::progress::eval_bar;

/// Arguments of `pcdp eval`.
#[derive(Args)]
pub struct EvalArgs {
    #[command(flatten)]
    source: EvalMaps,
    /// Side in metres of generated maps (with --generate).
    #[arg(long, default_value_t = pcdp_run::DEFAULT_SIZE_M)]
    size_m: f64,
    /// Comma-separated methods: planners (nearest, nbvp, tare, ...), learned presets
    /// (dare-rerank, pcdp-rerank, ...; `pcdp methods` lists them) or specs
    /// (MODEL/PROPOSER/SELECTION/SCORE).
    #[arg(long, value_delimiter = ',', required = true)]
    methods: Vec<String>,
    #[command(flatten)]
    learned: crate::method_args::LearnedArgs,
    /// --maps: skip this many files in numeric order of their names (3900 on dare-train: the
    /// validation maps 3901-4000).
    #[arg(long, default_value_t = 0)]
    first: usize,
    /// --maps: use at most this many files.
    #[arg(long, value_parser = in_range_usize::<1, MAX_MAPS>)]
    count: Option<usize>,
    /// Agents per episode (0 is refused by the evaluation, with its message).
    #[arg(long, default_value_t = 4, value_parser = in_range_usize::<0, MAX_AGENTS>)]
    agents: usize,
    #[command(flatten)]
    limit: EpisodeLimitArg,
    /// Output folder; a re-run with the same arguments resumes what is in it.
    #[arg(long)]
    out: PathBuf,
    /// Worker threads (default: one per core).
    #[arg(long, value_parser = in_range_usize::<1, MAX_THREADS>)]
    threads: Option<usize>,
    /// Execute every hop with mecanum robots under rapier physics (adds the physics columns).
    #[arg(long)]
    physics: bool,
    /// Comma-separated methods (of --methods) to run again: their rows in --out are dropped
    /// first (the old CSV is kept as results.rerun-N.csv). Resume an interrupted re-run without it.
    #[arg(long, value_delimiter = ',')]
    rerun: Vec<String>,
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

pub fn run(args: EvalArgs) -> Result<()> {
    use pcdp_eval::{EvalConfig, MapSource as EvalSource, markdown, run_eval};
    let maps = match (args.source.maps, args.source.generate) {
        (Some(folder), _) => EvalSource::Folder(folder),
        (None, Some(count)) => EvalSource::Generated {
            count,
            size_m: args.size_m,
        },
        (None, None) => bail!("give maps: --maps DIR or --generate N"),
    };
    let started = std::time::Instant::now();
    let learned = crate::method_args::resolve(&args.methods, &args.learned)?;
    let report = run_eval(&EvalConfig {
        maps,
        methods: args.methods,
        agents: args.agents,
        seed: args.limit.seed,
        max_steps: args.limit.max_steps,
        out: args.out,
        threads: args.threads,
        progress: if args.quiet {
            pcdp_run::Progress::none()
        } else {
            eval_bar()
        },
        first_map: args.first,
        map_count: args.count,
        external_methods: Vec::new(),
        physics: args.physics,
        recovery: args.learned.recovery,
        rerun: args.rerun,
        learned,
        sampler: args.learned.sampler,
        sampling_seed: args.learned.sampling_seed,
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
