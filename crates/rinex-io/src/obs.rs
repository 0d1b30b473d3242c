//! Reading an observation file: [`read_obs`] → [`ObsFile`] (header facts, epochs, warnings).
//!
//! Steps: load (plain or gzip) → identify (RINEX 2/3 observation, CRINEX 1/3) → read the header
//! ([`crate::header`]) → decompress CRINEX (`crinex`) → decode the records, by default with the
//! native decoder ([`crate::records`]: one pass that also walks the structure), or with the `rinex`
//! crate (`crate_decoder`: structural walk `scan`, the crate under a panic guard, conversion to core
//! types) → integrity checks (truncation, gaps, skipped epochs, header times).
//!
//! **Truncation policy.** A last epoch with fewer record lines than its epoch line declares, or whose
//! last line was cut (the file ends without an end of line), or a file whose epochs stop before the
//! header's `TIME OF LAST OBS`, is an error ([`RinexIoError::Truncated`]) by default. With
//! [`ObsReadOptions::allow_truncated`] the incomplete epoch is dropped (its data may be cut mid-value)
//! and a [`ObsWarning::Truncated`] is recorded instead. Gaps, epochs the decoder rejected and a stale
//! `TIME OF FIRST OBS` are warnings in both modes. A malformed field is an error
//! ([`RinexIoError::Record`], native decoder; the `rinex` crate drops such values silently).

use crate::header::{parse_obs_header, ObsHeader};
use crate::source::{identify, load_bytes, to_text, type_text};
use crate::RinexIoError;
use rtkwave_core::{EpochFlag, GpsTime, ObsEpoch};
use std::fmt;
use std::path::{Path, PathBuf};

/// Which decoder reads the observation records.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum ObsDecoder {
    /// This crate's fixed-column decoder ([`crate::records`]), about 4× faster than the `rinex` crate
    /// on the same files and strict about malformed fields.
    #[default]
    Native,
    /// The `rinex` crate (0.24), with the guards listed in the crate documentation; kept as the
    /// reference the native decoder is tested against.
    RinexCrate,
}

/// Options of [`read_obs_with`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ObsReadOptions {
    /// Accept a truncated file: drop its incomplete last epoch and report [`ObsWarning::Truncated`]
    /// instead of failing with [`RinexIoError::Truncated`].
    pub allow_truncated: bool,
    /// The record decoder (default [`ObsDecoder::Native`]).
    pub decoder: ObsDecoder,
}

impl ObsReadOptions {
    /// Truncated files are errors, native decoder (the default).
    pub const STRICT: ObsReadOptions = ObsReadOptions { allow_truncated: false, decoder: ObsDecoder::Native };
    /// Truncated files are read without their incomplete last epoch, native decoder.
    pub const LENIENT: ObsReadOptions = ObsReadOptions { allow_truncated: true, decoder: ObsDecoder::Native };
    /// These options with another decoder.
    pub const fn with_decoder(self, decoder: ObsDecoder) -> Self {
        ObsReadOptions { decoder, ..self }
    }
}

/// What a record decoder hands back to [`read_obs_text`] for the integrity checks.
pub(crate) struct Decoded {
    /// Observation epochs (flags 0/1) in time order, satellites sorted, without an incomplete last epoch.
    pub epochs: Vec<ObsEpoch>,
    /// Event epochs (flags 2–6).
    pub events: Vec<ObsEvent>,
    /// Epochs skipped and stray lines, in that order (each in file order).
    pub warnings: Vec<ObsWarning>,
    /// The incomplete last epoch, if any: (one-based line of its epoch line, what is missing).
    pub truncated: Option<(usize, String)>,
    /// Observation epochs (flags 0/1) in the text, the incomplete last one left out.
    pub in_text: usize,
    /// Lines of the body.
    pub body_lines: usize,
}

/// An event epoch (flags 2–5) or cycle-slip records (flag 6): not observations, kept aside.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ObsEvent {
    /// One-based line of the epoch line (in the decompressed text for CRINEX).
    pub line: usize,
    /// Time tag, when written.
    pub time: Option<GpsTime>,
    /// The flag.
    pub flag: EpochFlag,
    /// The special records as written (flags 2–5; empty for flag 6).
    pub records: Vec<String>,
}

/// Something a reader of the data should know; the data read are still valid.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum ObsWarning {
    /// Epochs missing between two epochs read: `missing` epochs at the nominal interval.
    Gap {
        /// Last epoch before the gap.
        after: GpsTime,
        /// First epoch after the gap.
        before: GpsTime,
        /// Epochs missing at the interval.
        missing: u64,
    },
    /// `TIME OF FIRST OBS` differs from the first epoch read (a stale header).
    HeaderFirstObsMismatch {
        /// Header value.
        header: GpsTime,
        /// First epoch in the file.
        first_epoch: GpsTime,
    },
    /// An epoch that could not be decoded (unreadable time tag, or repeated), skipped.
    EpochSkipped {
        /// One-based line where its block starts, when known.
        line: Option<usize>,
        /// What the decoder said.
        detail: String,
    },
    /// A line that belongs to no epoch (ignored).
    StrayLine {
        /// One-based line.
        line: usize,
        /// Its beginning.
        text: String,
    },
    /// The text holds more observation epochs than were decoded (beyond those reported as skipped):
    /// the decoder dropped some silently.
    EpochCountMismatch {
        /// Observation epochs (flags 0/1) found by the structural walk of the text.
        in_text: usize,
        /// Epochs decoded and converted.
        decoded: usize,
    },
    /// The file is truncated (only with [`ObsReadOptions::allow_truncated`]); the incomplete epoch was
    /// dropped.
    Truncated {
        /// One-based line of the incomplete epoch, or the file's last line.
        line: usize,
        /// What is missing.
        detail: String,
    },
}

impl fmt::Display for ObsWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ObsWarning::Gap { after, before, missing } => {
                write!(f, "gap of {missing} epoch(s) between {after} and {before}")
            }
            ObsWarning::HeaderFirstObsMismatch { header, first_epoch } => {
                write!(f, "header TIME OF FIRST OBS {header} differs from the first epoch {first_epoch} (stale header)")
            }
            ObsWarning::EpochSkipped { line: Some(line), detail } => write!(f, "line {line}: epoch skipped: {detail}"),
            ObsWarning::EpochSkipped { line: None, detail } => write!(f, "epoch skipped: {detail}"),
            ObsWarning::StrayLine { line, text } => write!(f, "line {line}: line outside any epoch ignored: {text:?}"),
            ObsWarning::Truncated { line, detail } => write!(f, "line {line}: truncated: {detail}"),
            ObsWarning::EpochCountMismatch { in_text, decoded } => {
                write!(f, "{in_text} observation epochs in the text, {decoded} decoded")
            }
        }
    }
}

/// An observation file read into core types.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ObsFile {
    /// The file read.
    pub path: PathBuf,
    /// Header facts.
    pub header: ObsHeader,
    /// Observation epochs (flags 0 and 1), in time order, satellites sorted by id.
    pub epochs: Vec<ObsEpoch>,
    /// Event epochs and cycle-slip records.
    pub events: Vec<ObsEvent>,
    /// Warnings (see the module documentation for what is a warning and what an error).
    pub warnings: Vec<ObsWarning>,
}

impl ObsFile {
    /// Nominal interval: the header's `INTERVAL`, else the smallest spacing between epochs, s.
    pub fn interval_s(&self) -> Option<f64> {
        self.header.interval_s.or_else(|| min_spacing_s(&self.epochs))
    }
}

fn min_spacing_s(epochs: &[ObsEpoch]) -> Option<f64> {
    epochs.windows(2).map(|w| w[1].time.diff_s(w[0].time)).filter(|d| *d > 0.0).min_by(|a, b| a.total_cmp(b))
}

/// Reads an observation file (RINEX 2.10/2.11/3.0x, plain or gzip, CRINEX 1/3); a truncated file is
/// an error. See [`read_obs_with`].
pub fn read_obs(path: impl AsRef<Path>) -> Result<ObsFile, RinexIoError> {
    read_obs_with(path, ObsReadOptions::default())
}

/// Reads an observation file with options.
pub fn read_obs_with(path: impl AsRef<Path>, options: ObsReadOptions) -> Result<ObsFile, RinexIoError> {
    let path = path.as_ref();
    let text = to_text(load_bytes(path)?);
    read_obs_text(path, &text, options)
}

/// Reads observation data from the bytes of a file already in memory (plain, gzip or CRINEX; `path` is
/// used in messages only).
pub fn read_obs_bytes(path: &Path, bytes: Vec<u8>, options: ObsReadOptions) -> Result<ObsFile, RinexIoError> {
    let text = to_text(crate::source::decode_bytes(path, bytes)?);
    read_obs_text(path, &text, options)
}

/// Reads observation data from text already in memory (`path` is used in messages only).
pub fn read_obs_text(path: &Path, text: &str, options: ObsReadOptions) -> Result<ObsFile, RinexIoError> {
    let id = identify(path, text)?;
    if id.type_letter != 'O' {
        return Err(RinexIoError::WrongType {
            path: path.to_path_buf(),
            expected: "observation",
            found: type_text(text),
        });
    }
    let parsed = parse_obs_header(path, text, &id)?;
    let header = parsed.header;
    let body_raw = text.get(parsed.body_offset..).unwrap_or("");
    let first_body_line = header.lines + 1;
    let body_plain;
    let (body, line0) = match id.crinex {
        Some(cv) => {
            body_plain = crate::crinex::decompress(path, &parsed.patched, body_raw, cv, first_body_line)?;
            // Line numbers then refer to the decompressed text (header without its 2 CRINEX lines).
            (body_plain.as_str(), parsed.patched.lines().count() + 1)
        }
        None => (body_raw, first_body_line),
    };

    let rec = match options.decoder {
        ObsDecoder::Native => crate::records::decode(path, &header, body, line0)?,
        ObsDecoder::RinexCrate => crate::crate_decoder::decode(path, &header, &parsed.patched, body, line0)?,
    };
    let Decoded { epochs, events, mut warnings, truncated, in_text, body_lines } = rec;
    if let Some((line, detail)) = truncated {
        if !options.allow_truncated {
            return Err(RinexIoError::Truncated { path: path.to_path_buf(), line, detail });
        }
        warnings.push(ObsWarning::Truncated { line, detail });
    }
    if epochs.is_empty() {
        return Err(RinexIoError::NoEpochs { path: path.to_path_buf() });
    }
    let skipped = warnings.iter().filter(|w| matches!(w, ObsWarning::EpochSkipped { .. })).count();
    if epochs.len() + skipped < in_text {
        warnings.push(ObsWarning::EpochCountMismatch { in_text, decoded: epochs.len() });
    }

    // Header times and gaps.
    let interval = header.interval_s.or_else(|| min_spacing_s(&epochs));
    let first = epochs[0].time;
    let last = epochs[epochs.len() - 1].time;
    if let Some(h) = header.time_of_first_obs {
        if h.diff_s(first).abs() > 1e-3 {
            warnings.push(ObsWarning::HeaderFirstObsMismatch { header: h, first_epoch: first });
        }
    }
    if let (Some(h), Some(dt)) = (header.time_of_last_obs, interval) {
        if h.diff_s(last) > 0.5 * dt {
            let missing = (h.diff_s(last) / dt).round() as u64;
            let detail =
                format!("epochs end at {last}, the header's TIME OF LAST OBS is {h} ({missing} epoch(s) missing)");
            let line = header.lines + body_lines;
            if !options.allow_truncated {
                return Err(RinexIoError::Truncated { path: path.to_path_buf(), line, detail });
            }
            warnings.push(ObsWarning::Truncated { line, detail });
        }
    }
    if let Some(dt) = interval {
        for w in epochs.windows(2) {
            let d = w[1].time.diff_s(w[0].time);
            if d > 1.5 * dt {
                let missing = (d / dt).round() as u64 - 1;
                warnings.push(ObsWarning::Gap { after: w[0].time, before: w[1].time, missing });
            }
        }
    }
    Ok(ObsFile { path: path.to_path_buf(), header, epochs, events, warnings })
}
