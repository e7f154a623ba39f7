//! A branch-free `exp` for f32 that the compiler vectorises (libm's `expf` is a call per element).
//!
//! Cody-Waite range reduction `x = n ln2 + r`, `|r| <= ln2/2`, a degree-7
//! Taylor polynomial for `e^r`, and `2^n` built from exponent bits in two
//! halves so that results stay exact down into the subnormals. Relative
//! error about 2e-7 (a couple of ulp) for normal results; NaN propagates,
//! overflow gives infinity, underflow 0.

const LOG2E: f32 = std::f32::consts::LOG2_E;
/// ln 2 split so that `n * LN2_HI` is exact for every `n` the clamp allows.
const LN2_HI: f32 = 0.693_359_4;
const LN2_LO: f32 = -2.121_944_4e-4;
/// Adding 1.5 * 2^23 rounds a float of magnitude below 2^22 to an integer,
/// which then sits in the low mantissa bits.
const ROUNDER: f32 = 12_582_912.0;

#[inline(always)]
pub fn exp(x: f32) -> f32 {
    // Beyond these bounds the result is 0 or infinity anyway; clamping keeps
    // the exponent arithmetic below in range.
    let xc = x.clamp(-104.0, 89.0);
    let t = xc * LOG2E + ROUNDER;
    let n_float = t - ROUNDER;
    let n = (t.to_bits() as i32).wrapping_sub(ROUNDER.to_bits() as i32);
    let r = (xc - n_float * LN2_HI) - n_float * LN2_LO;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0
                    + r * (1.0 / 24.0
                        + r * (1.0 / 120.0 + r * (1.0 / 720.0 + r * (1.0 / 5040.0)))))));
    // 2^n = 2^n1 * 2^n2, each half a normal float for |n| <= 150.
    let n1 = n >> 1;
    let n2 = n - n1;
    let s1 = f32::from_bits(((n1 + 127) as u32) << 23);
    let s2 = f32::from_bits(((n2 + 127) as u32) << 23);
    let y = p * s1 * s2;
    if x.is_nan() { x } else { y }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_f64_exp_across_the_range() {
        let mut worst = 0.0f64;
        let mut x = -87.0f32;
        while x < 88.7 {
            let want = (x as f64).exp();
            let got = exp(x) as f64;
            worst = worst.max(((got - want) / want).abs());
            x += 0.000_731;
        }
        assert!(worst < 3e-7, "worst relative error {worst}");
    }

    #[test]
    fn edges_overflow_underflow_and_nan() {
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(1000.0), f32::INFINITY);
        assert_eq!(exp(f32::INFINITY), f32::INFINITY);
        assert_eq!(exp(-1000.0), 0.0);
        assert_eq!(exp(f32::NEG_INFINITY), 0.0);
        assert!(exp(f32::NAN).is_nan());
        // Subnormal results are close in absolute terms.
        let x = -95.0f32;
        assert!((exp(x) as f64 - (x as f64).exp()).abs() < 1e-44);
        assert!(exp(88.72) > 3.3e38 && exp(88.72).is_finite());
    }
}
