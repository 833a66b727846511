//! Exhaustive enumeration of all joint combinations, in parallel.

use rayon::prelude::*;

use crate::error::{RerankError, Result};
use crate::overlap_table::OverlapTable;
use crate::score::GroupSelection;

/// Largest number of combinations [`exhaustive`] accepts (2^36).
pub const MAX_EXHAUSTIVE_COMBINATIONS: u64 = 1 << 36;

/// Combinations scanned by one rayon task. Fixed, so the work split never
/// depends on the thread count.
const CHUNK: u64 = 1 << 13;

/// Scans every combination and returns the minimiser of the canonical score
/// ([`OverlapTable::score`]); among equal scores the lexicographically
/// smallest combination (agent 0 most significant) wins.
///
/// The combination index space is cut into fixed chunks scanned in parallel
/// on the current rayon pool; each chunk reduces to `(score, index)` and chunks
/// reduce with the same total order, so the result is bit-identical on any
/// number of threads. Errors with [`RerankError::TooManyCombinations`] above
/// [`MAX_EXHAUSTIVE_COMBINATIONS`].
///
/// ```
/// use pcdp_rerank::{Candidate, OverlapTable, Weights, exhaustive};
/// let shared = Candidate::new([(0, 0), (1, 0)], 1.0).unwrap();
/// let apart = Candidate::new([(5, 5)], 20.0).unwrap();
/// let t = OverlapTable::new(&[vec![shared.clone(), apart], vec![shared]], &Weights::default())
///     .unwrap();
/// // sharing 2 cells costs 2.0, the detour only 0.02 * 19 more
/// assert_eq!(exhaustive(&t).unwrap().choice, vec![1, 0]);
/// ```
pub fn exhaustive(table: &OverlapTable) -> Result<GroupSelection> {
    let total = table
        .combinations()
        .filter(|&t| t <= MAX_EXHAUSTIVE_COMBINATIONS)
        .ok_or(RerankError::TooManyCombinations {
            agents: table.agents(),
            limit: MAX_EXHAUSTIVE_COMBINATIONS,
        })?;
    let chunks = total.div_ceil(CHUNK);
    let best = if chunks <= 1 {
        scan(table, 0, total)
    } else {
        (0..chunks)
            .into_par_iter()
            .map(|c| scan(table, c * CHUNK, ((c + 1) * CHUNK).min(total)))
            .reduce_with(min_pair)
            .expect("at least one chunk")
    };
    let choice = decode(table, best.1);
    debug_assert_eq!(table.score(&choice).to_bits(), best.0.to_bits());
    Ok(GroupSelection {
        choice,
        score: best.0,
        gap: Some(0.0),
    })
}

/// Total order used for the reduction: score, then combination index.
fn min_pair(a: (f64, u64), b: (f64, u64)) -> (f64, u64) {
    if b.0 < a.0 || (b.0 == a.0 && b.1 < a.1) {
        b
    } else {
        a
    }
}

/// Mixed-radix digits of a combination index, agent 0 most significant.
fn decode(table: &OverlapTable, mut index: u64) -> Vec<usize> {
    let n = table.agents();
    let mut digits = vec![0; n];
    for i in (0..n).rev() {
        let k = table.candidates(i) as u64;
        digits[i] = (index % k) as usize;
        index /= k;
    }
    digits
}

/// Best `(score, index)` over combination indices `start..end`.
///
/// The leading agents `0..n-2` are walked as an odometer with per-depth
/// prefix sums; for each such prefix the last two agents are scored as a
/// block from contiguous table rows. The operations are exactly those of the
/// canonical score: unary costs folded left to right from `0.0`, integer pair
/// counts (order-free), then `unary + pair_term`.
fn scan(table: &OverlapTable, start: u64, end: u64) -> (f64, u64) {
    let n = table.agents();
    if n == 1 {
        return scan_one_agent(table, start, end);
    }
    // Scores are finite (validated inputs), so the first one always wins; if
    // they overflowed to +inf the start index with score +inf is still exact.
    let mut best = (f64::INFINITY, start);
    let (la, lb) = (n - 2, n - 1);
    let kb = table.candidates(lb);
    let block = (table.candidates(la) * kb) as u64;
    let mut digits = decode(table, start);
    let mut prefix = Prefix::new(table, &digits, la);
    let mut rows = LastTwo::new(table, la, lb);
    let mut blk = start / block;
    let last_blk = (end - 1) / block;
    let mut inner_lo = (start % block) as usize;
    loop {
        let inner_hi = if blk == last_blk {
            ((end - 1) % block) as usize + 1
        } else {
            block as usize
        };
        rows.fill(table, &digits, prefix.before(la));
        rows.scan_block(table, blk * block, inner_lo..inner_hi, &mut best);
        if blk == last_blk {
            break;
        }
        blk += 1;
        inner_lo = 0;
        // la >= 1 here: with la == 0 there is a single block
        let p = advance_odometer(table, &mut digits, la);
        for k in p..la {
            prefix.recompute(table, k, &digits);
        }
    }
    best
}

/// [`scan`] of a lone agent: its candidates' unary costs and no pairs.
fn scan_one_agent(table: &OverlapTable, start: u64, end: u64) -> (f64, u64) {
    let mut best = (f64::INFINITY, start);
    let u = table.unary_row(0);
    for c in start..end {
        let s = (0.0 + u[c as usize]) + table.pair_term(0, 0);
        if s < best.0 {
            best = (s, c);
        }
    }
    best
}

/// Advances the odometer over agents `0..la` (`la >= 1`) by one; returns the most significant
/// agent whose digit changed (the prefix sums from it on are stale).
fn advance_odometer(table: &OverlapTable, digits: &mut [usize], la: usize) -> usize {
    let mut p = la - 1;
    loop {
        digits[p] += 1;
        if digits[p] < table.candidates(p) {
            return p;
        }
        digits[p] = 0;
        p -= 1;
    }
}

/// Prefix sums of the leading agents' choice: over agents `0..=k`, the unary costs (folded
/// left to right from `0.0`), the pair overlaps and the pair conflicts.
struct Prefix {
    unary: Vec<f64>,
    overlap: Vec<u64>,
    conflict: Vec<u64>,
    conflicts: bool,
}

impl Prefix {
    /// The sums of agents `0..la` for `digits`.
    fn new(table: &OverlapTable, digits: &[usize], la: usize) -> Self {
        let n = table.agents();
        let mut prefix = Self {
            unary: vec![0.0; n],
            overlap: vec![0; n],
            conflict: vec![0; n],
            conflicts: table.has_conflicts(),
        };
        for k in 0..la {
            prefix.recompute(table, k, digits);
        }
        prefix
    }

    /// The sums over agents `0..k`: `(unary, overlap, conflict)`, zeros for `k == 0`.
    fn before(&self, k: usize) -> (f64, u64, u64) {
        if k == 0 {
            (0.0, 0, 0)
        } else {
            (self.unary[k - 1], self.overlap[k - 1], self.conflict[k - 1])
        }
    }

    /// Recomputes the sums at agent `k` from those at `k - 1` and `digits[..=k]`.
    fn recompute(&mut self, table: &OverlapTable, k: usize, digits: &[usize]) {
        let ck = digits[k];
        let (pu, po, pc) = self.before(k);
        self.unary[k] = pu + table.unary(k, ck);
        let mut o = po;
        let mut c = pc;
        for (i, &ci) in digits[..k].iter().enumerate() {
            o += u64::from(table.overlap(i, ci, k, ck));
            if self.conflicts {
                c += u64::from(table.conflicts(i, ci, k, ck));
            }
        }
        self.overlap[k] = o;
        self.conflict[k] = c;
    }
}

/// The last two agents `la`, `lb` against a fixed prefix: per candidate of `la` its overlap,
/// conflict and unary sums with the prefix; per candidate of `lb` its overlap and conflict
/// sums with the prefix agents.
struct LastTwo<'a> {
    la: usize,
    lb: usize,
    conflicts: bool,
    a_o: Vec<u64>,
    a_c: Vec<u64>,
    a_u: Vec<f64>,
    b_o: Vec<u64>,
    b_c: Vec<u64>,
    ua: &'a [f64],
    ub: &'a [f64],
}

impl<'a> LastTwo<'a> {
    /// Buffers for agents `la` and `lb` of `table`.
    fn new(table: &'a OverlapTable, la: usize, lb: usize) -> Self {
        let (ka, kb) = (table.candidates(la), table.candidates(lb));
        Self {
            la,
            lb,
            conflicts: table.has_conflicts(),
            a_o: vec![0; ka],
            a_c: vec![0; ka],
            a_u: vec![0.0; ka],
            b_o: vec![0; kb],
            b_c: vec![0; kb],
            ua: table.unary_row(la),
            ub: table.unary_row(lb),
        }
    }

    /// The sums against the prefix `digits[..la]`, whose own sums are `(pu, po, pc)`.
    fn fill(&mut self, table: &OverlapTable, digits: &[usize], (pu, po, pc): (f64, u64, u64)) {
        let (la, lb) = (self.la, self.lb);
        self.a_o.fill(po);
        self.a_c.fill(pc);
        self.b_o.fill(0);
        self.b_c.fill(0);
        for (i, &ci) in digits[..la].iter().enumerate() {
            add_row(&mut self.a_o, table.overlap_row(i, ci, la));
            add_row(&mut self.b_o, table.overlap_row(i, ci, lb));
            if self.conflicts {
                add_row(&mut self.a_c, table.conflict_row(i, ci, la));
                add_row(&mut self.b_c, table.conflict_row(i, ci, lb));
            }
        }
        for (u, &x) in self.a_u.iter_mut().zip(self.ua) {
            *u = pu + x;
        }
    }

    /// Scores the pairs `inner` of the block starting at combination index `base` (pair
    /// `a * kb + b` is candidate `a` of `la` with candidate `b` of `lb`) into `best`.
    fn scan_block(
        &self,
        table: &OverlapTable,
        base: u64,
        inner: std::ops::Range<usize>,
        best: &mut (f64, u64),
    ) {
        let (b_o, b_c, ub) = (&self.b_o[..], &self.b_c[..], self.ub);
        let kb = b_o.len();
        let (lo, hi) = (inner.start, inner.end);
        let (a0, a1) = (lo / kb, (hi - 1) / kb);
        for a in a0..=a1 {
            let b0 = if a == a0 { lo % kb } else { 0 };
            let b1 = if a == a1 { (hi - 1) % kb + 1 } else { kb };
            let row = table.overlap_row(self.la, a, self.lb);
            let (ao, au) = (self.a_o[a], self.a_u[a]);
            let idx = base + (a * kb) as u64;
            if self.conflicts {
                let crow = table.conflict_row(self.la, a, self.lb);
                let ac = self.a_c[a];
                for b in b0..b1 {
                    let o = ao + b_o[b] + u64::from(row[b]);
                    let c = ac + b_c[b] + u64::from(crow[b]);
                    let s = (au + ub[b]) + table.pair_term(o, c);
                    if s < best.0 {
                        *best = (s, idx + b as u64);
                    }
                }
            } else {
                for b in b0..b1 {
                    let o = ao + b_o[b] + u64::from(row[b]);
                    let s = (au + ub[b]) + table.pair_term(o, 0);
                    if s < best.0 {
                        *best = (s, idx + b as u64);
                    }
                }
            }
        }
    }
}

/// Adds the table row `row` to the sums `acc`, element by element.
fn add_row(acc: &mut [u64], row: &[u32]) {
    for (a, &v) in acc.iter_mut().zip(row) {
        *a += u64::from(v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Candidate, Weights};

    #[test]
    fn any_split_of_the_index_space_gives_the_same_minimum() {
        // uneven candidate counts so chunks start mid-block
        let counts = [3, 5, 2, 7];
        let lists: Vec<Vec<Candidate>> = counts
            .iter()
            .enumerate()
            .map(|(a, &k)| {
                (0..k)
                    .map(|c| {
                        let cells = (0..6).map(move |d| ((a as i32 + c as i32 * d) % 5, d % 3));
                        Candidate::new(cells, ((a * 7 + c * 3) % 4) as f64).unwrap()
                    })
                    .collect()
            })
            .collect();
        for w in [
            Weights::default(),
            Weights {
                conflict: 1.0,
                ..Weights::default()
            },
        ] {
            let t = OverlapTable::new(&lists, &w).unwrap();
            let total = t.combinations().unwrap();
            let mut brute = (f64::INFINITY, 0);
            for idx in 0..total {
                let choice = decode(&t, idx);
                let s = t.score(&choice);
                if s < brute.0 {
                    brute = (s, idx);
                }
                let single = scan(&t, idx, idx + 1);
                assert_eq!(single.0.to_bits(), s.to_bits(), "index {idx}");
            }
            for cut in 1..total {
                let joined = min_pair(scan(&t, 0, cut), scan(&t, cut, total));
                assert_eq!(joined.1, brute.1);
                assert_eq!(joined.0.to_bits(), brute.0.to_bits());
            }
        }
    }
}
