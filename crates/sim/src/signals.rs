//! The simulated GPS signals: RINEX-3 codes, carrier, code chip length and T_GD scaling per band.

use crate::scenario::Band;
use rtkwave_core::constants::{GPS_L1_HZ, GPS_L2_HZ, SPEED_OF_LIGHT_M_S};
use rtkwave_core::ObsCode;

/// One band's observation codes and constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Signal {
    /// The band.
    pub band: Band,
    /// Pseudorange code (C1C / C2W).
    pub code: ObsCode,
    /// Carrier phase (L1C / L2W).
    pub phase: ObsCode,
    /// Doppler (D1C / D2W).
    pub doppler: ObsCode,
    /// C/N0 (S1C / S2W).
    pub snr: ObsCode,
    /// Carrier frequency, Hz.
    pub frequency_hz: f64,
    /// Carrier wavelength, m.
    pub wavelength_m: f64,
    /// Code chip length, m (C/A: c/1.023 MHz = 293.05 m; P(Y): c/10.23 MHz = 29.305 m).
    pub chip_m: f64,
    /// Factor of T_GD in this signal's satellite clock (IS-GPS-200 §20.3.3.3.3.2: 1 for L1 C/A,
    /// γ = (f1/f2)² for L2 P(Y)).
    pub tgd_factor: f64,
    /// Ionospheric delay relative to L1, (f1/f)².
    pub iono_factor: f64,
}

impl Signal {
    /// The signal of `band`.
    pub fn of(band: Band) -> Signal {
        let gamma = (GPS_L1_HZ / GPS_L2_HZ).powi(2);
        match band {
            Band::L1 => Signal {
                band,
                code: ObsCode(*b"C1C"),
                phase: ObsCode(*b"L1C"),
                doppler: ObsCode(*b"D1C"),
                snr: ObsCode(*b"S1C"),
                frequency_hz: GPS_L1_HZ,
                wavelength_m: SPEED_OF_LIGHT_M_S / GPS_L1_HZ,
                chip_m: SPEED_OF_LIGHT_M_S / 1.023e6,
                tgd_factor: 1.0,
                iono_factor: 1.0,
            },
            Band::L2 => Signal {
                band,
                code: ObsCode(*b"C2W"),
                phase: ObsCode(*b"L2W"),
                doppler: ObsCode(*b"D2W"),
                snr: ObsCode(*b"S2W"),
                frequency_hz: GPS_L2_HZ,
                wavelength_m: SPEED_OF_LIGHT_M_S / GPS_L2_HZ,
                chip_m: SPEED_OF_LIGHT_M_S / 10.23e6,
                tgd_factor: gamma,
                iono_factor: gamma,
            },
        }
    }

    /// The four codes in file order: code, phase, Doppler, C/N0.
    pub fn codes(&self) -> [ObsCode; 4] {
        [self.code, self.phase, self.doppler, self.snr]
    }
}

/// RINEX-3 signal-strength indicator from C/N0 (RINEX 3.04 §5.7: 1 ≤ 12 dB-Hz … 9 ≥ 54 dB-Hz).
pub fn ssi_from_cn0(cn0_dbhz: f64) -> u8 {
    ((cn0_dbhz / 6.0).floor() as i64).clamp(1, 9) as u8
}
