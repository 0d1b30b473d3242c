#!/usr/bin/env python3
"""Independent evaluation of IS-GPS-200 Table 20-IV and §20.3.3.3.3.1 in 40-digit arithmetic (mpmath).

Used to produce the reference numbers in `crates/orbit/tests/orbit_reference.rs`. Written directly from the
standard's equations, sharing no code with the Rust implementation. Input: the PRN 06 record with
toe 2010-03-18 04:00:00 GPST (week 1575, toe 360000 s) from ../shared/data/glab-upc1-upc2-2010/brdc0770.11n,
evaluated at 2010-03-18 05:00:00 GPST (tow 363600 s). Run: python3 is_gps_200_hand.py
"""
from mpmath import mp, mpf, sqrt, sin, cos, atan2

mp.dps = 40

MU = mpf("3.986005e14")           # m^3/s^2, IS-GPS-200 Table 20-IV
OMEGA_E = mpf("7.2921151467e-5")  # rad/s
F = mpf(-2) * sqrt(MU) / mpf(299792458) ** 2  # s/sqrt(m)

# brdc0770.11n, PRN 6, toc 2010-03-18 04:00:00 (lines 320-327 of the file)
af0, af1, af2 = mpf("6.865719333291E-04"), mpf("-7.503331289627E-12"), mpf(0)
crs, dn, m0 = mpf("-6.443750000000E+01"), mpf("5.251290165885E-09"), mpf("2.200831484208E+00")
cuc, e, cus, sqrt_a = mpf("-3.222376108170E-06"), mpf("6.110629299656E-03"), mpf("7.314607501030E-06"), mpf("5.153666589737E+03")
toe, cic, omega0, cis = mpf("3.600000000000E+05"), mpf("8.195638656616E-08"), mpf("-4.749807130361E-01"), mpf("-3.166496753693E-08")
i0, crc, omega, omega_dot = mpf("9.346002303310E-01"), mpf("2.193750000000E+02"), mpf("-1.123994689976E+00"), mpf("-8.361419715265E-09")
idot = mpf("-6.210972997670E-10")
toc = toe


def state(t):
    a = sqrt_a ** 2
    n0 = sqrt(MU / a ** 3)
    tk = t - toe
    n = n0 + dn
    mk = m0 + n * tk
    ek = mk
    for _ in range(100):
        ek = mk + e * sin(ek)
    nu = atan2(sqrt(1 - e * e) * sin(ek), cos(ek) - e)
    phi = nu + omega
    du = cus * sin(2 * phi) + cuc * cos(2 * phi)
    dr = crs * sin(2 * phi) + crc * cos(2 * phi)
    di = cis * sin(2 * phi) + cic * cos(2 * phi)
    u = phi + du
    r = a * (1 - e * cos(ek)) + dr
    i = i0 + di + idot * tk
    xp, yp = r * cos(u), r * sin(u)
    om = omega0 + (omega_dot - OMEGA_E) * tk - OMEGA_E * toe
    x = xp * cos(om) - yp * cos(i) * sin(om)
    y = xp * sin(om) + yp * cos(i) * cos(om)
    z = yp * sin(i)
    dt = t - toc
    clk = af0 + af1 * dt + af2 * dt * dt + F * e * sqrt_a * sin(ek)
    return x, y, z, clk, r, a, ek


for t in (mpf(363600), mpf(360000), mpf(367200)):
    x, y, z, clk, r, a, ek = state(t)
    print(f"t={t}: x={mp.nstr(x, 16)} y={mp.nstr(y, 16)} z={mp.nstr(z, 16)} clk={mp.nstr(clk, 16)}")
# velocity by a high-precision symmetric difference (h = 1e-3 s, error ~ h^2 * 1e-4 m/s^3)
h = mpf("1e-3")
p = state(mpf(363600) + h)
m = state(mpf(363600) - h)
print("v=", [mp.nstr((p[k] - m[k]) / (2 * h), 14) for k in range(3)], "clk_rate=", mp.nstr((p[3] - m[3]) / (2 * h), 14))
