//! The matrix product of a linear layer, `y = x Wᵀ + b`, for the small shapes of the shipped
//! networks (32 to 256 features, a few hundred rows).
//!
//! General GEMM libraries pack both operands on every call, which costs as much as the product
//! itself at these sizes. Here the weights are packed once, when the model is read, into panels
//! of [`PANEL`] output features (`[in, PANEL]` each, contiguous), and the rows of `x` are read in
//! place: a block of `R` rows times one panel is `R x PANEL` accumulators held in registers, one
//! fused multiply-add per weight and row. The loops are plain safe Rust that the compiler turns
//! into AVX2/FMA code (x86-64-v3, `.cargo/config.toml`), and on a CPU with AVX-512 into 16-lane
//! code over two panels at a time (`avx512`, the same sums: the same bits).
//!
//! Every output sums its products as torch's `addmm` (MKL `sgemm`, torch 2.16, this project's
//! CPUs) does, whatever block its row falls in, so results do not depend on how rows are split
//! into blocks or threads: from 12 outputs, `x_i0 w_0j, x_i1 w_1j, ...` added in order with one
//! rounding each (`mul_add`), in runs of 128 from zero added in turn to the bias past 192 inputs;
//! up to 11 outputs, and for a product of one row ([`Packed::apply_one_row`]), MKL's dot product
//! (`single_row`). An epilogue
//! (Mish or residual add) is applied to the accumulators before they are stored, so no pass
//! over the output is made after the product; the GELU, oneDNN's longer sequence, is a pass
//! over the stored product of a layer of 12 or more outputs instead (`math::gelu_slice`: it
//! spilled the block's registers in the epilogue, and cost more). The loops are built once per
//! epilogue, and the accumulators, bias and residual are added as 8-lane vectors (`wide`), so a
//! block's end stays in registers (the compiler had added the bias lane by lane through the
//! stack).

use ndarray::ArrayView2;
use wide::{bytemuck::cast, f32x8};

use crate::math::{Row, fma8, gelu_rows, gelu_slice};
use crate::sleef::mish8;

#[cfg(target_arch = "x86_64")]
mod avx512;
mod peak;

pub use peak::fma_peak_gflops;

/// Output features per packed panel: two 8-lane vectors.
pub const PANEL: usize = 16;

/// Where a block's outputs go: columns `c0..c0 + width` of each of its rows of `y`, whose rows
/// are `out` wide.
#[derive(Clone, Copy)]
struct Window {
    out: usize,
    c0: usize,
    width: usize,
}

impl Window {
    /// The columns of panels `p..p + n` of a layer of `out` outputs.
    fn panels(out: usize, p: usize, n: usize) -> Self {
        let c0 = p * PANEL;
        Self {
            out,
            c0,
            width: (n * PANEL).min(out - c0),
        }
    }

    /// Row `r`'s columns of `y`.
    #[inline(always)]
    fn row<'y>(&self, y: &'y mut [f32], r: usize) -> &'y mut [f32] {
        &mut y[r * self.out + self.c0..][..self.width]
    }
}

/// Rows of one register block.
const BLOCK_ROWS: usize = 6;

/// The most inputs summed in one run; longer rows are summed in runs of [`BLOCK`] inputs, each
/// from zero, added to the bias in turn, as torch's MKL `sgemm` sums them (measured for 256
/// inputs, the shipped feed-forward width).
const SINGLE_BLOCK_MAX: usize = 192;

/// The most outputs of a layer whose rows torch's MKL sums as dot products ([`single_row`]'s
/// order) whatever the number of rows (measured: 11 and fewer; from 12, as the register
/// blocks sum them). The denoiser's head (10 outputs) is one.
const DOT_MAX_OUT: usize = 11;

/// Inputs per run of a row longer than [`SINGLE_BLOCK_MAX`].
const BLOCK: usize = 128;

/// What happens to the accumulators `x Wᵀ + b` of an output before it is stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Epilogue {
    /// `y = x Wᵀ + b`.
    Store,
    /// `y = f(x Wᵀ + b)` with the layer's activation `f` applied elementwise.
    Activate(Activation),
    /// `y += x Wᵀ + b` (a residual connection).
    Add,
}

/// An elementwise activation applied in an [`Epilogue`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Activation {
    /// The exact (erf) GELU of `torch.nn.GELU()`.
    Gelu,
    /// `torch.nn.Mish`.
    Mish,
}

/// A linear layer's weights in [`PANEL`]-wide panels, and its bias padded to the panels.
#[derive(Clone, Debug)]
pub struct Packed {
    inp: usize,
    out: usize,
    /// Panel `p` is `data[p * inp * PANEL..][..inp * PANEL]`: row `k` of it holds
    /// `W[p * PANEL + c, k]` for `c` in `0..PANEL` (zero past `out`).
    data: Vec<f32>,
    /// `[panels * PANEL]`, zero past `out` (and everywhere for a layer without bias).
    bias: Vec<f32>,
}

impl Packed {
    /// Packs torch's `weight` `[out, in]` and `bias` `[out]`.
    pub fn new(weight: ArrayView2<'_, f32>, bias: Option<&[f32]>) -> Self {
        let (out, inp) = weight.dim();
        let panels = out.div_ceil(PANEL);
        let mut data = vec![0.0f32; panels * inp * PANEL];
        for ((j, k), &w) in weight.indexed_iter() {
            data[(j / PANEL) * inp * PANEL + k * PANEL + j % PANEL] = w;
        }
        let mut padded = vec![0.0f32; panels * PANEL];
        if let Some(b) = bias {
            padded[..out].copy_from_slice(b);
        }
        Self {
            inp,
            out,
            data,
            bias: padded,
        }
    }

    /// Input features.
    pub fn inp(&self) -> usize {
        self.inp
    }

    /// Output features.
    pub fn out(&self) -> usize {
        self.out
    }

    /// `x` (`rows x in`, row-major) through the layer into `y` (`rows x out`), with `epilogue`.
    ///
    /// # Panics
    /// If the slices are not `rows` rows of the layer's widths (a bug of the caller).
    pub fn apply(&self, x: &[f32], rows: usize, y: &mut [f32], epilogue: Epilogue) {
        assert!(
            x.len() == rows * self.inp && y.len() == rows * self.out,
            "shape"
        );
        // One copy of the loops per epilogue, so a block's end has no branch on it.
        match epilogue {
            Epilogue::Store => self.apply_as::<STORE>(x, rows, y),
            Epilogue::Add => self.apply_as::<ADD>(x, rows, y),
            Epilogue::Activate(Activation::Gelu) => self.apply_as::<GELU>(x, rows, y),
            Epilogue::Activate(Activation::Mish) => self.apply_as::<MISH>(x, rows, y),
        }
    }

    /// One row `x` through the layer into `y`, in the order torch sums a product of one row
    /// (its `gemv`, `single_row`), with `epilogue`. A row of a
    /// product of several rows goes through [`Self::apply`], summed otherwise.
    pub fn apply_one_row(&self, x: &[f32], y: &mut [f32], epilogue: Epilogue) {
        assert!(x.len() == self.inp && y.len() == self.out, "shape");
        let inp = self.inp;
        for (p, panel) in self.data.chunks_exact(inp * PANEL).enumerate() {
            let bias: &[f32; PANEL] = self.bias[p * PANEL..][..PANEL].try_into().expect("panel");
            let win = Window::panels(self.out, p, 1);
            match epilogue {
                Epilogue::Store => single_row::<STORE>(x, inp, panel, bias, y, win),
                Epilogue::Add => single_row::<ADD>(x, inp, panel, bias, y, win),
                Epilogue::Activate(Activation::Gelu) => {
                    single_row::<GELU>(x, inp, panel, bias, y, win)
                }
                Epilogue::Activate(Activation::Mish) => {
                    single_row::<MISH>(x, inp, panel, bias, y, win)
                }
            }
        }
    }

    fn apply_as<const E: u8>(&self, x: &[f32], rows: usize, y: &mut [f32]) {
        if E == GELU && self.out > DOT_MAX_OUT {
            // The GELU as a pass over the stored product ([`gelu_slice`]), on either path.
            self.apply_as::<STORE>(x, rows, y);
            return gelu_slice(y);
        }
        #[cfg(target_arch = "x86_64")]
        if let (true, Some(v4)) = (self.out > DOT_MAX_OUT && E != MISH, avx512::token()) {
            return self.apply_avx512::<E>(v4, x, rows, y);
        }
        self.apply_avx2::<E>(x, rows, y);
    }

    /// [`Self::apply`] in 8-lane vectors, the epilogue on the accumulators.
    fn apply_avx2<const E: u8>(&self, x: &[f32], rows: usize, y: &mut [f32]) {
        (0..self.bias.len() / PANEL).for_each(|p| self.panel_rows::<E>(p, x, rows, y));
    }

    /// Every row of `x` times panel `p`, in 8-lane vectors.
    fn panel_rows<const E: u8>(&self, p: usize, x: &[f32], rows: usize, y: &mut [f32]) {
        let (inp, out) = (self.inp, self.out);
        let panel = &self.data[p * inp * PANEL..][..inp * PANEL];
        let bias: &[f32; PANEL] = self.bias[p * PANEL..][..PANEL].try_into().expect("panel");
        let win = Window::panels(out, p, 1);
        if out <= DOT_MAX_OUT {
            // Few outputs: torch's MKL takes each row's products as a dot product.
            for (x, y) in x.chunks_exact(inp).zip(y.chunks_exact_mut(out)) {
                single_row::<E>(x, inp, panel, bias, y, win);
            }
            return;
        }
        for (r, n) in row_blocks(rows) {
            let (xs, ys) = (&x[r * inp..(r + n) * inp], &mut y[r * out..(r + n) * out]);
            by_rows!(n, block::<E>(xs, inp, panel, bias, ys, win));
        }
    }
}

/// `$block::<n, $e>(args)` for the block of `$n` rows (1 to [`BLOCK_ROWS`]): a row count
/// known at run time to the block function built for it.
macro_rules! by_rows {
    ($n:expr, $block:ident::<$e:ident>($($arg:expr),*)) => {
        match $n {
            6 => $block::<6, $e>($($arg),*),
            5 => $block::<5, $e>($($arg),*),
            4 => $block::<4, $e>($($arg),*),
            3 => $block::<3, $e>($($arg),*),
            2 => $block::<2, $e>($($arg),*),
            _ => $block::<1, $e>($($arg),*),
        }
    };
}
use by_rows;

/// The register blocks of `rows` rows, `(first row, rows)` each, as [`block_rows`] cuts them.
fn row_blocks(rows: usize) -> impl Iterator<Item = (usize, usize)> {
    let mut r = 0;
    std::iter::from_fn(move || {
        (r < rows).then(|| {
            let n = block_rows(rows - r);
            r += n;
            (r - n, n)
        })
    })
}

/// Rows of the next block when `left` rows are left: [`BLOCK_ROWS`], but for the last 7 to 9
/// rows, split in two (a block of 1 to 3 rows holds too few accumulators to keep both FMA units
/// busy, and the rows of a unit of 16 candidates, 128, would end in a block of 2).
fn block_rows(left: usize) -> usize {
    match left {
        7..=9 => left - left / 2,
        _ => BLOCK_ROWS.min(left),
    }
}

/// The epilogues as constants of [`block`].
const STORE: u8 = 0;
const ADD: u8 = 1;
const GELU: u8 = 2;
const MISH: u8 = 3;

/// `R` rows of `x` times one panel, into its window of those rows of `y`, with epilogue `E`.
#[inline(always)]
fn block<const R: usize, const E: u8>(
    x: &[f32],
    inp: usize,
    panel: &[f32],
    bias: &[f32; PANEL],
    y: &mut [f32],
    win: Window,
) {
    let rows: [&[f32]; R] = std::array::from_fn(|r| &x[r * inp..(r + 1) * inp]);
    let panel = &panel[..inp * PANEL];
    let bias: Row = cast(*bias);
    let mut acc = [bias; R];
    let block = if inp > SINGLE_BLOCK_MAX {
        BLOCK
    } else {
        inp.max(1)
    };
    for k0 in (0..inp).step_by(block) {
        let k1 = (k0 + block).min(inp);
        let xs: [&[f32]; R] = std::array::from_fn(|r| &rows[r][k0..k1]);
        let mut sums = [[f32x8::ZERO; 2]; R];
        for (k, w) in panel[k0 * PANEL..k1 * PANEL]
            .chunks_exact(PANEL)
            .enumerate()
        {
            let [w0, w1]: Row = cast(*<&[f32; PANEL]>::try_from(w).expect("panel row"));
            for r in 0..R {
                let a = f32x8::splat(xs[r][k]);
                sums[r] = [fma8(a, w0, sums[r][0]), fma8(a, w1, sums[r][1])];
            }
        }
        for (a, s) in acc.iter_mut().zip(sums) {
            *a = [a[0] + s[0], a[1] + s[1]];
        }
    }
    finish::<R, E>(acc, y, win);
}

/// A product of one row (torch's `gemv`, MKL's order): the inputs' rounded products into four
/// partial sums (input `k` into `k % 4`, in order), `(s0 + s2) + (s1 + s3)`, then the bias.
fn single_row<const E: u8>(
    x: &[f32],
    inp: usize,
    panel: &[f32],
    bias: &[f32; PANEL],
    y: &mut [f32],
    win: Window,
) {
    let add = |a: Row, b: Row| -> Row { [a[0] + b[0], a[1] + b[1]] };
    let term = |k: usize| -> Row {
        let w = &panel[k * PANEL..][..PANEL];
        let [w0, w1]: Row = cast(*<&[f32; PANEL]>::try_from(w).expect("panel row"));
        let a = f32x8::splat(x[k]);
        [a * w0, a * w1]
    };
    let mut part = [[f32x8::ZERO; 2]; 4];
    for (k, p) in part.iter_mut().enumerate().take(inp.min(4)) {
        *p = term(k);
    }
    // Four inputs at a time (constant partial sums, held in registers), then the rest.
    let whole = 4 + inp.saturating_sub(4) / 4 * 4;
    for k0 in (4..whole).step_by(4) {
        for (i, p) in part.iter_mut().enumerate() {
            *p = add(*p, term(k0 + i));
        }
    }
    for k in whole.max(4)..inp {
        part[k % 4] = add(part[k % 4], term(k));
    }
    let sum = add(add(part[0], part[2]), add(part[1], part[3]));
    finish::<1, E>([add(sum, cast(*bias))], y, win);
}

/// The epilogue `E` of `R` rows' accumulators, stored into their window of `y`.
#[inline(always)]
fn finish<const R: usize, const E: u8>(mut acc: [Row; R], y: &mut [f32], win: Window) {
    if E == GELU {
        gelu_rows(&mut acc);
    }
    for (r, mut lanes) in acc.into_iter().enumerate() {
        if E == MISH {
            lanes = lanes.map(mish8);
        }
        let v: [f32; PANEL] = cast(lanes);
        let dst = win.row(y, r);
        match <&mut [f32; PANEL]>::try_from(&mut *dst) {
            Ok(dst) if E == ADD => {
                let ([d0, d1], [v0, v1]): (Row, Row) = (cast(*dst), cast(v));
                *dst = cast([d0 + v0, d1 + v1]);
            }
            Ok(dst) => *dst = v,
            Err(_) if E == ADD => dst.iter_mut().zip(v).for_each(|(d, v)| *d += v),
            Err(_) => dst.copy_from_slice(&v[..win.width]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;

    /// torch's (MKL's) order, written out: a dot product's four partial sums for layers of
    /// at most 11 outputs (or one row, `dot`), else one multiply-add per input in order, in
    /// runs of 128 added to the bias in turn past 192 inputs.
    fn reference(w: &Array2<f32>, b: &[f32], x: &[f32], rows: usize, dot: bool) -> Vec<f32> {
        let (out, inp) = w.dim();
        let mut y = vec![0.0f32; rows * out];
        for i in 0..rows {
            let x = &x[i * inp..][..inp];
            for j in 0..out {
                y[i * out + j] = if dot || out <= 11 {
                    let mut part = [0.0f32; 4];
                    for k in 0..inp {
                        let t = x[k] * w[[j, k]];
                        part[k % 4] = if k < 4 { t } else { part[k % 4] + t };
                    }
                    ((part[0] + part[2]) + (part[1] + part[3])) + b[j]
                } else {
                    let run = if inp > 192 { 128 } else { inp.max(1) };
                    let mut acc = b[j];
                    for k0 in (0..inp).step_by(run) {
                        let s = (k0..(k0 + run).min(inp))
                            .fold(0.0f32, |s, k| x[k].mul_add(w[[j, k]], s));
                        acc += s;
                    }
                    acc
                };
            }
        }
        y
    }

    #[test]
    fn every_shape_equals_the_ordered_sum() {
        for (rows, inp, out) in [
            (1, 3, 1),
            (7, 5, 17),
            (13, 64, 10),
            (256, 64, 192),
            (6, 33, 32),
            (216, 64, 10),
            (5, 256, 64),
            (9, 300, 20),
        ] {
            let w = Array2::from_shape_fn((out, inp), |(j, k)| ((j * 7 + k * 3) % 11) as f32 - 5.1);
            let b: Vec<f32> = (0..out).map(|j| j as f32 * 0.25 - 1.0).collect();
            let x: Vec<f32> = (0..rows * inp)
                .map(|i| ((i * 13) % 17) as f32 * 0.1 - 0.8)
                .collect();
            let packed = Packed::new(w.view(), Some(&b));
            let mut y = vec![f32::NAN; rows * out];
            packed.apply(&x, rows, &mut y, Epilogue::Store);
            assert_eq!(y, reference(&w, &b, &x, rows, false), "{rows}x{inp}x{out}");
            let mut one = vec![f32::NAN; out];
            packed.apply_one_row(&x[..inp], &mut one, Epilogue::Store);
            assert_eq!(
                one,
                reference(&w, &b, &x[..inp], 1, true),
                "one row of {inp}x{out}"
            );
            let mut added = vec![1.5f32; rows * out];
            packed.apply(&x, rows, &mut added, Epilogue::Add);
            let want: Vec<f32> = y.iter().map(|v| 1.5 + v).collect();
            assert_eq!(added, want);
        }
    }

    /// Where the CPU has AVX-512 (else both sides are the AVX2 path): the AVX-512 products
    /// (panel pairs, an odd last panel, runs past 192 inputs, 1 to 13 rows) equal the AVX2
    /// ones bit for bit, stored and added; and `apply`'s GELU (the pass over the stored
    /// product) equals the AVX2 block's GELU on its accumulators.
    #[test]
    fn the_avx512_path_equals_the_avx2_path() {
        for (rows, inp, out) in [
            (13, 64, 256),
            (7, 256, 64),
            (5, 33, 40),
            (1, 300, 17),
            (9, 8, 12),
        ] {
            let w = Array2::from_shape_fn((out, inp), |(j, k)| {
                ((j * 5 + k * 7) % 13) as f32 * 0.3 - 1.7
            });
            let b: Vec<f32> = (0..out).map(|j| (j as f32 * 0.37).cos()).collect();
            let x: Vec<f32> = (0..rows * inp)
                .map(|i| (i as f32 * 0.11).sin() * 2.0)
                .collect();
            let packed = Packed::new(w.view(), Some(&b));
            for e in [
                Epilogue::Store,
                Epilogue::Add,
                Epilogue::Activate(Activation::Gelu),
            ] {
                let start: Vec<f32> = (0..rows * out).map(|i| i as f32 * 0.01).collect();
                let (mut fast, mut avx2) = (start.clone(), start);
                packed.apply(&x, rows, &mut fast, e);
                match e {
                    Epilogue::Store => packed.apply_avx2::<STORE>(&x, rows, &mut avx2),
                    Epilogue::Add => packed.apply_avx2::<ADD>(&x, rows, &mut avx2),
                    _ => packed.apply_avx2::<GELU>(&x, rows, &mut avx2),
                }
                let bits = |v: &[f32]| v.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&fast), bits(&avx2), "{rows}x{inp}x{out} {e:?}");
            }
        }
    }

    #[test]
    fn a_row_does_not_depend_on_its_block() {
        let (inp, out) = (20, 24);
        let w = Array2::from_shape_fn((out, inp), |(j, k)| (j as f32 - k as f32) / 7.0);
        let packed = Packed::new(w.view(), None);
        let x: Vec<f32> = (0..11 * inp).map(|i| (i as f32 * 0.37).sin()).collect();
        let mut all = vec![0.0; 11 * out];
        packed.apply(&x, 11, &mut all, Epilogue::Activate(Activation::Gelu));
        for i in 0..11 {
            let mut one = vec![0.0; out];
            packed.apply(
                &x[i * inp..(i + 1) * inp],
                1,
                &mut one,
                Epilogue::Activate(Activation::Gelu),
            );
            assert_eq!(one, all[i * out..(i + 1) * out]);
        }
    }
}
