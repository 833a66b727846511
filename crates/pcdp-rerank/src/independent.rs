//! Independent selection: every agent ignores the others.

use crate::overlap_table::OverlapTable;
use crate::score::GroupSelection;

/// Each agent picks its own lowest unary cost `travel·travel − gain·gain`
/// (ties: lowest index). The reported score is the joint canonical score of
/// that choice, overlaps included; the gap is 0 for a group of one, else unknown.
///
/// ```
/// use pcdp_rerank::{Candidate, OverlapTable, Weights, independent};
/// let a = vec![Candidate::new([(0, 0)], 3.0).unwrap(), Candidate::new([(0, 0)], 1.0).unwrap()];
/// let t = OverlapTable::new(&[a.clone(), a], &Weights::default()).unwrap();
/// let s = independent(&t);
/// assert_eq!(s.choice, vec![1, 1]);
/// assert_eq!(s.score, t.score(&[1, 1]));
/// ```
pub fn independent(table: &OverlapTable) -> GroupSelection {
    let choice = independent_choice(table);
    GroupSelection {
        score: table.score(&choice),
        gap: (table.agents() == 1).then_some(0.0),
        choice,
    }
}

/// The per-agent argmin of unary cost, ties to the lowest index.
pub(crate) fn independent_choice(table: &OverlapTable) -> Vec<usize> {
    (0..table.agents())
        .map(|i| {
            let mut best = 0;
            for c in 1..table.candidates(i) {
                if table.unary(i, c) < table.unary(i, best) {
                    best = c;
                }
            }
            best
        })
        .collect()
}
