//! An inlinable `sin_cos` for joint angles.
//!
//! Why: libm's `sincos` is an opaque call of ~115 instructions (glibc
//! 2.36, callgrind) and, measured on the benchmark machine, six of them took
//! about a third of a whole CRBA call. Joint angles are moderate (|q| of a
//! few rad), so a Cody–Waite reduction by π/2 and the fdlibm kernels
//! (`k_sin.c`, `k_cos.c`, < 1 ulp on |r| ≤ π/4) give libm-quality results
//! in ~45 inlined, branch-free instructions that the compiler can interleave
//! with the surrounding joint loop. Arguments outside `|x| < 2¹⁹·π/2`
//! (including NaN and ±∞) go to libm, so the function is exact-to-libm
//! quality everywhere.

// The constants are fdlibm's, digit for digit, so that they can be checked
// against the source; clippy would round them to 17 significant digits.
#![allow(clippy::excessive_precision)]

/// π/2 in three 33-bit pieces (fdlibm `e_rem_pio2.c`): `k·PIO2_1` and
/// `k·PIO2_2` are exact for |k| < 2²⁰.
const PIO2_1: f64 = 1.570_796_326_734_125_614_17e+00;
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
const PIO2_3: f64 = 2.022_266_248_711_166_455_80e-21;
const PIO2_3T: f64 = 8.478_427_660_368_899_569_97e-32;
/// Above this |x| the three-piece reduction loses exactness; use libm.
const LIMIT: f64 = 823_549.6;
/// 1.5·2⁵²: adding and subtracting it rounds to the nearest integer (ties
/// to even) without a libm `round` call (SSE2 has no `roundsd`).
const ROUND: f64 = 6_755_399_441_055_744.0;

/// `(sin x, cos x)`, within about 1 ulp of libm's (see the test).
#[inline(always)]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    // Written so that NaN fails the test and takes the libm path.
    if x.abs() >= LIMIT || x.is_nan() {
        return x.sin_cos();
    }
    sin_cos_reduced(x)
}

/// Whether [`sin_cos_reduced`] applies to `x` (|x| < 2¹⁹·π/2, not NaN).
#[inline(always)]
pub(crate) fn in_range(x: f64) -> bool {
    x.abs() < LIMIT
}

/// [`sin_cos`] without the range check: callers checked [`in_range`]. No
/// branch and no float-to-int conversion, so a loop over joints can keep it
/// in SIMD registers.
#[inline(always)]
pub(crate) fn sin_cos_reduced(x: f64) -> (f64, f64) {
    // t = k + 1.5·2⁵² holds k in its low mantissa bits: k mod 4 without a
    // float-to-int conversion.
    let t = x * std::f64::consts::FRAC_2_PI + ROUND;
    let n = t.to_bits();
    let kf = t - ROUND;
    let r = ((x - kf * PIO2_1) - kf * PIO2_2) - kf * PIO2_3;
    // The tail of the third piece, as fdlibm's `y[1]`.
    let rt = -kf * PIO2_3T;
    let z = r * r;
    // fdlibm __kernel_sin(r, rt, 1).
    const S1: f64 = -1.666_666_666_666_663_243_48e-01;
    const S2: f64 = 8.333_333_333_322_489_461_24e-03;
    const S3: f64 = -1.984_126_982_985_794_931_34e-04;
    const S4: f64 = 2.755_731_370_707_006_767_89e-06;
    const S5: f64 = -2.505_076_025_340_686_341_95e-08;
    const S6: f64 = 1.589_690_995_211_550_102_21e-10;
    let ps = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
    let v = z * r;
    let sin_r = r - ((z * (0.5 * rt - v * ps) - rt) - v * S1);
    // fdlibm __kernel_cos(r, rt).
    const C1: f64 = 4.166_666_666_666_660_190_37e-02;
    const C2: f64 = -1.388_888_888_887_410_957_49e-03;
    const C3: f64 = 2.480_158_728_947_672_941_78e-05;
    const C4: f64 = -2.755_731_435_139_066_330_35e-07;
    const C5: f64 = 2.087_572_321_298_174_827_90e-09;
    const C6: f64 = -1.135_964_755_778_819_482_65e-11;
    let pc = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let cos_r = w + (((1.0 - w) - hz) + (z * pc - r * rt));
    // Quadrant n = k mod 4: (s, c), (c, −s), (−s, −c), (−c, s).
    // Bit selects rather than `if`: the quadrant of a random angle is a coin
    // toss for the branch predictor.
    let swap = 0u64.wrapping_sub(n & 1);
    let (sb, cb) = (sin_r.to_bits(), cos_r.to_bits());
    let a = (sb & !swap) | (cb & swap);
    let b = (cb & !swap) | (sb & swap);
    let sign_s = (n & 2) << 62;
    let sign_c = (n.wrapping_add(1) & 2) << 62;
    (f64::from_bits(a ^ sign_s), f64::from_bits(b ^ sign_c))
}

#[cfg(test)]
mod tests {
    use super::sin_cos;

    #[test]
    fn matches_libm() {
        let mut worst = 0.0f64;
        let mut check = |x: f64| {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            // Absolute error against libm, in units of 2⁻⁵³ (half an ulp of 1).
            let e = ((s - s0).abs().max((c - c0).abs())) / f64::EPSILON * 2.0;
            worst = worst.max(e);
            assert!(
                e <= 4.0,
                "x = {x:e}: ({s:e}, {c:e}) vs libm ({s0:e}, {c0:e})"
            );
        };
        for i in -200_000..=200_000 {
            check(i as f64 * 1.0e-4);
            check(i as f64 * 0.0377);
        }
        for k in -40..=40 {
            // Near multiples of π/2, where the reduction cancels most.
            let m = k as f64 * std::f64::consts::FRAC_PI_2;
            for d in [0.0, 1e-12, -1e-12, 1e-6, -1e-6] {
                check(m + d);
            }
        }
        for x in [0.0, -0.0, 1e-300, 5e5, -8.2e5, 8.3e5, 1e9, f64::MAX] {
            check(x);
        }
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        assert!(sin_cos(f64::INFINITY).0.is_nan());
        assert!(worst <= 4.0);
    }
}
