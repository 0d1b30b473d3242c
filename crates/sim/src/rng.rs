//! A small deterministic random-number generator: xoshiro256** seeded through SplitMix64.
//!
//! Own implementation (Blackman & Vigna 2018, "Scrambled linear pseudorandom number generators",
//! reference code at prng.di.unimi.it) so that the same seed gives the same bytes whatever the version of
//! any external crate. Each random purpose (noise of one receiver, ambiguities, clocks, slips, ...) draws from
//! its own stream [`Rng::stream`]`(seed, id)`, so switching one error source on or off does not change the
//! numbers of the others.

/// SplitMix64 step (Steele, Lea & Flood 2014), used to expand a seed into xoshiro state.
fn splitmix64(x: &mut u64) -> u64 {
    *x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *x;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Identifiers of the independent random streams used by the simulator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum Stream {
    /// Receiver clock random walk of the base.
    BaseClock = 1,
    /// Receiver clock random walk of the rover.
    RoverClock = 2,
    /// Measurement noise of the base.
    BaseNoise = 3,
    /// Measurement noise of the rover.
    RoverNoise = 4,
    /// Integer ambiguities (initial and after re-acquisition).
    Ambiguities = 5,
    /// Cycle-slip schedule.
    Slips = 6,
    /// Code-outlier schedule.
    Outliers = 7,
}

/// xoshiro256** generator with a cached second Box–Muller deviate.
#[derive(Debug, Clone)]
pub struct Rng {
    s: [u64; 4],
    spare_normal: Option<f64>,
}

impl Rng {
    /// A generator from a 64-bit seed.
    pub fn new(seed: u64) -> Self {
        let mut x = seed;
        let s = [splitmix64(&mut x), splitmix64(&mut x), splitmix64(&mut x), splitmix64(&mut x)];
        Rng { s, spare_normal: None }
    }

    /// The independent stream `stream` of the simulation seeded with `seed`.
    pub fn stream(seed: u64, stream: Stream) -> Self {
        let mut x = seed ^ (stream as u64).wrapping_mul(0xD1B5_4A32_D192_ED03);
        Rng::new(splitmix64(&mut x))
    }

    /// Next 64 random bits (xoshiro256**).
    pub fn next_u64(&mut self) -> u64 {
        let result = self.s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1) with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi).
    pub fn uniform_range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Uniform integer in [lo, hi] (inclusive), by rejection (no modulo bias).
    pub fn integer(&mut self, lo: i64, hi: i64) -> i64 {
        if hi <= lo {
            return lo;
        }
        let span = (hi - lo) as u64 + 1;
        let zone = u64::MAX - (u64::MAX % span);
        loop {
            let r = self.next_u64();
            if r < zone {
                return lo + (r % span) as i64;
            }
        }
    }

    /// Standard normal deviate (Box–Muller, both deviates used).
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare_normal.take() {
            return z;
        }
        // u1 in (0, 1] so that ln(u1) is finite.
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare_normal = Some(r * s);
        r * c
    }

    /// Exponential deviate with the given rate (1/mean), rate > 0.
    pub fn exponential(&mut self, rate: f64) -> f64 {
        -(1.0 - self.uniform()).ln() / rate
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix_reference() {
        // Reference values of SplitMix64 seeded with 1234567 (from the reference C implementation).
        let mut x = 1_234_567u64;
        assert_eq!(splitmix64(&mut x), 6_457_827_717_110_365_317);
        assert_eq!(splitmix64(&mut x), 3_203_168_211_198_807_973);
    }

    #[test]
    fn moments() {
        let mut r = Rng::new(42);
        let n = 200_000;
        let (mut s1, mut s2, mut u1) = (0.0, 0.0, 0.0);
        for _ in 0..n {
            let z = r.normal();
            s1 += z;
            s2 += z * z;
            u1 += r.uniform();
        }
        let mean = s1 / n as f64;
        let var = s2 / n as f64 - mean * mean;
        // Standard errors: mean 1/sqrt(n) = 0.0022, variance sqrt(2/n) = 0.0032; 5 sigma bounds.
        assert!(mean.abs() < 0.011, "mean {mean}");
        assert!((var - 1.0).abs() < 0.016, "var {var}");
        assert!((u1 / n as f64 - 0.5).abs() < 5.0 * (1.0f64 / 12.0 / n as f64).sqrt());
    }

    #[test]
    fn integer_range_and_streams() {
        let mut r = Rng::new(7);
        let mut seen = [false; 5];
        for _ in 0..1000 {
            let k = r.integer(-2, 2);
            assert!((-2..=2).contains(&k));
            seen[(k + 2) as usize] = true;
        }
        assert!(seen.iter().all(|&s| s));
        let a = Rng::stream(1, Stream::BaseNoise).next_u64();
        let b = Rng::stream(1, Stream::RoverNoise).next_u64();
        let c = Rng::stream(1, Stream::BaseNoise).next_u64();
        assert_ne!(a, b);
        assert_eq!(a, c);
    }
}
