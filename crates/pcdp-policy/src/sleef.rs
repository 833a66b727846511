//! Bit-exact ports of SLEEF's AVX2+FMA single-precision `expf_u10`,
//! `log1pf_u10` and `tanhf_u10` (as used by ATen's `Vectorized<float>`).
//!
//! Every multiply-add rounds once ([`fma8`]), on any target. The constants are SLEEF's, as its
//! source writes them.

#![allow(clippy::excessive_precision, clippy::approx_constant)]

use wide::bytemuck::cast;

use crate::math::fma8;
use wide::{f32x8, i32x8};

const R_LN2: f32 =
    1.442_695_040_888_963_407_359_924_681_001_892_137_426_645_954_152_985_934_135_449_406_931;
const L2U: f32 = 0.693_145_751_953_125;
const L2L: f32 = 1.428_606_765_330_187_045e-06;

#[inline(always)]
fn splat(v: f32) -> f32x8 {
    f32x8::splat(v)
}

#[inline(always)]
fn bits(v: f32x8) -> i32x8 {
    cast(v)
}

#[inline(always)]
fn from_bits(v: i32x8) -> f32x8 {
    cast(v)
}

/// Round to nearest even, as `cvtps2dq` does.
#[inline(always)]
fn rint_i(v: f32x8) -> i32x8 {
    v.fast_round_int()
}

#[inline(always)]
fn to_f(v: i32x8) -> f32x8 {
    f32x8::from_i32x8(v)
}

/// Lane select by a full-lane mask.
#[inline(always)]
fn sel(m: f32x8, t: f32x8, f: f32x8) -> f32x8 {
    m.bitselect(t, f)
}

/// Clear lanes where `m` is set (`andnot`).
#[inline(always)]
fn zero_where(m: f32x8, v: f32x8) -> f32x8 {
    from_bits(!bits(m) & bits(v))
}

/// Set all bits (a NaN) where `m` is set (`or`).
#[inline(always)]
fn nan_where(m: f32x8, v: f32x8) -> f32x8 {
    from_bits(bits(m) | bits(v))
}

/// Flip the sign of `x` by the sign bit of `y`.
#[inline(always)]
fn mulsign(x: f32x8, y: f32x8) -> f32x8 {
    from_bits(bits(x) ^ (bits(y) & i32x8::splat(i32::MIN)))
}

#[inline(always)]
fn pow2i(q: i32x8) -> f32x8 {
    from_bits((q + i32x8::splat(0x7f)) << 23)
}

/// `d * 2^(q>>1) * 2^(q - (q>>1))`.
#[inline(always)]
fn ldexp2(d: f32x8, q: i32x8) -> f32x8 {
    let h = q >> 1;
    d * pow2i(h) * pow2i(q - h)
}

/// Adds `q` to the exponent field directly.
#[inline(always)]
fn ldexp3(d: f32x8, q: i32x8) -> f32x8 {
    from_bits(bits(d) + (q << 23))
}

/// Unbiased exponent field (no subnormal handling).
#[inline(always)]
fn ilogb2k(d: f32x8) -> i32x8 {
    let u: wide::u32x8 = cast(d);
    let e: i32x8 = cast((u >> 23) & wide::u32x8::splat(0xff));
    e - i32x8::splat(0x7f)
}

/// Unevaluated sum `x + y` of two floats (double-float).
#[derive(Clone, Copy)]
struct F2 {
    x: f32x8,
    y: f32x8,
}

#[inline(always)]
fn f2(x: f32x8, y: f32x8) -> F2 {
    F2 { x, y }
}

#[inline(always)]
fn dfneg(a: F2) -> F2 {
    f2(-a.x, -a.y)
}

#[inline(always)]
fn dfscale(a: F2, s: f32x8) -> F2 {
    f2(a.x * s, a.y * s)
}

/// float + float, assumes |x| >= |y|.
#[inline(always)]
fn dfadd_ff(x: f32x8, y: f32x8) -> F2 {
    let s = x + y;
    f2(s, (x - s) + y)
}

/// float + df, assumes |x| >= |y|.
#[inline(always)]
fn dfadd_f_f2(x: f32x8, y: F2) -> F2 {
    let s = x + y.x;
    f2(s, ((x - s) + y.x) + y.y)
}

/// df + float, assumes |x| >= |y|.
#[inline(always)]
fn dfadd_f2_f(x: F2, y: f32x8) -> F2 {
    let s = x.x + y;
    f2(s, ((x.x - s) + y) + x.y)
}

/// df + df, assumes |x| >= |y|.
#[inline(always)]
fn dfadd_f2_f2(x: F2, y: F2) -> F2 {
    let s = x.x + y.x;
    f2(s, (((x.x - s) + y.x) + x.y) + y.y)
}

/// df + float, no magnitude assumption.
#[inline(always)]
fn dfadd2_f2_f(x: F2, y: f32x8) -> F2 {
    let s = x.x + y;
    let v = s - x.x;
    let t = (x.x - (s - v)) + (y - v);
    f2(s, t + x.y)
}

/// df + df, no magnitude assumption.
#[inline(always)]
fn dfadd2_f2_f2(x: F2, y: F2) -> F2 {
    let s = x.x + y.x;
    let v = s - x.x;
    let t = (x.x - (s - v)) + (y.x - v);
    f2(s, t + (x.y + y.y))
}

#[inline(always)]
fn dfmul_f2_f(x: F2, y: f32x8) -> F2 {
    let s = x.x * y;
    f2(s, fma8(x.y, y, fma8(x.x, y, -s)))
}

#[inline(always)]
fn dfmul_f2_f2(x: F2, y: F2) -> F2 {
    let s = x.x * y.x;
    f2(s, fma8(x.x, y.y, fma8(x.y, y.x, fma8(x.x, y.x, -s))))
}

#[inline(always)]
fn dfsqu(x: F2) -> F2 {
    let s = x.x * x.x;
    f2(s, fma8(x.x + x.x, x.y, fma8(x.x, x.x, -s)))
}

#[inline(always)]
fn dfrec(d: F2) -> F2 {
    let s = splat(1.0) / d.x;
    f2(s, s * fma8(-d.y, s, fma8(-d.x, s, splat(1.0))))
}

#[inline(always)]
fn dfdiv(n: F2, d: F2) -> F2 {
    let t = splat(1.0) / d.x;
    let s = n.x * t;
    let u = fma8(t, n.x, -s);
    let v = fma8(-d.y, t, fma8(-d.x, t, splat(1.0)));
    f2(s, fma8(s, v, fma8(n.y, t, u)))
}

/// e^d in double-float (SLEEF `expk2f`, 3.6+ variant).
#[inline(always)]
fn expk2f(d: F2) -> F2 {
    let u = (d.x + d.y) * splat(R_LN2);
    let q = rint_i(u);
    let qf = to_f(q);
    let mut s = dfadd2_f2_f(d, qf * splat(-L2U));
    s = dfadd2_f2_f(s, qf * splat(-L2L));

    let mut u = splat(0.1980960224e-3);
    u = fma8(u, s.x, splat(0.1394256484e-2));
    u = fma8(u, s.x, splat(0.8333456703e-2));
    u = fma8(u, s.x, splat(0.4166637361e-1));

    let mut t = dfadd2_f2_f(dfmul_f2_f(s, u), splat(0.166666659414234244790680580464e+0));
    t = dfadd2_f2_f(dfmul_f2_f2(s, t), splat(0.5));
    t = dfadd2_f2_f2(s, dfmul_f2_f2(dfsqu(s), t));
    t = dfadd_f_f2(splat(1.0), t);

    let under = d.x.simd_lt(splat(-104.0));
    f2(
        zero_where(under, ldexp2(t.x, q)),
        zero_where(under, ldexp2(t.y, q)),
    )
}

/// SLEEF `Sleef_expf8_u10` (AVX2+FMA).
#[inline]
pub fn exp8(d: f32x8) -> f32x8 {
    let q = rint_i(d * splat(R_LN2));
    let qf = to_f(q);
    let mut s = fma8(qf, splat(-L2U), d);
    s = fma8(qf, splat(-L2L), s);

    let mut u = splat(0.000198527617612853646278381);
    u = fma8(u, s, splat(0.00139304355252534151077271));
    u = fma8(u, s, splat(0.00833336077630519866943359));
    u = fma8(u, s, splat(0.0416664853692054748535156));
    u = fma8(u, s, splat(0.166666671633720397949219));
    u = fma8(u, s, splat(0.5));
    u = splat(1.0) + fma8(s * s, u, s);

    u = ldexp2(u, q);
    u = zero_where(d.simd_lt(splat(-104.0)), u);
    sel(splat(100.0).simd_lt(d), splat(f32::INFINITY), u)
}

/// SLEEF `Sleef_log1pf8_u10` (AVX2+FMA).
#[inline]
pub fn log1p8(d: f32x8) -> f32x8 {
    let mut dp1 = d + splat(1.0);
    let o = dp1.simd_lt(splat(f32::MIN_POSITIVE));
    dp1 = sel(
        o,
        dp1 * splat((1u64 << 32) as f32 * (1u64 << 32) as f32),
        dp1,
    );
    let mut e = ilogb2k(dp1 * splat(1.0f32 / 0.75f32));
    let t = ldexp3(splat(1.0), -e);
    let m = fma8(d, t, t - splat(1.0));
    let oi = bits(o);
    e = ((e - i32x8::splat(64)) & oi) | (e & !oi);
    let mut s = dfmul_f2_f(
        f2(
            splat(0.69314718246459960938),
            splat(-1.904654323148236017e-09),
        ),
        to_f(e),
    );

    let x = dfdiv(f2(m, splat(0.0)), dfadd_ff(splat(2.0), m));
    let x2 = x.x * x.x;

    let mut t = splat(0.3027294874e+0);
    t = fma8(t, x2, splat(0.3996108174e+0));
    t = fma8(t, x2, splat(0.6666694880e+0));

    s = dfadd_f2_f2(s, dfscale(x, splat(2.0)));
    s = dfadd_f2_f(s, (x2 * x.x) * t);

    let mut r = s.x + s.y;
    r = sel(d.simd_gt(splat(1e38)), splat(f32::INFINITY), r);
    r = nan_where(splat(-1.0).simd_gt(d), r);
    r = sel(d.simd_eq(splat(-1.0)), splat(f32::NEG_INFINITY), r);
    let negzero: f32x8 = cast(bits(d).simd_eq(i32x8::splat(i32::MIN)));
    sel(negzero, splat(-0.0), r)
}

/// SLEEF `Sleef_tanhf8_u10` (AVX2+FMA).
#[inline]
pub fn tanh8(x: f32x8) -> f32x8 {
    let a = x.abs();
    let d = expk2f(f2(a, splat(0.0)));
    let e = dfrec(d);
    let d = dfdiv(dfadd_f2_f2(d, dfneg(e)), dfadd_f2_f2(d, e));
    let mut y = d.x + d.y;

    let big = a.simd_gt(splat(8.664339742)) | y.is_nan();
    y = sel(big, splat(1.0), y);
    y = mulsign(y, x);
    nan_where(x.is_nan(), y)
}

/// ATen's vectorised Mish: `x * tanh(log1p(exp(x)))`.
#[inline]
pub fn mish8(x: f32x8) -> f32x8 {
    x * tanh8(log1p8(exp8(x)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The largest relative error of `f` against `want` over `x` (8 lanes at a time).
    fn worst(x: &[f32], f: fn(f32x8) -> f32x8, want: fn(f64) -> f64) -> f64 {
        let mut worst = 0.0f64;
        for chunk in x.chunks_exact(8) {
            let got = f(f32x8::new(chunk.try_into().unwrap())).to_array();
            for (&x, g) in chunk.iter().zip(got) {
                let w = want(x as f64);
                worst = worst.max((g as f64 - w).abs() / w.abs().max(f64::MIN_POSITIVE));
            }
        }
        worst
    }

    #[test]
    fn exp_log1p_tanh_and_mish_are_within_an_ulp_or_two_of_their_definitions() {
        let x: Vec<f32> = (-80_000..80_000).map(|i| i as f32 / 1_000.0).collect();
        assert!(worst(&x, exp8, f64::exp) < 2.5e-7);
        assert!(worst(&x, tanh8, f64::tanh) < 2.5e-7);
        let pos: Vec<f32> = (-9_990..80_000).map(|i| i as f32 / 10_000.0).collect();
        assert!(worst(&pos, log1p8, f64::ln_1p) < 2.5e-7);
        let mish = |x: f64| x * x.exp().ln_1p().tanh();
        let wide: Vec<f32> = (-20_000..20_000).map(|i| i as f32 / 1_000.0).collect();
        assert!(worst(&wide, mish8, mish) < 5e-7);
    }

    #[test]
    fn special_values_are_sleef_s() {
        let x = f32x8::new([
            0.0,
            -0.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
            -1.0,
            -2.0,
            1e38,
            200.0,
        ]);
        let l = log1p8(x).to_array();
        assert_eq!((l[0], l[1].to_bits()), (0.0, (-0.0f32).to_bits()));
        assert_eq!((l[2], l[4]), (f32::INFINITY, f32::NEG_INFINITY));
        assert!(l[3].is_nan() && l[5].is_nan());
        let t = tanh8(x).to_array();
        assert_eq!([t[2], t[3], t[7]], [1.0, -1.0, 1.0]);
        let e = exp8(x).to_array();
        assert_eq!(
            [e[0], e[2], e[3], e[7]],
            [1.0, f32::INFINITY, 0.0, f32::INFINITY]
        );
        let m = mish8(f32x8::new([0.0, 30.0, -30.0, -200.0, 1.0, -2.0, 25.0, 2.0])).to_array();
        assert_eq!(m[..2], [0.0, 30.0]);
        assert!((m[4] - 0.865_098).abs() < 1e-5 && (m[5] + 0.252_501).abs() < 1e-5 && m[6] == 25.0);
        assert!(m[2] < 0.0 && m[2] > -1e-11 && m[3] == 0.0);
    }
}
