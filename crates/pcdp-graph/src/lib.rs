//! The 4 m line-of-sight lattice graph of DARE over a shared belief: nodes, edges, utility,
//! guidepost, shortest paths and per-agent observations.
//!
//! Depends on `pcdp-map` only. Line of sight is a supercover grid traversal (no diagonal leaks);
//! parry2d is used where exact geometry pays, for the optional robot-footprint clearance of edges.
//!
//! # Line of sight: grid traversal against parry
//!
//! `cargo bench -p pcdp-graph --bench graph -- line_of_sight` casts the same 4 m to 11.3 m lattice
//! segments through a 250 x 250 belief both ways (see `benches/graph.rs`); figures in the README's
//! benchmark table.

pub mod clearance;
pub mod graph;
pub mod lattice;
pub mod line_of_sight;
pub mod observation;
pub mod paths;

pub use clearance::Clearance;
pub use graph::{GraphConfig, LatticeGraph};
pub use lattice::{Lattice, LatticeId};
pub use observation::{Observation, observe};
