//! Re-expressing double differences under a new reference satellite, so that a per-pair series (residuals,
//! multipath estimates, ambiguities) stays continuous across a reference change.
//!
//! With `DD(r, s) = SD(s) − SD(r)`: `DD(r₂, s) = DD(r₁, s) − DD(r₁, r₂)` for s ≠ r₁, r₂, and
//! `DD(r₂, r₁) = −DD(r₁, r₂)`. The same integer transformation applies to DD ambiguities (goGPS pivot change,
//! METHOD-NOTES §4), so integers stay integers.

use rtkwave_core::SatId;

use crate::ids::FreqId;
use crate::DifferencingError;

/// Re-expresses in place one epoch of DD values keyed by satellite, `values[i] = (s, DD(old, s))`, under
/// `new_reference`: afterwards `values[i] = (s', DD(new, s'))`, where the entry of `new_reference` has become
/// that of `old_reference`. Order is kept. No allocation.
///
/// Errors when `new_reference` is not among the satellites (then it cannot be expressed). `freq` only names
/// the series in the error.
pub fn rereference(
    values: &mut [(SatId, f64)],
    old_reference: SatId,
    new_reference: SatId,
    freq: FreqId,
) -> Result<(), DifferencingError> {
    if old_reference == new_reference {
        return Ok(());
    }
    let pivot = values
        .iter()
        .find(|(s, _)| *s == new_reference)
        .map(|(_, v)| *v)
        .ok_or(DifferencingError::ReferenceNotInSeries { freq, old_reference, new_reference })?;
    for (s, v) in values.iter_mut() {
        if *s == new_reference {
            *s = old_reference;
            *v = -pivot;
        } else {
            *v -= pivot;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rereference_matches_sd_definition() {
        // SDs of 4 satellites; DDs under G01 re-expressed under G03 equal the DDs formed directly under G03.
        let sd = [(SatId::gps(1), 1.5), (SatId::gps(2), -0.25), (SatId::gps(3), 7.0), (SatId::gps(4), 3.0)];
        let dd = |r: usize| -> Vec<(SatId, f64)> {
            sd.iter().filter(|(s, _)| *s != sd[r].0).map(|(s, v)| (*s, v - sd[r].1)).collect()
        };
        let mut under1 = dd(0);
        rereference(&mut under1, SatId::gps(1), SatId::gps(3), FreqId::GPS_L1).unwrap();
        let mut direct = dd(2);
        under1.sort_by_key(|(s, _)| *s);
        direct.sort_by_key(|(s, _)| *s);
        assert_eq!(under1, direct);
        let mut bad = dd(0);
        assert!(rereference(&mut bad, SatId::gps(1), SatId::gps(9), FreqId::GPS_L1).is_err());
    }
}
