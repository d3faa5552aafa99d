//! The two special functions the Student-t predictive needs, for positive arguments only.
//!
//! The workspace has no special-function crate (no `libm`, `statrs` or `special` in the lock file),
//! and these are twenty lines, so they are written here rather than adding a dependency.

use std::f64::consts::PI;

/// Lanczos coefficients for g = 7, n = 9 (the Numerical Recipes / Godfrey set): relative error of
/// Γ below about 2e-15 over the positive reals.
const LANCZOS_G: f64 = 7.0;
const LANCZOS: [f64; 9] = [
    0.9999999999998099,
    676.5203681218851,
    -1259.1392167224028,
    771.3234287776531,
    -176.6150291621406,
    12.507343278686905,
    -0.13857109526572012,
    9.984369578019572e-06,
    1.5056327351493116e-07,
];

/// ln Γ(x) for x > 0 (Lanczos approximation).
///
/// Below 1/2 the recurrence Γ(x) = Γ(x + 1)/x is used instead of the reflection formula: only
/// positive arguments occur here, and the recurrence keeps tiny shape parameters (α0 = 1e-10)
/// accurate without a `sin`.
pub(crate) fn ln_gamma(x: f64) -> f64 {
    debug_assert!(x > 0.0, "ln_gamma is only used for positive arguments");
    if x < 0.5 {
        return ln_gamma(x + 1.0) - x.ln();
    }
    let z = x - 1.0;
    let mut a = LANCZOS[0];
    for (i, &c) in LANCZOS.iter().enumerate().skip(1) {
        a += c / (z + i as f64);
    }
    let t = z + LANCZOS_G + 0.5;
    0.5 * (2.0 * PI).ln() + (z + 0.5) * t.ln() - t + a.ln()
}

/// From this argument on, [`ln_gamma_half_ratio`] uses Stirling's series: its truncation error
/// there is below 1e-16, and it avoids subtracting two large ln Γ values.
const STIRLING_FROM: f64 = 16.0;

/// The Stirling-series coefficients B₂ₖ / (2k(2k − 1)), k = 1..5.
const STIRLING: [f64; 5] = [
    1.0 / 12.0,
    -1.0 / 360.0,
    1.0 / 1260.0,
    -1.0 / 1680.0,
    1.0 / 1188.0,
];

/// ln Γ(a + ½) − ln Γ(a) for a > 0: the Student-t normalising constant's Gamma ratio with
/// a = ν/2 = α.
///
/// For long runs α grows without bound (α_r = α0 + r/2) while the ratio is only about ½ ln α, so
/// the difference of two ln Γ values (each ≈ α ln α) would lose digits in proportion to α. Past
/// [`STIRLING_FROM`] the ratio is taken from the difference of the two Stirling series, arranged so
/// that nothing large cancels:
///
/// ln Γ(a + ½) − ln Γ(a) = ½ ln a + a·ln(1 + 1/(2a)) − ½ + Σₖ cₖ [(a + ½)^−(2k−1) − a^−(2k−1)].
pub(crate) fn ln_gamma_half_ratio(a: f64) -> f64 {
    debug_assert!(
        a > 0.0,
        "ln_gamma_half_ratio is only used for positive arguments"
    );
    if a < STIRLING_FROM {
        return ln_gamma(a + 0.5) - ln_gamma(a);
    }
    let b = a + 0.5;
    let (inv_a2, inv_b2) = (1.0 / (a * a), 1.0 / (b * b));
    let (mut pa, mut pb) = (1.0 / a, 1.0 / b);
    let mut series = 0.0;
    for c in STIRLING {
        series += c * (pb - pa);
        pa *= inv_a2;
        pb *= inv_b2;
    }
    0.5 * a.ln() + a * (0.5 / a).ln_1p() - 0.5 + series
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference values from CPython's `math.lgamma` (correct to about 1 ulp here).
    #[test]
    fn ln_gamma_matches_reference_values() {
        let cases: [(f64, f64); 11] = [
            (1e-10, 23.025_850_929_882_736),
            (0.1, 2.252_712_651_734_205_5),
            (0.5, 0.572_364_942_924_700_4),
            (1.0, 0.0),
            (1.5, -0.120_782_237_635_245_43),
            (2.0, 0.0),
            (3.7, 1.428_072_326_665_388_3),
            (10.0, 12.801_827_480_081_467),
            (33.3, 82.603_723_581_654_95),
            (100.0, 359.134_205_369_575_4),
            (1000.25, 5_906.947_268_271_117),
        ];
        for (x, want) in cases {
            let got = ln_gamma(x);
            let tol = 1e-14 * want.abs().max(1.0);
            assert!(
                (got - want).abs() <= tol,
                "ln_gamma({x}) = {got}, want {want}"
            );
        }
    }

    /// Exact values ln(Γ(n + ½)/Γ(n)) = ln((2n)! √π / (4ⁿ n! (n − 1)!)), on both sides of the switch to
    /// Stirling's series. Below the switch the ratio is a difference of two Lanczos values, each
    /// good to about 1e-15, hence the 1e-14 tolerance.
    #[test]
    fn half_ratio_matches_exact_integer_values() {
        let cases: [(f64, f64); 6] = [
            (1.0, -0.120_782_237_635_245_2),
            (2.0, 0.284_682_870_472_919_2),
            (5.0, 0.779_760_137_270_770_6),
            (16.0, 1.378_483_131_199_923),
            (20.0, 1.491_616_787_331_304_2),
            (50.0, 1.953_511_544_375_741_1),
        ];
        for (a, want) in cases {
            let got = ln_gamma_half_ratio(a);
            assert!(
                (got - want).abs() < 1e-14,
                "ratio({a}) = {got}, want {want}"
            );
        }
    }

    #[test]
    fn half_ratio_is_continuous_at_the_switch_and_asymptotic_far_out() {
        let below = ln_gamma(STIRLING_FROM + 0.5) - ln_gamma(STIRLING_FROM);
        assert!((ln_gamma_half_ratio(STIRLING_FROM) - below).abs() < 1e-14);
        // Far out the series' first terms are the answer: ½ ln a − 1/(8a) + 1/(192a³).
        let a = 1e6_f64;
        let want = 0.5 * a.ln() - 1.0 / (8.0 * a) + 1.0 / (192.0 * a * a * a);
        assert!((ln_gamma_half_ratio(a) - want).abs() < 1e-15);
    }
}
