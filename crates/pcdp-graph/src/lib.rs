//! The 4 m line-of-sight lattice graph of DARE over a shared belief: nodes, edges, utility,
//! guidepost, shortest paths and per-agent observations.
//!
//! Depends on `pcdp-map` only. Line of sight is a supercover grid traversal (no diagonal leaks);
//! parry2d is used where exact geometry pays, for the optional robot-footprint clearance of edges.
//!
//! # Speed (2-core development machine, `cargo bench -p pcdp-graph --bench graph`)
//!
//! | benchmark | median |
//! |---|---|
//! | one step on DARE map 3901 (sense + frontier and graph update + observation) | 201 us |
//! | full-knowledge graph of a generated 350 x 350 map | 1.21 ms |
//! | line of sight, 2006 lattice segments of a mid-episode belief, supercover grid traversal | 84 us |
//! | the same segments by parry2d `Voxels` ray casts | 990 us |
//!
//! The grid traversal is 11.7x faster than parry's voxel ray cast in the same run, and it is the
//! exact rule (both side cells at a corner); parry agrees on 1992 of the 2006 segments (the rest
//! graze a corner). parry is kept where exact geometry pays: the footprint clearance of edges.
//! DARE's own Python simulator takes 50-130 ms per step on this machine.

pub mod clearance;
pub mod compact;
pub mod graph;
pub mod lattice;
pub mod line_of_sight;
pub mod observation;
pub mod paths;

pub use clearance::Clearance;
pub use graph::{GraphConfig, LatticeGraph};
pub use lattice::{Lattice, LatticeId};
pub use observation::{Observation, observe};
