//! Special functions the closed-form beam integral needs: the scaled complementary error
//! function `erfcx(x) = e^(x²) erfc(x)` (Numerical Recipes' Chebyshev fit `erfcc`, relative error
//! below 1.2e-7 for all x ≥ 0), `erf`, and the integral of a Gaussian times an exponential,
//! `∫ exp(e0 − A u² − k u) du`, evaluated without overflow in every regime (thin crossing,
//! oblique, end-on). Hand-written because std has no erf and the exact stable combination below is
//! specific to this problem.

use std::f64::consts::PI;

/// `e^(x²) erfc(x)` for `x ≥ 0` (Press et al., Numerical Recipes, `erfcc`).
#[must_use]
pub fn erfcx(x: f64) -> f64 {
    debug_assert!(x >= 0.0 || x.is_nan());
    let t = 1.0 / (1.0 + 0.5 * x);
    t * (-1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98
                                + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77)))))))))
        .exp()
}

/// The error function, accurate to ~1e-7 relative (series near 0, `1 − erfc` elsewhere).
#[must_use]
pub fn erf(x: f64) -> f64 {
    let ax = x.abs();
    let v = if ax < 0.5 {
        // Maclaurin series: 2/√π Σ (−1)^n x^(2n+1) / (n! (2n+1)).
        let x2 = ax * ax;
        let mut term = ax;
        let mut sum = ax;
        for n in 1..12 {
            term *= -x2 / n as f64;
            sum += term / (2 * n + 1) as f64;
        }
        sum * 2.0 / PI.sqrt()
    } else {
        1.0 - (-ax * ax).exp() * erfcx(ax)
    };
    v.copysign(x)
}

/// `∫_lo^hi exp(e0 − A u² − k u) du` for `A ≥ 0`, `lo < hi` (`hi` may be +∞ when `A > 0` or
/// `k > 0`). The exponent is assumed ≤ ~0 over `[lo, hi]` (a physical transmittance), which keeps
/// every branch below free of overflow.
#[must_use]
pub fn gauss_exp_integral(a: f64, k: f64, lo: f64, hi: f64, e0: f64) -> f64 {
    if hi <= lo {
        return 0.0;
    }
    let term = |u: f64| -> f64 {
        if u.is_infinite() {
            0.0
        } else {
            (e0 - a * u * u - k * u).exp()
        }
    };
    if a < 1e-300 {
        // No Gaussian: a pure exponential (a beam seen exactly end-on).
        if k.abs() < 1e-300 {
            return if hi.is_finite() {
                (hi - lo) * e0.exp()
            } else {
                0.0
            };
        }
        return (term(lo) - term(hi)) / k;
    }
    let sa = a.sqrt();
    let w0 = -k / (2.0 * a); // peak of the integrand
    let xa = sa * (lo - w0);
    let xb = if hi.is_infinite() {
        f64::INFINITY
    } else {
        sa * (hi - w0)
    };
    let pref = PI.sqrt() / (2.0 * sa);
    if xa >= 0.0 {
        // Both limits right of the peak: e^(k²/4A) erfc(x) = term · erfcx(x).
        let tb = if xb.is_infinite() {
            0.0
        } else {
            term(hi) * erfcx(xb)
        };
        pref * (term(lo) * erfcx(xa) - tb)
    } else if xb <= 0.0 {
        // Both limits left of the peak.
        pref * (term(hi) * erfcx(-xb) - term(lo) * erfcx(-xa))
    } else {
        // Peak inside: its value e^(e0 + k²/4A) is the largest integrand value, ≤ ~1.
        let peak = (e0 + k * k / (4.0 * a)).exp();
        // erf(±6) = ±1 to 2e-17: a thin beam crossed well inside the limits needs no erf.
        let fb = if xb > 6.0 { 1.0 } else { erf(xb) };
        let fa = if xa < -6.0 { -1.0 } else { erf(xa) };
        pref * peak * (fb - fa)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn erf_matches_tables() {
        // Abramowitz & Stegun Table 7.1.
        assert_relative_eq!(erf(0.1), 0.112_462_916, max_relative = 1e-7);
        assert_relative_eq!(erf(0.5), 0.520_499_878, max_relative = 1e-7);
        assert_relative_eq!(erf(1.0), 0.842_700_793, max_relative = 1e-7);
        assert_relative_eq!(erf(-2.0), -0.995_322_265, max_relative = 1e-7);
        assert_relative_eq!(erfcx(10.0), 0.056_140_992_743, max_relative = 1e-6);
    }

    fn brute(a: f64, k: f64, lo: f64, hi: f64, e0: f64) -> f64 {
        let n = 200_000;
        let h = (hi - lo) / n as f64;
        (0..n)
            .map(|i| {
                let u = lo + (i as f64 + 0.5) * h;
                (e0 - a * u * u - k * u).exp() * h
            })
            .sum()
    }

    #[test]
    fn integral_matches_quadrature_in_every_regime() {
        for &(a, k, lo, hi, e0) in &[
            (1e6, 0.3, -0.01, 0.01, -1.0),   // thin crossing, peak inside
            (1e6, 0.3, 0.001, 0.01, -1.0),   // right tail
            (1e6, 0.3, -0.01, -0.002, -1.0), // left tail
            (1e-3, 0.3, 0.0, 40.0, -0.5),    // nearly end-on
            (0.0, 0.3, 0.0, 5.0, -0.2),      // exactly end-on
            (0.0, 0.0, 0.0, 5.0, -0.2),      // end-on without attenuation difference
            (2.0, 0.01, -3.0, 3.0, 0.0),
        ] {
            let exact = brute(a, k, lo, hi, e0);
            let got = gauss_exp_integral(a, k, lo, hi, e0);
            assert_relative_eq!(got, exact, max_relative = 2e-6);
        }
        // Infinite upper limit.
        let got = gauss_exp_integral(1.0, 0.5, 0.0, f64::INFINITY, 0.0);
        assert_relative_eq!(got, brute(1.0, 0.5, 0.0, 12.0, 0.0), max_relative = 2e-6);
    }
}
