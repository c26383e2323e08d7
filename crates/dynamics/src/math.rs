//! The transcendental functions of the trial path, computed the same way on every machine.
//!
//! `f64::sin` and friends call the platform's libm, and glibc picks a variant by CPU at run
//! time (FMA or not on x86-64), so the last bit of a result — and, after thousands of
//! periods of a closed loop, a trajectory — could depend on the machine. These call the pure
//! Rust `libm` crate instead (a port of musl's, plain IEEE 754 arithmetic, no run-time
//! dispatch), so a scenario and a seed give the same trajectory on any CPU. `sqrt`, `abs`,
//! `powi`, `min`/`max` and the basic operations are exact in IEEE 754 and stay as they are.
//!
//! `clippy.toml` in `dynamics`, `bilateral` and `sim_touch` disallows the `std` versions, so
//! a new call cannot slip in.

/// sin x.
#[inline]
pub fn sin(x: f64) -> f64 {
    libm::sin(x)
}

/// cos x.
#[inline]
pub fn cos(x: f64) -> f64 {
    libm::cos(x)
}

/// (sin x, cos x).
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    libm::sincos(x)
}

/// tan x.
#[inline]
pub fn tan(x: f64) -> f64 {
    libm::tan(x)
}

/// atan2(y, x) in (−π, π].
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    libm::atan2(y, x)
}

/// atan x.
#[inline]
pub fn atan(x: f64) -> f64 {
    libm::atan(x)
}

/// acos x in [0, π].
#[inline]
pub fn acos(x: f64) -> f64 {
    libm::acos(x)
}

/// e^x.
#[inline]
pub fn exp(x: f64) -> f64 {
    libm::exp(x)
}

/// ln x.
#[inline]
pub fn ln(x: f64) -> f64 {
    libm::log(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agree_with_the_platform_libm_to_an_ulp_or_two() {
        // Both are faithful (< 1 ulp); they may differ in the last bit, never more.
        let close = |a: f64, b: f64| (a - b).abs() <= 2.0 * f64::EPSILON * a.abs().max(b.abs());
        for k in -2000..=2000 {
            let x = f64::from(k) * 1.7e-3;
            #[allow(clippy::disallowed_methods)] // the reference
            let (s, c, e) = (x.sin(), x.cos(), x.exp());
            assert!(close(sin(x), s) && close(cos(x), c) && close(exp(x), e), "x = {x}");
            assert_eq!(sin_cos(x), (sin(x), cos(x)), "sincos is sin and cos");
        }
        assert_eq!(atan2(1.0, -1.0), 3.0 * std::f64::consts::FRAC_PI_4);
        assert_eq!(acos(-1.0), std::f64::consts::PI);
        assert_eq!(ln(1.0), 0.0);
    }

    #[test]
    fn known_bit_patterns_hold_on_every_machine() {
        // Golden values computed once by this implementation; a CPU-dependent libm would move
        // some of them.
        let got = [sin(0.5), cos(1.25), tan(0.3), atan2(0.2, 0.7), acos(0.1), exp(-2.5), ln(3.0)];
        let bits: Vec<u64> = got.iter().map(|v| v.to_bits()).collect();
        assert_eq!(bits, GOLDEN_BITS, "{got:?}");
    }

    const GOLDEN_BITS: [u64; 7] = [
        0x3fdeaee8744b05f0,
        0x3fd42e3dd88bd952,
        0x3fd3cc2a44e29998,
        0x3fd1cfa95f7a8dcf,
        0x3ff787b22ce3f590,
        0x3fb50385c094f425,
        0x3ff193ea7aad030a,
    ];
}
