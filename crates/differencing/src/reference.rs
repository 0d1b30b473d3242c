//! Reference-satellite selection per frequency: the highest satellite, changed only when needed
//! ([`crate::ReferencePolicy`]).

use rtkwave_core::SatId;

use crate::config::ReferencePolicy;
use crate::epoch::ReferenceChangeReason;

/// A candidate for the reference: satellite, elevation at the rover (rad), continuity broken this epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// Satellite.
    pub sat: SatId,
    /// Elevation at the rover, rad.
    pub elevation_rad: f64,
    /// Slip or new channel at either receiver.
    pub slipped: bool,
}

/// Chooses the reference among `candidates` given the `current` one (module docs of [`ReferencePolicy`]):
/// returns the reference and, when it changed, why. `None` when there is no candidate.
///
/// Rules, in order: no current → the highest slip-free candidate (or the highest) [`ReferenceChangeReason::Initial`];
/// current not among the candidates → highest slip-free ([`ReferenceChangeReason::Lost`]); current slipped and a
/// slip-free candidate exists → that highest ([`ReferenceChangeReason::Slip`]); current below
/// `low_elevation_rad` and more than `switch_margin_rad` under the highest slip-free candidate → that one
/// ([`ReferenceChangeReason::Low`]); otherwise keep the current.
pub fn choose_reference(
    current: Option<SatId>,
    candidates: &[Candidate],
    policy: &ReferencePolicy,
) -> Option<(SatId, Option<ReferenceChangeReason>)> {
    let highest = |only_clean: bool| {
        candidates
            .iter()
            .filter(|c| !only_clean || !c.slipped)
            .max_by(|a, b| a.elevation_rad.total_cmp(&b.elevation_rad).then(b.sat.cmp(&a.sat)))
    };
    let best = highest(true).or_else(|| highest(false))?;
    let Some(cur) = current else {
        return Some((best.sat, Some(ReferenceChangeReason::Initial)));
    };
    let Some(c) = candidates.iter().find(|c| c.sat == cur) else {
        return Some((best.sat, Some(ReferenceChangeReason::Lost)));
    };
    if c.slipped {
        return Some(if best.slipped { (cur, None) } else { (best.sat, Some(ReferenceChangeReason::Slip)) });
    }
    if best.sat != cur
        && c.elevation_rad < policy.low_elevation_rad
        && c.elevation_rad < best.elevation_rad - policy.switch_margin_rad
    {
        return Some((best.sat, Some(ReferenceChangeReason::Low)));
    }
    Some((cur, None))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(prn: u8, el_deg: f64, slipped: bool) -> Candidate {
        Candidate { sat: SatId::gps(prn), elevation_rad: el_deg.to_radians(), slipped }
    }

    #[test]
    fn hysteresis() {
        let p = ReferencePolicy::default(); // 10° margin, low below 40°
        let g = SatId::gps;
        use ReferenceChangeReason::*;
        // All new at the first epoch: the highest.
        assert_eq!(choose_reference(None, &[c(1, 30.0, true), c(2, 70.0, true)], &p), Some((g(2), Some(Initial))));
        // Another satellite rises higher: keep (current high).
        assert_eq!(choose_reference(Some(g(2)), &[c(2, 60.0, false), c(3, 80.0, false)], &p), Some((g(2), None)));
        // Current low (35°) but within 10° of the highest (44°): keep.
        assert_eq!(choose_reference(Some(g(2)), &[c(2, 35.0, false), c(3, 44.0, false)], &p), Some((g(2), None)));
        // Current low and 11° below: switch.
        assert_eq!(choose_reference(Some(g(2)), &[c(2, 35.0, false), c(3, 46.0, false)], &p), Some((g(3), Some(Low))));
        // Current slipped: highest clean one, even if lower.
        assert_eq!(
            choose_reference(Some(g(2)), &[c(2, 80.0, true), c(3, 40.0, false), c(4, 50.0, true)], &p),
            Some((g(3), Some(Slip)))
        );
        // Everything slipped: keep.
        assert_eq!(choose_reference(Some(g(2)), &[c(2, 80.0, true), c(3, 40.0, true)], &p), Some((g(2), None)));
        // Current gone.
        assert_eq!(choose_reference(Some(g(9)), &[c(2, 20.0, false), c(3, 40.0, false)], &p), Some((g(3), Some(Lost))));
        assert_eq!(choose_reference(Some(g(9)), &[], &p), None);
    }
}
