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
    // Scores are finite (validated inputs), so the first one always wins; if
    // they overflowed to +inf the start index with score +inf is still exact.
    let mut best = (f64::INFINITY, start);
    if n == 1 {
        let u = table.unary_row(0);
        for c in start..end {
            let s = (0.0 + u[c as usize]) + table.pair_term(0, 0);
            if s < best.0 {
                best = (s, c);
            }
        }
        return best;
    }
    let (la, lb) = (n - 2, n - 1);
    let (ka, kb) = (table.candidates(la), table.candidates(lb));
    let block = (ka * kb) as u64;
    let conflicts = table.has_conflicts();
    let mut digits = decode(table, start);
    // prefix sums over agents 0..=k for k < la
    let mut unary = vec![0.0_f64; n];
    let mut overlap = vec![0_u64; n];
    let mut conflict = vec![0_u64; n];
    let recompute = |k: usize,
                     digits: &[usize],
                     unary: &mut [f64],
                     overlap: &mut [u64],
                     conflict: &mut [u64]| {
        let ck = digits[k];
        let (pu, po, pc) = if k == 0 {
            (0.0, 0, 0)
        } else {
            (unary[k - 1], overlap[k - 1], conflict[k - 1])
        };
        unary[k] = pu + table.unary(k, ck);
        let mut o = po;
        let mut c = pc;
        for (i, &ci) in digits[..k].iter().enumerate() {
            o += u64::from(table.overlap(i, ci, k, ck));
            if conflicts {
                c += u64::from(table.conflicts(i, ci, k, ck));
            }
        }
        overlap[k] = o;
        conflict[k] = c;
    };
    for k in 0..la {
        recompute(k, &digits, &mut unary, &mut overlap, &mut conflict);
    }
    let (mut a_o, mut a_c, mut a_u) = (vec![0_u64; ka], vec![0_u64; ka], vec![0.0_f64; ka]);
    let (mut b_o, mut b_c) = (vec![0_u64; kb], vec![0_u64; kb]);
    let ub = table.unary_row(lb);
    let ua = table.unary_row(la);
    let mut blk = start / block;
    let last_blk = (end - 1) / block;
    let mut inner_lo = (start % block) as usize;
    loop {
        let inner_hi = if blk == last_blk {
            ((end - 1) % block) as usize + 1
        } else {
            block as usize
        };
        let (pu, po, pc) = if la == 0 {
            (0.0, 0, 0)
        } else {
            (unary[la - 1], overlap[la - 1], conflict[la - 1])
        };
        a_o.fill(po);
        a_c.fill(pc);
        b_o.fill(0);
        b_c.fill(0);
        for (i, &ci) in digits[..la].iter().enumerate() {
            for (acc, &v) in a_o.iter_mut().zip(table.overlap_row(i, ci, la)) {
                *acc += u64::from(v);
            }
            for (acc, &v) in b_o.iter_mut().zip(table.overlap_row(i, ci, lb)) {
                *acc += u64::from(v);
            }
            if conflicts {
                for (acc, &v) in a_c.iter_mut().zip(table.conflict_row(i, ci, la)) {
                    *acc += u64::from(v);
                }
                for (acc, &v) in b_c.iter_mut().zip(table.conflict_row(i, ci, lb)) {
                    *acc += u64::from(v);
                }
            }
        }
        for (u, &x) in a_u.iter_mut().zip(ua) {
            *u = pu + x;
        }
        let base = blk * block;
        let (a0, a1) = (inner_lo / kb, (inner_hi - 1) / kb);
        for a in a0..=a1 {
            let b0 = if a == a0 { inner_lo % kb } else { 0 };
            let b1 = if a == a1 { (inner_hi - 1) % kb + 1 } else { kb };
            let row = table.overlap_row(la, a, lb);
            let (ao, au) = (a_o[a], a_u[a]);
            let idx = base + (a * kb) as u64;
            if conflicts {
                let crow = table.conflict_row(la, a, lb);
                let ac = a_c[a];
                for b in b0..b1 {
                    let o = ao + b_o[b] + u64::from(row[b]);
                    let c = ac + b_c[b] + u64::from(crow[b]);
                    let s = (au + ub[b]) + table.pair_term(o, c);
                    if s < best.0 {
                        best = (s, idx + b as u64);
                    }
                }
            } else {
                for b in b0..b1 {
                    let o = ao + b_o[b] + u64::from(row[b]);
                    let s = (au + ub[b]) + table.pair_term(o, 0);
                    if s < best.0 {
                        best = (s, idx + b as u64);
                    }
                }
            }
        }
        if blk == last_blk {
            break;
        }
        blk += 1;
        inner_lo = 0;
        // advance the odometer over agents 0..la (la >= 1 here: with la == 0
        // there is a single block)
        let mut p = la - 1;
        loop {
            digits[p] += 1;
            if digits[p] < table.candidates(p) {
                break;
            }
            digits[p] = 0;
            p -= 1;
        }
        for k in p..la {
            recompute(k, &digits, &mut unary, &mut overlap, &mut conflict);
        }
    }
    best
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
