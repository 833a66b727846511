//! The denoiser's attention over each candidate's `T_p` action tokens: causal self-attention
//! and cross-attention over the candidate's memory.
//!
//! A candidate's queries are transposed first (`[feature][token]`, scaled by `1/sqrt(head_dim)`
//! as torch's attention scales them, tokens padded to a multiple of [`LANES`]), so a score is
//! computed for [`LANES`] queries at once, one multiply-add per feature into accumulators held
//! in registers, and the softmax runs across those lanes too: no horizontal sums. Scores sum
//! features in order; the softmax subtracts the row's maximum; weighted values are added in key
//! order.

use crate::math::exp;
use crate::nn::axpy;

/// Queries scored together (one 8-lane vector).
const LANES: usize = 8;

/// Widths of the attention: model width, heads, tokens per candidate.
#[derive(Clone, Copy, Debug)]
pub struct Shape {
    /// Model width `d` (`heads * head_dim`).
    pub dim: usize,
    /// Attention heads.
    pub heads: usize,
    /// Action tokens per candidate (`T_p`).
    pub tokens: usize,
}

impl Shape {
    fn head_dim(self) -> usize {
        self.dim / self.heads
    }

    /// Tokens padded to whole [`LANES`].
    fn padded(self) -> usize {
        self.tokens.next_multiple_of(LANES)
    }
}

/// Reusable buffers: the transposed queries and one head's scores.
#[derive(Default)]
pub struct Buffers {
    queries: Vec<f32>,
    scores: Vec<f32>,
    max: Vec<f32>,
    sum: Vec<f32>,
}

impl Buffers {
    fn fit(&mut self, shape: Shape, keys: usize) {
        let t = shape.padded();
        // The padding lanes stay 0: their scores are finite and never read.
        self.queries.resize(shape.dim * t, 0.0);
        self.scores.resize(keys * t, 0.0);
        self.max.resize(t, 0.0);
        self.sum.resize(t, 0.0);
    }
}

/// `queries` `[t, stride]` (the first `d` of each row) scaled and transposed into `out`
/// `[d][padded t]`.
fn transpose_queries(queries: &[f32], stride: usize, shape: Shape, out: &mut [f32]) {
    let (d, t) = (shape.dim, shape.padded());
    let scale = (shape.head_dim() as f32).powf(-0.5);
    for (i, row) in queries.chunks(stride).take(shape.tokens).enumerate() {
        for (f, &q) in row[..d].iter().enumerate() {
            out[f * t + i] = q * scale;
        }
    }
}

/// Scores `[key][padded query]` of one head (features `c..c + head_dim`) for `keys` (one
/// `[d]` row each).
fn scores<'k>(
    queries: &[f32],
    keys: impl Iterator<Item = &'k [f32]>,
    c: usize,
    shape: Shape,
    out: &mut [f32],
) {
    let t = shape.padded();
    for (key, s) in keys.zip(out.chunks_exact_mut(t)) {
        let key = &key[c..c + shape.head_dim()];
        for (lane, s) in s.chunks_exact_mut(LANES).enumerate() {
            let mut acc = [0.0f32; LANES];
            for (f, &k) in key.iter().enumerate() {
                let q: &[f32; LANES] = queries[(c + f) * t + lane * LANES..][..LANES]
                    .try_into()
                    .expect("lanes");
                for (a, q) in acc.iter_mut().zip(q) {
                    *a = q.mul_add(k, *a);
                }
            }
            s.copy_from_slice(&acc);
        }
    }
}

/// The softmax over keys of every query of `scores` `[keys][padded t]`, key `j` masked
/// (weight 0) for queries `i < j` when `causal`.
fn softmax(scores: &mut [f32], keys: usize, causal: bool, b: &mut Buffers) {
    let t = b.max.len();
    let valid = |j: usize, i: usize| !causal || j <= i;
    b.max.copy_from_slice(&scores[..t]);
    for j in 1..keys {
        for (i, (m, &s)) in b.max.iter_mut().zip(&scores[j * t..][..t]).enumerate() {
            if valid(j, i) {
                *m = m.max(s);
            }
        }
    }
    b.sum.fill(0.0);
    for j in 0..keys {
        let row = &mut scores[j * t..][..t];
        for (i, ((s, &m), sum)) in row.iter_mut().zip(&b.max).zip(&mut b.sum).enumerate() {
            let e = exp(*s - m);
            *s = if valid(j, i) { e } else { 0.0 };
            *sum += *s;
        }
    }
    for j in 0..keys {
        for (s, &sum) in scores[j * t..][..t].iter_mut().zip(&b.sum) {
            *s /= sum;
        }
    }
}

/// Causal self-attention of every candidate: `qkv` `[tokens, 3 d]` (query, key, value per
/// token) into `y` `[tokens, d]`.
pub fn self_attention(qkv: &[f32], y: &mut [f32], shape: Shape, b: &mut Buffers) {
    let (d, t, hd, tp) = (shape.dim, shape.tokens, shape.head_dim(), shape.padded());
    b.fit(shape, t);
    for (qkv, y) in qkv.chunks_exact(t * 3 * d).zip(y.chunks_exact_mut(t * d)) {
        transpose_queries(qkv, 3 * d, shape, &mut b.queries);
        y.fill(0.0);
        for c in (0..d).step_by(hd) {
            let keys = qkv.chunks_exact(3 * d).map(|r| &r[d..2 * d]);
            let mut s = std::mem::take(&mut b.scores);
            scores(&b.queries, keys, c, shape, &mut s);
            softmax(&mut s, t, true, b);
            for (i, yi) in y.chunks_exact_mut(d).enumerate() {
                let yi = &mut yi[c..c + hd];
                for (j, value) in qkv.chunks_exact(3 * d).take(i + 1).enumerate() {
                    axpy(s[j * tp + i], &value[2 * d + c..][..hd], yi);
                }
            }
            b.scores = s;
        }
    }
}

/// Cross-attention of every candidate's tokens `q` `[tokens, d]` over its memory: the shared
/// time token (`time` key and value, `[d]` each), then the candidate's `memory_rows` static
/// rows (`keys` and `values`, `[candidates * memory_rows, d]`); into `y` `[tokens, d]`.
pub fn cross_attention(
    q: &[f32],
    time: (&[f32], &[f32]),
    memory: (&[f32], &[f32]),
    memory_rows: usize,
    y: &mut [f32],
    shape: Shape,
    b: &mut Buffers,
) {
    let (d, t, hd, m) = (shape.dim, shape.tokens, shape.head_dim(), memory_rows);
    let tp = shape.padded();
    b.fit(shape, m + 1);
    for (cand, (q, y)) in q
        .chunks_exact(t * d)
        .zip(y.chunks_exact_mut(t * d))
        .enumerate()
    {
        transpose_queries(q, d, shape, &mut b.queries);
        let keys = &memory.0[cand * m * d..][..m * d];
        let values = &memory.1[cand * m * d..][..m * d];
        y.fill(0.0);
        for c in (0..d).step_by(hd) {
            let all_keys = std::iter::once(time.0).chain(keys.chunks_exact(d));
            let mut s = std::mem::take(&mut b.scores);
            scores(&b.queries, all_keys, c, shape, &mut s);
            softmax(&mut s, m + 1, false, b);
            for (i, yi) in y.chunks_exact_mut(d).enumerate() {
                let yi = &mut yi[c..c + hd];
                let all_values = std::iter::once(time.1).chain(values.chunks_exact(d));
                for (j, value) in all_values.enumerate() {
                    axpy(s[j * tp + i], &value[c..][..hd], yi);
                }
            }
            b.scores = s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Attention written out for one query: scores, softmax, weighted sum, in f64.
    fn reference(q: &[f32], keys: &[&[f32]], values: &[&[f32]]) -> Vec<f32> {
        let scale = (q.len() as f64).powf(-0.5);
        let s: Vec<f64> = keys
            .iter()
            .map(|k| {
                q.iter()
                    .zip(*k)
                    .map(|(a, b)| (*a as f64) * (*b as f64))
                    .sum::<f64>()
                    * scale
            })
            .collect();
        let max = s.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let e: Vec<f64> = s.iter().map(|v| (v - max).exp()).collect();
        let total: f64 = e.iter().sum();
        (0..q.len())
            .map(|f| {
                (e.iter()
                    .zip(values)
                    .map(|(w, v)| w * v[f] as f64)
                    .sum::<f64>()
                    / total) as f32
            })
            .collect()
    }

    fn value(i: usize) -> f32 {
        ((i * 7919) % 101) as f32 / 50.0 - 1.0
    }

    #[test]
    fn self_attention_attends_to_earlier_tokens_only() {
        let shape = Shape {
            dim: 8,
            heads: 2,
            tokens: 3,
        };
        let (d, t) = (8, 3);
        let qkv: Vec<f32> = (0..2 * t * 3 * d).map(value).collect();
        let mut y = vec![0.0; 2 * t * d];
        self_attention(&qkv, &mut y, shape, &mut Buffers::default());
        for cand in 0..2 {
            let row = |i: usize| &qkv[(cand * t + i) * 3 * d..][..3 * d];
            for i in 0..t {
                for h in 0..2 {
                    let c = h * 4;
                    let keys: Vec<&[f32]> = (0..=i).map(|j| &row(j)[d + c..d + c + 4]).collect();
                    let vals: Vec<&[f32]> =
                        (0..=i).map(|j| &row(j)[2 * d + c..2 * d + c + 4]).collect();
                    let want = reference(&row(i)[c..c + 4], &keys, &vals);
                    let got = &y[(cand * t + i) * d + c..][..4];
                    for (g, w) in got.iter().zip(&want) {
                        assert!(
                            (g - w).abs() < 1e-5,
                            "candidate {cand} token {i}: {got:?} {want:?}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn cross_attention_attends_to_the_time_token_and_own_memory() {
        let shape = Shape {
            dim: 8,
            heads: 2,
            tokens: 2,
        };
        let (d, t, m) = (8, 2, 3);
        let q: Vec<f32> = (0..2 * t * d).map(value).collect();
        let (kt, vt): (Vec<f32>, Vec<f32>) = (
            (0..d).map(|i| value(i + 500)).collect(),
            (0..d).map(|i| value(i + 600)).collect(),
        );
        let mk: Vec<f32> = (0..2 * m * d).map(|i| value(i + 1000)).collect();
        let mv: Vec<f32> = (0..2 * m * d).map(|i| value(i + 2000)).collect();
        let mut y = vec![0.0; 2 * t * d];
        cross_attention(
            &q,
            (&kt, &vt),
            (&mk, &mv),
            m,
            &mut y,
            shape,
            &mut Buffers::default(),
        );
        for cand in 0..2 {
            for i in 0..t {
                for c in [0, 4] {
                    let mut keys: Vec<&[f32]> = vec![&kt[c..c + 4]];
                    let mut vals: Vec<&[f32]> = vec![&vt[c..c + 4]];
                    for j in 0..m {
                        keys.push(&mk[(cand * m + j) * d + c..][..4]);
                        vals.push(&mv[(cand * m + j) * d + c..][..4]);
                    }
                    let want = reference(&q[(cand * t + i) * d + c..][..4], &keys, &vals);
                    let got = &y[(cand * t + i) * d + c..][..4];
                    for (g, w) in got.iter().zip(&want) {
                        assert!((g - w).abs() < 1e-5, "{got:?} {want:?}");
                    }
                }
            }
        }
    }
}
