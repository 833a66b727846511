//! Coordination groups and joint candidate selection ("reranking") for
//! planner-conditioned multi-agent exploration.
//!
//! Each agent has `K` candidate trajectories, reduced to a set of covered grid
//! cells and a travel cost ([`Candidate`]). Agents within `R_local` form
//! coordination groups ([`coordination_groups`]). Inside a group the joint
//! combination `C` minimising
//! `S(C) = λ_overlap·Ω(C) + λ_travel·D(C)` ([`Weights`], optional gain and
//! conflict terms) is chosen by one of the selectors: [`independent`],
//! [`exhaustive`], [`branch_and_bound`] (same answer as exhaustive, much
//! faster) or [`anytime`] for large groups; [`select`] runs one for the whole
//! team. Pairwise overlaps are computed once per group ([`OverlapTable`]).
//!
//! ```
//! use pcdp_rerank::{Selector, Weights, coordination_groups, select};
//! use pcdp_rerank::bench_support::synthetic_instance;
//! let inst = synthetic_instance(4, 8, 7);
//! let groups = coordination_groups(&inst.positions, 25.0).unwrap();
//! let exact = select(&groups, &inst.candidates, &Weights::default(), &Selector::Exhaustive).unwrap();
//! let bnb = select(&groups, &inst.candidates, &Weights::default(), &Selector::BranchAndBound).unwrap();
//! assert_eq!(exact.choice, bnb.choice);
//! assert_eq!(exact.score.to_bits(), bnb.score.to_bits());
//! ```

pub mod anytime;
#[doc(hidden)]
pub mod bench_support;
pub mod branch_and_bound;
pub mod candidate;
pub mod error;
pub mod exhaustive;
pub mod footprint;
pub mod group;
pub mod independent;
pub mod overlap_table;
pub mod rng;
pub mod score;
pub mod selector;
pub mod supercover;
pub mod weights;

pub use anytime::{AnytimeConfig, anytime};
pub use branch_and_bound::branch_and_bound;
pub use candidate::{Candidate, DEFAULT_CELL_SIZE};
pub use error::{RerankError, Result};
pub use exhaustive::{MAX_EXHAUSTIVE_COMBINATIONS, exhaustive};
pub use footprint::Footprint;
pub use group::{DEFAULT_RADIUS, coordination_groups};
pub use independent::independent;
pub use overlap_table::OverlapTable;
pub use rng::SplitMix64;
pub use score::GroupSelection;
pub use selector::{Selector, TeamSelection, select, select_team};
pub use supercover::Cell;
pub use weights::Weights;
