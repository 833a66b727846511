//! The canonical joint score and the result of a group selection.

use crate::overlap_table::OverlapTable;

/// The result of selecting one candidate per agent of a group.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupSelection {
    /// Chosen candidate index per agent of the group (group order).
    pub choice: Vec<usize>,
    /// Canonical score [`OverlapTable::score`] of `choice`.
    pub score: f64,
    /// `score − optimum` when the exact optimum is known (0 for exact
    /// selectors), `None` otherwise.
    pub gap: Option<f64>,
}

impl OverlapTable {
    /// The canonical score of a combination (one candidate index per agent).
    ///
    /// Every selector computes scores with exactly this sequence of floating
    /// point operations, so equal combinations give bit-identical scores:
    /// the unary costs are added left to right in agent order starting from
    /// `0.0`; overlap and conflict counts are summed as exact integers; then
    /// `score = unary_sum + (overlap_weight·Ω + conflict_weight·K)`.
    ///
    /// ```
    /// use pcdp_rerank::{Candidate, OverlapTable, Weights};
    /// let a = vec![Candidate::new([(0, 0), (1, 0)], 10.0).unwrap()];
    /// let b = vec![Candidate::new([(1, 0)], 5.0).unwrap()];
    /// let t = OverlapTable::new(&[a, b], &Weights::default()).unwrap();
    /// assert_eq!(t.score(&[0, 0]), (0.0 + 0.02 * 10.0 + 0.02 * 5.0) + 1.0);
    /// ```
    ///
    /// # Panics
    /// If `choice` has the wrong length or an index out of range.
    pub fn score(&self, choice: &[usize]) -> f64 {
        assert_eq!(choice.len(), self.agents(), "one index per agent");
        let mut unary = 0.0;
        let (mut overlap, mut conflicts) = (0_u64, 0_u64);
        for (j, &cj) in choice.iter().enumerate() {
            unary += self.unary(j, cj);
            for (i, &ci) in choice[..j].iter().enumerate() {
                overlap += u64::from(self.overlap(i, ci, j, cj));
                conflicts += u64::from(self.conflicts(i, ci, j, cj));
            }
        }
        unary + self.pair_term(overlap, conflicts)
    }

    /// Rounding tolerance for lower bounds computed in another order than the
    /// canonical score: a generous multiple of the worst-case summation error.
    pub(crate) fn tolerance(&self) -> f64 {
        let n = self.agents() as f64;
        (4.0 * n * n + 16.0 * n + 16.0) * f64::EPSILON * self.magnitude()
    }
}

/// Deterministic preference: lower score, then lexicographically smaller
/// combination (agent 0 most significant).
#[inline]
pub(crate) fn is_better(score: f64, choice: &[usize], best_score: f64, best: &[usize]) -> bool {
    score < best_score || (score == best_score && choice < best)
}
