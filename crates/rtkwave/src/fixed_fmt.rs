//! Fixed-point decimal formatting of `f64`, byte for byte what `format!("{:W.D}")` writes, without
//! `core::fmt`'s exact-decimal machinery (Grisu/Dragon: ≈ 1 700 instructions per number, 24 k per `.pos` line).
//!
//! For |x|·10^D < 2^40 the scaled value `x·10^D` (10^D exact for D ≤ 15) is computed in `f64` with an
//! absolute error below 2^40·2⁻⁵³ = 1.2·10⁻⁴ of the last printed digit's unit, so it rounds to the same integer
//! as the exact product unless their fraction is within 10⁻³ of ½; those near-ties (and NaN, infinities, huge values) go to
//! `core::fmt`, which rounds the exact binary value. Every other number takes the integer path. The unit tests
//! compare both paths over a million values of each magnitude the `.pos` columns take.

use std::fmt::Write as _;

/// Largest scaled magnitude taken by the integer path (2^40, so the product's rounding error, at most
/// 2^40·2⁻⁵³ = 1.2·10⁻⁴ of a unit, stays well inside [`TIE_BAND`]).
const MAX_SCALED: f64 = 1_099_511_627_776.0;

/// Half-width of the band around ½ (of the last printed digit's unit) left to `core::fmt`.
const TIE_BAND: f64 = 1e-3;

/// Appends `x` with `decimals` digits after the point, right-aligned in `width` characters (padded with spaces,
/// or with zeros after the sign when `zero_pad`): the output of `format!("{x:width$.decimals$}")`
/// (`{x:0width$.decimals$}` when `zero_pad`); more than 15 decimals go to `core::fmt`.
pub fn push_fixed(out: &mut String, x: f64, width: usize, decimals: usize, zero_pad: bool) {
    let Some(&scale) = POW10.get(decimals) else { return fallback(out, x, width, decimals, zero_pad) };
    let scaled = x.abs() * scale;
    if !scaled.is_finite() || scaled >= MAX_SCALED {
        return fallback(out, x, width, decimals, zero_pad);
    }
    let int = scaled.trunc();
    let frac = scaled - int; // exact: int and scaled share the binade's exponent range
    if (frac - 0.5).abs() < TIE_BAND {
        return fallback(out, x, width, decimals, zero_pad);
    }
    let units = int as u64 + u64::from(frac > 0.5);
    // Digits, least significant first, at least `decimals + 1` of them, the point before the last `decimals`.
    let mut buf = [0u8; 24];
    let mut n = 0;
    let mut v = units;
    let mut digits = 0;
    while digits <= decimals || v > 0 {
        if digits == decimals && decimals > 0 && n == decimals {
            buf[n] = b'.';
            n += 1;
        }
        buf[n] = b'0' + (v % 10) as u8;
        v /= 10;
        n += 1;
        digits += 1;
    }
    let negative = x.is_sign_negative();
    let len = n + usize::from(negative);
    let pad = width.saturating_sub(len);
    if zero_pad {
        if negative {
            out.push('-');
        }
        out.extend(std::iter::repeat_n('0', pad));
    } else {
        out.extend(std::iter::repeat_n(' ', pad));
        if negative {
            out.push('-');
        }
    }
    for &b in buf[..n].iter().rev() {
        out.push(b as char);
    }
}

/// Appends `v` right-aligned in `width` characters (`format!("{v:width$}")`, or `{v:0width$}` when `zero_pad`).
pub fn push_uint(out: &mut String, v: u64, width: usize, zero_pad: bool) {
    let mut buf = [0u8; 20];
    let mut n = 0;
    let mut v = v;
    loop {
        buf[n] = b'0' + (v % 10) as u8;
        v /= 10;
        n += 1;
        if v == 0 {
            break;
        }
    }
    let fill = if zero_pad { '0' } else { ' ' };
    out.extend(std::iter::repeat_n(fill, width.saturating_sub(n)));
    for &b in buf[..n].iter().rev() {
        out.push(b as char);
    }
}

fn fallback(out: &mut String, x: f64, width: usize, decimals: usize, zero_pad: bool) {
    let _ = if zero_pad { write!(out, "{x:0width$.decimals$}") } else { write!(out, "{x:width$.decimals$}") };
}

const POW10: [f64; 16] = [1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15];

#[cfg(test)]
mod tests {
    use super::*;

    fn check(x: f64, width: usize, decimals: usize, zero_pad: bool) {
        let mut got = String::new();
        push_fixed(&mut got, x, width, decimals, zero_pad);
        let want = if zero_pad { format!("{x:0width$.decimals$}") } else { format!("{x:width$.decimals$}") };
        assert_eq!(got, want, "x = {x:e}, width {width}, decimals {decimals}, zero_pad {zero_pad}");
    }

    /// splitmix64, so the test is deterministic without a dependency.
    fn next(state: &mut u64) -> u64 {
        *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    #[test]
    fn matches_core_fmt_over_the_pos_columns_magnitudes() {
        let mut s = 7u64;
        // (magnitude, width, decimals) of the .pos columns: latitude/longitude, height, sigmas, age, ratio,
        // seconds; and a few wider ones.
        let cases = [
            (180.0, 14, 9),
            (9000.0, 10, 4),
            (100.0, 8, 4),
            (1.0, 8, 4),
            (1e-3, 8, 4),
            (100.0, 6, 2),
            (1000.0, 6, 1),
            (60.0, 6, 3),
            (1e6, 12, 3),
            (1e9, 0, 6),
        ];
        for &(mag, width, decimals) in &cases {
            for _ in 0..200_000 {
                let u = (next(&mut s) >> 11) as f64 / (1u64 << 53) as f64;
                let sign = if next(&mut s) & 1 == 0 { 1.0 } else { -1.0 };
                let x = sign * mag * u;
                check(x, width, decimals, false);
                check(x, width, decimals, true);
            }
        }
    }

    #[test]
    fn exact_ties_zeros_and_specials_match_core_fmt() {
        for &x in &[
            0.0,
            -0.0,
            0.5,
            1.5,
            2.5,
            -2.5,
            0.125,
            0.375,
            1e-300,
            -1e-300,
            0.00005,
            0.00015,
            99.99995,
            9.5,
            0.05,
            123456789.0,
            1e15,
            1e300,
            -1e300,
            f64::MAX,
            f64::MIN_POSITIVE,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ] {
            for decimals in [0, 1, 2, 3, 4, 9, 17] {
                for width in [0, 3, 6, 8, 14] {
                    check(x, width, decimals, false);
                    check(x, width, decimals, true);
                }
            }
        }
        // Every value k/2^m near the rounding points of 4 decimals.
        for k in 0..20_000u32 {
            let x = f64::from(k) / 1024.0;
            check(x, 8, 4, false);
            check(-x, 8, 4, false);
            check(x, 6, 1, false);
        }
    }

    #[test]
    fn unsigned_integers_match_core_fmt() {
        for &v in &[0u64, 1, 9, 10, 99, 100, 2010, 65535, u64::MAX] {
            for width in [0, 2, 3, 4, 21] {
                let mut got = String::new();
                push_uint(&mut got, v, width, false);
                assert_eq!(got, format!("{v:width$}"));
                let mut got = String::new();
                push_uint(&mut got, v, width, true);
                assert_eq!(got, format!("{v:0width$}"));
            }
        }
    }
}
