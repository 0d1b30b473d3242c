//! How satellite states come in: a small trait, implemented by any `Fn(SatId, GpsTime) -> Option<SatState>`
//! closure (synthetic geometry in tests), by `rtkwave-orbit`'s broadcast [`EphemerisStore`], and by
//! [`CachedEphemerides`] (the store through one epoch's table of states, evaluated once per satellite).
//!
//! **One record per epoch.** Both receivers of an epoch must see a satellite through the same ephemeris
//! record: broadcast clock (and orbit) polynomials of consecutive records differ by up to a few ns, which
//! would not cancel in the single difference if the base's emission time picked one record and the rover's,
//! milliseconds later, the next. The differencer therefore calls [`SatelliteSource::state_selected`] with a
//! selection time common to both receivers (the rover's time tag).

use rtkwave_core::{GpsTime, SatId, SatState};
use rtkwave_orbit::{EphemerisStore, EpochStates};

/// A source of satellite states.
pub trait SatelliteSource {
    /// The state of `sat` at the (true, GPST) signal emission time `t_emission`: ECEF position and velocity in
    /// the Earth-fixed frame **of the emission epoch** (no Earth-rotation correction: the differencer applies it,
    /// knowing the receiver), clock bias (with the relativistic term; a group delay common to both receivers
    /// may be left out, it cancels) and drift. `None` when the satellite has no usable ephemeris (unknown,
    /// unhealthy, out of its fit interval): that satellite is then skipped.
    fn state_at(&self, sat: SatId, t_emission: GpsTime) -> Option<SatState>;

    /// As [`SatelliteSource::state_at`], choosing the ephemeris record (where there is a choice) by
    /// `t_select` rather than by `t_emission`, so that base and rover use the same record (module docs).
    /// The default ignores `t_select`.
    fn state_selected(&self, sat: SatId, t_emission: GpsTime, t_select: GpsTime) -> Option<SatState> {
        let _ = t_select;
        self.state_at(sat, t_emission)
    }

    /// The satellite clock bias alone of [`SatelliteSource::state_selected`], s (the first pass of the
    /// emission time needs nothing else). The default evaluates the whole state; a source that can evaluate
    /// its clock alone overrides it with the same value for less work.
    fn clock_selected(&self, sat: SatId, t_emission: GpsTime, t_select: GpsTime) -> Option<f64> {
        self.state_selected(sat, t_emission, t_select).map(|s| s.clock_bias_s)
    }

    /// One pass of the emission time from the satellite-clock instant `t_sv` (= t_tag − P/c): the clock at
    /// `t_sv` ([`SatelliteSource::clock_selected`]), t_tx = t_sv − δt^s, and the state at t_tx
    /// ([`SatelliteSource::state_selected`]); `(t_tx, state)`. A source that can look the satellite up once for
    /// both overrides it with the same values.
    fn emission_selected(&self, sat: SatId, t_sv: GpsTime, t_select: GpsTime) -> Option<(GpsTime, SatState)> {
        let t_tx = rtkwave_orbit::broadcast::add_seconds(t_sv, -self.clock_selected(sat, t_sv, t_select)?);
        Some((t_tx, self.state_selected(sat, t_tx, t_select)?))
    }
}

impl<F> SatelliteSource for F
where
    F: Fn(SatId, GpsTime) -> Option<SatState>,
{
    fn state_at(&self, sat: SatId, t_emission: GpsTime) -> Option<SatState> {
        self(sat, t_emission)
    }
}

/// GPS broadcast ephemerides (IS-GPS-200 via `rtkwave-orbit`): the record is selected at `t_select` (healthy,
/// in its fit interval, nearest t_oe; [`EphemerisStore::select`]) and evaluated at the emission time. The
/// clock excludes T_GD, which is the same for both receivers and cancels in the differences.
impl SatelliteSource for EphemerisStore {
    fn state_at(&self, sat: SatId, t_emission: GpsTime) -> Option<SatState> {
        self.sat_state(sat, t_emission).ok()
    }

    fn state_selected(&self, sat: SatId, t_emission: GpsTime, t_select: GpsTime) -> Option<SatState> {
        rtkwave_orbit::broadcast::sat_state(self.select(sat, t_select).ok()?, t_emission).ok()
    }

    /// IS-GPS-200 §20.3.3.3.3.1 alone (Kepler's equation for the relativistic term, no orbit): the very value
    /// `sat_state` returns as `clock_bias_s` (same function, `broadcast::clock_at`).
    fn clock_selected(&self, sat: SatId, t_emission: GpsTime, t_select: GpsTime) -> Option<f64> {
        rtkwave_orbit::broadcast::clock_at(self.select(sat, t_select).ok()?, t_emission).ok().map(|(bias, _)| bias)
    }
}

/// The broadcast ephemerides through one epoch's [`EpochStates`] table (`rtkwave-orbit`): states by the table's
/// second-order expansion about each satellite's single exact evaluation of the epoch, the store's exact
/// evaluation for what the table cannot serve (another selection time, a missing satellite, an emission beyond
/// `rtkwave_orbit::epoch_states::MAX_EXPANSION_S`). Same values as [`EphemerisStore`] to ≈ 5·10⁻⁸ m.
#[derive(Debug, Clone, Copy)]
pub struct CachedEphemerides<'a> {
    /// The exact source.
    pub store: &'a EphemerisStore,
    /// The epoch's table (filled for the rover epoch being differenced).
    pub states: &'a EpochStates,
}

impl SatelliteSource for CachedEphemerides<'_> {
    fn state_at(&self, sat: SatId, t_emission: GpsTime) -> Option<SatState> {
        self.store.state_at(sat, t_emission)
    }

    fn state_selected(&self, sat: SatId, t_emission: GpsTime, t_select: GpsTime) -> Option<SatState> {
        self.states.state_at(sat, t_emission, t_select).or_else(|| self.store.state_selected(sat, t_emission, t_select))
    }

    fn clock_selected(&self, sat: SatId, t_emission: GpsTime, t_select: GpsTime) -> Option<f64> {
        self.states.clock_at(sat, t_emission, t_select).or_else(|| self.store.clock_selected(sat, t_emission, t_select))
    }

    /// The default's clock and state with one table lookup of the satellite (the same values: each falls back
    /// to the store as `clock_selected` and `state_selected` do).
    fn emission_selected(&self, sat: SatId, t_sv: GpsTime, t_select: GpsTime) -> Option<(GpsTime, SatState)> {
        let entry = if t_select == self.states.t_select() { self.states.get(sat) } else { None };
        let clock_s = match entry.and_then(|e| e.clock_at(t_sv)) {
            Some(c) => c,
            None => self.store.clock_selected(sat, t_sv, t_select)?,
        };
        let t_tx = rtkwave_orbit::broadcast::add_seconds(t_sv, -clock_s);
        let state = match entry.and_then(|e| e.state_at(t_tx)) {
            Some(s) => s,
            None => self.store.state_selected(sat, t_tx, t_select)?,
        };
        Some((t_tx, state))
    }
}
