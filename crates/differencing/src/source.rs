//! How satellite states come in: a small trait, implemented by any `Fn(SatId, GpsTime) -> Option<SatState>`
//! closure, so that the broadcast-ephemeris store of `rtkwave-orbit`, a precise-orbit interpolator or a
//! synthetic geometry in a test all plug in the same way.

use rtkwave_core::{GpsTime, SatId, SatState};

/// A source of satellite states.
pub trait SatelliteSource {
    /// The state of `sat` at the (true, GPST) signal emission time `t_emission`: ECEF position and velocity in
    /// the Earth-fixed frame **of the emission epoch** (no Earth-rotation correction: the differencer applies it,
    /// knowing the receiver), clock bias (with the relativistic term) and drift. `None` when the satellite has no
    /// usable ephemeris (unknown, unhealthy, out of its fit interval): that satellite is then skipped.
    fn state_at(&self, sat: SatId, t_emission: GpsTime) -> Option<SatState>;
}

impl<F> SatelliteSource for F
where
    F: Fn(SatId, GpsTime) -> Option<SatState>,
{
    fn state_at(&self, sat: SatId, t_emission: GpsTime) -> Option<SatState> {
        self(sat, t_emission)
    }
}
