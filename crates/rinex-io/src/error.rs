//! The error type of this crate: every variant names the file, and the line or epoch where known.

use std::path::PathBuf;

/// Errors reading a RINEX observation or navigation file.
#[derive(Debug, thiserror::Error)]
pub enum RinexIoError {
    /// The file does not exist or cannot be opened / read.
    #[error("{path}: cannot read the file: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file (after decompression) holds no bytes.
    #[error("{path}: the file is empty")]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// The gzip stream could not be decompressed.
    #[error("{path}: gzip decompression failed: {detail}")]
    Gzip {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        detail: String,
    },
    /// The first line is not a RINEX (or CRINEX) `RINEX VERSION / TYPE` line.
    #[error("{path}: line {line}: not a RINEX file ({detail})")]
    NotRinex {
        /// The file.
        path: PathBuf,
        /// One-based line number.
        line: usize,
        /// What was found.
        detail: String,
    },
    /// A RINEX file of another type than the one asked for (e.g. a navigation file given as observations).
    #[error("{path}: expected a RINEX {expected} file, but the header says {found:?} (RINEX VERSION / TYPE, line 1)")]
    WrongType {
        /// The file.
        path: PathBuf,
        /// What the caller asked for ("observation" or "navigation").
        expected: &'static str,
        /// The file type as written in the header.
        found: String,
    },
    /// A RINEX version this crate does not read.
    #[error("{path}: RINEX version {version} is not supported (2.xx and 3.xx are)")]
    UnsupportedVersion {
        /// The file.
        path: PathBuf,
        /// The version as written.
        version: String,
    },
    /// The header is malformed (missing END OF HEADER, unparsable required field, ...).
    #[error("{path}: line {line}: bad header: {detail}")]
    Header {
        /// The file.
        path: PathBuf,
        /// One-based line number (the last header line read when the problem is a missing record).
        line: usize,
        /// What was wrong.
        detail: String,
    },
    /// The observation records could not be decoded by the `rinex` crate (or it panicked on them).
    #[error("{path}: observation records could not be decoded: {detail}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What the parser reported.
        detail: String,
    },
    /// A field of an observation record is malformed (native decoder, [`crate::ObsDecoder::Native`]):
    /// a value that is not an `F14.3` number, an `LLI` / signal-strength character that is not a
    /// digit, a satellite number that does not read, an unreadable receiver clock offset.
    #[error("{path}: line {line}, column {column}: bad observation record: {detail}")]
    Record {
        /// The file.
        path: PathBuf,
        /// One-based line number (in the decompressed text for CRINEX).
        line: usize,
        /// One-based column where the field starts.
        column: usize,
        /// What was wrong.
        detail: String,
    },
    /// The CRINEX (Hatanaka) decompression failed.
    #[error("{path}: CRINEX decompression failed near compressed line {line}: {detail}")]
    Crinex {
        /// The file.
        path: PathBuf,
        /// One-based line of the compressed input (approximate when the decompressor panicked).
        line: usize,
        /// What went wrong.
        detail: String,
    },
    /// The observation file is truncated or has an incomplete epoch (see [`crate::ObsWarning`]).
    #[error("{path}: line {line}: truncated observation file: {detail}")]
    Truncated {
        /// The file.
        path: PathBuf,
        /// One-based line where the incomplete epoch starts (or the last line of the file).
        line: usize,
        /// What is missing.
        detail: String,
    },
    /// The observation file holds a header but no epoch could be read.
    #[error("{path}: no observation epoch could be read")]
    NoEpochs {
        /// The file.
        path: PathBuf,
    },
    /// A navigation record is malformed.
    #[error("{path}: line {line}: bad navigation record: {detail}")]
    NavRecord {
        /// The file.
        path: PathBuf,
        /// One-based line number.
        line: usize,
        /// What was wrong.
        detail: String,
    },
}
