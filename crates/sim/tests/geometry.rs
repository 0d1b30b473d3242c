//! Geometry sanity of the nominal constellation at the paper's site (METHOD-NOTES §6.1).

use rtkwave_core::coords::azimuth_elevation;
use rtkwave_core::{Geodetic, GpsTime};
use rtkwave_sim::constellation::NominalConstellation;
use rtkwave_sim::{BroadcastOrbits, SatelliteSource};

#[test]
fn six_to_ten_satellites_above_ten_degrees_all_day() {
    let c = NominalConstellation { semi_major_axis_m: 26_561_760.0, inclination_rad: 55f64.to_radians() };
    let start = GpsTime::from_calendar(2024, 6, 24, 0, 0, 0.0).unwrap();
    let end = start.add_s(86_164.0);
    let src = BroadcastOrbits::new(c.ephemerides(start, end, 7200.0));
    assert_eq!(src.satellites().len(), 24);
    let site = Geodetic::from_degrees(-22.12, -51.41, 430.0).to_ecef();
    let (mut min, mut max, mut sum, mut n) = (usize::MAX, 0, 0usize, 0usize);
    let mut hist = [0usize; 25];
    let mut t = start;
    while t <= end {
        let mut visible = 0;
        for sat in src.satellites() {
            let st = src.state(sat, t).unwrap();
            // Orbit radius: circular, a = 26 561.76 km (two revolutions per sidereal day).
            assert!((st.pos_m.norm() - 26_561_760.0).abs() < 1e-3, "{sat} at {t}: r = {}", st.pos_m.norm());
            let (_, el) = azimuth_elevation(&site, &st.pos_m);
            if el >= 10f64.to_radians() {
                visible += 1;
            }
        }
        hist[visible] += 1;
        min = min.min(visible);
        max = max.max(visible);
        sum += visible;
        n += 1;
        t = t.add_s(300.0);
    }
    // Every 5 min over a sidereal day at 22.12° S 51.41° W (measured: 5: 9, 6: 58, 7: 151, 8: 64, 9: 6 of
    // 288 samples). The 24-slot constellation has 6-10 satellites above 10° for ~97 % of the day and
    // never fewer than 5 (SPS PS 2001 guarantees ≥ 4 at 5°).
    let six_to_ten: usize = hist[6..=10].iter().sum();
    assert!(min >= 5 && max <= 10, "visible satellites over a sidereal day: min {min}, max {max}, {hist:?}");
    assert!(six_to_ten as f64 >= 0.95 * n as f64, "6-10 visible only {six_to_ten} of {n}: {hist:?}");
    let mean = sum as f64 / n as f64;
    assert!((7.0..8.0).contains(&mean), "mean {mean}");
}
