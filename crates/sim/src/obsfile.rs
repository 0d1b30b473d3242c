//! RINEX 3.04 observation files (GPS only), strict fixed format (RINEX 3.04, IGS/RTCM 2018, Tables A1–A3):
//! header labels in columns 61–80; epoch lines `> YYYY MM DD HH MM SS.SSSSSSS  F NNN`; one line per
//! satellite, `A1,I2.2` then per observation `F14.3,I1,I1` (value, LLI, SSI; blank LLI = no slip).

use crate::fmt::{f14_3, header_line};
use crate::scenario::Receiver;
use crate::signals::Signal;
use crate::SimError;
use rtkwave_core::{Ecef, EpochFlag, GpsTime, ObsEpoch};
use std::fmt::Write as _;

/// What the header says about one receiver's file.
#[derive(Debug, Clone)]
pub struct ObsHeader<'a> {
    /// Which receiver.
    pub receiver: Receiver,
    /// Scenario name (marker name = `<name>-BASE` / `<name>-ROVER`).
    pub scenario_name: &'a str,
    /// Approximate position written in the header, ECEF m.
    pub approx_position_m: Ecef,
    /// Sampling interval, s.
    pub interval_s: f64,
    /// The signals, in file order.
    pub signals: &'a [Signal],
    /// First and last epoch.
    pub first: GpsTime,
    /// Last epoch.
    pub last: GpsTime,
    /// Seed (a comment line).
    pub seed: u64,
}

fn calendar_fields(t: GpsTime) -> String {
    let (y, mo, d, h, mi, s) = t.to_calendar();
    format!("{y:>6}{mo:>6}{d:>6}{h:>6}{mi:>6}{s:>13.7}     GPS")
}

/// The header text.
pub fn header_text(h: &ObsHeader<'_>) -> String {
    let mut s = String::with_capacity(2048);
    s.push_str(&header_line(
        &format!("{:>9}{:11}{:<20}{:<20}", "3.04", "", "OBSERVATION DATA", "G"),
        "RINEX VERSION / TYPE",
    ));
    // The "date" field carries the first epoch rather than the wall clock, so the bytes are reproducible.
    let (y, mo, d, hh, mi, sec) = h.first.to_calendar();
    let date = format!("{y:04}{mo:02}{d:02} {hh:02}{mi:02}{:02} GPS", sec as u32);
    s.push_str(&header_line(&format!("{:<20}{:<20}{:<20}", "rtkwave-sim", "rtkwave", date), "PGM / RUN BY / DATE"));
    s.push_str(&header_line(&format!("simulated scenario {}, seed {}", h.scenario_name, h.seed), "COMMENT"));
    s.push_str(&header_line("time tags are receiver time; truth in truth.csv", "COMMENT"));
    let marker = format!("{}-{}", h.scenario_name, h.receiver.as_str().to_uppercase());
    s.push_str(&header_line(&marker, "MARKER NAME"));
    let marker_type = match h.receiver {
        Receiver::Base => "GEODETIC",
        Receiver::Rover => "NON_GEODETIC",
    };
    s.push_str(&header_line(marker_type, "MARKER TYPE"));
    s.push_str(&header_line(&format!("{:<20}{:<40}", "rtkwave", "rtkwave-sim"), "OBSERVER / AGENCY"));
    let rec_no = match h.receiver {
        Receiver::Base => "SIM-1",
        Receiver::Rover => "SIM-2",
    };
    s.push_str(&header_line(
        &format!("{:<20}{:<20}{:<20}", rec_no, "RTKWAVE-SIM", env!("CARGO_PKG_VERSION")),
        "REC # / TYPE / VERS",
    ));
    s.push_str(&header_line(&format!("{:<20}{:<20}", rec_no, "SIMULATED       NONE"), "ANT # / TYPE"));
    let p = h.approx_position_m;
    s.push_str(&header_line(&format!("{:14.4}{:14.4}{:14.4}", p.x, p.y, p.z), "APPROX POSITION XYZ"));
    s.push_str(&header_line(&format!("{:14.4}{:14.4}{:14.4}", 0.0, 0.0, 0.0), "ANTENNA: DELTA H/E/N"));
    let codes: Vec<String> = h.signals.iter().flat_map(|sig| sig.codes()).map(|c| c.to_string()).collect();
    for (i, chunk) in codes.chunks(13).enumerate() {
        let lead = if i == 0 { format!("G  {:>3}", codes.len()) } else { "      ".to_string() };
        let list: String = chunk.iter().map(|c| format!(" {c}")).collect();
        s.push_str(&header_line(&format!("{lead}{list}"), "SYS / # / OBS TYPES"));
    }
    s.push_str(&header_line("DBHZ", "SIGNAL STRENGTH UNIT"));
    s.push_str(&header_line(&format!("{:10.3}", h.interval_s), "INTERVAL"));
    s.push_str(&header_line(&calendar_fields(h.first), "TIME OF FIRST OBS"));
    s.push_str(&header_line(&calendar_fields(h.last), "TIME OF LAST OBS"));
    for sig in h.signals {
        s.push_str(&header_line(&format!("G {} {:8.5}", sig.phase, 0.0), "SYS / PHASE SHIFT"));
    }
    s.push_str(&header_line(&format!("{:>6}", 18), "LEAP SECONDS"));
    s.push_str(&header_line("", "END OF HEADER"));
    s
}

fn flag_digit(f: EpochFlag) -> u8 {
    match f {
        EpochFlag::Ok => 0,
        EpochFlag::PowerFailure => 1,
        EpochFlag::CycleSlip => 6,
        EpochFlag::Event(n) => n.min(9),
    }
}

/// Appends one epoch (epoch line and one line per satellite) in the order of `signals`' codes.
pub fn write_epoch(out: &mut String, epoch: &ObsEpoch, signals: &[Signal]) -> Result<(), SimError> {
    let (y, mo, d, h, mi, sec) = epoch.time.to_calendar();
    let _ = writeln!(
        out,
        "> {y:04} {mo:02} {d:02} {h:02} {mi:02}{sec:11.7}  {}{:3}",
        flag_digit(epoch.flag),
        epoch.sats.len()
    );
    for so in &epoch.sats {
        let _ = write!(out, "{}", so.sat);
        for sig in signals {
            for code in sig.codes() {
                match so.get(code) {
                    Some(v) => {
                        let text = f14_3(v.value).ok_or(SimError::Format {
                            sat: so.sat,
                            code,
                            time: epoch.time,
                            value: v.value,
                            format: "F14.3",
                        })?;
                        out.push_str(&text);
                        match v.lli {
                            Some(l) if l != 0 => out.push(char::from(b'0' + l.min(9))),
                            _ => out.push(' '),
                        }
                        match v.snr {
                            Some(s) => out.push(char::from(b'0' + s.min(9))),
                            None => out.push(' '),
                        }
                    }
                    None => out.push_str("                "),
                }
            }
        }
        // Trailing blanks of missing observations at the end of the line are dropped.
        let trimmed = out.trim_end_matches(' ').len();
        out.truncate(trimmed);
        out.push('\n');
    }
    Ok(())
}

/// The whole file text.
pub fn obs_text(h: &ObsHeader<'_>, epochs: &[ObsEpoch]) -> Result<String, SimError> {
    let per_epoch = 40 + 8 * (3 + 16 * 4 * h.signals.len());
    let mut s = header_text(h);
    s.reserve(epochs.len() * per_epoch);
    for e in epochs {
        write_epoch(&mut s, e, h.signals)?;
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Band;
    use rtkwave_core::{ObsValue, SatId, SatObs};

    #[test]
    fn columns() {
        let signals = [Signal::of(Band::L1)];
        let t = GpsTime::from_calendar(2024, 6, 24, 12, 0, 1.0).unwrap();
        let v = |value, lli, snr| ObsValue { value, lli, snr };
        let e = ObsEpoch {
            time: t,
            flag: EpochFlag::Ok,
            clock_offset_s: None,
            sats: vec![SatObs {
                sat: SatId::gps(5),
                signals: vec![
                    (signals[0].code, v(21_234_567.890_4, None, Some(7))),
                    (signals[0].phase, v(111_589_123.456_7, Some(1), Some(7))),
                    (signals[0].doppler, v(-1234.5678, None, Some(7))),
                    (signals[0].snr, v(45.25, None, Some(7))),
                ],
            }],
        };
        let mut out = String::new();
        write_epoch(&mut out, &e, &signals).unwrap();
        let lines: Vec<&str> = out.lines().collect();
        assert_eq!(lines[0], "> 2024 06 24 12 00  1.0000000  0  1");
        assert_eq!(lines[1], "G05  21234567.890 7 111589123.45717     -1234.568 7        45.250 7");
        let h = header_text(&ObsHeader {
            receiver: Receiver::Rover,
            scenario_name: "S1",
            approx_position_m: Ecef::new(3_687_624.367, -4_620_818.683, -2_386_880.241),
            interval_s: 1.0,
            signals: &signals,
            first: t,
            last: t,
            seed: 1,
        });
        for line in h.lines() {
            assert!(line.len() <= 80 && line.len() >= 61, "{line:?}");
        }
        assert!(h.starts_with("     3.04           OBSERVATION DATA    G                   RINEX VERSION / TYPE\n"));
        assert!(h.contains("G    4 C1C L1C D1C S1C"));
        assert!(h.contains("  2024     6    24    12     0    1.0000000     GPS         TIME OF FIRST OBS"));
        assert!(h.ends_with(&format!("{:60}END OF HEADER       \n", "")));
    }
}
