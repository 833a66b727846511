//! Episodes, planners, metrics and the `pcdp` command-line tool.
//!
//! Depends on `pcdp-map` and `pcdp-graph`; the binary lives in `main.rs`, the logic here.

pub mod bench_step;
pub mod map_info;
pub mod world;

pub use world::World;
