//! How a team picks among its candidates: group radius, weights, selector, footprint, score.

use pcdp_rerank::{DEFAULT_RADIUS, Footprint, Selector, Weights};

use super::score::Score;

/// How a team picks among its candidates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SelectionConfig {
    /// Group radius in metres (the paper's R_local = 25 m).
    pub radius_m: f64,
    /// Score weights.
    pub weights: Weights,
    /// Selection inside each group.
    pub selector: Selector,
    /// Cells a candidate is predicted to occupy (with [`Score::Paper`]).
    pub footprint: Footprint,
    /// How candidates are described.
    pub score: Score,
}

impl SelectionConfig {
    /// The default configuration with `score` and its weights.
    pub fn with_score(score: Score) -> Self {
        Self {
            weights: score.weights(),
            score,
            ..Self::default()
        }
    }
}

impl Default for SelectionConfig {
    fn default() -> Self {
        Self {
            radius_m: DEFAULT_RADIUS,
            weights: Weights::default(),
            selector: Selector::default(),
            footprint: Footprint::Supercover,
            score: Score::Paper,
        }
    }
}
