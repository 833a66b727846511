//! Episode metrics: the paper's columns and the diagnostics beside them.

use serde::{Deserialize, Serialize};

/// The outcome of one episode.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct EpisodeMetrics {
    /// Fully explored (no node with utility) within the step limit.
    pub success: bool,
    /// Known free cells over reachable free cells.
    pub explored_rate: f64,
    /// Decision steps taken.
    pub steps: usize,
    /// Travel of each agent in metres.
    pub travel_m: Vec<f64>,
    /// Largest single-agent travel (the primary metric).
    pub d_max: f64,
    /// Sum of agents' travel.
    pub d_sum: f64,
    /// Largest minus smallest travel.
    pub d_imbalance: f64,
    /// Largest single-agent travel when the team first reached 90% explored (None if never).
    pub d_max_at_90: Option<f64>,
    /// Sum of cells sensed per agent over cells sensed by the team, minus 1.
    pub overlap_ratio: f64,
    /// Wall time of the whole episode in seconds.
    pub wall_s: f64,
    /// Mean planning time per decision step in milliseconds.
    pub plan_ms_per_step: f64,
}

impl EpisodeMetrics {
    /// Fills the travel aggregates from per-agent travel.
    pub fn travel_stats(travel_m: &[f64]) -> (f64, f64, f64) {
        let max = travel_m.iter().copied().fold(0.0, f64::max);
        let min = travel_m.iter().copied().fold(f64::INFINITY, f64::min);
        let sum = travel_m.iter().sum();
        (max, sum, if travel_m.is_empty() { 0.0 } else { max - min })
    }
}
