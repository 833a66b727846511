//! Per-method aggregates over episodes: the paper's columns and the diagnostics beside them.

use serde::Serialize;

use crate::csv::EpisodeRow;

/// Methods that see the ground truth (marked † in the table).
pub const PRIVILEGED_METHODS: &[&str] = &["ground_truth"];

/// Mean and population standard deviation (numpy's default, `ddof = 0`) over `n` values.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Stat {
    /// Mean (0 when `n` is 0).
    pub mean: f64,
    /// Population standard deviation.
    pub std: f64,
    /// Number of values.
    pub n: usize,
}

impl Stat {
    /// The mean and standard deviation of `values`, summed in order.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Self {
        let v: Vec<f64> = values.into_iter().collect();
        if v.is_empty() {
            return Self::default();
        }
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n;
        Self {
            mean,
            std: var.sqrt(),
            n: v.len(),
        }
    }
}

/// One method's aggregates over its episodes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MethodSummary {
    /// Method name.
    pub method: String,
    /// Whether the method sees the ground truth.
    pub privileged: bool,
    /// Episodes.
    pub episodes: usize,
    /// Fraction of episodes fully explored within the step limit.
    pub success_rate: f64,
    /// Explored rate.
    pub explored_rate: Stat,
    /// Largest single-agent travel (m).
    pub d_max: Stat,
    /// Team travel (m).
    pub d_sum: Stat,
    /// Largest minus smallest travel (m).
    pub d_imbalance: Stat,
    /// Travel of one agent (m), over every agent of every episode.
    pub travel_per_agent: Stat,
    /// D_max when 90% was first explored (m), over episodes that reached 90% (`n` of them).
    pub d_max_at_90: Stat,
    /// Overlap ratio.
    pub overlap_ratio: Stat,
    /// Decision steps.
    pub steps: Stat,
    /// Stand-still agent-steps per agent-step (see [`pcdp_sim::EpisodeMetrics::stand_still_steps`]).
    pub stand_still_rate: Stat,
    /// Return agent-steps per agent-step (see [`pcdp_sim::EpisodeMetrics::return_steps`]).
    pub return_rate: Stat,
    /// Episode wall time (s); a timing, varies between runs.
    pub wall_s: Stat,
    /// Planning time per step (ms); a timing, varies between runs.
    pub plan_ms_per_step: Stat,
    /// Under physics: what the robots did (absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub physics: Option<PhysicsSummary>,
    /// With stall recovery: decisions it moved per decision, and episodes in which it moved
    /// any (absent otherwise; see [`pcdp_sim::EpisodeMetrics::recovery_steps`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recovery: Option<RecoverySummary>,
}

/// One method's stall-recovery aggregates (episodes run with `--recovery`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RecoverySummary {
    /// Decisions moved by the recovery over all decisions, per episode.
    pub rate: Stat,
    /// Episodes in which it moved at least one decision.
    pub episodes: usize,
}

fn recovery_summary(rows: &[&pcdp_sim::EpisodeMetrics]) -> Option<RecoverySummary> {
    let r: Vec<_> = rows.iter().filter(|m| m.recovery_steps.is_some()).collect();
    if r.is_empty() {
        return None;
    }
    Some(RecoverySummary {
        rate: Stat::of(r.iter().filter_map(|m| m.recovery_rate())),
        episodes: r.iter().filter(|m| m.recovery_steps > Some(0)).count(),
    })
}

/// One method's physics aggregates (episodes run under `--physics`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PhysicsSummary {
    /// Simulated time until the last hop ended (s).
    pub makespan_s: Stat,
    /// Distance the team drove over its lattice travel (`sum driven_m / d_sum`).
    pub driven_over_travel: Stat,
    /// Robot-robot contacts per episode.
    pub collisions: Stat,
    /// Robot pairs closer than the safety distance, per episode.
    pub near_misses: Stat,
    /// Robot-wall contacts per episode.
    pub wall_contacts: Stat,
    /// Hops that did not reach their waypoint in time, per episode.
    pub blocked_hops: Stat,
}

fn physics_summary(rows: &[&pcdp_sim::EpisodeMetrics]) -> Option<PhysicsSummary> {
    let p: Vec<_> = rows
        .iter()
        .filter_map(|m| Some((m.physics.as_ref()?, m.d_sum)))
        .collect();
    if p.is_empty() {
        return None;
    }
    let stat = |f: fn(&pcdp_sim::PhysicsMetrics) -> f64| Stat::of(p.iter().map(|(m, _)| f(m)));
    Some(PhysicsSummary {
        makespan_s: stat(|m| m.makespan_s),
        driven_over_travel: Stat::of(
            p.iter()
                .filter(|(_, d_sum)| *d_sum > 0.0)
                .map(|(m, d_sum)| m.driven_m.iter().sum::<f64>() / d_sum),
        ),
        collisions: stat(|m| m.collisions as f64),
        near_misses: stat(|m| m.near_misses as f64),
        wall_contacts: stat(|m| m.wall_contacts as f64),
        blocked_hops: stat(|m| m.blocked_hops as f64),
    })
}

/// Aggregates `rows` (sorted by map index) per method, in `methods` order.
pub fn summarize(rows: &[EpisodeRow], methods: &[String]) -> Vec<MethodSummary> {
    methods
        .iter()
        .map(|method| {
            let r: Vec<_> = rows
                .iter()
                .filter(|r| &r.method == method)
                .map(|r| &r.metrics)
                .collect();
            let stat = |f: fn(&pcdp_sim::EpisodeMetrics) -> f64| Stat::of(r.iter().map(|m| f(m)));
            MethodSummary {
                method: method.clone(),
                privileged: PRIVILEGED_METHODS.contains(&method.as_str()),
                episodes: r.len(),
                success_rate: if r.is_empty() {
                    0.0
                } else {
                    r.iter().filter(|m| m.success).count() as f64 / r.len() as f64
                },
                explored_rate: stat(|m| m.explored_rate),
                d_max: stat(|m| m.d_max),
                d_sum: stat(|m| m.d_sum),
                d_imbalance: stat(|m| m.d_imbalance),
                travel_per_agent: Stat::of(r.iter().flat_map(|m| m.travel_m.iter().copied())),
                d_max_at_90: Stat::of(r.iter().filter_map(|m| m.d_max_at_90)),
                overlap_ratio: stat(|m| m.overlap_ratio),
                steps: stat(|m| m.steps as f64),
                stand_still_rate: stat(pcdp_sim::EpisodeMetrics::stand_still_rate),
                return_rate: stat(pcdp_sim::EpisodeMetrics::return_rate),
                wall_s: stat(|m| m.wall_s),
                plan_ms_per_step: stat(|m| m.plan_ms_per_step),
                physics: physics_summary(&r),
                recovery: recovery_summary(&r),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn population_std() {
        let s = Stat::of([1.0, 2.0, 3.0, 4.0]);
        assert_eq!(s.mean, 2.5);
        assert!((s.std - 1.25f64.sqrt()).abs() < 1e-12);
        assert_eq!(Stat::of([]), Stat::default());
    }
}
