//! From candidate trajectories to one choice per agent: coordination groups and joint
//! selection (the "select" stage of a planning step; the moves a choice leads to are
//! [`crate::moves`]).
//!
//! A candidate is 8 lattice offsets `(di, dj)` in `-2..=2` (4 m units) from the agent's node.
//! It becomes the set of cells its straight segments cross (supercover, the paper's definition)
//! and its travel (cumulative Euclidean length, m). Agents within 25 m form groups; each group
//! picks the combination minimising `1.0 * overlap + 0.02 * travel` (`pcdp-rerank`).
//!
//! [`Score::FrontierGain`] is our alternative description of the same candidates (what each
//! would see, see [`gain`]); [`Score::CoverageTour`] prices each by the coverage route it
//! would leave ([`tour`], ours; [`Score::TeamTour`] with agents in turn); [`Score::Paper`]
//! is the paper's.
//!
//! One file per concept: the scores ([`Score`]), the team's settings ([`SelectionConfig`]),
//! the selection itself ([`select_candidates`]), and the two scores of ours that describe a
//! candidate otherwise ([`gain`], [`tour`]).

mod config;
pub mod gain;
mod score;
mod select;
pub mod tour;

pub use config::SelectionConfig;
pub use score::Score;
pub use select::{candidate, select_candidates, select_candidates_scored};
