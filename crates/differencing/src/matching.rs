//! Matching base and rover epochs by their time tags.
//!
//! RINEX 2 receivers tag epochs in receiver time, so two receivers' "same" epoch may differ by milliseconds
//! (and tags may carry a fractional part). Each rover epoch is paired with the base epoch nearest in time
//! (ties: the earlier), if within `tolerance_s` (e.g. 0.5 × the interval). A base epoch can serve several
//! rover epochs when the base rate is lower. The differencer models each receiver at its own time, so the
//! residual tag offset does not bias the double differences (see [`crate::geometry`]).

use rtkwave_core::GpsTime;

/// One matched pair of epochs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpochMatch {
    /// Index into the base times.
    pub base_index: usize,
    /// Index into the rover times.
    pub rover_index: usize,
    /// rover − base tag offset, s.
    pub offset_s: f64,
}

/// Matches sorted (non-decreasing) base and rover time tags (linear merge, O(n + m)): fills `out` (cleared
/// first) with, for each rover epoch that has one, its nearest base epoch within `tolerance_s`.
pub fn match_epochs(base: &[GpsTime], rover: &[GpsTime], tolerance_s: f64, out: &mut Vec<EpochMatch>) {
    out.clear();
    if base.is_empty() {
        return;
    }
    let mut j = 0usize;
    for (i, &t) in rover.iter().enumerate() {
        while j + 1 < base.len() && base[j + 1] <= t {
            j += 1;
        }
        // Candidates: base[j] (≤ t unless j == 0) and base[j + 1] (> t).
        let mut best = j;
        if j + 1 < base.len() && (base[j + 1].diff_s(t)).abs() < (t.diff_s(base[j])).abs() {
            best = j + 1;
        }
        let offset_s = t.diff_s(base[best]);
        if offset_s.abs() <= tolerance_s {
            out.push(EpochMatch { base_index: best, rover_index: i, offset_s });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_within_tolerance() {
        let t0 = GpsTime::from_week_tow(1575, 363_600.0);
        // Base at 1 Hz with +2 ms tags; rover at 1 Hz with −3 ms tags, missing its epoch 2, plus an extra
        // epoch 10 s later with no base counterpart.
        let base: Vec<_> = (0..5).map(|k| t0.add_s(k as f64 + 0.002)).collect();
        let rover: Vec<_> = [0, 1, 3, 4, 14].iter().map(|&k| t0.add_s(k as f64 - 0.003)).collect();
        let mut out = Vec::new();
        match_epochs(&base, &rover, 0.5, &mut out);
        let pairs: Vec<_> = out.iter().map(|m| (m.base_index, m.rover_index)).collect();
        assert_eq!(pairs, vec![(0, 0), (1, 1), (3, 2), (4, 3)]);
        assert!(out.iter().all(|m| (m.offset_s + 0.005).abs() < 1e-12));
        // A 5 Hz rover against a 1 Hz base with a 0.1 s tolerance keeps only the coinciding epochs.
        let rover5: Vec<_> = (0..20).map(|k| t0.add_s(k as f64 * 0.2)).collect();
        let base1: Vec<_> = (0..5).map(|k| t0.add_s(k as f64)).collect();
        match_epochs(&base1, &rover5, 0.1, &mut out);
        assert_eq!(out.iter().map(|m| m.rover_index).collect::<Vec<_>>(), vec![0, 5, 10, 15]);
        match_epochs(&[], &rover5, 0.1, &mut out);
        assert!(out.is_empty());
    }
}
