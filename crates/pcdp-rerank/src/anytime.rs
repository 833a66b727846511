//! Anytime selection for large groups: coordinate descent with restarts.

use std::time::{Duration, Instant};

use crate::independent::independent_choice;
use crate::overlap_table::OverlapTable;
use crate::rng::SplitMix64;
use crate::score::{GroupSelection, is_better};

/// Budget and seed of [`anytime`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnytimeConfig {
    /// Seed of the explicit [`SplitMix64`] generator.
    pub seed: u64,
    /// Number of perturb-and-descend restarts after the first descent.
    pub restarts: u32,
    /// Maximum coordinate-descent sweeps per descent.
    pub max_sweeps: u32,
    /// Optional wall-clock budget, checked before each restart. With `None`
    /// the result is a pure function of the inputs and the seed.
    pub time_budget: Option<Duration>,
    /// In [`crate::select`], groups with at most this many combinations are
    /// also solved exactly (branch and bound) to report the gap.
    pub verify_up_to: u64,
}

impl Default for AnytimeConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            restarts: 64,
            max_sweeps: 32,
            time_budget: None,
            verify_up_to: 1 << 16,
        }
    }
}

/// Coordinate descent: each agent in turn switches to its best candidate
/// given the others (ties keep the current one, then lowest index) until a
/// sweep changes nothing or `max_sweeps` is reached.
pub(crate) fn descend(table: &OverlapTable, choice: &mut [usize], max_sweeps: u32) {
    let n = table.agents();
    for _ in 0..max_sweeps {
        let mut changed = false;
        for i in 0..n {
            let cost = |c: usize| {
                let mut v = table.unary(i, c);
                for (j, &cj) in choice.iter().enumerate() {
                    if j != i {
                        v += table.pair_cost(i, c, j, cj);
                    }
                }
                v
            };
            let current = choice[i];
            let mut best = (cost(current), current);
            for c in 0..table.candidates(i) {
                if c != current {
                    let v = cost(c);
                    if v < best.0 {
                        best = (v, c);
                    }
                }
            }
            if best.1 != current {
                choice[i] = best.1;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
}

/// Anytime heuristic for groups too large to enumerate (16+ agents).
///
/// Starts from the independent choice, descends, then repeatedly perturbs the
/// best combination found (a seeded random subset of agents gets random
/// candidates) and descends again, keeping the best by canonical score (ties:
/// lexicographically smaller). `known_optimum` (the exact optimum's score, if
/// the caller has it) turns into `gap = score − optimum`, which is `>= 0`.
///
/// ```
/// use pcdp_rerank::{AnytimeConfig, OverlapTable, Weights, anytime, exhaustive};
/// use pcdp_rerank::bench_support::synthetic_instance;
/// let inst = synthetic_instance(3, 4, 1);
/// let t = OverlapTable::new(&inst.candidates, &Weights::default()).unwrap();
/// let opt = exhaustive(&t).unwrap();
/// let any = anytime(&t, &AnytimeConfig::default(), Some(opt.score));
/// assert!(any.gap.unwrap() >= 0.0);
/// ```
pub fn anytime(
    table: &OverlapTable,
    config: &AnytimeConfig,
    known_optimum: Option<f64>,
) -> GroupSelection {
    let started = Instant::now();
    let n = table.agents();
    let mut rng = SplitMix64::new(config.seed);
    let mut best = independent_choice(table);
    descend(table, &mut best, config.max_sweeps);
    let mut best_score = table.score(&best);
    let mut trial = best.clone();
    for _ in 0..config.restarts {
        if config.time_budget.is_some_and(|b| started.elapsed() >= b) {
            break;
        }
        trial.copy_from_slice(&best);
        let flips = 1 + rng.below(n.div_ceil(3).max(1));
        for _ in 0..flips {
            let i = rng.below(n);
            trial[i] = rng.below(table.candidates(i));
        }
        descend(table, &mut trial, config.max_sweeps);
        let s = table.score(&trial);
        if is_better(s, &trial, best_score, &best) {
            best_score = s;
            best.copy_from_slice(&trial);
        }
    }
    GroupSelection {
        gap: known_optimum.map(|o| best_score - o),
        choice: best,
        score: best_score,
    }
}
