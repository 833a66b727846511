//! The elementwise functions of the networks in float32, written branch-free so loops over them
//! vectorise: `exp`, `erf` and the GELU and Mish activations built on them; the fused
//! multiply-add of 8-lane vectors; and an 8 x 8 transpose.

use wide::f32x8;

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
/// place.
#[inline(always)]
pub fn gelu_rows<const R: usize>(v: &mut [Row; R]) {
    let s = f32x8::splat(std::f32::consts::FRAC_1_SQRT_2);
    let mut e = [[f32x8::ZERO; 2]; R];
    for r in 0..R {
        for h in 0..2 {
            e[r][h] = v[r][h] * s;
        }
    }
    erf_rows(&mut e);
    let (one, half) = (f32x8::ONE, f32x8::splat(0.5));
    for r in 0..R {
        for h in 0..2 {
            v[r][h] = half * v[r][h] * (one + e[r][h]);
        }
    }
}

/// `erf(x)` in float32 of `R` rows, in place, by Eigen's rational approximation
/// (`generic_fast_erf_float`, within a few ULP of the correctly rounded value), its polynomials
/// in fused multiply-adds as Eigen's `pmadd`. The rows go through each step in lock step, so the
/// core overlaps their dependency chains (a division and eleven multiply-adds deep).
#[inline(always)]
fn erf_rows<const R: usize>(x: &mut [Row; R]) {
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
    let mut x2 = [[f32x8::ZERO; 2]; R];
    for r in 0..R {
        for h in 0..2 {
            x2[r][h] = x[r][h] * x[r][h];
        }
    }
    let mut p = [[f32x8::splat(ALPHA[0]); 2]; R];
    for &a in &ALPHA[1..] {
        for r in 0..R {
            for h in 0..2 {
                p[r][h] = fma8(p[r][h], x2[r][h], f32x8::splat(a));
            }
        }
    }
    let mut q = [[f32x8::splat(BETA[0]); 2]; R];
    for &b in &BETA[1..] {
        for r in 0..R {
            for h in 0..2 {
                q[r][h] = fma8(q[r][h], x2[r][h], f32x8::splat(b));
            }
        }
    }
    // erf rounds to +-1 in float32 beyond 3.92 (1 - 1.2e-8); the ratio does not quite (and
    // however large it grows there, it is not the result): no clamp of x.
    let (one, cut) = (f32x8::ONE, f32x8::splat(3.92));
    for r in 0..R {
        for h in 0..2 {
            let v = x[r][h];
            let ratio = (p[r][h] * v) / q[r][h];
            // +-1 by x's sign bit (read only where |x| >= 3.92).
            let sign = one | (v & f32x8::splat(-0.0));
            x[r][h] = v.abs().simd_ge(cut).select(sign, ratio);
        }
    }
}

/// `torch.nn.Mish`: `x tanh(softplus(x))` (softplus linear above 20, as torch's).
#[inline(always)]
pub fn mish_one(v: f32) -> f32 {
    // tanh(ln(1 + e^v)) = (e^2v + 2 e^v) / (e^2v + 2 e^v + 2): one exponential.
    let e = exp(v.min(20.0));
    let n = e * (e + 2.0);
    if v > 20.0 { v } else { v * n / (n + 2.0) }
}

/// `e^x` in float32 by Cephes' `expf` (range reduction by `ln 2` in two parts, a degree-6
/// polynomial, within 2 ULP of the correctly rounded value over the range used):
/// branch-free, so loops over it vectorise. Inputs are clamped to `[-87, 88]` (results from
/// 1.6e-38 to 1.7e38).
#[inline(always)]
pub fn exp(x: f32) -> f32 {
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    const P: [f32; 6] = [
        1.987_569_1e-4,
        1.398_2e-3,
        8.333_452e-3,
        4.166_579_6e-2,
        1.666_666_5e-1,
        0.5,
    ];
    let x = x.clamp(-87.0, 88.0);
    let n = x.mul_add(std::f32::consts::LOG2_E, 0.5).floor();
    let r = n.mul_add(-LN2_LO, n.mul_add(-LN2_HI, x));
    let p = P[1..].iter().fold(P[0], |acc, &c| acc.mul_add(r, c));
    let e = p.mul_add(r * r, r) + 1.0;
    // 2^n from the bits of 1.5 * 2^23 + n, which holds the integer n in its low mantissa bits
    // (a float-to-int cast would not vectorise: Rust's saturates).
    let biased = (n + 12_582_912.0).to_bits().wrapping_sub(0x4B40_0000 - 127);
    e * f32::from_bits(biased << 23)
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
    fn erf_is_within_float_precision_of_libm() {
        let x: Vec<f32> = (-6000..=6000).map(|i| i as f32 / 1000.0).collect();
        let got = through_rows::<1>(&x, erf_rows);
        let worst = (x.iter().zip(&got))
            .map(|(&x, &e)| (e - libm::erff(x)).abs())
            .fold(0.0f32, f32::max);
        assert!(worst < 5e-7, "{worst}");
        let ends = [4.5f32, -1e30, f32::INFINITY, f32::NAN];
        let got = through_rows::<1>(&ends, erf_rows);
        assert_eq!(got[..3], [1.0, -1.0, 1.0]);
        assert!(got[3].is_nan());
    }

    #[test]
    fn a_value_s_erf_does_not_depend_on_its_row_or_lane() {
        let x: Vec<f32> = (0..96).map(|i| (i as f32 * 0.7).sin() * 4.5).collect();
        let six = through_rows::<6>(&x, erf_rows);
        for (i, &v) in x.iter().enumerate() {
            let alone = through_rows::<1>(&[v], erf_rows)[0];
            assert_eq!(six[i].to_bits(), alone.to_bits(), "erf({v}) at {i}");
        }
        let mut shifted = x.clone();
        shifted.rotate_left(5);
        let moved = through_rows::<6>(&shifted, erf_rows);
        assert_eq!(moved[..91], six[5..]);
    }

    #[test]
    fn exp_is_within_two_ulp_of_libm() {
        let mut worst = 0.0f32;
        for i in -870_000..=880_000 {
            let x = i as f32 / 10_000.0;
            let (got, want) = (exp(x), libm::expf(x));
            worst = worst.max((got - want).abs() / want);
        }
        assert!(worst < 2.5e-7, "relative error {worst}");
        assert_eq!(exp(0.0), 1.0);
    }

    #[test]
    fn activations_match_their_definitions() {
        let x = through_rows::<1>(&[-1.0, 0.0, 2.0, 30.0], gelu_rows);
        assert!((x[0] + 0.158_655_3).abs() < 1e-6 && x[1] == 0.0);
        assert!((x[2] - 1.954_5).abs() < 1e-3 && x[3] == 30.0);
        let m = [1.0f32, -2.0, 25.0].map(mish_one);
        assert!((m[0] - 0.865_098).abs() < 1e-5);
        assert!((m[1] + 0.252_501).abs() < 1e-5 && m[2] == 25.0);
    }
}
