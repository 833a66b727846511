//! The elementwise functions of the networks in float32 on 8-lane vectors, branch-free: the
//! GELU as torch's oneDNN computes it (with oneDNN's `exp`); the fused multiply-add; an 8 x 8
//! transpose. (Mish and the softmax's `exp` are SLEEF's: [`crate::sleef`].)

use std::f32::consts::FRAC_1_SQRT_2;

use wide::{bytemuck::cast, f32x8, i32x8};

/// `rows` transposed, `[i][j]` to `[j][i]`, in shuffles of 8-lane vectors (`wide`'s safe SIMD).
#[inline(always)]
pub fn transpose8(rows: [[f32; 8]; 8]) -> [[f32; 8]; 8] {
    use wide::{bytemuck::cast, u32x8};
    u32x8::transpose(rows.map(cast::<[f32; 8], u32x8>)).map(cast::<u32x8, [f32; 8]>)
}

/// `a * b + c` in each lane with one rounding, as `f32::mul_add`: one fused multiply-add where
/// the build targets FMA (x86-64-v3, this project's default; aarch64), else lane by lane through
/// `f32::mul_add` (slower, the same bits), so no result depends on the build's target CPU
/// (`wide`'s own `mul_add` rounds twice without FMA).
#[inline(always)]
pub fn fma8(a: f32x8, b: f32x8, c: f32x8) -> f32x8 {
    #[cfg(any(target_feature = "fma", target_arch = "aarch64"))]
    {
        a.mul_add(b, c)
    }
    #[cfg(not(any(target_feature = "fma", target_arch = "aarch64")))]
    {
        let (a, b, c) = (a.to_array(), b.to_array(), c.to_array());
        f32x8::new(std::array::from_fn(|i| a[i].mul_add(b[i], c[i])))
    }
}

/// A panel's row: two 8-lane vectors.
pub type Row = [f32x8; 2];

/// The exact (erf) GELU of `torch.nn.GELU()`, `0.5 v (1 + erf(v / sqrt 2))`, of `R` rows, in
/// place, as torch computes it on a CPU with AVX2: oneDNN's `gelu_erf` kernel (torch hands float32
/// GELUs to oneDNN), its operations in its order, bit for bit (`tests/python/test_runtime_parity.py`
/// compares it with `torch.nn.functional.gelu`). The erf is Abramowitz and Stegun's 7.1.26,
/// `1 - (a1 t + ... + a5 t^5) e^(-x^2)` with `t = 1 / (1 + p |x|)` (within 1.5e-7): torch's
/// rounding, not a more accurate erf, since a DDIM-10 decision turns a GELU's last-bit
/// differences into 1e-4s.
#[inline(always)]
pub fn gelu_rows<const R: usize>(v: &mut [Row; R]) {
    // Two rows (four vectors) in lock step: their dependency chains overlap, in registers.
    let mut rows = v.chunks_exact_mut(2);
    for pair in &mut rows {
        let mut four = [pair[0][0], pair[0][1], pair[1][0], pair[1][1]];
        gelu_lanes(&mut four);
        [pair[0][0], pair[0][1], pair[1][0], pair[1][1]] = four;
    }
    for row in rows.into_remainder() {
        gelu_lanes(row);
    }
}

/// [`gelu_rows`] of `N` vectors, each step on all of them in turn.
#[inline(always)]
fn gelu_lanes<const N: usize>(v: &mut [f32x8; N]) {
    const P: u32 = 0x3ea7_ba05; // 0.3275911
    const A: [u32; 5] = [
        0x3f87_dc22,
        0xbfba_00e3,
        0x3fb5_f0e3,
        0xbe91_a98e,
        0x3e82_7906,
    ];
    let (one, sign_bit) = (f32x8::ONE, f32x8::splat(-0.0));
    let x = v.map(|s| s * f32x8::splat(FRAC_1_SQRT_2));
    let t = x.map(|x| one / fma8(bits(P), x.abs(), one));
    let e: [f32x8; N] =
        std::array::from_fn(|i| (exp_of_negative((x[i] * x[i]) ^ sign_bit) ^ sign_bit) * t[i]);
    let mut r = [bits(A[0]); N];
    for &a in &A[1..] {
        for i in 0..N {
            r[i] = fma8(r[i], t[i], bits(a));
        }
    }
    for i in 0..N {
        let erf = fma8(e[i], r[i], one) ^ (v[i] & sign_bit);
        let half = v[i] * f32x8::splat(0.5);
        v[i] = fma8(erf, half, half);
    }
}

/// [`gelu_rows`] of every value of `v`, in place, four vectors in lock step: a pass after a
/// product rather than in its epilogue (measured on this project's Zen 5: the product's
/// registers are free, and a layer of 256 x 256 GELUs costs 113 us instead of 150-180 us).
pub fn gelu_slice(v: &mut [f32]) {
    let mut chunks = v.chunks_exact_mut(32);
    for c in &mut chunks {
        let mut four: [f32x8; 4] =
            std::array::from_fn(|i| f32x8::new(c[i * 8..][..8].try_into().expect("8 lanes")));
        gelu_lanes(&mut four);
        for (i, l) in four.iter().enumerate() {
            c[i * 8..][..8].copy_from_slice(&l.to_array());
        }
    }
    for c in chunks.into_remainder().chunks_mut(8) {
        let mut lanes = [0.0f32; 8];
        lanes[..c.len()].copy_from_slice(c);
        let g = gelu8(f32x8::new(lanes)).to_array();
        let n = c.len();
        c.copy_from_slice(&g[..n]);
    }
}

/// [`gelu_rows`] of one vector.
#[inline(always)]
pub fn gelu8(s: f32x8) -> f32x8 {
    let mut one = [s];
    gelu_lanes(&mut one);
    one[0]
}

/// `e^x` of `x <= 0` (or NaN) as oneDNN's AVX2 GELU computes it: `x = n ln 2 + r`, `n =
/// floor(x log2 e + 1/2)`, a degree-5 polynomial in `r`, times `2^(n - 1)` and then 2. oneDNN's
/// `exp` also masks inputs below `ln(FLT_MIN)` to 0 and clamps from above; the GELU never needs
/// either (its erf rounds to 1 with `2^(n - 1)` the smallest normal's half, as with 0; its
/// inputs are never positive), so they are left out, with the same bits.
#[inline(always)]
fn exp_of_negative(x: f32x8) -> f32x8 {
    const LOG2E: u32 = 0x3fb8_aa3b;
    const LN2: u32 = 0x3f31_7218;
    const LN_FLT_MIN: u32 = 0xc2ae_ac50;
    let x = x.fast_max(bits(LN_FLT_MIN));
    let n = (x * bits(LOG2E) + f32x8::splat(0.5)).floor();
    let r = fma8(-n, bits(LN2), x);
    let shifted: i32x8 = cast((n - f32x8::ONE) + f32x8::splat(12_582_912.0));
    let scale: f32x8 = cast((shifted - i32x8::splat(0x4b40_0000 - 0x7f)) << 23);
    let y = EXP_POLY[1..]
        .iter()
        .fold(bits(EXP_POLY[0]), |y, &p| fma8(y, r, bits(p)));
    fma8(y, r, f32x8::ONE) * scale * f32x8::splat(2.0)
}

/// oneDNN's degree-5 polynomial of `e^r`, highest power first.
const EXP_POLY: [u32; 5] = [
    0x3c07_cfce,
    0x3d2b_9d0d,
    0x3e2a_ad40,
    0x3eff_fee3,
    0x3f7f_fffb,
];

/// A float's bits in every lane.
#[inline(always)]
fn bits(b: u32) -> f32x8 {
    f32x8::splat(f32::from_bits(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `f` of `values` through rows of `R`, every lane its own value.
    fn through_rows<const R: usize>(values: &[f32], f: fn(&mut [Row; R])) -> Vec<f32> {
        let mut out = Vec::new();
        for chunk in values.chunks(16 * R) {
            let lane = |i: usize| chunk.get(i).copied().unwrap_or(0.0);
            let mut rows: [Row; R] = std::array::from_fn(|r| {
                [0, 1].map(|h| f32x8::new(std::array::from_fn(|l| lane(r * 16 + h * 8 + l))))
            });
            f(&mut rows);
            let lanes = rows
                .iter()
                .flat_map(|r| r.iter().flat_map(|v| v.to_array()));
            out.extend(lanes.take(chunk.len()));
        }
        out
    }

    #[test]
    fn gelu_is_within_float_precision_of_its_definition() {
        let x: Vec<f32> = (-8000..=8000).map(|i| i as f32 / 1000.0).collect();
        let got = through_rows::<1>(&x, gelu_rows);
        for (&x, &g) in x.iter().zip(&got) {
            let x64 = x as f64;
            let want = 0.5 * x64 * (1.0 + libm::erf(x64 / std::f64::consts::SQRT_2));
            let err = (g as f64 - want).abs();
            assert!(
                err <= 1e-6 * x64.abs().max(1.0),
                "gelu({x}) = {g}, not {want}"
            );
        }
        let ends = through_rows::<1>(&[30.0, -30.0, f32::INFINITY, f32::NAN], gelu_rows);
        assert_eq!(ends[..3], [30.0, 0.0, f32::INFINITY]);
        assert!(ends[3].is_nan());
    }

    #[test]
    fn the_gelu_s_exp_is_within_a_few_ulp_of_libm_and_tiny_below_it() {
        // From -87 (2^(n - 1) = 2^-127) oneDNN's scale underflows: 0 or the smallest normals.
        let x: Vec<f32> = (-865_000..=0).map(|i| i as f32 / 10_000.0).collect();
        let mut worst = 0.0f32;
        for chunk in x.chunks(8) {
            let mut lanes = [0.0f32; 8];
            lanes[..chunk.len()].copy_from_slice(chunk);
            let got = exp_of_negative(f32x8::new(lanes)).to_array();
            for (&x, g) in chunk.iter().zip(got) {
                let want = libm::expf(x);
                worst = worst.max((g - want).abs() / want);
            }
        }
        assert!(worst < 6e-7, "relative error {worst}");
        let ends = exp_of_negative(f32x8::new([
            0.0,
            -104.0,
            -1e30,
            f32::NEG_INFINITY,
            0.0,
            0.0,
            0.0,
            0.0,
        ]));
        assert_eq!(ends.to_array()[0], 1.0);
        assert!(
            ends.to_array()[1..4]
                .iter()
                .all(|&v| v < 2.0 * f32::MIN_POSITIVE)
        );
    }

    #[test]
    fn a_value_s_gelu_does_not_depend_on_its_row_or_lane() {
        let x: Vec<f32> = (0..96).map(|i| (i as f32 * 0.7).sin() * 4.5).collect();
        let six = through_rows::<6>(&x, gelu_rows);
        for (i, &v) in x.iter().enumerate() {
            let alone = through_rows::<1>(&[v], gelu_rows)[0];
            assert_eq!(six[i].to_bits(), alone.to_bits(), "gelu({v}) at {i}");
        }
    }

    #[test]
    fn the_gelu_matches_its_definition_at_a_few_points() {
        let x = through_rows::<1>(&[-1.0, 0.0, 2.0, 30.0], gelu_rows);
        assert!((x[0] + 0.158_655_3).abs() < 1e-6 && x[1] == 0.0);
        assert!((x[2] - 1.954_5).abs() < 1e-3 && x[3] == 30.0);
    }
}
