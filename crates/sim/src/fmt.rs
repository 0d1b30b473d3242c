//! RINEX fixed-format helpers: header lines (content in columns 1–60, label in 61–80), Fortran D19.12
//! (written with `E`) and F14.3.

/// One header line: `content` left-justified in 60 columns (cut at 60), `label` in columns 61–80.
pub fn header_line(content: &str, label: &str) -> String {
    let c: String = content.chars().take(60).collect();
    format!("{c:<60}{label:<20}\n")
}

/// Fortran `D19.12` written with an `E` exponent: `" 1.234567890123E+04"`, `"-1.234567890123E-04"`.
pub fn d19_12(v: f64) -> String {
    // Two-digit exponents only: magnitudes below 1e-99 are written as zero (no RINEX quantity is that small).
    if v.abs() < 1e-99 || !v.is_finite() {
        return " 0.000000000000E+00".to_string();
    }
    // Rust's `{:.12E}` gives `1.234567890123E4`: rebuild the exponent as a sign and two digits.
    let s = format!("{:.12E}", v.abs());
    let (mant, exp) = s.split_once('E').unwrap_or((&s, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    let sign = if v < 0.0 { '-' } else { ' ' };
    let esign = if exp < 0 { '-' } else { '+' };
    format!("{sign}{mant}E{esign}{:02}", exp.abs())
}

/// Fortran `F14.3` (a value that rounds to zero is written as `0.000`, not `-0.000`), or `None` when the
/// value does not fit in 14 columns.
pub fn f14_3(v: f64) -> Option<String> {
    let v = if (v * 1000.0).round() == 0.0 { 0.0 } else { v };
    let s = format!("{v:14.3}");
    (s.len() == 14 && v.is_finite()).then_some(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fortran_formats() {
        assert_eq!(d19_12(12345.678901234567), " 1.234567890123E+04");
        assert_eq!(d19_12(-1.5e-10), "-1.500000000000E-10");
        assert_eq!(d19_12(0.0), " 0.000000000000E+00");
        assert_eq!(d19_12(5153.79589081), " 5.153795890810E+03");
        assert_eq!(d19_12(1.0e-300), " 0.000000000000E+00");
        for v in [1.0e-99, -9.999999999999e99, 0.1, 7.0] {
            assert_eq!(d19_12(v).len(), 19);
            let back: f64 = d19_12(v).trim().parse().unwrap();
            assert!((back - v).abs() <= v.abs() * 1e-12);
        }
        assert_eq!(f14_3(23456789.1234).as_deref(), Some("  23456789.123"));
        assert_eq!(f14_3(-0.0004).as_deref(), Some("         0.000"));
        assert!(f14_3(1.0e11).is_none());
        let h = header_line("G    4 C1C L1C D1C S1C", "SYS / # / OBS TYPES");
        assert_eq!(h.len(), 81);
        assert_eq!(&h[60..79], "SYS / # / OBS TYPES");
    }
}
