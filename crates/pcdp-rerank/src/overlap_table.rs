//! Per-group cost tables: unary costs and pairwise overlap/conflict counts.

use crate::candidate::Candidate;
use crate::error::{RerankError, Result};
use crate::weights::Weights;

/// Everything a selector needs about one coordination group, computed once.
///
/// * `unary(i, c) = travel·travel(c) − gain·gain(c)` for candidate `c` of the
///   group's `i`-th agent;
/// * `overlap(i, c, j, d) = |cells(c) ∩ cells(d)|` for every pair of
///   candidates of *different* agents, computed with bitsets over the cells
///   that at least two agents of the group cover (popcount of AND);
/// * `conflicts(i, c, j, d)`, the conflict count (only when the conflict weight
///   is non-zero, otherwise 0).
///
/// After that a combination costs only table look-ups and additions.
///
/// ```
/// use pcdp_rerank::{Candidate, OverlapTable, Weights};
/// let a = vec![Candidate::new([(0, 0), (1, 0)], 1.0).unwrap()];
/// let b = vec![
///     Candidate::new([(1, 0), (0, 0), (9, 9)], 2.0).unwrap(),
///     Candidate::new([(5, 5)], 3.0).unwrap(),
/// ];
/// let t = OverlapTable::new(&[a, b], &Weights::default()).unwrap();
/// assert_eq!(t.overlap(0, 0, 1, 0), 2);
/// assert_eq!(t.overlap(1, 1, 0, 0), 0);
/// assert_eq!(t.combinations(), Some(2));
/// ```
#[derive(Debug, Clone)]
pub struct OverlapTable {
    counts: Vec<usize>,
    unary: Vec<Vec<f64>>,
    /// `offset[i * n + j]` (i < j): start of the `K_i × K_j` block of pair (i, j).
    offset: Vec<usize>,
    overlap: Vec<u32>,
    conflict: Vec<u32>,
    w_overlap: f64,
    w_conflict: f64,
}

/// Maps cells to dense ids with a small open-addressing hash table and
/// returns, per candidate (flattened in agent order), the ids of its cells,
/// plus for each id whether two or more agents cover it.
fn dense_cell_ids<C: AsRef<[Candidate]>>(candidates: &[C]) -> (Vec<u32>, Vec<bool>) {
    let total: usize = candidates
        .iter()
        .flat_map(|a| a.as_ref().iter())
        .map(|c| c.cells().len())
        .sum();
    let cap = (total * 2).next_power_of_two().max(16);
    let shift = 64 - cap.trailing_zeros();
    let mut keys = vec![0_u64; cap];
    let mut vals = vec![u32::MAX; cap];
    let mut ids = Vec::with_capacity(total);
    let mut first_agent: Vec<u32> = Vec::new();
    let mut shared: Vec<bool> = Vec::new();
    for (agent, list) in candidates.iter().enumerate() {
        for cand in list.as_ref() {
            for &(x, y) in cand.cells() {
                let key = (u64::from(x as u32) << 32) | u64::from(y as u32);
                let mut h = (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> shift) as usize;
                let id = loop {
                    if vals[h] == u32::MAX {
                        let id = first_agent.len() as u32;
                        keys[h] = key;
                        vals[h] = id;
                        first_agent.push(agent as u32);
                        shared.push(false);
                        break id;
                    }
                    if keys[h] == key {
                        let id = vals[h];
                        if first_agent[id as usize] != agent as u32 {
                            shared[id as usize] = true;
                        }
                        break id;
                    }
                    h = (h + 1) & (cap - 1);
                };
                ids.push(id);
            }
        }
    }
    (ids, shared)
}

/// Bit index meaning "covered by one agent only".
const NOT_SHARED: u32 = u32::MAX;

/// Largest bounding-box area (cells) for the dense cell index.
const DENSE_AREA_LIMIT: i64 = 1 << 21;

/// Bitsets (one row of `words` u64 per candidate, candidates flattened in
/// agent order) over the cells covered by two or more agents of the group;
/// cells covered by a single agent can never overlap and get no bit.
fn shared_bitsets<C: AsRef<[Candidate]>>(candidates: &[C]) -> (Vec<u64>, usize) {
    let ncand: usize = candidates.iter().map(|l| l.as_ref().len()).sum();
    let (mut x0, mut x1, mut y0, mut y1) = (i32::MAX, i32::MIN, i32::MAX, i32::MIN);
    let mut total = 0_i64;
    for c in candidates.iter().flat_map(|l| l.as_ref()) {
        if let Some([cx0, cx1, cy0, cy1]) = c.bbox() {
            x0 = x0.min(cx0);
            x1 = x1.max(cx1);
            y0 = y0.min(cy0);
            y1 = y1.max(cy1);
            total += c.cells().len() as i64;
        }
    }
    if total == 0 {
        return (vec![0; ncand], 1);
    }
    let w = i64::from(x1) - i64::from(x0) + 1;
    let area = w * (i64::from(y1) - i64::from(y0) + 1);
    if area > DENSE_AREA_LIMIT || area > 64 * total {
        return sparse_bitsets(candidates, ncand);
    }
    // Dense slot per cell of the bounding box: 0 unseen, agent + 1 seen by
    // one agent, SHARED seen by two or more, TAG | bit once a bit is assigned.
    const SHARED: u32 = u32::MAX;
    const TAG: u32 = 1 << 31;
    let (x0, y0) = (i64::from(x0), i64::from(y0));
    let index = |(x, y): (i32, i32)| ((i64::from(y) - y0) * w + (i64::from(x) - x0)) as usize;
    let mut slot = vec![0_u32; area as usize];
    let mut nshared = 0_usize;
    for (a, list) in candidates.iter().enumerate() {
        let me = a as u32 + 1;
        for c in list.as_ref() {
            for &cell in c.cells() {
                let s = &mut slot[index(cell)];
                if *s == 0 {
                    *s = me;
                } else if *s != me && *s != SHARED {
                    *s = SHARED;
                    nshared += 1;
                }
            }
        }
    }
    let words = nshared.div_ceil(64).max(1);
    let mut sets = vec![0_u64; ncand * words];
    let mut nbits = 0_u32;
    let mut rows = sets.chunks_exact_mut(words);
    for c in candidates.iter().flat_map(|l| l.as_ref()) {
        let row = rows.next().expect("one row per candidate");
        for &cell in c.cells() {
            let s = &mut slot[index(cell)];
            let b = if *s == SHARED {
                *s = TAG | nbits;
                nbits += 1;
                nbits - 1
            } else if *s & TAG != 0 {
                *s & !TAG
            } else {
                continue;
            };
            row[(b / 64) as usize] |= 1 << (b % 64);
        }
    }
    (sets, words)
}

/// [`shared_bitsets`] for groups whose bounding box is too large or sparse
/// for a dense index: cells are numbered with a hash table first.
fn sparse_bitsets<C: AsRef<[Candidate]>>(candidates: &[C], ncand: usize) -> (Vec<u64>, usize) {
    let (ids, shared) = dense_cell_ids(candidates);
    let mut bit = vec![NOT_SHARED; shared.len()];
    let mut nbits = 0_u32;
    for (b, &s) in bit.iter_mut().zip(&shared) {
        if s {
            *b = nbits;
            nbits += 1;
        }
    }
    let words = (nbits as usize).div_ceil(64).max(1);
    let mut sets = vec![0_u64; ncand * words];
    let mut pos = 0;
    for (row, c) in sets
        .chunks_exact_mut(words)
        .zip(candidates.iter().flat_map(|l| l.as_ref()))
    {
        for &id in &ids[pos..pos + c.cells().len()] {
            let b = bit[id as usize];
            if b != NOT_SHARED {
                row[(b / 64) as usize] |= 1 << (b % 64);
            }
        }
        pos += c.cells().len();
    }
    (sets, words)
}

impl OverlapTable {
    /// Builds the tables for a group; `candidates[i]` are the candidates of the
    /// group's `i`-th agent. Rejects invalid weights, an empty group, an agent
    /// with zero candidates and unary costs that overflow.
    pub fn new<C: AsRef<[Candidate]>>(candidates: &[C], weights: &Weights) -> Result<Self> {
        weights.validate()?;
        let n = candidates.len();
        if n == 0 {
            return Err(RerankError::EmptyGroup { group: 0 });
        }
        assert!(n < (1 << 30), "group too large");
        let counts: Vec<usize> = candidates.iter().map(|c| c.as_ref().len()).collect();
        if let Some(agent) = counts.iter().position(|&k| k == 0) {
            return Err(RerankError::NoCandidates { agent });
        }
        let mut unary = Vec::with_capacity(n);
        for list in candidates {
            let mut row = Vec::with_capacity(list.as_ref().len());
            for c in list.as_ref() {
                let u = weights.travel * c.travel() - weights.gain * c.gain();
                if !u.is_finite() {
                    return Err(RerankError::InvalidCost {
                        what: "weighted unary cost",
                        value: u,
                    });
                }
                row.push(u);
            }
            unary.push(row);
        }

        let mut offset = vec![0; n * n];
        let mut len = 0;
        for i in 0..n {
            for j in i + 1..n {
                offset[i * n + j] = len;
                len += counts[i] * counts[j];
            }
        }
        let mut overlap = vec![0_u32; len];
        if n > 1 {
            let (sets, words) = shared_bitsets(candidates);
            let mut first = vec![0; n];
            for i in 1..n {
                first[i] = first[i - 1] + counts[i - 1];
            }
            for i in 0..n {
                for j in i + 1..n {
                    let block = &mut overlap[offset[i * n + j]..][..counts[i] * counts[j]];
                    for ci in 0..counts[i] {
                        let a = &sets[(first[i] + ci) * words..][..words];
                        for cj in 0..counts[j] {
                            let b = &sets[(first[j] + cj) * words..][..words];
                            let pop: u32 = a.iter().zip(b).map(|(x, y)| (x & y).count_ones()).sum();
                            block[ci * counts[j] + cj] = pop;
                        }
                    }
                }
            }
        }
        let mut conflict = Vec::new();
        if weights.conflict > 0.0 {
            conflict = vec![0_u32; len];
            for i in 0..n {
                for j in i + 1..n {
                    let block = &mut conflict[offset[i * n + j]..][..counts[i] * counts[j]];
                    for (ci, a) in candidates[i].as_ref().iter().enumerate() {
                        for (cj, b) in candidates[j].as_ref().iter().enumerate() {
                            block[ci * counts[j] + cj] =
                                a.conflicts(b, weights.conflict_distance) as u32;
                        }
                    }
                }
            }
        }
        Ok(Self {
            counts,
            unary,
            offset,
            overlap,
            conflict,
            w_overlap: weights.overlap,
            w_conflict: weights.conflict,
        })
    }

    /// Number of agents in the group.
    pub fn agents(&self) -> usize {
        self.counts.len()
    }

    /// Number of candidates of agent `i`.
    pub fn candidates(&self, i: usize) -> usize {
        self.counts[i]
    }

    /// Number of joint combinations `∏ K_i`, `None` if it overflows `u64`.
    pub fn combinations(&self) -> Option<u64> {
        self.counts
            .iter()
            .try_fold(1_u64, |acc, &k| acc.checked_mul(k as u64))
    }

    /// Unary cost `travel·travel − gain·gain` of candidate `c` of agent `i`.
    #[inline]
    pub fn unary(&self, i: usize, c: usize) -> f64 {
        self.unary[i][c]
    }

    /// Unary costs of every candidate of agent `i`.
    #[inline]
    pub(crate) fn unary_row(&self, i: usize) -> &[f64] {
        &self.unary[i]
    }

    #[inline]
    fn index(&self, i: usize, ci: usize, j: usize, cj: usize) -> usize {
        let n = self.counts.len();
        if i < j {
            self.offset[i * n + j] + ci * self.counts[j] + cj
        } else {
            self.offset[j * n + i] + cj * self.counts[i] + ci
        }
    }

    /// Shared cells of candidate `ci` of agent `i` and `cj` of agent `j`
    /// (`i != j`, either order).
    #[inline]
    pub fn overlap(&self, i: usize, ci: usize, j: usize, cj: usize) -> u32 {
        self.overlap[self.index(i, ci, j, cj)]
    }

    /// Overlaps of candidate `ci` of agent `i` with every candidate of agent
    /// `j > i`, contiguous.
    #[inline]
    pub(crate) fn overlap_row(&self, i: usize, ci: usize, j: usize) -> &[u32] {
        let k = self.counts[j];
        &self.overlap[self.offset[i * self.counts.len() + j] + ci * k..][..k]
    }

    /// Like [`Self::overlap_row`] for conflicts; only when [`Self::has_conflicts`].
    #[inline]
    pub(crate) fn conflict_row(&self, i: usize, ci: usize, j: usize) -> &[u32] {
        let k = self.counts[j];
        &self.conflict[self.offset[i * self.counts.len() + j] + ci * k..][..k]
    }

    /// Conflict count of the pair (0 when the conflict weight is 0).
    #[inline]
    pub fn conflicts(&self, i: usize, ci: usize, j: usize, cj: usize) -> u32 {
        if self.conflict.is_empty() {
            0
        } else {
            self.conflict[self.index(i, ci, j, cj)]
        }
    }

    /// Whether the conflict table is in use.
    #[inline]
    pub(crate) fn has_conflicts(&self) -> bool {
        !self.conflict.is_empty()
    }

    /// Weighted pairwise cost `overlap·Ω + conflict·K` of one pair.
    #[inline]
    pub fn pair_cost(&self, i: usize, ci: usize, j: usize, cj: usize) -> f64 {
        self.w_overlap * f64::from(self.overlap(i, ci, j, cj))
            + self.w_conflict * f64::from(self.conflicts(i, ci, j, cj))
    }

    /// The pairwise part of the canonical score from exact integer totals.
    #[inline]
    pub(crate) fn pair_term(&self, overlap: u64, conflicts: u64) -> f64 {
        // Counts stay far below 2^53, so going through i64 (one instruction on
        // x86-64) converts exactly.
        self.w_overlap * overlap as i64 as f64 + self.w_conflict * conflicts as i64 as f64
    }

    /// Upper bound on the magnitude of any partial or full score, used to size
    /// the rounding tolerance of bounds.
    pub(crate) fn magnitude(&self) -> f64 {
        let n = self.agents();
        let mut m: f64 = self
            .unary
            .iter()
            .map(|r| r.iter().fold(0.0_f64, |a, &u| a.max(u.abs())))
            .sum();
        for i in 0..n {
            for j in i + 1..n {
                let mut best: f64 = 0.0;
                for ci in 0..self.counts[i] {
                    for cj in 0..self.counts[j] {
                        best = best.max(self.pair_cost(i, ci, j, cj));
                    }
                }
                m += best;
            }
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Footprint;

    #[test]
    fn bitset_counts_match_sorted_merge() {
        let mut lists = Vec::new();
        for a in 0..4 {
            let mut list = Vec::new();
            for k in 0..5 {
                let steps: Vec<(i32, i32)> = (0..4)
                    .map(|s| {
                        (
                            ((a * 7 + k * 3 + s) % 5) * 10 - 20,
                            ((a + k * 2 + s * 3) % 5) * 10 - 20,
                        )
                    })
                    .collect();
                list.push(
                    Candidate::from_path((a * 10, 0), &steps, 0.4, Footprint::Supercover).unwrap(),
                );
            }
            lists.push(list);
        }
        let t = OverlapTable::new(&lists, &Weights::default()).unwrap();
        let mut nonzero = 0;
        for i in 0..4 {
            for j in 0..4 {
                if i == j {
                    continue;
                }
                for ci in 0..5 {
                    for cj in 0..5 {
                        let want = lists[i][ci].overlap(&lists[j][cj]) as u32;
                        assert_eq!(t.overlap(i, ci, j, cj), want);
                        nonzero += usize::from(want > 0);
                    }
                }
            }
        }
        assert!(nonzero > 0);
    }

    #[test]
    fn sparse_hash_path_matches_dense_path() {
        let far = |x: i32, y: i32| {
            (0..3)
                .map(|k| Candidate::new((0..20).map(|d| (x + d, y + k)), 1.0).unwrap())
                .collect::<Vec<_>>()
        };
        // spread-out agents force the hash index, close ones the dense grid
        for spread in [1_000_000, 5] {
            let lists = vec![
                far(0, 0),
                far(10, 1),
                far(spread, spread),
                far(spread + 3, spread),
            ];
            let t = OverlapTable::new(&lists, &Weights::default()).unwrap();
            for i in 0..4 {
                for j in 0..4 {
                    for (ci, a) in lists[i].iter().enumerate() {
                        for (cj, b) in lists[j].iter().enumerate() {
                            if i != j {
                                assert_eq!(t.overlap(i, ci, j, cj), a.overlap(b) as u32);
                            }
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn rejects_zero_candidates() {
        let lists = vec![vec![Candidate::new([], 0.0).unwrap()], vec![]];
        assert_eq!(
            OverlapTable::new(&lists, &Weights::default()).unwrap_err(),
            RerankError::NoCandidates { agent: 1 }
        );
    }

    #[test]
    fn conflict_table_only_when_weighted() {
        let a = Candidate::from_path((0, 0), &[(10, 0)], 0.4, Footprint::Supercover).unwrap();
        let b = Candidate::from_path((0, 1), &[(10, 0)], 0.4, Footprint::Supercover).unwrap();
        let lists = vec![vec![a], vec![b]];
        let w = Weights::default();
        assert_eq!(
            OverlapTable::new(&lists, &w).unwrap().conflicts(0, 0, 1, 0),
            0
        );
        let w = Weights { conflict: 2.0, ..w };
        let t = OverlapTable::new(&lists, &w).unwrap();
        assert_eq!(t.conflicts(0, 0, 1, 0), 2);
        assert_eq!(t.pair_cost(0, 0, 1, 0), 4.0);
    }
}
