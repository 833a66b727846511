//! The episode arguments several commands share: `--planner NAME --agents N` (`pcdp run`,
//! `pcdp bench physics`) and `--seed S --max-steps N` (`pcdp run`, `pcdp eval`).

use anyhow::{Context, Result};
use clap::Args;
use pcdp_sim::planners::{Planner, planner_by_name, planner_names};

use crate::bounds::{MAX_AGENTS, MAX_STEPS, in_range_usize};

/// A planner and how many agents follow it.
#[derive(Args, Clone)]
pub struct TeamArg {
    /// Planner name.
    #[arg(long, default_value = "nearest")]
    pub planner: String,
    /// Number of agents.
    #[arg(long, default_value_t = 4, value_parser = in_range_usize::<1, MAX_AGENTS>)]
    pub agents: usize,
}

impl TeamArg {
    /// The named planner, seeded with `seed`; an unknown name lists the known ones.
    pub fn planner(&self, seed: u64) -> Result<Box<dyn Planner>> {
        planner_by_name(&self.planner, seed).with_context(|| {
            format!(
                "unknown planner {:?}; known: {}",
                self.planner,
                planner_names().join(", ")
            )
        })
    }
}

/// The seed and decision limit of the episodes a command runs.
#[derive(Args, Clone)]
pub struct EpisodeLimitArg {
    /// Seed: the episode's (`pcdp run`); for `pcdp eval` the evaluation's, from which every
    /// episode's seed derives with its map index (generated maps use S + index).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Decision limit per episode (default: 128 on maps up to 100 m, 256 on larger ones).
    #[arg(long, value_parser = in_range_usize::<1, MAX_STEPS>)]
    pub max_steps: Option<usize>,
}
