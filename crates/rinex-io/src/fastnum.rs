//! Byte-level parsing of FORTRAN fixed-column numbers for the native record decoder
//! ([`crate::records`]): `F14.3` observation values, `F11.7` seconds, `F12.9`/`F15.12` clock
//! offsets, `I1`–`I4` integers.
//!
//! Exactness: a decimal with an integer mantissa `m < 2^53` and `k ≤ 22` fraction digits is
//! `m / 10^k` with both operands exact in binary64, so one IEEE division gives the correctly rounded
//! value (Clinger 1990, "How to read floating point numbers accurately", the fast path) — the same
//! double `str::parse::<f64>` (correctly rounded) returns. `F14.3` has at most 13 digits, so every
//! value written by the format takes this path; anything else (exponents, `+`, more digits) goes to
//! the general parser. The common `F14.3` spelling is read eight digits at a time (SWAR: the digit
//! bytes of a little-endian `u64` combined pairwise, ×10, ×100, ×10⁴).

/// Exact powers of ten (all representable in f64 up to 1e22).
const POW10: [f64; 16] = [1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15];

const HIGH: u64 = 0x8080_8080_8080_8080;
const ZEROS: u64 = 0x3030_3030_3030_3030;
const SPACES: u64 = 0x2020_2020_2020_2020;

/// The value of eight ASCII digits (first character in the lowest byte).
#[inline]
fn swar8(x: u64) -> u64 {
    let mut v = x - ZEROS;
    v = (v * 10 + (v >> 8)) & 0x00FF_00FF_00FF_00FF;
    v = (v * 100 + (v >> 16)) & 0x0000_FFFF_0000_FFFF;
    (v * 10_000 + (v >> 32)) & 0xFFFF_FFFF
}

/// High bit of every byte of `x` (ASCII) that is a digit.
#[inline]
fn digit_mask(x: u64) -> u64 {
    // c + 0x50 has its high bit set iff c ≥ '0'; c + 0x46 iff c ≥ ':' (no carries: c < 0x80).
    let ge0 = x.wrapping_add(0x5050_5050_5050_5050);
    let ge10 = x.wrapping_add(0x4646_4646_4646_4646);
    ge0 & !ge10 & HIGH
}

/// Eight digits, or `None`.
#[inline]
fn all8(x: u64) -> Option<u64> {
    (x & HIGH == 0 && digit_mask(x) == HIGH).then(|| swar8(x))
}

/// `[blanks][-]digits` in eight bytes (digits possibly none): (negative, value).
#[inline]
fn lead8(x: u64) -> Option<(bool, u64)> {
    if x & HIGH != 0 {
        return None;
    }
    let digits = digit_mask(x);
    let nondigits = !digits & HIGH;
    // Bytes before the first digit (lowest bytes come first in the text).
    let k = if digits == 0 { 8 } else { (digits.trailing_zeros() / 8) as usize };
    if k < 8 && nondigits >> (8 * k) != 0 {
        return None;
    }
    let low = if k == 8 { u64::MAX } else { (1u64 << (8 * k)) - 1 };
    let lead = x & low;
    let neg = if lead == SPACES & low {
        false
    } else {
        // k ≥ 1 here: a leading part that is not all blanks must end with the sign.
        let before = (1u64 << (8 * (k - 1))) - 1;
        if lead != (SPACES & before) | (0x2D << (8 * (k - 1))) {
            return None;
        }
        true
    };
    Some((neg, swar8((x & !low) | (ZEROS & low))))
}

/// The common `F14.3` spelling: 14 bytes, `[blanks][-]digits.ddd`, point in column 10.
#[inline]
fn f14_3(b: &[u8]) -> Option<f64> {
    let b: &[u8; 14] = b.try_into().ok()?;
    if b[10] != b'.' {
        return None;
    }
    let (d1, d2, d3) = (b[11].wrapping_sub(b'0'), b[12].wrapping_sub(b'0'), b[13].wrapping_sub(b'0'));
    if d1 > 9 || d2 > 9 || d3 > 9 {
        return None;
    }
    let x = u64::from_le_bytes([b[2], b[3], b[4], b[5], b[6], b[7], b[8], b[9]]);
    let digit = |c: u8| c.is_ascii_digit().then(|| u64::from(c - b'0'));
    let (neg, int) = match (b[0], b[1]) {
        (b' ', b' ') => lead8(x)?,
        (b' ', b'-') => (true, all8(x)?),
        (b' ' | b'-', d) => (b[0] == b'-', digit(d)? * 100_000_000 + all8(x)?),
        (d0, d1) => (false, (digit(d0)? * 10 + digit(d1)?) * 100_000_000 + all8(x)?),
    };
    let m = int * 1000 + u64::from(d1) * 100 + u64::from(d2) * 10 + u64::from(d3);
    // m ≤ 10^13 − 1 < 2^53: exact; one correctly rounded division.
    let v = m as f64 / 1000.0;
    Some(if neg { -v } else { v })
}

/// Parses a FORTRAN `F` field (`F14.3`, `F11.7`, `F12.9`, `F15.12`); `Ok(None)` when blank, `Err`
/// when it is not a finite number.
#[inline]
pub(crate) fn parse_fixed(b: &[u8]) -> Result<Option<f64>, ()> {
    match f14_3(b) {
        Some(v) => Ok(Some(v)),
        None => parse_general(b),
    }
}

/// [`parse_fixed`] for the spellings other than the common `F14.3` one.
#[inline(never)]
fn parse_general(b: &[u8]) -> Result<Option<f64>, ()> {
    let mut i = 0;
    let mut end = b.len();
    while i < end && b[i] == b' ' {
        i += 1;
    }
    while end > i && b[end - 1] == b' ' {
        end -= 1;
    }
    if i == end {
        return Ok(None);
    }
    let s = &b[i..end];
    let (neg, digits) = if s[0] == b'-' { (true, &s[1..]) } else { (false, s) };
    let mut mantissa: u64 = 0;
    let mut n_digits = 0usize;
    let mut n_frac = 0usize;
    let mut point = false;
    let mut fast = true;
    for &c in digits {
        match c {
            b'0'..=b'9' if n_digits < 15 => {
                mantissa = mantissa * 10 + u64::from(c - b'0');
                n_digits += 1;
                n_frac += usize::from(point);
            }
            b'.' if !point => point = true,
            _ => {
                fast = false;
                break;
            }
        }
    }
    if fast && n_digits > 0 {
        // m < 10^15 < 2^53 and 10^k (k ≤ 15) are exact: the quotient is correctly rounded.
        let v = mantissa as f64 / POW10[n_frac];
        return Ok(Some(if neg { -v } else { v }));
    }
    let t = std::str::from_utf8(s).map_err(|_| ())?;
    crate::fields::parse_f64(t).map(Some).ok_or(())
}

/// An integer field (`I1`–`I4`): blanks around, optional sign, digits — what
/// `str::trim().parse::<i64>()` accepts for ASCII text. `None` when blank or not an integer.
pub(crate) fn parse_int(b: &[u8]) -> Option<i64> {
    let t = b.trim_ascii();
    let (neg, digits) = match t.first()? {
        b'-' => (true, &t[1..]),
        b'+' => (false, &t[1..]),
        _ => (false, t),
    };
    if digits.is_empty() || digits.len() > 18 {
        return None;
    }
    let mut v: i64 = 0;
    for &c in digits {
        if !c.is_ascii_digit() {
            return None;
        }
        v = v * 10 + i64::from(c - b'0');
    }
    Some(if neg { -v } else { v })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn std_parse(s: &str) -> Option<f64> {
        let t = s.trim();
        if t.is_empty() {
            return None;
        }
        t.parse::<f64>().ok().filter(|v| v.is_finite())
    }

    #[test]
    fn fixed_fields_match_the_standard_parser_bit_for_bit() {
        for s in [
            "  22328592.731",
            " -21674473.343",
            " 191050392.041",
            "-191050392.041",
            "9999999999.999",
            "1234567890.123",
            "        -0.000",
            "         -.001",
            "          .999",
            "         0.5",
            "  .125",
            "7.",
            "123456789012.345",
            "1234567890123.456",
            "  0.0000000",
            "  -.000123456789",
        ] {
            let got = parse_fixed(s.as_bytes()).unwrap().unwrap();
            assert_eq!(got.to_bits(), std_parse(s).unwrap().to_bits(), "{s:?}");
        }
        assert_eq!(parse_fixed(b"   1.5D+02").unwrap(), Some(150.0));
        assert_eq!(parse_fixed(b"              ").unwrap(), None);
        assert_eq!(parse_fixed(b""), Ok(None));
        for bad in [
            &b"  12x.5"[..],
            b"  -",
            b" . ",
            b"1.2.3",
            b"NaN",
            b"inf",
            b"1e999",
            b"  2232 592.731",
            b"  -2232592-.73",
            b" --21674473.34",
            b"-  21674473.34",
            b"  22328592.7x1",
            b"          .   ",
        ] {
            assert!(parse_fixed(bad).is_err(), "{:?}", String::from_utf8_lossy(bad));
        }
    }

    /// Every F14.3 spelling of random values (all magnitudes, signs, digit counts), and random
    /// 14-byte strings over the field alphabet: the same answer as the standard parser.
    #[test]
    fn f14_3_agrees_with_the_standard_parser_on_random_fields() {
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for _ in 0..200_000 {
            let r = next();
            let digits = (r % 13) as u32 + 1;
            let m = (next() % 10u64.pow(digits)) as i64 * if r & (1 << 40) != 0 { -1 } else { 1 };
            let s = format!("{:14.3}", m as f64 / 1000.0);
            if s.len() != 14 {
                continue;
            }
            let got = parse_fixed(s.as_bytes()).unwrap().unwrap();
            assert_eq!(got.to_bits(), std_parse(&s).unwrap().to_bits(), "{s:?}");
        }
        let alphabet = b"  0123456789-.";
        for _ in 0..200_000 {
            let mut b = [b' '; 14];
            for c in &mut b {
                *c = alphabet[(next() % alphabet.len() as u64) as usize];
            }
            let s = std::str::from_utf8(&b).unwrap();
            let got = parse_fixed(&b).ok().flatten().map(f64::to_bits);
            assert_eq!(got, std_parse(s).map(f64::to_bits), "{s:?}");
        }
    }

    #[test]
    fn integers() {
        assert_eq!(parse_int(b"  17 "), Some(17));
        assert_eq!(parse_int(b" -3"), Some(-3));
        assert_eq!(parse_int(b"+12"), Some(12));
        assert_eq!(parse_int(b"   "), None);
        assert_eq!(parse_int(b" 1 2"), None);
        assert_eq!(parse_int(b" x"), None);
        assert_eq!(parse_int(b"-"), None);
    }
}
