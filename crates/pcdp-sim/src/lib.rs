//! Episodes, planners, metrics and the `pcdp` command-line tool.
//!
//! Depends on `pcdp-map` and `pcdp-graph`; the binary lives in `main.rs`, the logic here.

pub mod bench_rerank;
pub mod bench_step;
pub mod bounds;
pub mod cli;
pub mod demos;
pub mod episode;
pub mod episode_log;
pub mod eval;
pub mod gain;
pub mod map_check;
pub mod map_info;
pub mod metrics;
pub mod out_lock;
pub mod output;
pub mod physics;
pub mod planners;
pub mod proposals;
pub mod safety;
pub mod scenario;
pub mod selection;
pub mod world;

pub use episode::{Episode, EpisodeConfig, EpisodeError, StartRule};
pub use metrics::{EpisodeMetrics, PhysicsMetrics};
pub use world::World;
