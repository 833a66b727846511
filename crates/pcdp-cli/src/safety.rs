//! `pcdp safety`: the collision-aware selection study ([`pcdp_eval::studies::safety`]).

use anyhow::{Result, bail};
use clap::Args;

use crate::bounds::{MAX_STEPS, in_range_usize};
use crate::output::{out, outln};

#[derive(Args)]
pub struct SafetyArgs {
    /// Generated maps (seeds SEED, SEED+1, ...).
    #[arg(long, default_value_t = 20)]
    generate: usize,
    /// Side of the maps in metres.
    #[arg(long, default_value_t = pcdp_run::DEFAULT_SIZE_M)]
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

pub fn run(args: SafetyArgs) -> Result<()> {
    use pcdp_eval::studies::safety::{SafetyConfig, markdown, run_safety_study};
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
