//! The `rinex`-crate decoder of observation records ([`crate::ObsDecoder::RinexCrate`]): the
//! structural walk of the text (`scan`), then `rinex::Rinex::parse_with_diagnostics` on the patched
//! header and the body (under the panic guard), then conversion to core types (`convert`). Kept as
//! the reference the native decoder ([`crate::records`]) is checked against.

use crate::convert::{convert_epoch, flag_digit};
use crate::guard::catch_panic;
use crate::header::ObsHeader;
use crate::obs::{Decoded, ObsEvent, ObsWarning};
use crate::scan::scan_body;
use crate::RinexIoError;
use rinex::record::ParsingDiagnosticKind;
use rtkwave_core::{EpochFlag, GpsTime, ObsEpoch};
use std::path::Path;

/// Decodes `body` (`line0`: its first line's one-based number) with the `rinex` crate; `patched` is
/// the header text handed to the crate (see [`crate::header`]).
pub(crate) fn decode(
    path: &Path,
    header: &ObsHeader,
    patched: &str,
    body: &str,
    line0: usize,
) -> Result<Decoded, RinexIoError> {
    let types_of = |letter: char| {
        let c = rtkwave_core::Constellation::from_letter(letter);
        header
            .obs_types
            .iter()
            .find(|t| Some(t.constellation) == c)
            .or_else(|| header.obs_types.first())
            .map(|t| t.written.len())
            .unwrap_or(0)
    };
    let scan = scan_body(header.version.major, body, line0, header.time_system, types_of);

    // The patched header followed by the (plain) body, without a copy.
    let reader = std::io::Read::chain(patched.as_bytes(), body.as_bytes());
    let decoded =
        catch_panic(|| rinex::Rinex::parse_with_diagnostics(&mut std::io::BufReader::with_capacity(1 << 16, reader)))
            .map_err(|p| RinexIoError::Parse {
                path: path.to_path_buf(),
                detail: format!("rinex crate panicked: {p}"),
            })?
            .map_err(|e| RinexIoError::Parse { path: path.to_path_buf(), detail: e.to_string() })?;
    let (rnx, diagnostics) = decoded;
    let Some(record) = rnx.record.as_obs() else {
        return Err(RinexIoError::Parse { path: path.to_path_buf(), detail: "no observation record decoded".into() });
    };

    let mut warnings = Vec::new();
    let event_lines: Vec<usize> = scan.epochs.iter().filter(|e| e.flag >= 2).map(|e| e.line).collect();
    for d in &diagnostics {
        let line = line0 + d.record_line.saturating_sub(1);
        match &d.kind {
            ParsingDiagnosticKind::ObservationFailure(e) if !event_lines.contains(&line) => {
                warnings.push(ObsWarning::EpochSkipped { line: Some(line), detail: e.to_string() });
            }
            ParsingDiagnosticKind::DuplicateObservation { .. } => warnings.push(ObsWarning::EpochSkipped {
                line: Some(line),
                detail: "epoch repeated (same time and flag): the last one is kept".into(),
            }),
            _ => {}
        }
    }
    for (line, text) in &scan.stray_lines {
        warnings.push(ObsWarning::StrayLine { line: *line, text: text.clone() });
    }

    // Truncation: the last epoch of the walk; the crate keeps its partial data, dropped here.
    let last_incomplete = scan.epochs.last().filter(|e| !e.complete());
    let truncated = last_incomplete.map(|e| (e.line, e.truncation_detail()));
    let drop_time: Option<GpsTime> = last_incomplete.and_then(|e| e.time);

    let blank = header.time_system;
    let mut cache = Vec::new();
    let mut epochs: Vec<ObsEpoch> = Vec::with_capacity(record.len());
    for (key, obs) in record.iter() {
        if flag_digit(key.flag) >= 2 {
            continue;
        }
        let Some(e) = convert_epoch(header.version.major, blank, key.epoch, key.flag, obs, &mut cache) else {
            warnings.push(ObsWarning::EpochSkipped {
                line: None,
                detail: format!("time tag {:?} out of range", key.epoch),
            });
            continue;
        };
        if Some(e.time) == drop_time {
            continue;
        }
        epochs.push(e);
    }
    let events = scan
        .epochs
        .iter()
        .filter(|e| e.flag >= 2)
        .map(|raw| ObsEvent {
            line: raw.line,
            time: raw.time,
            flag: EpochFlag::from_digit(raw.flag),
            records: raw.records.clone(),
        })
        .collect();
    let in_text = scan.epochs.iter().filter(|e| e.flag <= 1 && !(drop_time.is_some() && e.time == drop_time)).count();
    Ok(Decoded { epochs, events, warnings, truncated, in_text, body_lines: body.lines().count() })
}
