//! What the simulator knows and the engine must find: per-epoch positions and clocks, the undifferenced
//! integer ambiguities (as arcs of constant value), the injected events and the rover's multipath.

use crate::scenario::{Band, Receiver};
use rtkwave_core::{Ecef, Enu, GpsTime, SatId};

/// Truth at one epoch (time tag `time`).
#[derive(Debug, Clone, PartialEq)]
pub struct TruthEpoch {
    /// Time tag of the epoch in both files (receiver time of both receivers).
    pub time: GpsTime,
    /// Rover antenna ECEF at its true reception instant (tag − rover clock), m.
    pub rover_ecef_m: Ecef,
    /// Rover antenna relative to the base, in the base's ENU frame, m.
    pub rover_enu_m: Enu,
    /// Rover velocity in the base's ENU frame, m/s.
    pub rover_vel_enu_m_s: Enu,
    /// Base receiver clock offset (tag − true reception time), s.
    pub base_clock_s: f64,
    /// Rover receiver clock offset, s.
    pub rover_clock_s: f64,
    /// Number of satellites in the rover epoch.
    pub rover_sat_count: usize,
    /// Number of satellites in the base epoch.
    pub base_sat_count: usize,
}

/// An interval of epochs over which the undifferenced ambiguity of one receiver, satellite and band is
/// constant: Φ(cycles) = (range terms)/λ + `cycles`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AmbiguityArc {
    /// Receiver.
    pub receiver: Receiver,
    /// Satellite.
    pub sat: SatId,
    /// Band.
    pub band: Band,
    /// First epoch of the arc.
    pub start: GpsTime,
    /// Last epoch of the arc (inclusive).
    pub end: GpsTime,
    /// The ambiguity, cycles: an integer, or an integer + ½ after a half-cycle slip.
    pub cycles: f64,
}

/// What was injected.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EventKind {
    /// A cycle slip of `cycles` on the phase; `lli` tells whether LLI bit 0 was set.
    CycleSlip {
        /// Slip size, cycles (±½ for half-cycle slips).
        cycles: f64,
        /// LLI set in the file.
        lli: bool,
    },
    /// A code outlier of `error_m` on C1C.
    CodeOutlier {
        /// Added error, m.
        error_m: f64,
    },
    /// The satellite is masked at both receivers from this epoch until `until` (exclusive) to force a
    /// reference-satellite change.
    Masked {
        /// First epoch after the mask.
        until: GpsTime,
    },
    /// The phase lock starts again (new ambiguity, LLI bit 0 set) after a gap.
    Reacquired,
}

/// One injected event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimEvent {
    /// Epoch at which it shows in the file.
    pub time: GpsTime,
    /// Receiver (`None`: both).
    pub receiver: Option<Receiver>,
    /// Satellite.
    pub sat: SatId,
    /// Band (`None`: all bands).
    pub band: Option<Band>,
    /// What.
    pub kind: EventKind,
}

/// Rover multipath at one epoch, satellite and band (only where the specular point is on the plate).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MultipathSample {
    /// Epoch.
    pub time: GpsTime,
    /// Satellite.
    pub sat: SatId,
    /// Band.
    pub band: Band,
    /// Elevation at the rover, rad.
    pub elevation_rad: f64,
    /// Path excess δ, m.
    pub path_delay_m: f64,
    /// Code error, m.
    pub code_m: f64,
    /// Carrier error, m.
    pub phase_m: f64,
}
