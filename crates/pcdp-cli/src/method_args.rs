//! The learned-method options shared by `pcdp run`, `pcdp eval` and `pcdp bench decide`, and
//! the resolution of method names (presets, planners, specs) into what runs.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use pcdp_policy::{ResolvedMethod, Sampler};

/// How learned methods sample, and where their models are.
#[derive(Args, Clone, Debug)]
pub struct LearnedArgs {
    /// Reverse process of the learned methods: ddim:N or ddpm:N (N in 1..=100).
    #[arg(long, default_value = "ddim:10", value_parser = parse_sampler)]
    pub sampler: Sampler,
    /// Added to each episode's seed for the diffusion noise only: the same maps, starts and
    /// classical rows, other candidates.
    #[arg(long, default_value_t = 0)]
    pub sampling_seed: u64,
    /// Stall recovery of the learned methods: after W decisions without progress every agent
    /// follows its guidepost for W decisions (off by default, the paper's configuration).
    #[arg(long, value_name = "W", value_parser = crate::bounds::in_range_usize::<1, 100_000>)]
    pub recovery: Option<usize>,
    /// Folder of the models index (index.json) that model names refer to (default:
    /// $PCDP_MODELS, else ./models, else the repository's models/; the wheel's `pcdp` sets
    /// $PCDP_MODELS to the package's own models unless it is set).
    #[arg(long, value_name = "DIR")]
    pub models: Option<PathBuf>,
}

fn parse_sampler(s: &str) -> Result<Sampler, String> {
    s.parse()
        .map_err(|e: pcdp_policy::PolicyError| e.to_string())
}

impl LearnedArgs {
    /// The models folder.
    pub fn models_dir(&self) -> PathBuf {
        self.models
            .clone()
            .unwrap_or_else(pcdp_policy::learned::models_dir)
    }
}

/// Every method of `names` parsed once: the learned ones with their models loaded
/// ([`pcdp_policy::learned::resolve_methods`]); planners are left to the caller.
pub fn resolve(names: &[String], args: &LearnedArgs) -> Result<Vec<(String, ResolvedMethod)>> {
    Ok(pcdp_policy::learned::resolve_methods(
        names,
        &args.models_dir(),
    )?)
}
