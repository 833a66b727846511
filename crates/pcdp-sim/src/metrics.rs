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
    /// Agent-steps in which an agent stayed on its node while nodes with utility remained.
    pub stand_still_steps: usize,
    /// Agent-steps in which an agent moved back to the node it had just left.
    pub return_steps: usize,
    /// Decisions whose moves the stall recovery made (`None`: run without it, see
    /// [`crate::EpisodeConfig::recovery`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recovery_steps: Option<usize>,
    /// Continuous-time execution figures, for episodes run with physics.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub physics: Option<PhysicsMetrics>,
}

impl EpisodeMetrics {
    /// Stand-still agent-steps over all agent-steps (0 without steps).
    pub fn stand_still_rate(&self) -> f64 {
        self.per_agent_step(self.stand_still_steps)
    }

    /// Return agent-steps over all agent-steps (0 without steps).
    pub fn return_rate(&self) -> f64 {
        self.per_agent_step(self.return_steps)
    }

    /// Decisions moved by the stall recovery over all decisions (`None` without it).
    pub fn recovery_rate(&self) -> Option<f64> {
        let n = self.recovery_steps?;
        Some(if self.steps == 0 {
            0.0
        } else {
            n as f64 / self.steps as f64
        })
    }

    fn per_agent_step(&self, count: usize) -> f64 {
        let n = self.steps * self.travel_m.len();
        if n == 0 { 0.0 } else { count as f64 / n as f64 }
    }

    /// Fills the travel aggregates from per-agent travel.
    pub fn travel_stats(travel_m: &[f64]) -> (f64, f64, f64) {
        let max = travel_m.iter().copied().fold(0.0, f64::max);
        let min = travel_m.iter().copied().fold(f64::INFINITY, f64::min);
        let sum = travel_m.iter().sum();
        (max, sum, if travel_m.is_empty() { 0.0 } else { max - min })
    }
}

/// What executing an episode's hops with mecanum robots under rapier measured.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PhysicsMetrics {
    /// Simulated time until the last hop ended (s).
    pub makespan_s: f64,
    /// Distance each robot drove (m), beside the lattice `travel_m`.
    pub driven_m: Vec<f64>,
    /// Robot-robot contacts (each pair once until it separates).
    pub collisions: usize,
    /// Robot-wall contacts.
    pub wall_contacts: usize,
    /// Robot pairs closer than the safety distance.
    pub near_misses: usize,
    /// Hops that did not reach their waypoint in time (the agent stays on its node).
    pub blocked_hops: usize,
}
