//! Exact depth-first branch and bound.

use crate::anytime::descend;
use crate::independent::independent_choice;
use crate::overlap_table::OverlapTable;
use crate::score::{GroupSelection, is_better};

/// Exact minimiser of the canonical score, returning the *same* combination
/// as [`crate::exhaustive`] (lowest score, then lexicographically smallest).
///
/// Agents are assigned in group order 0, 1, …, so the prefix sums along a
/// branch are exactly the canonical score's operations and every leaf score
/// is bit-identical to [`OverlapTable::score`]. Pairwise counts along a
/// branch are exact integers. Candidate values are tried cheapest first
/// (a heuristic that cannot change the answer, since leaves are compared with
/// the full tie-break). The lower bound for a node adds, for every unassigned
/// agent, `min_c (unary + pair costs with the assigned agents)`; a subtree is
/// pruned only when that bound exceeds the incumbent by more than a rigorous
/// rounding tolerance, so no leaf that could tie or win is ever cut. The
/// incumbent starts from coordinate descent on the independent choice.
///
/// ```
/// use pcdp_rerank::{Candidate, OverlapTable, Weights, branch_and_bound, exhaustive};
/// let c = |cells: &[(i32, i32)], t| Candidate::new(cells.iter().copied(), t).unwrap();
/// let agents = vec![
///     vec![c(&[(0, 0), (1, 0)], 1.0), c(&[(5, 5)], 3.0)],
///     vec![c(&[(1, 0)], 1.0), c(&[(6, 6)], 2.0)],
///     vec![c(&[(0, 0)], 1.0), c(&[(5, 5), (6, 6)], 1.0)],
/// ];
/// let t = OverlapTable::new(&agents, &Weights::default()).unwrap();
/// assert_eq!(branch_and_bound(&t), exhaustive(&t).unwrap());
/// ```
pub fn branch_and_bound(table: &OverlapTable) -> GroupSelection {
    let n = table.agents();
    let mut start = independent_choice(table);
    descend(table, &mut start, 64);
    let kmax = (0..n).map(|i| table.candidates(i)).max().unwrap_or(0);
    let mut s = Search {
        table,
        n,
        kmax,
        tol: table.tolerance(),
        conflicts: table.has_conflicts(),
        digits: vec![0; n],
        unary: vec![0.0; n],
        overlap: vec![0; n],
        conflict: vec![0; n],
        acc_overlap: vec![0; n * kmax],
        acc_conflict: vec![0; n * kmax],
        order: vec![Vec::with_capacity(kmax); n],
        best_score: table.score(&start),
        best: start,
    };
    s.node(0);
    GroupSelection {
        choice: s.best,
        score: s.best_score,
        gap: Some(0.0),
    }
}

struct Search<'a> {
    table: &'a OverlapTable,
    n: usize,
    kmax: usize,
    tol: f64,
    conflicts: bool,
    digits: Vec<usize>,
    /// Canonical prefix sums after agents `0..=k`.
    unary: Vec<f64>,
    overlap: Vec<u64>,
    conflict: Vec<u64>,
    /// `acc_*[j * kmax + c]`: counts of candidate `c` of unassigned agent `j`
    /// with every assigned agent.
    acc_overlap: Vec<u64>,
    acc_conflict: Vec<u64>,
    /// Per-depth scratch for value ordering.
    order: Vec<Vec<(f64, usize)>>,
    best_score: f64,
    best: Vec<usize>,
}

impl Search<'_> {
    /// Lower-bound cost of candidate `c` of unassigned agent `j` given the
    /// assigned prefix.
    #[inline]
    fn local(&self, j: usize, c: usize) -> f64 {
        let a = j * self.kmax + c;
        self.table.unary(j, c)
            + self
                .table
                .pair_term(self.acc_overlap[a], self.acc_conflict[a])
    }

    fn rest_bound(&self, from: usize) -> f64 {
        (from..self.n)
            .map(|j| {
                (0..self.table.candidates(j))
                    .map(|c| self.local(j, c))
                    .fold(f64::INFINITY, f64::min)
            })
            .sum()
    }

    fn add_pairs(&mut self, k: usize, ck: usize, sign_add: bool) {
        for j in k + 1..self.n {
            for c in 0..self.table.candidates(j) {
                let a = j * self.kmax + c;
                let o = u64::from(self.table.overlap(k, ck, j, c));
                let f = if self.conflicts {
                    u64::from(self.table.conflicts(k, ck, j, c))
                } else {
                    0
                };
                if sign_add {
                    self.acc_overlap[a] += o;
                    self.acc_conflict[a] += f;
                } else {
                    self.acc_overlap[a] -= o;
                    self.acc_conflict[a] -= f;
                }
            }
        }
    }

    /// Prefix sums of agent `k` taking candidate `ck` (canonical order).
    #[inline]
    fn prefix(&self, k: usize, ck: usize) -> (f64, u64, u64) {
        let a = k * self.kmax + ck;
        let (pu, po, pc) = if k == 0 {
            (0.0, 0, 0)
        } else {
            (self.unary[k - 1], self.overlap[k - 1], self.conflict[k - 1])
        };
        (
            pu + self.table.unary(k, ck),
            po + self.acc_overlap[a],
            pc + self.acc_conflict[a],
        )
    }

    fn node(&mut self, k: usize) {
        let t = self.table;
        let kk = t.candidates(k);
        if k + 1 == self.n {
            for ck in 0..kk {
                let (u, o, c) = self.prefix(k, ck);
                let s = u + t.pair_term(o, c);
                self.digits[k] = ck;
                if is_better(s, &self.digits, self.best_score, &self.best) {
                    self.best_score = s;
                    self.best.copy_from_slice(&self.digits);
                }
            }
            return;
        }
        let partial = if k == 0 {
            0.0
        } else {
            self.unary[k - 1] + t.pair_term(self.overlap[k - 1], self.conflict[k - 1])
        };
        let rest_after = self.rest_bound(k + 1);
        let mut order = std::mem::take(&mut self.order[k]);
        order.clear();
        order.extend((0..kk).map(|c| (self.local(k, c), c)));
        order.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for &(v, ck) in &order {
            if partial + v + rest_after > self.best_score + self.tol {
                break; // sorted: every later value is pruned too
            }
            let (u, o, c) = self.prefix(k, ck);
            self.digits[k] = ck;
            self.unary[k] = u;
            self.overlap[k] = o;
            self.conflict[k] = c;
            self.add_pairs(k, ck, true);
            let bound = u + t.pair_term(o, c) + self.rest_bound(k + 1);
            if bound <= self.best_score + self.tol {
                self.node(k + 1);
            }
            self.add_pairs(k, ck, false);
        }
        self.order[k] = order;
    }
}
