//! `pcdp bench decide`: the learned policy's decision time (sampling K candidates for every
//! agent, the frame cache as a live episode uses it) on real observations of an episode.

use std::time::Instant;

use anyhow::{Result, bail};
use pcdp_policy::{Network, Policy, Sampler, SeededNoise};
use pcdp_sim::frames::FrameHistory;
use pcdp_sim::planners::planner_by_name;
use pcdp_sim::{Episode, EpisodeConfig};
use serde::Serialize;

/// What `pcdp bench decide` measured.
#[derive(Debug, Serialize)]
pub struct DecideResult {
    /// Model file.
    pub model: String,
    /// Sampler.
    pub sampler: String,
    /// Agents and candidates per agent.
    pub agents: usize,
    /// Candidates per agent.
    pub k: usize,
    /// Rayon threads.
    pub threads: usize,
    /// Decisions timed.
    pub decisions: usize,
    /// Median decision time.
    pub median_ms: f64,
    /// 95th percentile.
    pub p95_ms: f64,
    /// Denoiser arithmetic per decision, GFLOP.
    pub gflop_per_decision: f64,
    /// At the median.
    pub gflops: f64,
    /// The threads' fused multiply-add peak, measured before the decisions
    /// ([`pcdp_policy::kernel::fma_peak_gflops`] on each thread, summed).
    pub peak_gflops: f64,
    /// `gflops / peak_gflops`.
    pub peak_fraction: f64,
}

/// Times `decisions` decisions of `net` on the episode `ep` (advanced by `nearest` between
/// them, untimed).
pub fn bench_decide(
    net: Network,
    mut ep: Episode,
    k: usize,
    sampler: Sampler,
    decisions: usize,
    threads: usize,
) -> Result<DecideResult> {
    let cfg = net.config.clone();
    let ids: Vec<usize> = if cfg.condition_on_planner {
        (0..k).map(|i| i % cfg.planners.len()).collect()
    } else {
        vec![cfg.null_id(); k]
    };
    let agents = ep.agents.len();
    let ids = vec![ids; agents];
    let flops = net.denoiser_flops_per_candidate() * (agents * k) as f64 * sampler.steps as f64;
    let model = net.path.display().to_string();
    let mut policy = Policy::new(std::sync::Arc::new(net), sampler);
    let mut noise = SeededNoise::new(0);
    let mut history = FrameHistory::new();
    let mut nearest = planner_by_name("nearest", 0).expect("nearest exists");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let peak_gflops: f64 = pool
        .broadcast(|_| pcdp_policy::kernel::fma_peak_gflops(2_000_000))
        .iter()
        .sum();
    let mut times = Vec::new();
    for _ in 0..decisions {
        if ep.finished() {
            break;
        }
        let frames = pcdp_policy::learned::live_frames(&ep, &mut history);
        let t = Instant::now();
        pool.install(|| policy.sample_actions(&frames, &ids, None, &mut noise))?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
        ep.step(nearest.as_mut());
    }
    if times.is_empty() {
        bail!("the episode finished before the first decision");
    }
    times.sort_by(f64::total_cmp);
    let at = |q: f64| times[((times.len() - 1) as f64 * q).round() as usize];
    let median = at(0.5);
    let gflops = flops / 1e9 / (median / 1e3);
    Ok(DecideResult {
        model,
        sampler: sampler.to_string(),
        agents,
        k,
        threads,
        decisions: times.len(),
        median_ms: median,
        p95_ms: at(0.95),
        gflop_per_decision: flops / 1e9,
        gflops,
        peak_gflops,
        peak_fraction: gflops / peak_gflops,
    })
}

/// The episode of `pcdp bench decide`: `agents` agents on `map`, seed 0.
pub fn episode(map: pcdp_map::MapFile, agents: usize) -> Result<Episode> {
    let config = EpisodeConfig {
        agents,
        ..EpisodeConfig::default()
    };
    Ok(Episode::new(map, &config)?)
}
