//! Special functions for the statistical tests: ln Γ, the regularised incomplete gamma function, the
//! chi-square distribution and its quantile, and the standard normal distribution.
//!
//! - ln Γ: Lanczos (1964) approximation, g = 7, 9 coefficients (relative error ≈ 1e-15).
//! - P(a, x), Q(a, x): power series for x < a + 1, Legendre continued fraction (modified Lentz) otherwise
//!   (Abramowitz & Stegun 6.5.29, 6.5.31).
//! - χ² quantile: Wilson–Hilferty (1931) start, refined by Newton steps on whichever tail of the regularised
//!   gamma function is smaller (so the upper tail at α = 0.001 keeps full relative precision).
//! - Φ(x) = ½(1 + erf(x/√2)) with erf(y) = P(½, y²).

const LANCZOS: [f64; 9] = [
    0.999_999_999_999_809_9,
    676.520_368_121_885_1,
    -1_259.139_216_722_402_8,
    771.323_428_777_653_1,
    -176.615_029_162_140_6,
    12.507_343_278_686_905,
    -0.138_571_095_265_720_12,
    9.984_369_578_019_572e-6,
    1.505_632_735_149_311_6e-7,
];

/// ln Γ(x) for x > 0.
pub fn ln_gamma(x: f64) -> f64 {
    if x < 0.5 {
        // Reflection: Γ(x) Γ(1 − x) = π / sin(πx).
        let s = (core::f64::consts::PI * x).sin();
        return (core::f64::consts::PI / s).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = LANCZOS[0];
    let t = x + 7.5;
    for (i, &c) in LANCZOS.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * core::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// (P(a, x), Q(a, x)): the lower and upper regularised incomplete gamma functions, a > 0, x ≥ 0.
pub fn regularized_gamma(a: f64, x: f64) -> (f64, f64) {
    if !(a > 0.0) || x.is_nan() {
        return (f64::NAN, f64::NAN);
    }
    if x <= 0.0 {
        return (0.0, 1.0);
    }
    if x.is_infinite() {
        return (1.0, 0.0);
    }
    let ln_pre = a * x.ln() - x - ln_gamma(a);
    if x < a + 1.0 {
        // Series: P = e^{-x} x^a / Γ(a+1) · Σ x^k / ((a+1)…(a+k)).
        let mut term = 1.0 / a;
        let mut sum = term;
        let mut ap = a;
        for _ in 0..1000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-17 {
                break;
            }
        }
        let p = (ln_pre.exp() * sum).min(1.0);
        (p, 1.0 - p)
    } else {
        // Continued fraction for Q (modified Lentz).
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..1000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-16 {
                break;
            }
        }
        let q = (ln_pre.exp() * h).min(1.0);
        (1.0 - q, q)
    }
}

/// Chi-square cumulative distribution function F(x; k) = P(k/2, x/2).
pub fn chi_square_cdf(x: f64, dof: u32) -> f64 {
    regularized_gamma(0.5 * f64::from(dof), 0.5 * x).0
}

/// Chi-square probability density f(x; k).
pub fn chi_square_pdf(x: f64, dof: u32) -> f64 {
    if x <= 0.0 {
        return if dof == 2 { 0.5 } else { 0.0 };
    }
    let h = 0.5 * f64::from(dof);
    ((h - 1.0) * x.ln() - 0.5 * x - h * core::f64::consts::LN_2 - ln_gamma(h)).exp()
}

/// Upper-tail chi-square quantile χ²_{k,α}: the x with P(χ²_k > x) = α, for 0 < α < 1 and k ≥ 1.
///
/// Returns NaN for parameters out of range. Accurate to ~1e-12 relative.
pub fn chi_square_quantile_upper(alpha: f64, dof: u32) -> f64 {
    if !(alpha > 0.0 && alpha < 1.0) || dof == 0 {
        return f64::NAN;
    }
    let k = f64::from(dof);
    // Wilson–Hilferty: (χ²/k)^{1/3} ≈ N(1 − 2/(9k), 2/(9k)).
    let z = normal_quantile_approx(1.0 - alpha);
    let c = 2.0 / (9.0 * k);
    let mut x = k * (1.0 - c + z * c.sqrt()).powi(3);
    if !(x > 0.0) {
        x = k * 0.1;
    }
    for _ in 0..100 {
        let (p, q) = regularized_gamma(0.5 * k, 0.5 * x);
        // g(x) = tail(x) − target, with the smaller tail for precision; dg/dx = ∓ pdf.
        let g = if q < 0.5 { -(q - alpha) } else { p - (1.0 - alpha) };
        let f = chi_square_pdf(x, dof);
        if !(f > 0.0) {
            break;
        }
        let mut step = g / f;
        // Keep x positive: at most halve it.
        if x - step <= 0.0 {
            step = 0.5 * x;
        }
        x -= step;
        if step.abs() <= 1e-14 * x {
            break;
        }
    }
    x
}

/// Standard normal cumulative distribution Φ(x).
pub fn normal_cdf(x: f64) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    let erf = regularized_gamma(0.5, 0.5 * x * x);
    if x >= 0.0 {
        0.5 * (1.0 + erf.0)
    } else {
        0.5 * erf.1
    }
}

/// erf(y) for y ≥ 0 (NaN for negative or NaN input), to ~1e-16 absolute, without the incomplete gamma
/// function: for y < 2 the positive series erf(y) = (2/√π) e^{−y²} Σ_k (2y²)^k y / (1·3·…·(2k+1))
/// (Abramowitz & Stegun 7.1.6; no cancellation), for y ≥ 2 erf = 1 − erfc with erfc from the Laplace
/// continued fraction erfc(y) = e^{−y²}/√π · 1/(y + ½/(y + 1/(y + (3/2)/(y + 2/(y + …))))) (A&S 7.1.14)
/// evaluated bottom-up at a fixed depth that makes its truncation error negligible against 1 − erfc; 1 for
/// y > 6 (erfc(6) = 2.2e-17 < ½ ulp(1)).
///
/// It is the building block of [`crate::bootstrap_success_rate`], where it replaced Φ through
/// [`regularized_gamma`] (several times faster; agrees to 2e-15, tested).
pub fn erf_nonnegative(y: f64) -> f64 {
    if !(y >= 0.0) {
        return f64::NAN;
    }
    if y > 6.0 {
        return 1.0;
    }
    const FRAC_2_SQRT_PI: f64 = core::f64::consts::FRAC_2_SQRT_PI;
    let y2 = y * y;
    if y < 2.0 {
        let two_y2 = 2.0 * y2;
        let (mut t, mut sum) = (y, y);
        let mut k = 1.0;
        while t > sum * 1e-17 {
            t *= two_y2 / (2.0 * k + 1.0);
            sum += t;
            k += 1.0;
        }
        return FRAC_2_SQRT_PI * (-y2).exp() * sum;
    }
    // Depth: enough for 1e-17 absolute on erfc at each y (checked against the incomplete-gamma route).
    let depth = if y < 3.0 {
        40
    } else if y < 4.0 {
        24
    } else {
        14
    };
    let mut f = y;
    for k in (1..=depth).rev() {
        f = y + 0.5 * f64::from(k) / f;
    }
    let erfc = 0.5 * FRAC_2_SQRT_PI * (-y2).exp() / f;
    1.0 - erfc
}

/// Two-sided standard normal critical value k with P(|N(0,1)| > k) = α (e.g. 3.2905 for α = 0.001), computed
/// as √χ²_{1,α}.
pub fn normal_critical_two_sided(alpha: f64) -> f64 {
    chi_square_quantile_upper(alpha, 1).sqrt()
}

/// Φ⁻¹(p) to ~4.5e-4 (Abramowitz & Stegun 26.2.23): only a starting value for the Newton refinement.
fn normal_quantile_approx(p: f64) -> f64 {
    let (pp, sign) = if p < 0.5 { (p, -1.0) } else { (1.0 - p, 1.0) };
    let t = (-2.0 * pp.ln()).sqrt();
    let num = 2.515_517 + 0.802_853 * t + 0.010_328 * t * t;
    let den = 1.0 + 1.432_788 * t + 0.189_269 * t * t + 0.001_308 * t * t * t;
    sign * (t - num / den)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ln_gamma_known_values() {
        // Γ(1) = Γ(2) = 1, Γ(1/2) = √π, Γ(10) = 362880.
        assert!(ln_gamma(1.0).abs() < 1e-14);
        assert!(ln_gamma(2.0).abs() < 1e-14);
        assert!((ln_gamma(0.5) - 0.5 * core::f64::consts::PI.ln()).abs() < 1e-14);
        assert!((ln_gamma(10.0) - 362_880f64.ln()).abs() < 1e-12);
    }

    #[test]
    fn chi_square_table_values() {
        // Standard tables (e.g. NIST/SEMATECH e-Handbook §1.3.6.7.4), upper-tail critical values, 3 decimals.
        let table: [(u32, f64, f64); 15] = [
            (1, 0.05, 3.841),
            (1, 0.01, 6.635),
            (1, 0.001, 10.828),
            (2, 0.05, 5.991),
            (2, 0.01, 9.210),
            (2, 0.001, 13.816),
            (4, 0.05, 9.488),
            (10, 0.05, 18.307),
            (10, 0.01, 23.209),
            (10, 0.001, 29.588),
            (30, 0.05, 43.773),
            (30, 0.01, 50.892),
            (30, 0.001, 59.703),
            (100, 0.05, 124.342),
            (100, 0.001, 149.449),
        ];
        for (k, a, expect) in table {
            let x = chi_square_quantile_upper(a, k);
            assert!((x - expect).abs() < 6e-4, "chi2({k}, {a}) = {x}, table {expect}");
            // And the CDF inverts it to near machine precision.
            let back = 1.0 - chi_square_cdf(x, k);
            assert!((back - a).abs() < 1e-12 * a.max(1e-3) * 1e3, "tail {back} vs {a}");
        }
    }

    #[test]
    fn lom_critical_values_method_notes() {
        // METHOD-NOTES §2 table of F_α(q, ∞) = χ²_{q,α}/q.
        let table: [(u32, [f64; 3]); 7] = [
            (4, [2.372, 3.319, 4.617]),
            (6, [2.099, 2.802, 3.743]),
            (8, [1.938, 2.511, 3.266]),
            (10, [1.831, 2.321, 2.959]),
            (12, [1.752, 2.185, 2.742]),
            (16, [1.644, 2.000, 2.453]),
            (20, [1.571, 1.878, 2.266]),
        ];
        for (q, vals) in table {
            for (a, v) in [0.05, 0.01, 0.001].into_iter().zip(vals) {
                let t = chi_square_quantile_upper(a, q) / f64::from(q);
                assert!((t - v).abs() < 6e-4, "q={q} a={a}: {t} vs {v}");
            }
        }
    }

    #[test]
    fn exact_two_dof_quantile() {
        // χ²_2 is exponential with mean 2: χ²_{2,α} = −2 ln α exactly.
        for a in [0.5, 0.1, 0.01, 1e-6] {
            let x = chi_square_quantile_upper(a, 2);
            assert!((x - (-2.0 * f64::ln(a))).abs() < 1e-11 * x, "{x}");
        }
    }

    #[test]
    fn erf_agrees_with_the_incomplete_gamma_route() {
        // erf(y) = 2Φ(y√2) − 1 = P(½, y²), on a fine grid through both branches and their joins.
        let (mut worst, mut at, mut worst_cf): (f64, f64, f64) = (0.0, 0.0, 0.0);
        for i in 0..=6000 {
            let y = i as f64 * 0.001;
            let reference = regularized_gamma(0.5, y * y).0;
            let e = erf_nonnegative(y);
            if (e - reference).abs() > worst {
                (worst, at) = ((e - reference).abs(), y);
            }
            if y >= 2.0 {
                worst_cf = worst_cf.max((e - reference).abs());
            }
        }
        // The series accumulates ~(2y² + 2)ε of relative rounding (its terms are running products):
        // 2e-15 at y → 2; the continued-fraction branch is at the ulp level of 1.
        assert!(worst < 2e-15, "max |erf − P(½, y²)| = {worst:e} at y = {at}");
        assert!(worst_cf <= 4.0 * f64::EPSILON, "continued fraction: {worst_cf:e}");
        // Known values (A&S Table 7.1): erf(0.5) = 0.520499877813047, erf(1) = 0.842700792949715,
        // erf(2) = 0.995322265018953.
        assert!((erf_nonnegative(0.5) - 0.520_499_877_813_047).abs() < 1e-15);
        assert!((erf_nonnegative(1.0) - 0.842_700_792_949_715).abs() < 1e-15);
        assert!((erf_nonnegative(2.0) - 0.995_322_265_018_953).abs() < 1e-15);
        assert!(erf_nonnegative(-1.0).is_nan());
        assert_eq!(erf_nonnegative(7.0), 1.0);
    }

    #[test]
    fn normal_values() {
        assert!((normal_cdf(0.0) - 0.5).abs() < 1e-15);
        assert!((normal_cdf(1.0) - 0.841_344_746_068_542_9).abs() < 1e-14);
        assert!((normal_cdf(1.96) - 0.975_002_104_851_780_1).abs() < 1e-14);
        assert!((normal_cdf(-3.0) - 0.001_349_898_031_630_094_6).abs() < 1e-16);
        assert!((normal_critical_two_sided(0.05) - 1.959_963_984_540_054).abs() < 1e-10);
        assert!((normal_critical_two_sided(0.001) - 3.290_526_731_491_926).abs() < 1e-10);
    }
}
