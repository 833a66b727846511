//! The layers the networks are made of, over row-major `[rows, dim]` matrices: linear maps
//! (matrixmultiply's GEMM through ndarray), layer norm, GELU, Mish and a softmax over a few keys.
//! Each computes what its torch module computes, in float32.

use ndarray::linalg::general_mat_mul;
use ndarray::{Array1, Array2, ArrayView2, Axis, Slice};

/// `torch.nn.Linear`: `y = x Wᵀ + b`, `W` `[out, in]` as torch stores it, kept transposed
/// (`[in, out]`, contiguous) so the GEMM reads its rows in order.
#[derive(Clone, Debug)]
pub struct Linear {
    weight_t: Array2<f32>,
    /// `[out]`, if the layer has a bias.
    pub bias: Option<Array1<f32>>,
}

impl Linear {
    /// The layer of torch's `weight` `[out, in]` and `bias` `[out]`.
    pub fn new(weight: Array2<f32>, bias: Option<Array1<f32>>) -> Self {
        Self {
            weight_t: weight.t().as_standard_layout().into_owned(),
            bias,
        }
    }

    /// Output features.
    pub fn out_dim(&self) -> usize {
        self.weight_t.ncols()
    }

    /// `x` `[rows, in]` -> `[rows, out]`.
    pub fn forward(&self, x: ArrayView2<'_, f32>) -> Array2<f32> {
        let mut y = Array2::<f32>::zeros((x.nrows(), self.out_dim()));
        let beta = match &self.bias {
            Some(b) => {
                let b = b.as_slice().expect("vector");
                for row in y
                    .as_slice_mut()
                    .expect("standard layout")
                    .chunks_exact_mut(b.len())
                {
                    row.copy_from_slice(b);
                }
                1.0
            }
            None => 0.0,
        };
        general_mat_mul(1.0, &x, &self.weight_t, beta, &mut y);
        y
    }

    /// Output features `from..to` only (a slice of a packed in-projection).
    pub fn rows(&self, from: usize, to: usize) -> Linear {
        Linear {
            weight_t: self
                .weight_t
                .slice_axis(Axis(1), Slice::from(from..to))
                .as_standard_layout()
                .into_owned(),
            bias: (self.bias.as_ref())
                .map(|b| b.slice_axis(Axis(0), Slice::from(from..to)).to_owned()),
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
        let mut y = x.as_standard_layout().into_owned();
        let dim = x.ncols();
        let d = dim as f32;
        let (w, b) = (
            self.weight.as_slice().expect("vector"),
            self.bias.as_slice().expect("vector"),
        );
        for row in y
            .as_slice_mut()
            .expect("standard layout")
            .chunks_exact_mut(dim)
        {
            let mean = sum(row) / d;
            for v in row.iter_mut() {
                *v -= mean;
            }
            let var = dot(row, row) / d;
            let inv = 1.0 / (var + Self::EPS).sqrt();
            for ((v, w), b) in row.iter_mut().zip(w).zip(b) {
                *v = *v * inv * w + b;
            }
        }
        y
    }
}

/// The exact (erf) GELU of `torch.nn.GELU()`, in place.
pub fn gelu(x: &mut Array2<f32>) {
    for v in x.as_slice_mut().expect("standard layout") {
        *v = 0.5 * *v * (1.0 + erf(*v * std::f32::consts::FRAC_1_SQRT_2));
    }
}

/// `erf(x)` in float32 by Eigen's rational approximation (`generic_fast_erf_float`, within a
/// few ULP of the correctly rounded value): branch-free, so the GELU loop vectorises.
pub fn erf(x: f32) -> f32 {
    const ALPHA: [f32; 7] = [
        -2.726_142_3e-10,
        2.770_681_4e-8,
        -2.101_024e-6,
        -5.692_506_4e-5,
        -7.349_906_3e-4,
        -2.954_6e-3,
        -1.609_603_3e-2,
    ];
    const BETA: [f32; 5] = [
        -1.456_607_2e-5,
        -2.133_740_6e-4,
        -1.682_827e-3,
        -7.373_329e-3,
        -1.426_474e-2,
    ];
    let x = x.clamp(-4.0, 4.0);
    let x2 = x * x;
    let p = ALPHA.iter().fold(0.0f32, |acc, &a| acc * x2 + a) * x;
    let q = BETA.iter().fold(0.0f32, |acc, &b| acc * x2 + b);
    // erf rounds to +-1 in float32 beyond 3.92 (1 - 1.2e-8); the ratio does not quite.
    if x.abs() >= 3.92 { x.signum() } else { p / q }
}

/// `torch.nn.Mish`: `x tanh(softplus(x))` (softplus linear above 20, as torch's), in place.
pub fn mish(x: &mut Array2<f32>) {
    // tanh(ln(1 + e^v)) = (e^2v + 2 e^v) / (e^2v + 2 e^v + 2): one exponential.
    x.mapv_inplace(|v| {
        if v > 20.0 {
            return v;
        }
        let e = v.exp();
        let n = e * (e + 2.0);
        v * n / (n + 2.0)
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

/// The dot product of two equal-length slices, in [`LANES`] accumulators.
#[inline]
pub fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; LANES];
    let (ca, cb) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
    let tail: f32 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for ((s, x), y) in acc.iter_mut().zip(x).zip(y) {
            *s += x * y;
        }
    }
    acc.iter().sum::<f32>() + tail
}

/// `y += alpha x`.
#[inline]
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
    fn erf_is_within_float_precision_of_libm() {
        let worst = (-6000..=6000)
            .map(|i| i as f32 / 1000.0)
            .map(|x| (erf(x) - libm::erff(x)).abs())
            .fold(0.0f32, f32::max);
        assert!(worst < 5e-7, "{worst}");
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
