//! Fixed-column field access for RINEX text lines (FORTRAN-style formats, `D` exponents).

/// The text of columns `start..start+len` (0-based, clipped to the line), or `""`.
pub(crate) fn field(line: &str, start: usize, len: usize) -> &str {
    let b = line.as_bytes();
    if start >= b.len() {
        return "";
    }
    let end = (start + len).min(b.len());
    // RINEX is ASCII; a non-ASCII byte makes the slice invalid and is treated as an empty field.
    line.get(start..end).unwrap_or("")
}

/// Parses a FORTRAN floating-point field (`1.5D-09`, `.123E+02`, blanks → `None`).
pub(crate) fn parse_f64(s: &str) -> Option<f64> {
    let t = s.trim();
    if t.is_empty() {
        return None;
    }
    if t.bytes().any(|c| c == b'D' || c == b'd') {
        let fixed: String = t.chars().map(|c| if c == 'D' || c == 'd' { 'E' } else { c }).collect();
        fixed.parse::<f64>().ok().filter(|v| v.is_finite())
    } else {
        t.parse::<f64>().ok().filter(|v| v.is_finite())
    }
}

/// Parses an integer field (blanks → `None`).
pub(crate) fn parse_i64(s: &str) -> Option<i64> {
    let t = s.trim();
    if t.is_empty() {
        return None;
    }
    t.parse::<i64>().ok()
}

/// The header label of a header line (columns 61–80, trimmed), or `""`.
pub(crate) fn label(line: &str) -> &str {
    field(line, 60, 20).trim()
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn fortran_numbers() {
        assert_eq!(parse_f64(" -9.914208203554D-05"), Some(-9.914208203554e-5));
        assert_eq!(parse_f64("    .123E+02"), Some(12.3));
        assert_eq!(parse_f64("    "), None);
        assert_eq!(parse_f64("abc"), None);
        assert_eq!(field("abc", 1, 10), "bc");
        assert_eq!(field("abc", 5, 10), "");
        assert_eq!(parse_i64("  17 "), Some(17));
    }
}
