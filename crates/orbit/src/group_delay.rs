//! The broadcast group delay T_GD and which signals it applies to (IS-GPS-200 §20.3.3.3.3.2).
//!
//! The broadcast clock polynomial a_f0, a_f1, a_f2 refers to the L1/L2 P(Y) ionosphere-free combination.
//! A single-frequency user corrects the satellite clock by T_GD scaled to the frequency used:
//! (Δt_sv)_L1 = Δt_sv − T_GD for L1 P(Y) and L1 C/A, (Δt_sv)_L2 = Δt_sv − γ T_GD for L2 P(Y), with
//! γ = (f_L1/f_L2)² = (77/60)². Users of the L1/L2 ionosphere-free combination (P1/P2) apply no T_GD.
//!
//! [`rtkwave_core::SatState::clock_bias_s`] as produced here never includes T_GD; apply
//! [`clock_bias_for_s`] to get the clock of the signal actually measured.

use rtkwave_core::GpsEphemeris;

/// γ = (f_L1 / f_L2)² = (1575.42 / 1227.60)² = (77/60)² (IS-GPS-200 §20.3.3.3.3.2).
pub const GAMMA_L1_L2: f64 = (77.0 / 60.0) * (77.0 / 60.0);

/// The code measurement a satellite clock is wanted for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ClockSignal {
    /// L1 C/A or L1 P(Y) single frequency: subtract T_GD.
    L1,
    /// L2 P(Y) single frequency: subtract γ·T_GD.
    L2,
    /// L1/L2 P(Y) ionosphere-free combination: T_GD does not apply.
    IonoFreeL1L2,
}

/// The group-delay correction to subtract from Δt_sv for `signal`, s.
pub fn group_delay_s(eph: &GpsEphemeris, signal: ClockSignal) -> f64 {
    match signal {
        ClockSignal::L1 => eph.tgd_s,
        ClockSignal::L2 => GAMMA_L1_L2 * eph.tgd_s,
        ClockSignal::IonoFreeL1L2 => 0.0,
    }
}

/// The satellite clock bias for `signal`: `clock_bias_s − group_delay_s(eph, signal)`, s.
pub fn clock_bias_for_s(clock_bias_s: f64, eph: &GpsEphemeris, signal: ClockSignal) -> f64 {
    clock_bias_s - group_delay_s(eph, signal)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rtkwave_core::constants::{GPS_L1_HZ, GPS_L2_HZ};

    #[test]
    fn gamma_is_the_frequency_ratio_squared() {
        assert!((GAMMA_L1_L2 - (GPS_L1_HZ / GPS_L2_HZ).powi(2)).abs() < 1e-12);
    }

    #[test]
    fn iono_free_combination_cancels_tgd() {
        // The ionosphere-free combination of L1 and L2 clocks, (γ·dt_L1 − dt_L2)/(γ − 1), equals Δt_sv.
        let mut eph = crate::test_support::g06_0400();
        eph.tgd_s = -1.7e-8;
        let dt = 1.2345e-4;
        let l1 = clock_bias_for_s(dt, &eph, ClockSignal::L1);
        let l2 = clock_bias_for_s(dt, &eph, ClockSignal::L2);
        let ifree = (GAMMA_L1_L2 * l1 - l2) / (GAMMA_L1_L2 - 1.0);
        assert!((ifree - clock_bias_for_s(dt, &eph, ClockSignal::IonoFreeL1L2)).abs() < 1e-18);
        assert_eq!(clock_bias_for_s(dt, &eph, ClockSignal::IonoFreeL1L2), dt);
        assert!((l1 - (dt + 1.7e-8)).abs() < 1e-18);
    }
}
