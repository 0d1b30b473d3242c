//! Conversion of the `rinex` crate's observation record into rtkwave-core types.

use crate::codes::map_obs_type;
use crate::timescale::{epoch_to_gps, TimeSystem};
use rinex::observation::{EpochFlag as RxFlag, Observations, SNR};
use rinex::prelude::{Constellation as RxConstellation, Observable, SV};
use rtkwave_core::{Constellation, EpochFlag, ObsCode, ObsEpoch, ObsValue, SatId, SatObs};

/// The core constellation of a `rinex` one (every SBAS augmentation system is [`Constellation::Sbas`]).
pub(crate) fn constellation(c: RxConstellation) -> Option<Constellation> {
    Some(match c {
        RxConstellation::GPS => Constellation::Gps,
        RxConstellation::Glonass => Constellation::Glonass,
        RxConstellation::Galileo => Constellation::Galileo,
        RxConstellation::BeiDou => Constellation::BeiDou,
        RxConstellation::QZSS => Constellation::Qzss,
        RxConstellation::IRNSS => Constellation::Irnss,
        c if c.is_sbas() => Constellation::Sbas,
        _ => return None,
    })
}

pub(crate) fn sat_id(sv: SV) -> Option<SatId> {
    Some(SatId { constellation: constellation(sv.constellation)?, prn: sv.prn })
}

/// The epoch flag as its RINEX digit.
pub(crate) fn flag_digit(f: RxFlag) -> u8 {
    match f {
        RxFlag::Ok => 0,
        RxFlag::PowerFailure => 1,
        RxFlag::AntennaBeingMoved => 2,
        RxFlag::NewSiteOccupation => 3,
        RxFlag::HeaderInformationFollows => 4,
        RxFlag::ExternalEvent => 5,
        RxFlag::CycleSlip => 6,
    }
}

/// The signal-strength digit 0–9 of RINEX (§5.7 of RINEX 3.04).
fn snr_digit(s: SNR) -> u8 {
    match s {
        SNR::DbHz0 => 0,
        SNR::DbHz12 => 1,
        SNR::DbHz12_17 => 2,
        SNR::DbHz18_23 => 3,
        SNR::DbHz24_29 => 4,
        SNR::DbHz30_35 => 5,
        SNR::DbHz36_41 => 6,
        SNR::DbHz42_47 => 7,
        SNR::DbHz48_53 => 8,
        SNR::DbHz54 => 9,
    }
}

/// The type as written, for the observables that carry one.
fn written(o: &Observable) -> Option<&str> {
    match o {
        Observable::PhaseRange(s) | Observable::Doppler(s) | Observable::SSI(s) | Observable::PseudoRange(s) => {
            Some(s.as_str())
        }
        _ => None,
    }
}

/// Cache of written type → code: the types repeat for every satellite, so each distinct
/// (constellation, type) is mapped once. Keys pack the constellation and the ≤ 3 type bytes in a u32.
pub(crate) type CodeCache = Vec<(u32, Option<ObsCode>)>;

fn cached_code(cache: &mut CodeCache, major: u8, c: Constellation, w: &str) -> Option<ObsCode> {
    let b = w.as_bytes();
    if b.len() > 3 {
        return None;
    }
    let mut key = (c as u32 + 1) << 24;
    for (i, &x) in b.iter().enumerate() {
        key |= (x as u32) << (8 * (2 - i));
    }
    if let Some(&(_, code)) = cache.iter().find(|e| e.0 == key) {
        return code;
    }
    let code = map_obs_type(major, c, w);
    cache.push((key, code));
    code
}

/// Converts one epoch (`None` when its time tag is outside 1980–2200). Satellites come out sorted by [`SatId`]; a satellite listed twice is merged;
/// satellites of an unknown system and non-observable types are skipped.
pub(crate) fn convert_epoch(
    major: u8,
    blank: TimeSystem,
    epoch: rinex::prelude::Epoch,
    flag: RxFlag,
    obs: &Observations,
    cache: &mut CodeCache,
) -> Option<ObsEpoch> {
    let time = epoch_to_gps(epoch, blank)?;
    let mut sats: Vec<SatObs> = Vec::with_capacity(32);
    let mut current: Option<SV> = None;
    for s in &obs.signals {
        let Some(sat) = sat_id(s.sv) else { continue };
        let Some(code) = written(&s.observable).and_then(|w| cached_code(cache, major, sat.constellation, w)) else {
            continue;
        };
        if !s.value.is_finite() {
            continue;
        }
        let value = ObsValue { value: s.value, lli: s.lli.map(|l| l.bits()), snr: s.snr.map(snr_digit) };
        if current != Some(s.sv) || sats.last().map(|x| x.sat) != Some(sat) {
            current = Some(s.sv);
            sats.push(SatObs { sat, signals: Vec::with_capacity(8) });
        }
        if let Some(last) = sats.last_mut() {
            last.signals.push((code, value));
        }
    }
    crate::records::sort_and_merge(&mut sats);
    Some(ObsEpoch {
        time,
        flag: EpochFlag::from_digit(flag_digit(flag)),
        clock_offset_s: obs.clock.map(|c| c.offset_s),
        sats,
    })
}
