//! The paper's episode-level comparison: on how many maps one method beats another.

use serde::Serialize;

use crate::csv::EpisodeRow;

/// Head-to-head counts of one ordered pair of methods.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct PairCount {
    /// The method counted.
    pub method: String,
    /// The method it is compared with.
    pub versus: String,
    /// Episodes where `method` has a strictly lower D_max than `versus`.
    pub lower_d_max: usize,
    /// Episodes where `method` has a strictly lower D_sum than `versus`.
    pub lower_d_sum: usize,
    /// Episodes compared (maps where both ran).
    pub episodes: usize,
}

/// Per-method D_max rank counts over the maps where every method ran.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct RankCount {
    /// Method name.
    pub method: String,
    /// Maps where its D_max is the lowest (ties count for every tied method).
    pub best_d_max: usize,
    /// Maps where its D_max is the highest (ties count for every tied method).
    pub worst_d_max: usize,
}

/// Episode-level comparison of the methods.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Comparison {
    /// Every ordered pair of distinct methods, row-major in method order.
    pub pairs: Vec<PairCount>,
    /// Rank counts in method order.
    pub ranks: Vec<RankCount>,
    /// Maps where every method ran (the rank counts' denominator).
    pub maps: usize,
}

/// Compares `methods` map by map over `rows`.
pub fn compare(rows: &[EpisodeRow], methods: &[String]) -> Comparison {
    let maps = rows.iter().map(|r| r.map_index + 1).max().unwrap_or(0);
    // by_map[m][k]: (D_max, D_sum) of method k on map m.
    let mut by_map = vec![vec![None; methods.len()]; maps];
    for r in rows {
        if let Some(k) = methods.iter().position(|m| *m == r.method) {
            by_map[r.map_index][k] = Some((r.metrics.d_max, r.metrics.d_sum));
        }
    }
    let mut pairs = Vec::new();
    for (a, ma) in methods.iter().enumerate() {
        for (b, mb) in methods.iter().enumerate() {
            if a == b {
                continue;
            }
            let both: Vec<_> = by_map.iter().filter_map(|m| Some((m[a]?, m[b]?))).collect();
            pairs.push(PairCount {
                method: ma.clone(),
                versus: mb.clone(),
                lower_d_max: both.iter().filter(|(x, y)| x.0 < y.0).count(),
                lower_d_sum: both.iter().filter(|(x, y)| x.1 < y.1).count(),
                episodes: both.len(),
            });
        }
    }
    let complete: Vec<Vec<f64>> = by_map
        .iter()
        .filter_map(|m| m.iter().map(|v| v.map(|(d, _)| d)).collect())
        .collect();
    let ranks = methods
        .iter()
        .enumerate()
        .map(|(k, method)| {
            let count = |pick: fn(f64, f64) -> f64| {
                complete
                    .iter()
                    .filter(|d| d[k] == d.iter().copied().reduce(pick).unwrap_or(d[k]))
                    .count()
            };
            RankCount {
                method: method.clone(),
                best_d_max: count(f64::min),
                worst_d_max: count(f64::max),
            }
        })
        .collect();
    Comparison {
        pairs,
        ranks,
        maps: complete.len(),
    }
}
