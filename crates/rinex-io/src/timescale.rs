//! Time tags as written in RINEX files, brought to GPS time.
//!
//! RINEX observation time tags are in the time system of the header's `TIME OF FIRST OBS` (blank: GPS
//! for GPS and mixed files, UTC for GLONASS-only files, RINEX 3.04 §5.2 / Table A2). Galileo (GST), QZSS
//! and NavIC system times are aligned with GPST to the nanosecond level and are taken as written; BDT is
//! GPST − 14 s; UTC and GLONASS time (UTC(SU), written as UTC) are shifted by the leap seconds using
//! hifitime's leap-second table (through the `rinex` crate's re-export).

use rinex::prelude::{Epoch, TimeScale};
use rtkwave_core::GpsTime;

/// The time system of the tags of a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum TimeSystem {
    /// GPS time (also used for GST, QZSST and IRNSST, which are aligned with it).
    Gps,
    /// BeiDou time: GPST − 14 s.
    Bdt,
    /// UTC (also GLONASS time, which is UTC(SU) + 3 h written as UTC in RINEX).
    Utc,
}

impl TimeSystem {
    /// From the three letters of `TIME OF FIRST OBS` (columns 49–51); a blank takes `default`.
    pub fn from_header(s: &str, default: TimeSystem) -> Option<TimeSystem> {
        match s.trim() {
            "" => Some(default),
            "GPS" | "GAL" | "QZS" | "IRN" => Some(TimeSystem::Gps),
            "BDT" => Some(TimeSystem::Bdt),
            "GLO" | "UTC" => Some(TimeSystem::Utc),
            _ => None,
        }
    }
}

/// `GpsTime::from_calendar` for years a GNSS file can hold (1980–2200): the core conversion overflows
/// `i64` nanoseconds for years far outside (a corrupt field must give an error, not a panic).
pub(crate) fn from_calendar_checked(
    year: i32,
    month: u8,
    day: u8,
    hour: u8,
    minute: u8,
    second: f64,
) -> Option<GpsTime> {
    if !(1980..=2200).contains(&year) {
        return None;
    }
    GpsTime::from_calendar(year, month, day, hour, minute, second).ok()
}

/// A calendar time tag written in `system`, as GPS time. `None` when the calendar fields are invalid.
pub fn calendar_to_gps(
    system: TimeSystem,
    year: i32,
    month: u8,
    day: u8,
    hour: u8,
    minute: u8,
    second: f64,
) -> Option<GpsTime> {
    let as_written = from_calendar_checked(year, month, day, hour, minute, second)?;
    match system {
        TimeSystem::Gps => Some(as_written),
        TimeSystem::Bdt => Some(as_written.add_s(14.0)),
        TimeSystem::Utc => {
            // hifitime can panic on out-of-range dates; the calendar was validated above.
            let whole = second.floor();
            let ns = ((second - whole) * 1e9).round() as u32;
            let utc =
                Epoch::maybe_from_gregorian(year, month, day, hour, minute, whole as u8, ns, TimeScale::UTC).ok()?;
            epoch_to_gps(utc, TimeSystem::Gps)
        }
    }
}

/// A `rinex`-crate epoch as GPS time (`None` outside 1980–2200). The crate tags epochs with the header's time scale, or TAI when
/// the header leaves it blank (it then holds the calendar as written); `blank` says what a blank means.
pub fn epoch_to_gps(e: Epoch, blank: TimeSystem) -> Option<GpsTime> {
    let written = |ts: TimeScale| {
        let (y, mo, d, h, mi, s, ns) = e.to_gregorian(ts);
        from_calendar_checked(y, mo, d, h, mi, s as f64 + ns as f64 * 1e-9)
    };
    match e.time_scale {
        TimeScale::GPST | TimeScale::GST | TimeScale::QZSST => written(e.time_scale),
        TimeScale::TAI => match blank {
            TimeSystem::Gps => written(TimeScale::TAI),
            TimeSystem::Bdt => written(TimeScale::TAI).map(|t| t.add_s(14.0)),
            TimeSystem::Utc => {
                let (y, mo, d, h, mi, s, ns) = e.to_gregorian(TimeScale::TAI);
                epoch_to_gps(Epoch::from_gregorian_utc(y, mo, d, h, mi, s, ns), TimeSystem::Gps)
            }
        },
        _ => {
            let g = e.to_time_scale(TimeScale::GPST);
            let (y, mo, d, h, mi, s, ns) = g.to_gregorian(TimeScale::GPST);
            from_calendar_checked(y, mo, d, h, mi, s as f64 + ns as f64 * 1e-9)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn systems() {
        let g = calendar_to_gps(TimeSystem::Gps, 2010, 3, 18, 5, 0, 0.0).unwrap();
        assert_eq!((g.week(), g.tow_s()), (1575, 363_600.0));
        // 2010: GPS − UTC = 15 s.
        let u = calendar_to_gps(TimeSystem::Utc, 2010, 3, 18, 4, 59, 45.0).unwrap();
        assert_eq!(u, g);
        let b = calendar_to_gps(TimeSystem::Bdt, 2010, 3, 18, 4, 59, 46.0).unwrap();
        assert_eq!(b, g);
        assert!(calendar_to_gps(TimeSystem::Gps, 2010, 13, 18, 5, 0, 0.0).is_none());
        let e = Epoch::from_gregorian(2010, 3, 18, 5, 0, 0, 0, TimeScale::GPST);
        assert_eq!(epoch_to_gps(e, TimeSystem::Gps), Some(g));
        let e = Epoch::from_gregorian(2010, 3, 18, 5, 0, 0, 0, TimeScale::TAI);
        assert_eq!(epoch_to_gps(e, TimeSystem::Gps), Some(g));
    }
}
