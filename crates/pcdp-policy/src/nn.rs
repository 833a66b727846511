//! The layers the networks are made of, over row-major `[rows, dim]` matrices: linear maps
//! (weights packed once, [`crate::kernel`]), layer norm, the two-layer MLP and a softmax over a
//! few keys (the elementwise functions are in [`crate::math`] and [`crate::sleef`]). Each
//! computes what its torch module computes, in float32, rounding as torch's CPU kernel does.

use ndarray::{Array1, Array2, ArrayView2};
use wide::f32x8;

use crate::kernel::{Activation, Epilogue, Packed};
use crate::moments;
use crate::sleef;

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

    /// One row `x` `[in]` -> `[out]`, summed as torch sums a product of one row.
    pub fn forward_row(&self, x: &[f32], epilogue: Epilogue) -> Vec<f32> {
        let mut y = vec![0.0f32; self.out_dim()];
        self.packed.apply_one_row(x, &mut y, epilogue);
        y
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

    /// The rows of `x` (row-major, [`Self::weight`]'s width) normalised into `y`, as torch's
    /// CPU kernel computes them: each row's mean and variance by ATen's `RowwiseMoments`
    /// ([`moments`]), then `(x - mean) * rstd * weight + bias` with the last two steps in one
    /// multiply-add. A row's result does not depend on the rows beside it.
    pub fn forward_into(&self, x: &[f32], y: &mut [f32]) {
        let dim = self.weight.len();
        let (w, b) = (
            self.weight.as_slice().expect("vector"),
            self.bias.as_slice().expect("vector"),
        );
        for (xg, yg) in x.chunks(8 * dim).zip(y.chunks_mut(8 * dim)) {
            let (mean, var) = moments::rows8(xg, dim);
            let rstd = f32x8::ONE / (var + f32x8::splat(Self::EPS)).sqrt();
            let (mean, rstd) = (mean.to_array(), rstd.to_array());
            let rows = xg.chunks_exact(dim).zip(yg.chunks_exact_mut(dim));
            for (r, (x, y)) in rows.enumerate() {
                let (m, s) = (mean[r], rstd[r]);
                for ((y, &x), (&w, &b)) in y.iter_mut().zip(x).zip(w.iter().zip(b)) {
                    *y = ((x - m) * s).mul_add(w, b);
                }
            }
        }
    }
}

/// Softmax of `scores` in place (entries of `-inf` get 0), as torch's last-dimension softmax
/// (`_vec_softmax_lastdim`) rounds: SLEEF's exp over 8-lane vectors, the sum in 8 lanes
/// (element `j` into lane `j % 8`) added as a tree, then each element times the sum's
/// reciprocal.
pub fn softmax(scores: &mut [f32]) {
    let max = scores.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut lanes = f32x8::ZERO;
    for c in scores.chunks_mut(LANES) {
        let mut v = [f32::NEG_INFINITY; LANES];
        v[..c.len()].copy_from_slice(c);
        let e = sleef::exp8(f32x8::new(v) - f32x8::splat(max)).to_array();
        c.copy_from_slice(&e[..c.len()]);
        lanes += f32x8::new(e);
    }
    let l = lanes.to_array();
    let total = ((l[0] + l[4]) + (l[2] + l[6])) + ((l[1] + l[5]) + (l[3] + l[7]));
    let rec = 1.0 / total;
    for v in scores.iter_mut() {
        *v *= rec;
    }
}

/// The elements of a matrix in standard (row-major) layout.
#[inline]
pub fn flat(x: &Array2<f32>) -> &[f32] {
    x.as_slice().expect("standard layout")
}

/// Lanes of the softmax's sum.
const LANES: usize = 8;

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

    /// One row `x` `[in]` -> `[out]`, each layer summed as torch sums a product of one row.
    pub fn forward_row(&self, x: &[f32]) -> Vec<f32> {
        let h = self
            .first
            .forward_row(x, Epilogue::Activate(self.activation));
        self.second.forward_row(&h, Epilogue::Store)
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
        // Fewer rows than a group of eight; two groups and three more; whole lanes of 64; rows
        // of several Welford chunks (over 128 features) and a scalar tail.
        for (rows, dim) in [(7, 20), (19, 20), (17, 64), (5, 300)] {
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
