//! The layers the networks are made of, over row-major `[rows, dim]` matrices: linear maps
//! (matrixmultiply's GEMM through ndarray), layer norm, GELU, Mish and a softmax over a few keys.
//! Each computes what its torch module computes, in float32.

use ndarray::linalg::general_mat_mul;
use ndarray::{Array1, Array2, ArrayView2, Axis, Slice};

/// `torch.nn.Linear`: `y = x Wᵀ + b`, `W` `[out, in]`.
#[derive(Clone, Debug)]
pub struct Linear {
    /// `[out, in]`, as torch stores it.
    pub weight: Array2<f32>,
    /// `[out]`, if the layer has a bias.
    pub bias: Option<Array1<f32>>,
}

impl Linear {
    /// Output features.
    pub fn out_dim(&self) -> usize {
        self.weight.nrows()
    }

    /// `x` `[rows, in]` -> `[rows, out]`.
    pub fn forward(&self, x: ArrayView2<'_, f32>) -> Array2<f32> {
        let mut y = Array2::<f32>::zeros((x.nrows(), self.out_dim()));
        general_mat_mul(1.0, &x, &self.weight.t(), 0.0, &mut y);
        if let Some(b) = &self.bias {
            y += b;
        }
        y
    }

    /// Rows `range` of the output features only (a slice of a packed in-projection).
    pub fn rows(&self, from: usize, to: usize) -> Linear {
        Linear {
            weight: self.weight.slice_axis(Axis(0), Slice::from(from..to)).to_owned(),
            bias: (self.bias.as_ref()).map(|b| b.slice_axis(Axis(0), Slice::from(from..to)).to_owned()),
        }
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
        let mut y = x.to_owned();
        let d = x.ncols() as f32;
        for mut row in y.axis_iter_mut(Axis(0)) {
            let mean = row.sum() / d;
            let var = row.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / d;
            let inv = 1.0 / (var + Self::EPS).sqrt();
            for ((v, w), b) in row.iter_mut().zip(&self.weight).zip(&self.bias) {
                *v = (*v - mean) * inv * w + b;
            }
        }
        y
    }
}

/// The exact (erf) GELU of `torch.nn.GELU()`, in place.
pub fn gelu(x: &mut Array2<f32>) {
    x.mapv_inplace(|v| 0.5 * v * (1.0 + libm::erff(v * std::f32::consts::FRAC_1_SQRT_2)));
}

/// `torch.nn.Mish`: `x tanh(softplus(x))` (softplus linear above 20, as torch's), in place.
pub fn mish(x: &mut Array2<f32>) {
    x.mapv_inplace(|v| {
        let softplus = if v > 20.0 { v } else { v.exp().ln_1p() };
        v * softplus.tanh()
    });
}

/// Softmax of `scores` in place (entries of `-inf` get 0).
pub fn softmax(scores: &mut [f32]) {
    let max = scores.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut sum = 0.0;
    for v in scores.iter_mut() {
        *v = (*v - max).exp();
        sum += *v;
    }
    for v in scores.iter_mut() {
        *v /= sum;
    }
}

/// The elements of a matrix in standard (row-major) layout.
pub fn flat(x: &Array2<f32>) -> &[f32] {
    x.as_slice().expect("standard layout")
}

/// The dot product of two equal-length slices.
pub fn dot(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `y += alpha x`.
pub fn axpy(alpha: f32, x: &[f32], y: &mut [f32]) {
    for (yv, xv) in y.iter_mut().zip(x) {
        *yv += alpha * xv;
    }
}

/// A two-layer MLP with an activation between (`nn.Sequential(Linear, act, Linear)`).
#[derive(Clone, Debug)]
pub struct Mlp {
    /// The first layer.
    pub first: Linear,
    /// The second layer.
    pub second: Linear,
    /// The activation between them.
    pub activation: fn(&mut Array2<f32>),
}

impl Mlp {
    /// `x` `[rows, in]` -> `[rows, out]`.
    pub fn forward(&self, x: ArrayView2<'_, f32>) -> Array2<f32> {
        let mut h = self.first.forward(x);
        (self.activation)(&mut h);
        self.second.forward(h.view())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    #[test]
    fn linear_is_x_times_w_transposed_plus_bias() {
        let l = Linear {
            weight: array![[1.0, 2.0], [0.0, -1.0], [3.0, 0.5]],
            bias: Some(array![0.5, 0.0, -1.0]),
        };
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
    fn activations_match_their_definitions() {
        let mut x = array![[-1.0f32, 0.0, 2.0, 30.0]];
        gelu(&mut x);
        assert!((x[[0, 0]] + 0.158_655_3).abs() < 1e-6 && x[[0, 1]] == 0.0);
        assert!((x[[0, 2]] - 1.954_5).abs() < 1e-3 && x[[0, 3]] == 30.0);
        let mut m = array![[1.0f32, -2.0, 25.0]];
        mish(&mut m);
        assert!((m[[0, 0]] - 0.865_098).abs() < 1e-5);
        assert!((m[[0, 1]] + 0.252_501).abs() < 1e-5 && m[[0, 2]] == 25.0);
        let mut p = [0.0f32, f32::NEG_INFINITY, 0.0];
        softmax(&mut p);
        assert_eq!(p, [0.5, 0.0, 0.5]);
    }
}
