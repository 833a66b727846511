//! The episode's metrics: travel, overlap of what the agents sensed, planning time, and the
//! physics counts.

use super::Episode;
use crate::metrics::{EpisodeMetrics, PhysicsMetrics};

impl Episode {
    /// The metrics so far.
    pub fn metrics(&self) -> EpisodeMetrics {
        let (d_max, d_sum, d_imbalance) = EpisodeMetrics::travel_stats(&self.travel_m);
        let per_agent: u64 = self
            .sensed
            .iter()
            .flatten()
            .map(|w| u64::from(w.count_ones()))
            .sum();
        let words = self.sensed[0].len();
        let team: u64 = (0..words)
            .map(|i| {
                u64::from(
                    self.sensed
                        .iter()
                        .fold(0u64, |acc, s| acc | s[i])
                        .count_ones(),
                )
            })
            .sum();
        EpisodeMetrics {
            success: self.world.done(&self.agents),
            explored_rate: self.world.explored_rate(),
            steps: self.steps,
            travel_m: self.travel_m.clone(),
            d_max,
            d_sum,
            d_imbalance,
            d_max_at_90: self.d_max_at_90,
            overlap_ratio: if team == 0 {
                0.0
            } else {
                per_agent as f64 / team as f64 - 1.0
            },
            wall_s: self.started.elapsed().as_secs_f64(),
            plan_ms_per_step: if self.steps == 0 {
                0.0
            } else {
                1e3 * self.plan_s / self.steps as f64
            },
            stand_still_steps: self.stand_still_steps,
            return_steps: self.return_steps,
            recovery_steps: self.recovery.map(|_| self.recovery_steps),
            physics: self.robots.as_ref().map(|r| {
                let c = r.counts();
                PhysicsMetrics {
                    makespan_s: r.time_s(),
                    driven_m: r.driven_m().to_vec(),
                    collisions: c.collisions,
                    wall_contacts: c.wall_contacts,
                    near_misses: c.near_misses,
                    blocked_hops: self.blocked_hops,
                }
            }),
        }
    }

    /// Records the longest travel when the explored rate first reaches 90 %.
    pub(super) fn check_90(&mut self) {
        if self.d_max_at_90.is_none() && self.world.explored_rate() >= 0.9 {
            self.d_max_at_90 = Some(EpisodeMetrics::travel_stats(&self.travel_m).0);
        }
    }
}
