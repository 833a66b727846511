//! The layers the networks are made of, over row-major `[rows, dim]` matrices: linear maps
//! (weights packed once, [`crate::kernel`]), layer norm, the two-layer MLP and a softmax over a
//! few keys (the elementwise functions are in [`crate::math`]). Each computes what its torch
//! module computes, in float32.

use ndarray::{Array1, Array2, ArrayView2};
use wide::{bytemuck::cast, f32x8};

use crate::kernel::{Activation, Epilogue, Packed};
use crate::math::exp;

/// `torch.nn.Linear`: `y = x Wᵀ + b`, `W` `[out, in]` as torch stores it, packed for
/// [`crate::kernel`].
#[derive(Clone, Debug)]
pub struct Linear {
    packed: Packed,
}

impl Linear {
    /// The layer of torch's `weight` `[out, in]` and `bias` `[out]`.
    pub fn new(weight: Array2<f32>, bias: Option<Array1<f32>>) -> Self {
        let bias = bias.map(|b| b.to_vec());
        Self {
            packed: Packed::new(weight.view(), bias.as_deref()),
        }
    }

    /// Input features.
    pub fn in_dim(&self) -> usize {
        self.packed.inp()
    }

    /// Output features.
    pub fn out_dim(&self) -> usize {
        self.packed.out()
    }

    /// `x` `[rows, in]` -> `[rows, out]`.
    pub fn forward(&self, x: ArrayView2<'_, f32>) -> Array2<f32> {
        self.forward_with(x, Epilogue::Store)
    }

    /// `x` `[rows, in]` -> `[rows, out]`, with `epilogue` applied (not [`Epilogue::Add`]).
    fn forward_with(&self, x: ArrayView2<'_, f32>, epilogue: Epilogue) -> Array2<f32> {
        let x = x.as_standard_layout();
        let rows = x.nrows();
        let mut y = vec![0.0f32; rows * self.out_dim()];
        let xs = x.as_slice().expect("standard layout");
        self.packed.apply(xs, rows, &mut y, epilogue);
        Array2::from_shape_vec((rows, self.out_dim()), y).expect("output shape")
    }

    /// `x` (`rows x in`, row-major) into `y` (`rows x out`) with `epilogue`.
    pub fn apply(&self, x: &[f32], rows: usize, y: &mut [f32], epilogue: Epilogue) {
        self.packed.apply(x, rows, y, epilogue);
    }
}

/// `torch.nn.LayerNorm` over the last dimension (eps 1e-5, elementwise affine).
#[derive(Clone, Debug)]
pub struct LayerNorm {
    /// `[dim]`.
    pub weight: Array1<f32>,
    /// `[dim]`.
    pub bias: Array1<f32>,
}

impl LayerNorm {
    const EPS: f32 = 1e-5;

    /// `x` `[rows, dim]` normalised per row.
    pub fn forward(&self, x: ArrayView2<'_, f32>) -> Array2<f32> {
        let x = x.as_standard_layout();
        let mut y = Array2::<f32>::zeros(x.dim());
        let ys = y.as_slice_mut().expect("standard layout");
        self.forward_into(x.as_slice().expect("standard layout"), ys);
        y
    }

    /// The rows of `x` (row-major, [`Self::weight`]'s width) normalised into `y`. A row's sum
    /// is taken in [`LANES`] partial sums (feature `k` into lane `k % LANES`, in order), then
    /// the lanes pairwise ([`lane_total`]); [`LANES`] rows at a time, their lanes are added as
    /// vectors across the rows (the same additions), so a row's result does not depend on the
    /// rows beside it.
    pub fn forward_into(&self, x: &[f32], y: &mut [f32]) {
        // The shipped widths by constant, so their loops are unrolled.
        match self.weight.len() {
            32 => self.rows_into(32, x, y),
            64 => self.rows_into(64, x, y),
            128 => self.rows_into(128, x, y),
            dim => self.rows_into(dim, x, y),
        }
    }

    #[inline(always)]
    fn rows_into(&self, dim: usize, x: &[f32], y: &mut [f32]) {
        let (w, b) = (
            self.weight.as_slice().expect("vector"),
            self.bias.as_slice().expect("vector"),
        );
        let n = dim as f32;
        // Groups of LANES rows as vectors where the width is whole vectors, the rest row by row.
        let whole = if dim.is_multiple_of(LANES) {
            x.len() / (LANES * dim) * LANES * dim
        } else {
            0
        };
        let ((xg, xr), (yg, yr)) = (x.split_at(whole), y.split_at_mut(whole));
        for (x, y) in xg
            .chunks_exact(LANES * dim)
            .zip(yg.chunks_exact_mut(LANES * dim))
        {
            self.group_into(dim, x, y);
        }
        for (x, y) in xr.chunks_exact(dim).zip(yr.chunks_exact_mut(dim)) {
            let mean = lane_total(lane_sums(x, |v| v)) / n;
            for (y, x) in y.iter_mut().zip(x) {
                *y = x - mean;
            }
            let var = lane_total(lane_sums(y, |v| v * v)) / n;
            let inv = 1.0 / (var + Self::EPS).sqrt();
            for ((v, w), b) in y.iter_mut().zip(w).zip(b) {
                *v = *v * inv * w + b;
            }
        }
    }

    /// [`LANES`] rows of width `dim` (whole vectors) normalised into `y`: each statistic of
    /// the rows at once, [`rows_into`](Self::rows_into)'s additions in 8-lane vectors.
    #[inline(always)]
    fn group_into(&self, dim: usize, x: &[f32], y: &mut [f32]) {
        let load = |c: &[f32]| f32x8::new(c.try_into().expect("eight lanes"));
        let (w, b) = (
            self.weight.as_slice().expect("vector"),
            self.bias.as_slice().expect("vector"),
        );
        let n = f32x8::splat(dim as f32);
        fn row(a: &[f32], dim: usize, r: usize) -> std::slice::ChunksExact<'_, f32> {
            a[r * dim..][..dim].chunks_exact(LANES)
        }
        let sums =
            std::array::from_fn(|r| row(x, dim, r).fold(f32x8::ZERO, |acc, c| acc + load(c)));
        let mean = (lane_totals_of(sums) / n).to_array();
        for (r, mean) in mean.into_iter().enumerate() {
            let (xs, ys) = (row(x, dim, r), y[r * dim..][..dim].chunks_exact_mut(LANES));
            for (y, x) in ys.zip(xs) {
                y.copy_from_slice(&(load(x) - f32x8::splat(mean)).to_array());
            }
        }
        let squares = std::array::from_fn(|r| {
            row(y, dim, r).fold(f32x8::ZERO, |acc, c| {
                let v = load(c);
                acc + v * v
            })
        });
        let var = lane_totals_of(squares) / n;
        let inv = (f32x8::ONE / (var + f32x8::splat(Self::EPS)).sqrt()).to_array();
        for (r, inv) in inv.into_iter().enumerate() {
            let ys = y[r * dim..][..dim].chunks_exact_mut(LANES);
            for ((y, w), b) in ys.zip(w.chunks_exact(LANES)).zip(b.chunks_exact(LANES)) {
                let v = load(y) * f32x8::splat(inv) * load(w) + load(b);
                y.copy_from_slice(&v.to_array());
            }
        }
    }
}

/// `f` of `a`'s elements summed into [`LANES`] lanes: element `k` into lane `k % LANES`, in
/// order.
#[inline(always)]
fn lane_sums(a: &[f32], f: impl Fn(f32) -> f32) -> [f32; LANES] {
    let mut acc = [0.0f32; LANES];
    let chunks = a.chunks_exact(LANES);
    let tail = chunks.remainder();
    for c in chunks {
        for (s, &v) in acc.iter_mut().zip(c) {
            *s += f(v);
        }
    }
    for (s, &v) in acc.iter_mut().zip(tail) {
        *s += f(v);
    }
    acc
}

/// The lanes of `l` added pairwise: `((l0 + l4) + (l2 + l6)) + ((l1 + l5) + (l3 + l7))`.
#[inline(always)]
fn lane_total(l: [f32; LANES]) -> f32 {
    ((l[0] + l[4]) + (l[2] + l[6])) + ((l[1] + l[5]) + (l[3] + l[7]))
}

/// [`lane_total`] of each of [`LANES`] rows' lanes, the rows in the lanes of the result: the
/// same additions, as vectors (the lanes transposed first).
#[inline(always)]
fn lane_totals_of(rows: [f32x8; LANES]) -> f32x8 {
    let t: [f32x8; LANES] = cast(crate::math::transpose8(cast(rows)));
    ((t[0] + t[4]) + (t[2] + t[6])) + ((t[1] + t[5]) + (t[3] + t[7]))
}

/// Softmax of `scores` in place (entries of `-inf` get 0). The exponentials are taken in one
/// loop and summed in [`LANES`] accumulators in another, so both vectorise.
pub fn softmax(scores: &mut [f32]) {
    let max = scores.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    for v in scores.iter_mut() {
        *v = if *v == f32::NEG_INFINITY {
            0.0
        } else {
            exp(*v - max)
        };
    }
    let total = sum(scores);
    for v in scores.iter_mut() {
        *v /= total;
    }
}

/// The elements of a matrix in standard (row-major) layout.
#[inline]
pub fn flat(x: &Array2<f32>) -> &[f32] {
    x.as_slice().expect("standard layout")
}

/// Lanes of the sums below: independent accumulators, so the loops vectorise and do not wait
/// on one add after another.
const LANES: usize = 8;

/// The sum of `a`, in [`LANES`] accumulators.
#[inline]
pub fn sum(a: &[f32]) -> f32 {
    let mut acc = [0.0f32; LANES];
    let mut chunks = a.chunks_exact(LANES);
    for c in &mut chunks {
        for (s, v) in acc.iter_mut().zip(c) {
            *s += v;
        }
    }
    acc.iter().sum::<f32>() + chunks.remainder().iter().sum::<f32>()
}

/// A two-layer MLP with an activation between (`nn.Sequential(Linear, act, Linear)`).
#[derive(Clone, Debug)]
pub struct Mlp {
    /// The first layer.
    pub first: Linear,
    /// The second layer.
    pub second: Linear,
    /// The activation between them.
    pub activation: Activation,
}

impl Mlp {
    /// `x` `[rows, in]` -> `[rows, out]`.
    pub fn forward(&self, x: ArrayView2<'_, f32>) -> Array2<f32> {
        let h = self
            .first
            .forward_with(x, Epilogue::Activate(self.activation));
        self.second.forward(h.view())
    }

    /// `y += mlp(x)` over row-major slices, `hidden` the first layer's output (`rows x hidden`).
    pub fn add_into(&self, x: &[f32], rows: usize, hidden: &mut [f32], y: &mut [f32]) {
        let act = Epilogue::Activate(self.activation);
        self.first.apply(x, rows, hidden, act);
        self.second.apply(hidden, rows, y, Epilogue::Add);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    #[test]
    fn linear_is_x_times_w_transposed_plus_bias() {
        let l = Linear::new(
            array![[1.0, 2.0], [0.0, -1.0], [3.0, 0.5]],
            Some(array![0.5, 0.0, -1.0]),
        );
        let y = l.forward(array![[1.0, 1.0], [2.0, -2.0]].view());
        assert_eq!(y, array![[3.5, -1.0, 2.5], [-1.5, 2.0, 4.0]]);
    }

    #[test]
    fn layer_norm_centres_and_scales_each_row() {
        let n = LayerNorm {
            weight: array![1.0, 1.0],
            bias: array![0.0, 1.0],
        };
        let y = n.forward(array![[1.0, 3.0]].view());
        assert!((y[[0, 0]] + 1.0).abs() < 1e-4 && (y[[0, 1]] - 2.0).abs() < 1e-4);
    }

    #[test]
    fn a_row_normalises_alike_beside_others_and_alone() {
        // Fewer rows than a group of eight; two groups and three more; whole lanes of 64.
        for (rows, dim) in [(7, 20), (19, 20), (17, 64)] {
            let n = LayerNorm {
                weight: Array1::from_iter((0..dim).map(|i| 1.0 + i as f32 * 0.1)),
                bias: Array1::from_iter((0..dim).map(|i| i as f32 * -0.05)),
            };
            let x: Vec<f32> = (0..rows * dim)
                .map(|i| ((i * 37) % 23) as f32 * 0.3 - 2.0)
                .collect();
            let mut all = vec![0.0; x.len()];
            n.forward_into(&x, &mut all);
            for (row, want) in x.chunks_exact(dim).zip(all.chunks_exact(dim)) {
                let mut one = vec![0.0; dim];
                n.forward_into(row, &mut one);
                assert_eq!(one, want, "{rows} x {dim}");
                let mean = row.iter().map(|&v| v as f64).sum::<f64>() / dim as f64;
                let var = row.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / dim as f64;
                for (k, (&v, &got)) in row.iter().zip(&one).enumerate() {
                    let z = (v as f64 - mean) / (var + 1e-5).sqrt();
                    let want = z * n.weight[k] as f64 + n.bias[k] as f64;
                    assert!(
                        (got as f64 - want).abs() < 1e-5,
                        "{rows} x {dim}: {got} {want}"
                    );
                }
            }
        }
    }

    #[test]
    fn softmax_gives_masked_keys_no_weight() {
        let mut p = [0.0f32, f32::NEG_INFINITY, 0.0];
        softmax(&mut p);
        assert_eq!(p, [0.5, 0.0, 0.5]);
    }
}
