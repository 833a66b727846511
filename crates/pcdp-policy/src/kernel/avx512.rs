//! The products' AVX-512 path, taken where the CPU has it (checked once, `pulp`'s safe
//! dispatch; `PCDP_MAX_ISA=avx2` turns it off): two panels (32 outputs) times up to
//! [`super::BLOCK_ROWS`] rows per register block in 16-lane vectors ([`F16`]), each output summed
//! as [`super::block`] sums it (each lane's multiply-adds are the same operations in the same
//! order), so both paths give the same bits. The GELU is the 8-lane pass that [`Packed::apply`]
//! runs over the stored product after either path (`math::gelu_slice`): a 16-lane GELU, left to
//! the compiler's vectoriser, came out in 4-lane pieces and slower.

use std::sync::OnceLock;

use pulp::x86::V4;

use super::{ADD, BLOCK, PANEL, Packed, SINGLE_BLOCK_MAX, Window, by_rows, row_blocks};

/// One product, run by `V4::vectorize` under AVX-512 (its `call` is `#[inline(always)]`, so it
/// is compiled with AVX-512; a closure's body was not inlined there, and ran as the build's
/// target).
struct Product<'a, const E: u8> {
    packed: &'a Packed,
    x: &'a [f32],
    rows: usize,
    y: &'a mut [f32],
}

impl<const E: u8> pulp::NullaryFnOnce for Product<'_, E> {
    type Output = ();

    #[inline(always)]
    fn call(self) {
        self.packed.apply16::<E>(self.x, self.rows, self.y);
    }
}

/// [`super::fma_peak_gflops`] in 16-lane vectors.
pub(super) fn fma_peak_gflops(v4: V4, iterations: usize) -> f64 {
    struct Peak(usize);
    impl pulp::NullaryFnOnce for Peak {
        type Output = f64;
        #[inline(always)]
        fn call(self) -> f64 {
            let mut best = f64::INFINITY;
            for _ in 0..5 {
                let start = std::time::Instant::now();
                // Six rows of two vectors, as a register block of the products (a flat loop
                // over twelve was vectorised across the accumulators, with gathers).
                let mut acc = [[F16::splat(std::hint::black_box(1.0)); 2]; 6];
                let m = F16::splat(std::hint::black_box(0.999));
                let a = F16::splat(std::hint::black_box(1e-3));
                for _ in 0..self.0 {
                    for row in &mut acc {
                        *row = [row[0].fma(m, a), row[1].fma(m, a)];
                    }
                }
                std::hint::black_box(acc);
                best = best.min(start.elapsed().as_secs_f64());
            }
            (self.0 * 12 * 16 * 2) as f64 / best.max(1e-9) / 1e9
        }
    }
    v4.vectorize(Peak(iterations))
}

/// 16 float32 lanes as a plain array: under `V4::vectorize` the compiler makes each of the
/// products' lane loops (splat, load, multiply-add, add) one AVX-512 operation.
#[derive(Clone, Copy)]
#[repr(C, align(64))]
struct F16([f32; 16]);

impl F16 {
    #[inline(always)]
    fn splat(v: f32) -> Self {
        F16([v; 16])
    }

    /// The first 16 values of `v`.
    #[inline(always)]
    fn load(v: &[f32]) -> Self {
        F16(v[..16].try_into().expect("16 lanes"))
    }

    #[inline(always)]
    fn add(self, o: Self) -> Self {
        let mut r = self.0;
        for (r, o) in r.iter_mut().zip(o.0) {
            *r += o;
        }
        F16(r)
    }

    /// `self * b + c` in each lane, one rounding.
    #[inline(always)]
    fn fma(self, b: Self, c: Self) -> Self {
        let mut r = c.0;
        for ((r, a), b) in r.iter_mut().zip(self.0).zip(b.0) {
            *r = a.mul_add(b, *r);
        }
        F16(r)
    }
}

/// Two panels' row: the block's vectors of one row.
type Pair = [F16; 2];

/// The AVX-512 token if this CPU has AVX-512 (F, BW, CD, DQ, VL) and the environment does not
/// cap the ISA (`PCDP_MAX_ISA=avx2`; `avx512` or unset: the CPU's best; any other value is
/// named on stderr, once, and ignored).
pub(super) fn token() -> Option<V4> {
    static TOKEN: OnceLock<Option<V4>> = OnceLock::new();
    *TOKEN.get_or_init(|| {
        let cap = std::env::var("PCDP_MAX_ISA").unwrap_or_default();
        match cap.to_ascii_lowercase().as_str() {
            "avx2" => return None,
            "" | "avx512" => {}
            _ => eprintln!("PCDP_MAX_ISA={cap:?} is not avx2 or avx512: ignored"),
        }
        V4::try_new()
    })
}

impl Packed {
    /// [`Packed::apply`]'s product of a layer of more than [`super::DOT_MAX_OUT`] outputs with
    /// epilogue `E` (store or add) under AVX-512: panels in pairs, an odd last panel
    /// through the AVX2 block.
    pub(super) fn apply_avx512<const E: u8>(&self, v4: V4, x: &[f32], rows: usize, y: &mut [f32]) {
        v4.vectorize(Product::<E> {
            packed: self,
            x,
            rows,
            y,
        })
    }

    #[inline(always)]
    fn apply16<const E: u8>(&self, x: &[f32], rows: usize, y: &mut [f32]) {
        let (inp, out) = (self.inp, self.out);
        let panel_len = inp * PANEL;
        let panels = self.bias.len() / PANEL;
        for p in (0..panels).step_by(2) {
            if p + 1 == panels {
                self.panel_rows::<E>(p, x, rows, y);
                continue;
            }
            let panel = |q: usize| &self.data[q * panel_len..][..panel_len];
            let lanes = |q: usize| F16::load(&self.bias[q * PANEL..]);
            let (two, bias) = ([panel(p), panel(p + 1)], [lanes(p), lanes(p + 1)]);
            let win = Window::panels(out, p, 2);
            for (r, n) in row_blocks(rows) {
                let (xs, ys) = (&x[r * inp..(r + n) * inp], &mut y[r * out..(r + n) * out]);
                by_rows!(n, block16::<E>(xs, inp, two, bias, ys, win));
            }
        }
    }
}

/// `R` rows of `x` times two panels, into their window of those rows of `y`, with epilogue `E`
/// (store or add): [`super::block`]'s sums over 16-lane vectors.
#[inline(always)]
fn block16<const R: usize, const E: u8>(
    x: &[f32],
    inp: usize,
    panels: [&[f32]; 2],
    bias: Pair,
    y: &mut [f32],
    win: Window,
) {
    let rows: [&[f32]; R] = std::array::from_fn(|r| &x[r * inp..(r + 1) * inp]);
    let mut acc = [bias; R];
    let run = if inp > SINGLE_BLOCK_MAX {
        BLOCK
    } else {
        inp.max(1)
    };
    for k0 in (0..inp).step_by(run) {
        let k1 = (k0 + run).min(inp);
        let xs: [&[f32]; R] = std::array::from_fn(|r| &rows[r][k0..k1]);
        let mut sums = [[F16::splat(0.0); 2]; R];
        let (w0, w1) = (
            panels[0][k0 * PANEL..k1 * PANEL].chunks_exact(PANEL),
            panels[1][k0 * PANEL..k1 * PANEL].chunks_exact(PANEL),
        );
        for (k, (w0, w1)) in w0.zip(w1).enumerate() {
            let (w0, w1) = (F16::load(w0), F16::load(w1));
            for r in 0..R {
                let a = F16::splat(xs[r][k]);
                sums[r] = [a.fma(w0, sums[r][0]), a.fma(w1, sums[r][1])];
            }
        }
        for (a, s) in acc.iter_mut().zip(sums) {
            *a = [a[0].add(s[0]), a[1].add(s[1])];
        }
    }
    for (r, lanes) in acc.iter().enumerate() {
        let dst = win.row(y, r);
        if win.width == 2 * PANEL {
            for (h, v) in lanes.iter().enumerate() {
                let d = &mut dst[h * PANEL..][..PANEL];
                let v = if E == ADD { F16::load(d).add(*v) } else { *v };
                d.copy_from_slice(&v.0);
            }
        } else {
            let v = lanes.iter().flat_map(|v| v.0);
            for (d, v) in dst.iter_mut().zip(v) {
                *d = if E == ADD { *d + v } else { v };
            }
        }
    }
}
