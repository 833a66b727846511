//! Episode logs that Foxglove opens: a live episode recorded step by step ([`episode_log`]),
//! and a demonstration episode replayed from its dataset into such a log ([`replay`]).
//!
//! Depends on `pcdp-sim` (the episodes) and `pcdp-demos` (the datasets); its own crate so that
//! the libraries under it do not link foxglove.

pub mod clock;
pub mod episode_log;
pub mod replay;
pub mod team_metrics;

pub use clock::{LogStart, episode_time_s};
pub use episode_log::{EpisodeLog, LogError, StepCandidates, refuse_inputs};
pub use replay::replay_to_log;
pub use team_metrics::TeamMetrics;
