//! Episodes: the world, the episode loop, the planners, joint selection, metrics, physics and
//! observation frames.
//!
//! Depends on `pcdp-map`, `pcdp-graph` and `pcdp-rerank`; demonstration datasets live in
//! `pcdp-demos`, evaluations in `pcdp-eval`, Foxglove logs in `pcdp-log` and the `pcdp` tool in
//! `pcdp-cli`.

pub mod episode;
pub mod frames;
pub mod metrics;
pub mod moves;
pub mod physics;
pub mod planners;
pub mod proposals;
pub mod selection;
pub mod world;

pub use episode::{Episode, EpisodeConfig, EpisodeError, StartRule};
pub use metrics::{EpisodeMetrics, PhysicsMetrics};
pub use world::World;
