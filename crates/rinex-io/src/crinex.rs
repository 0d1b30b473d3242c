//! CRINEX (Hatanaka compact RINEX, versions 1 and 3) decompression to plain RINEX text, with the
//! `rinex` crate's decompressor, before anything else reads the records. Decompressing first lets the
//! same structural checks ([`crate::scan`]) run on compressed and plain files alike.
//!
//! The decompressor is line based (Hatanaka 2008, "A compression format and tools for GNSS observation
//! data", Bull. GSI 55): epoch lines are text-differenced, observations are differenced up to order 5
//! (M = 5, as the historical CRX2RNX). The special records of event epochs (flags 2–5) pass through
//! as written; `COMMENT` lines outside events are forwarded as they are.

use crate::guard::catch_panic;
use crate::RinexIoError;
use rinex::hatanaka::DecompressorExpert;
use std::path::Path;

/// Decompresses `body` (the lines after END OF HEADER) given the patched plain header text.
/// `first_line`: one-based line number of the first body line in the compressed file.
pub(crate) fn decompress(
    path: &Path,
    patched_header: &str,
    body: &str,
    crinex_major: u8,
    first_line: usize,
) -> Result<String, RinexIoError> {
    let crinex_err = |line: usize, detail: String| RinexIoError::Crinex { path: path.to_path_buf(), line, detail };
    let header = catch_panic(|| rinex::prelude::Header::parse(&mut std::io::BufReader::new(patched_header.as_bytes())))
        .map_err(|p| crinex_err(first_line, format!("header: rinex crate panicked: {p}")))?
        .map_err(|e| crinex_err(first_line, format!("header: {e}")))?;
    let codes = header.obs.as_ref().map(|o| o.codes.clone()).unwrap_or_default();
    let constellation = header.constellation.unwrap_or_default();
    let v3 = crinex_major >= 3;
    let mut line_no = first_line;
    let result = catch_panic(|| -> Result<String, RinexIoError> {
        let mut dec = DecompressorExpert::<5>::new(v3, constellation, codes);
        let mut out = String::with_capacity(body.len() * 3);
        // Large enough for any epoch the format allows (RINEX 2 epoch lines with 999 satellites).
        let mut buf = vec![0u8; 64 * 1024];
        let mut event_lines = 0usize;
        for line in body.lines() {
            let line = line.trim_end_matches('\r');
            if event_lines == 0 && crate::fields::label(line) == "COMMENT" {
                out.push_str(line);
                out.push('\n');
                line_no += 1;
                continue;
            }
            let input = format!("{line}\n");
            let size = buf.len();
            match dec.decompress(&input, input.len(), &mut buf, size) {
                Ok(0) => {}
                Ok(n) => {
                    let text = std::str::from_utf8(&buf[..n])
                        .map_err(|_| crinex_err(line_no, "decompressed text is not ASCII".into()))?;
                    if event_lines > 0 {
                        event_lines -= 1;
                    } else {
                        event_lines = event_records(text, v3);
                    }
                    out.push_str(text);
                    out.push('\n');
                }
                Err(e) => {
                    if line.trim().is_empty() {
                        line_no += 1;
                        continue;
                    }
                    return Err(crinex_err(line_no, format!("{e:?}")));
                }
            }
            line_no += 1;
        }
        Ok(out)
    });
    match result {
        Ok(r) => r,
        Err(p) => Err(crinex_err(line_no, format!("rinex crate decompressor panicked: {p}"))),
    }
}

/// When `text` is an event epoch line (flag 2–5), the number of special records that follow.
fn event_records(text: &str, v3: bool) -> usize {
    let first = text.lines().next().unwrap_or("");
    let (flag_col, n_col) = if v3 { (31, 32) } else { (28, 29) };
    match crate::fields::field(first, flag_col, 1).trim().parse::<u8>() {
        Ok(2..=5) => crate::fields::field(first, n_col, 3).trim().parse().unwrap_or(0),
        _ => 0,
    }
}
