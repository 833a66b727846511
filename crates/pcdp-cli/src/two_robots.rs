//! `pcdp two-robots`: the paper's two-robot scenario ([`pcdp_eval::studies::scenario`]).

use anyhow::{Result, bail};
use clap::Args;

use crate::map_arg::MapArg;
use crate::output::{out, outln};

#[derive(Args)]
pub struct TwoRobotsArgs {
    #[command(flatten)]
    source: MapArg,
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

pub fn run(args: TwoRobotsArgs) -> Result<()> {
    use pcdp_eval::studies::scenario::{markdown, two_robot_run};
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
