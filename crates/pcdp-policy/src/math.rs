//! The elementwise functions of the networks in float32, written branch-free so loops over them
//! vectorise: `exp`, `erf` and the GELU and Mish activations built on them; and an 8 x 8
//! transpose.

/// `rows` transposed, `[i][j]` to `[j][i]`, in shuffles of 8-lane vectors (`wide`'s safe SIMD).
#[inline(always)]
pub fn transpose8(rows: [[f32; 8]; 8]) -> [[f32; 8]; 8] {
    use wide::{bytemuck::cast, u32x8};
    u32x8::transpose(rows.map(cast::<[f32; 8], u32x8>)).map(cast::<u32x8, [f32; 8]>)
}

/// The exact (erf) GELU of `torch.nn.GELU()`.
#[inline(always)]
pub fn gelu_one(v: f32) -> f32 {
    0.5 * v * (1.0 + erf(v * std::f32::consts::FRAC_1_SQRT_2))
}

/// `erf(x)` in float32 by Eigen's rational approximation (`generic_fast_erf_float`, within a
/// few ULP of the correctly rounded value), its polynomials in fused multiply-adds as Eigen's
/// `pmadd`: branch-free, so the GELU loop vectorises.
#[inline(always)]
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
    // No clamp: beyond 3.92 the ratio (however large) is not the result.
    let x2 = x * x;
    let p = ALPHA[1..]
        .iter()
        .fold(ALPHA[0], |acc, &a| acc.mul_add(x2, a))
        * x;
    let q = BETA[1..].iter().fold(BETA[0], |acc, &b| acc.mul_add(x2, b));
    // erf rounds to +-1 in float32 beyond 3.92 (1 - 1.2e-8); the ratio does not quite.
    if x.abs() >= 3.92 {
        1.0f32.copysign(x)
    } else {
        p / q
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

    #[test]
    fn erf_is_within_float_precision_of_libm() {
        let worst = (-6000..=6000)
            .map(|i| i as f32 / 1000.0)
            .map(|x| (erf(x) - libm::erff(x)).abs())
            .fold(0.0f32, f32::max);
        assert!(worst < 5e-7, "{worst}");
        for (x, want) in [(4.5f32, 1.0f32), (-1e30, -1.0), (f32::INFINITY, 1.0)] {
            assert_eq!(erf(x), want, "erf({x})");
        }
        assert!(erf(f32::NAN).is_nan());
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
        let x = [-1.0f32, 0.0, 2.0, 30.0].map(gelu_one);
        assert!((x[0] + 0.158_655_3).abs() < 1e-6 && x[1] == 0.0);
        assert!((x[2] - 1.954_5).abs() < 1e-3 && x[3] == 30.0);
        let m = [1.0f32, -2.0, 25.0].map(mish_one);
        assert!((m[0] - 0.865_098).abs() < 1e-5);
        assert!((m[1] + 0.252_501).abs() < 1e-5 && m[2] == 25.0);
    }
}
