//! The denoiser's attention over each candidate's `T_p` action tokens: causal self-attention
//! and cross-attention over the candidate's memory.
//!
//! A candidate's queries are transposed first (`[feature][token]`, scaled by `1/sqrt(head_dim)`
//! as torch's attention scales them, tokens padded to whole vectors of [`LANES`]), so a score is
//! computed for [`LANES`] queries at once and the softmax runs across those lanes too: no
//! horizontal sums. Each sum is taken in the order of the torch operation it mirrors
//! (`Denoiser.forward_cached`): the self-attention's `baddbmm` in four partial sums and its
//! `bmm` one multiply-add per key, the cross-attention's time key in eight partial sums, its
//! static keys and values in order; the softmax is torch's (SLEEF's `exp`, the sum in key
//! order, a division).

use wide::f32x8;

use crate::math::{fma8, transpose8};
use crate::sleef;

/// Queries scored together (one 8-lane vector).
const LANES: usize = 8;

/// One value per query lane.
type Lanes = f32x8;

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

    /// The queries' scale, `1 / sqrt(head_dim)`.
    fn scale(self) -> f32 {
        (self.head_dim() as f32).powf(-0.5)
    }

    /// Vectors of [`LANES`] queries per candidate.
    fn groups(self) -> usize {
        self.tokens.div_ceil(LANES)
    }
}

/// Reusable buffers: the transposed queries `[d][group]` and one head's scores
/// `[group][key]`.
#[derive(Default)]
pub struct Buffers {
    queries: Vec<Lanes>,
    scores: Vec<Lanes>,
    /// One head's features of one query group.
    head: Vec<Lanes>,
}

impl Buffers {
    fn fit(&mut self, shape: Shape, keys: usize) {
        // The padding lanes stay 0: their scores are finite and never read.
        self.queries.resize(shape.dim * shape.groups(), Lanes::ZERO);
        self.scores.resize(keys * shape.groups(), Lanes::ZERO);
    }
}

/// `queries` `[t, stride]` (the first `d` of each row) times `scale` and transposed into `out`
/// `[d][group]` (lanes past the last token 0).
fn transpose_queries(queries: &[f32], stride: usize, shape: Shape, scale: f32, out: &mut [Lanes]) {
    let (d, groups) = (shape.dim, shape.groups());
    let whole = d - d % LANES;
    for g in 0..groups {
        let rows = &queries[g * LANES * stride..];
        let n = LANES.min(shape.tokens - g * LANES);
        for f0 in (0..whole).step_by(LANES) {
            let block = std::array::from_fn(|i| {
                if i < n {
                    rows[i * stride + f0..][..LANES]
                        .try_into()
                        .expect("eight features")
                } else {
                    [0.0; LANES]
                }
            });
            for (f, lanes) in transpose8(block).into_iter().enumerate() {
                out[(f0 + f) * groups + g] = Lanes::new(lanes) * Lanes::splat(scale);
            }
        }
        for f in whole..d {
            out[f * groups + g] = Lanes::new(std::array::from_fn(|i| {
                if i < n {
                    rows[i * stride + f] * scale
                } else {
                    0.0
                }
            }));
        }
    }
}

/// One candidate's attention, one head (features `c..c + head_dim`) after another: the
/// transposed queries `b.queries`, keys and values by index (`[d]` rows), `keys` of them; into
/// `y` `[t, d]`, overwritten.
fn attend<'a>(
    key: impl Fn(usize) -> &'a [f32],
    value: impl Fn(usize) -> &'a [f32],
    keys: usize,
    causal: bool,
    shape: Shape,
    b: &mut Buffers,
    y: &mut [f32],
) {
    let (d, hd, groups) = (shape.dim, shape.head_dim(), shape.groups());
    for c in (0..d).step_by(hd) {
        for g in 0..groups {
            let s = &mut b.scores[g * keys..][..keys];
            // The head's features of this group's queries, in order.
            b.head.clear();
            b.head
                .extend((0..hd).map(|f| b.queries[(c + f) * groups + g]));
            let q = &b.head[..];
            for (j, s) in s.iter_mut().enumerate() {
                let k = &key(j)[c..][..hd];
                *s = if causal {
                    score_by_four(q, k)
                } else if j == 0 {
                    score_by_eight(q, k)
                } else {
                    score_in_order(q, k)
                };
            }
            softmax(s, g * LANES, causal);
        }
        for g in 0..groups {
            let p = &b.scores[g * keys..][..keys];
            let first = g * LANES;
            let n = LANES.min(shape.tokens - first);
            let whole = hd - hd % LANES;
            for f0 in (0..whole).step_by(LANES) {
                let v = |j: usize| -> &[f32; LANES] {
                    value(j)[c + f0..][..LANES]
                        .try_into()
                        .expect("eight features")
                };
                let sums = if causal {
                    weighted_values_fused(p, v)
                } else {
                    weighted_values_cross(p, v)
                };
                for (sums, yi) in sums.iter().zip(y.chunks_exact_mut(d).skip(first).take(n)) {
                    yi[c + f0..][..LANES].copy_from_slice(sums);
                }
            }
            for (lane, yi) in y.chunks_exact_mut(d).skip(first).take(n).enumerate() {
                for f in whole..hd {
                    yi[c + f] = p.iter().enumerate().fold(0.0, |acc, (j, w)| {
                        acc + w.as_array()[lane] * value(j)[c + f]
                    });
                }
            }
        }
    }
}

/// For [`LANES`] queries, [`LANES`] value features summed over the keys: `sums[lane][f] =
/// sum_j p[j][lane] v_j[f]`, one multiply-add a key in key order (torch's `bmm` of the
/// self-attention; a masked key's weight is 0 and adds nothing).
#[inline(always)]
fn weighted_values_fused<'a>(
    p: &[Lanes],
    value: impl Fn(usize) -> &'a [f32; LANES],
) -> [[f32; LANES]; LANES] {
    let mut sums = [f32x8::ZERO; LANES];
    for (j, w) in p.iter().enumerate() {
        let v = f32x8::new(*value(j));
        let w = w.as_array();
        for l in 0..LANES {
            sums[l] = fma8(f32x8::splat(w[l]), v, sums[l]);
        }
    }
    sums.map(|s| s.to_array())
}

/// The cross-attention's weighted values as torch's cached path sums them: the static keys'
/// rounded products added in order (`att[1:] @ v_static`), then the time key's rounded
/// product added to that (`att[:1] * v_time + ...`).
#[inline(always)]
fn weighted_values_cross<'a>(
    p: &[Lanes],
    value: impl Fn(usize) -> &'a [f32; LANES],
) -> [[f32; LANES]; LANES] {
    let mut sums = [f32x8::ZERO; LANES];
    for (j, w) in p.iter().enumerate().skip(1) {
        let v = f32x8::new(*value(j));
        let w = w.as_array();
        for l in 0..LANES {
            let t = f32x8::splat(w[l]) * v;
            sums[l] = if j == 1 { t } else { sums[l] + t };
        }
    }
    let v = f32x8::new(*value(0));
    let w = p[0].as_array();
    for l in 0..LANES {
        sums[l] = f32x8::splat(w[l]) * v + sums[l];
    }
    sums.map(|s| s.to_array())
}

/// A key's score for [`LANES`] queries (`q`: one head's features, transposed) as torch's
/// `baddbmm` of the self-attention sums it: rounded products into four partial sums (feature
/// `f` into `f % 4`, in order), then `(s0 + s2) + (s1 + s3)`.
#[inline(always)]
fn score_by_four(q: &[Lanes], k: &[f32]) -> Lanes {
    partial_sums::<4>(q, k, |p| (p[0] + p[2]) + (p[1] + p[3]))
}

/// The time key's score (`(q * k_time).sum(-1)`): rounded products into eight partial sums
/// (feature `f` into `f % 8`, in order), then those added in order.
#[inline(always)]
fn score_by_eight(q: &[Lanes], k: &[f32]) -> Lanes {
    partial_sums::<8>(q, k, |p| p[1..].iter().fold(p[0], |s, v| s + *v))
}

/// The rounded products `q[f] k[f]` summed into `N` partial sums (feature `f` into `f % N`, in
/// order; a sum no feature reaches stays 0), combined by `total`.
#[inline(always)]
fn partial_sums<const N: usize>(
    q: &[Lanes],
    k: &[f32],
    total: impl Fn(&[Lanes; N]) -> Lanes,
) -> Lanes {
    let term = |f: usize| q[f] * Lanes::splat(k[f]);
    let first = N.min(q.len());
    let mut p = [Lanes::ZERO; N];
    for (f, p) in p.iter_mut().enumerate().take(first) {
        *p = term(f);
    }
    let (qs, ks) = (q[first..].chunks_exact(N), k[first..].chunks_exact(N));
    let whole = first + qs.len() * N;
    for (qc, kc) in qs.zip(ks) {
        for i in 0..N {
            p[i] += qc[i] * Lanes::splat(kc[i]);
        }
    }
    for f in whole..q.len() {
        p[f % N] += term(f);
    }
    total(&p)
}

/// A static key's score (`q @ k_static^T`): rounded products added in feature order.
#[inline(always)]
fn score_in_order(q: &[Lanes], k: &[f32]) -> Lanes {
    let first = q[0] * Lanes::splat(k[0]);
    q[1..]
        .iter()
        .zip(&k[1..])
        .fold(first, |s, (q, &k)| s + *q * Lanes::splat(k))
}

/// The softmax over keys (rows of `s`) of each query lane, queries numbered from
/// `first_query`; key `j` is masked (weight 0) for query `i < j` when `causal`.
#[inline(always)]
fn softmax(s: &mut [Lanes], first_query: usize, causal: bool) {
    // Each lane's query index; key `j` is visible to the lanes whose index is at least `j`.
    let query = Lanes::new(std::array::from_fn(|l| (first_query + l) as f32));
    let visible = |j: usize| {
        if causal {
            query.simd_ge(Lanes::splat(j as f32))
        } else {
            query.simd_ge(Lanes::ZERO)
        }
    };
    let mut max = s[0];
    for (j, row) in s.iter().enumerate().skip(1) {
        max = visible(j).select(max.max(*row), max);
    }
    let mut sum = Lanes::ZERO;
    for (j, row) in s.iter_mut().enumerate() {
        let e = sleef::exp8(*row - max);
        *row = visible(j).select(e, Lanes::ZERO);
        sum += *row;
    }
    for row in s.iter_mut() {
        *row /= sum;
    }
}

/// Causal self-attention of every candidate: `qkv` `[tokens, 3 d]` (query, key, value per
/// token) into `y` `[tokens, d]`.
pub fn self_attention(qkv: &[f32], y: &mut [f32], shape: Shape, b: &mut Buffers) {
    let (d, t) = (shape.dim, shape.tokens);
    b.fit(shape, t);
    let scale = shape.scale();
    for (qkv, y) in qkv.chunks_exact(t * 3 * d).zip(y.chunks_exact_mut(t * d)) {
        transpose_queries(qkv, 3 * d, shape, scale, &mut b.queries);
        let row = |j: usize| &qkv[j * 3 * d..][..3 * d];
        attend(|j| &row(j)[d..], |j| &row(j)[2 * d..], t, true, shape, b, y);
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
    let (d, t, m) = (shape.dim, shape.tokens, memory_rows);
    b.fit(shape, m + 1);
    let scale = shape.scale();
    for (cand, (q, y)) in q
        .chunks_exact(t * d)
        .zip(y.chunks_exact_mut(t * d))
        .enumerate()
    {
        transpose_queries(q, d, shape, scale, &mut b.queries);
        let keys = &memory.0[cand * m * d..][..m * d];
        let values = &memory.1[cand * m * d..][..m * d];
        attend(
            |j| {
                if j == 0 {
                    time.0
                } else {
                    &keys[(j - 1) * d..][..d]
                }
            },
            |j| {
                if j == 0 {
                    time.1
                } else {
                    &values[(j - 1) * d..][..d]
                }
            },
            m + 1,
            false,
            shape,
            b,
            y,
        );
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
        // 3 tokens: one short key block; 11: two query groups, a block of 8 keys and one of 3.
        for t in [3, 11] {
            self_attention_case(t);
        }
    }

    fn self_attention_case(t: usize) {
        let shape = Shape {
            dim: 8,
            heads: 2,
            tokens: t,
        };
        let d = 8;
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
