//! GPS time.
//!
//! [`GpsTime`] counts integer nanoseconds since the GPS epoch, 1980-01-06 00:00:00 GPST, so that epoch
//! matching and differences are exact; arithmetic with fractional seconds goes through `f64`.
//! No leap seconds: GPS time is continuous. Calendar conversion is the proleptic Gregorian calendar
//! read as GPST (the way RINEX writes GPS time tags).

use crate::constants::SECONDS_PER_WEEK;
use crate::CoreError;
use std::fmt;

const NS_PER_S: i64 = 1_000_000_000;

/// A GPS time: nanoseconds since 1980-01-06 00:00:00 GPST.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
pub struct GpsTime {
    ns: i64,
}

/// Days from 1970-01-01 for a proleptic Gregorian date (Howard Hinnant's `days_from_civil`).
fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = if y >= 0 { y } else { y - 399 } / 400;
    let yoe = y - era * 400;
    let mp = (m + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// Inverse of [`days_from_civil`].
fn civil_from_days(z: i64) -> (i64, i64, i64) {
    let z = z + 719_468;
    let era = if z >= 0 { z } else { z - 146_096 } / 146_097;
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    (if m <= 2 { y + 1 } else { y }, m, d)
}

/// Days between 1970-01-01 and the GPS epoch 1980-01-06.
const GPS_EPOCH_DAYS: i64 = 3657;

impl GpsTime {
    /// The GPS epoch itself.
    pub const EPOCH: GpsTime = GpsTime { ns: 0 };

    /// From integer nanoseconds since the GPS epoch.
    pub const fn from_nanos(ns: i64) -> Self {
        GpsTime { ns }
    }
    /// Nanoseconds since the GPS epoch.
    pub const fn nanos(self) -> i64 {
        self.ns
    }
    /// From seconds since the GPS epoch (rounded to the nanosecond).
    pub fn from_seconds(s: f64) -> Self {
        GpsTime { ns: (s * 1e9).round() as i64 }
    }
    /// Seconds since the GPS epoch (f64: ~0.2 µs resolution in this era).
    pub fn seconds(self) -> f64 {
        self.ns as f64 / 1e9
    }
    /// From GPS week and seconds of week.
    pub fn from_week_tow(week: u32, tow_s: f64) -> Self {
        GpsTime { ns: week as i64 * 604_800 * NS_PER_S + (tow_s * 1e9).round() as i64 }
    }
    /// GPS week number (continuous, not modulo 1024).
    pub fn week(self) -> u32 {
        self.ns.div_euclid(604_800 * NS_PER_S) as u32
    }
    /// Seconds of the GPS week, s.
    pub fn tow_s(self) -> f64 {
        self.ns.rem_euclid(604_800 * NS_PER_S) as f64 * 1e-9
    }
    /// From a GPST calendar date and time of day (seconds may carry a fraction).
    pub fn from_calendar(year: i32, month: u8, day: u8, hour: u8, minute: u8, second: f64) -> Result<Self, CoreError> {
        if !(1900..=2200).contains(&year)
            || !(1..=12).contains(&month)
            || !(1..=31).contains(&day)
            || hour > 24
            || minute > 59
            || !(0.0..61.0).contains(&second)
        {
            return Err(CoreError::InvalidTime(format!(
                "{year:04}-{month:02}-{day:02} {hour:02}:{minute:02}:{second}"
            )));
        }
        let days = days_from_civil(year as i64, month as i64, day as i64) - GPS_EPOCH_DAYS;
        let whole = days * 86_400 + hour as i64 * 3600 + minute as i64 * 60;
        Ok(GpsTime { ns: whole * NS_PER_S + (second * 1e9).round() as i64 })
    }
    /// GPST calendar: (year, month, day, hour, minute, second with fraction).
    pub fn to_calendar(self) -> (i32, u8, u8, u8, u8, f64) {
        let days = self.ns.div_euclid(86_400 * NS_PER_S);
        let rem_ns = self.ns.rem_euclid(86_400 * NS_PER_S);
        let (y, m, d) = civil_from_days(days + GPS_EPOCH_DAYS);
        let secs = rem_ns / NS_PER_S;
        let frac = (rem_ns % NS_PER_S) as f64 * 1e-9;
        (y as i32, m as u8, d as u8, (secs / 3600) as u8, ((secs % 3600) / 60) as u8, (secs % 60) as f64 + frac)
    }
    /// This time rounded to the millisecond, as solution files print it (`Display`: `SS.SSS`).
    pub fn rounded_to_ms(self) -> GpsTime {
        GpsTime { ns: (self.ns as f64 / 1e6).round() as i64 * 1_000_000 }
    }
    /// This time shifted by `dt_s` seconds.
    pub fn add_s(self, dt_s: f64) -> Self {
        GpsTime { ns: self.ns + (dt_s * 1e9).round() as i64 }
    }
    /// `self − other` in seconds (exact to the nanosecond before the conversion to f64).
    pub fn diff_s(self, other: GpsTime) -> f64 {
        // Division (not multiplication by 1e-9) keeps whole seconds exact: 7500 s is 7500.0, not 7500.000000000001.
        (self.ns - other.ns) as f64 / 1e9
    }
    /// Time difference `t − t_ref` in seconds, folded into ±half a week (IS-GPS-200 §20.3.3.3.3.1 "tk").
    pub fn week_crossover_s(dt_s: f64) -> f64 {
        if dt_s > SECONDS_PER_WEEK / 2.0 {
            dt_s - SECONDS_PER_WEEK
        } else if dt_s < -SECONDS_PER_WEEK / 2.0 {
            dt_s + SECONDS_PER_WEEK
        } else {
            dt_s
        }
    }
}

impl fmt::Display for GpsTime {
    /// `YYYY/MM/DD HH:MM:SS.SSS` (GPST), as RTKLIB writes solution times.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (y, mo, d, h, mi, s) = self.rounded_to_ms().to_calendar();
        write!(f, "{y:04}/{mo:02}/{d:02} {h:02}:{mi:02}:{s:06.3}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn known_dates() {
        assert_eq!(GpsTime::from_calendar(1980, 1, 6, 0, 0, 0.0).unwrap(), GpsTime::EPOCH);
        // 2010-03-18 05:00:00 GPST = week 1575, tow 4*86400 + 5*3600 = 363600.
        let t = GpsTime::from_calendar(2010, 3, 18, 5, 0, 0.0).unwrap();
        assert_eq!(t.week(), 1575);
        assert_eq!(t.tow_s(), 363_600.0);
        // 2024-06-24 is a Monday of week 2320.
        let t = GpsTime::from_calendar(2024, 6, 24, 8, 20, 0.0).unwrap();
        assert_eq!(t.week(), 2320);
        assert_eq!(t.tow_s(), 86_400.0 + 8.0 * 3600.0 + 1200.0);
        assert_eq!(t.to_string(), "2024/06/24 08:20:00.000");
    }

    proptest! {
        #[test]
        fn calendar_roundtrip(days in 0i64..30_000, sec_ns in 0i64..86_400_000_000_000) {
            let t = GpsTime::from_nanos(days * 86_400 * NS_PER_S + sec_ns);
            let (y, mo, d, h, mi, s) = t.to_calendar();
            let back = GpsTime::from_calendar(y, mo, d, h, mi, s).unwrap();
            prop_assert!((back.nanos() - t.nanos()).abs() <= 1);
        }
        #[test]
        fn week_tow_roundtrip(week in 0u32..4000, tow in 0.0f64..604_799.0) {
            let t = GpsTime::from_week_tow(week, tow);
            prop_assert_eq!(t.week(), week);
            prop_assert!((t.tow_s() - tow).abs() < 1e-9);
        }
    }
}
