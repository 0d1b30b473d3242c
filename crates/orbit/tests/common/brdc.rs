//! Ephemeris records transcribed from `../shared/data/glab-upc1-upc2-2010/brdc0770.11n` (RINEX 2.10 GPS
//! navigation, gAGE/UPC gLAB tutorial 8), shared by the unit tests, the integration tests and the benches.
#![allow(dead_code)]

use rtkwave_core::{GpsEphemeris, GpsTime, SatId};

/// PRN 06, toc = toe = 2010-03-18 04:00:00 GPST (week 1575, toe 360000 s), IODE = IODC = 86; file lines 320–327.
pub fn g06_0400() -> GpsEphemeris {
    let toe = GpsTime::from_week_tow(1575, 360_000.0);
    GpsEphemeris {
        sat: SatId::gps(6),
        toc: toe,
        af0_s: 6.865719333291E-04,
        af1: -7.503331289627E-12,
        af2_per_s: 0.0,
        iode: 86,
        iodc: 86,
        crs_m: -6.443750000000E+01,
        delta_n_rad_s: 5.251290165885E-09,
        m0_rad: 2.200831484208E+00,
        cuc_rad: -3.222376108170E-06,
        e: 6.110629299656E-03,
        cus_rad: 7.314607501030E-06,
        sqrt_a: 5.153666589737E+03,
        toe,
        cic_rad: 8.195638656616E-08,
        omega0_rad: -4.749807130361E-01,
        cis_rad: -3.166496753693E-08,
        i0_rad: 9.346002303310E-01,
        crc_m: 2.193750000000E+02,
        omega_rad: -1.123994689976E+00,
        omega_dot_rad_s: -8.361419715265E-09,
        idot_rad_s: -6.210972997670E-10,
        health: 0,
        tgd_s: -4.656612873077E-09,
        ura_m: 2.0,
        fit_interval_h: 4.0,
    }
}

/// PRN 06, toc = toe = 2010-03-18 06:00:00 GPST (toe 367200 s), IODE = IODC = 104; file lines 408–415.
pub fn g06_0600() -> GpsEphemeris {
    let toe = GpsTime::from_week_tow(1575, 367_200.0);
    GpsEphemeris {
        sat: SatId::gps(6),
        toc: toe,
        af0_s: 6.865179166198E-04,
        af1: -7.503331289627E-12,
        af2_per_s: 0.0,
        iode: 104,
        iodc: 104,
        crs_m: -6.275000000000E+01,
        delta_n_rad_s: 5.314864242572E-09,
        m0_rad: -3.032106732239E+00,
        cuc_rad: -3.121793270111E-06,
        e: 6.111600203440E-03,
        cus_rad: 7.102265954018E-06,
        sqrt_a: 5.153664663315E+03,
        toe,
        cic_rad: 5.029141902924E-08,
        omega0_rad: -4.750414694868E-01,
        cis_rad: 9.872019290924E-08,
        i0_rad: 9.345961370862E-01,
        crc_m: 2.265937500000E+02,
        omega_rad: -1.124050169681E+00,
        omega_dot_rad_s: -8.352133614175E-09,
        idot_rad_s: -5.146642949766E-10,
        health: 0,
        tgd_s: -4.656612873077E-09,
        ura_m: 2.0,
        fit_interval_h: 4.0,
    }
}
