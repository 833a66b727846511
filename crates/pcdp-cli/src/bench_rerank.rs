//! `pcdp bench rerank`: joint candidate selection on realistic candidates, timed per stage.
//!
//! A coordination group of `agents` agents stands on the nodes nearest the start of a generated
//! 140 m map (after the team's first sensing); each agent gets `k` candidates, seeded random
//! walks of [`PRED_HORIZON`] (8) hops along the graph's edges, turned into traversed cells
//! (supercover) and travel.
//! Stages: the pairwise overlap table, independent, exhaustive (when `k^agents <= 2^24`), branch
//! and bound (exact; skipped above 16 agents, where it takes seconds), and the anytime solver with its gap where the
//! exact optimum is known. For groups of at most 4096 combinations the paper's procedure written
//! plainly in Python (itertools.product over sets) runs on the same candidates in the same run,
//! and the ratio is reported.

use std::time::Instant;

use pcdp_graph::LatticeId;
use pcdp_map::generator::{GeneratorParams, generate};
use pcdp_rerank::bench_support::{PLAIN_RERANK_PY, instance_to_json};
use pcdp_rerank::{
    AnytimeConfig, Candidate, DEFAULT_CELL_SIZE, Footprint, OverlapTable, Weights, anytime,
    branch_and_bound, exhaustive, independent,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use pcdp_sim::frames::PRED_HORIZON;
use pcdp_sim::{Episode, EpisodeConfig};

/// Median time of one stage, with the score it found.
#[derive(Clone, Debug, Serialize)]
pub struct StageResult {
    /// Median microseconds per group.
    pub median_us: f64,
    /// Score of the chosen combination.
    pub score: f64,
    /// Score minus the exact optimum, where known.
    pub gap: Option<f64>,
}

/// What `pcdp bench rerank` reports.
#[derive(Clone, Debug, Serialize)]
pub struct RerankBench {
    /// Agents in the group.
    pub agents: usize,
    /// Candidates per agent.
    pub k: usize,
    /// `k^agents`.
    pub combinations: f64,
    /// Building the pairwise overlap table.
    pub overlap_table_us: f64,
    /// Each agent alone.
    pub independent: StageResult,
    /// All combinations (table included in the time).
    pub exhaustive: Option<StageResult>,
    /// Branch and bound (table included).
    pub branch_and_bound: Option<StageResult>,
    /// Anytime coordinate descent (table included).
    pub anytime: StageResult,
    /// The plain-Python procedure on the same candidates, seconds per group.
    pub python_s: Option<f64>,
    /// Python time over exhaustive time (both including the overlap computation).
    pub speedup_vs_python: Option<f64>,
    /// Whether Python chose the same combination as exhaustive.
    pub python_same_choice: Option<bool>,
}

/// Runs the benchmark; `repeats` timings per stage (fewer for slow stages).
pub fn bench_rerank(
    agents: usize,
    k: usize,
    seed: u64,
    repeats: usize,
) -> anyhow::Result<RerankBench> {
    let candidates = realistic_candidates(agents, k, seed)?;
    let weights = Weights::default();
    let combinations = (k as f64).powi(agents as i32);
    let time = |reps: usize, f: &mut dyn FnMut() -> f64| -> (f64, f64) {
        let mut samples = Vec::with_capacity(reps);
        let mut score = 0.0;
        for _ in 0..reps.max(1) {
            let t = Instant::now();
            score = f();
            samples.push(t.elapsed().as_secs_f64() * 1e6);
        }
        samples.sort_by(f64::total_cmp);
        (samples[samples.len() / 2], score)
    };
    let table = || OverlapTable::new(&candidates, &weights).expect("valid candidates");
    let (overlap_table_us, _) = time(repeats, &mut || {
        std::hint::black_box(table());
        0.0
    });
    let (t, s) = time(repeats, &mut || independent(&table()).score);
    let mut independent_r = StageResult {
        median_us: t,
        score: s,
        gap: None,
    };
    let exact_reps = if combinations > 1e6 { 3 } else { repeats };
    let exhaustive_r = (combinations <= f64::from(1u32 << 24)).then(|| {
        let (t, s) = time(exact_reps, &mut || {
            exhaustive(&table()).expect("small enough").score
        });
        StageResult {
            median_us: t,
            score: s,
            gap: Some(0.0),
        }
    });
    let bnb = (agents <= 16).then(|| {
        let (t, s) = time(exact_reps, &mut || branch_and_bound(&table()).score);
        StageResult {
            median_us: t,
            score: s,
            gap: Some(0.0),
        }
    });
    let optimum = bnb.as_ref().or(exhaustive_r.as_ref()).map(|r| r.score);
    let config = AnytimeConfig {
        seed,
        ..AnytimeConfig::default()
    };
    let (t, s) = time(repeats, &mut || anytime(&table(), &config, optimum).score);
    let anytime_r = StageResult {
        median_us: t,
        score: s,
        gap: optimum.map(|o| s - o),
    };
    independent_r.gap = optimum.map(|o| independent_r.score - o);
    let mut python_s = None;
    let mut python_same_choice = None;
    if combinations <= 4096.0
        && let Some((secs, best)) = run_plain_python(&candidates)?
    {
        python_s = Some(secs);
        python_same_choice = Some(best == exhaustive(&table())?.choice);
    }
    let speedup_vs_python = python_s
        .zip(exhaustive_r.as_ref())
        .map(|(p, e)| p * 1e6 / e.median_us);
    Ok(RerankBench {
        agents,
        k,
        combinations,
        overlap_table_us,
        independent: independent_r,
        exhaustive: exhaustive_r,
        branch_and_bound: bnb,
        anytime: anytime_r,
        python_s,
        speedup_vs_python,
        python_same_choice,
    })
}

/// `k` seeded graph walks of [`PRED_HORIZON`] hops for each of `agents` agents standing near the start of a
/// generated 140 m map.
pub fn realistic_candidates(
    agents: usize,
    k: usize,
    seed: u64,
) -> anyhow::Result<Vec<Vec<Candidate>>> {
    let map = generate(&GeneratorParams::for_size(140.0)?, seed)?;
    let ep = Episode::new(
        map,
        &EpisodeConfig {
            agents,
            seed,
            ..EpisodeConfig::default()
        },
    )?;
    let graph = &ep.world.graph;
    let lattice = graph.lattice();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(agents);
    for &start in &ep.agents {
        let mut list = Vec::with_capacity(k);
        for _ in 0..k {
            let mut at: LatticeId = start;
            let mut steps = Vec::with_capacity(PRED_HORIZON);
            for _ in 0..PRED_HORIZON {
                let next: Vec<LatticeId> = graph.neighbours(at).filter(|&n| n != at).collect();
                let to = if next.is_empty() {
                    at
                } else {
                    next[rng.random_range(0..next.len())]
                };
                let (a, b) = (lattice.cell(at), lattice.cell(to));
                steps.push((b.x - a.x, b.y - a.y));
                at = to;
            }
            let c = lattice.cell(start);
            list.push(Candidate::from_path(
                (c.x, c.y),
                &steps,
                DEFAULT_CELL_SIZE,
                Footprint::Supercover,
            )?);
        }
        out.push(list);
    }
    Ok(out)
}

/// Runs the plain-Python reference; `None` when python3 is not available.
fn run_plain_python(candidates: &[Vec<Candidate>]) -> anyhow::Result<Option<(f64, Vec<usize>)>> {
    let dir = std::env::temp_dir().join(format!("pcdp-bench-rerank-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let script = dir.join("plain_rerank.py");
    let instance = dir.join("instance.json");
    std::fs::write(&script, PLAIN_RERANK_PY)?;
    std::fs::write(&instance, instance_to_json(candidates))?;
    let output = std::process::Command::new("python3")
        .arg(&script)
        .arg(&instance)
        .arg("3")
        .output();
    std::fs::remove_dir_all(&dir).ok();
    let Ok(output) = output else { return Ok(None) };
    anyhow::ensure!(
        output.status.success(),
        "plain Python reference failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&output.stdout)?;
    let secs = v["seconds_per_group"].as_f64().unwrap_or(f64::NAN);
    let best = v["best"].as_array().map(|a| {
        a.iter()
            .filter_map(|x| x.as_u64())
            .map(|x| x as usize)
            .collect()
    });
    Ok(best.map(|b| (secs, b)))
}
