//! Deterministic simulation of a linear short-baseline DD problem with known truth.
#![allow(dead_code)]

use rtkwave_kalman::{AmbiguityKey, DdAmbiguity, DdAmbiguityColumns, FilterState, MeasurementModel};

pub const L1_M: f64 = 0.190_293_672_798_364_9;
pub const L2_M: f64 = 0.244_210_213_424_568_2;

/// xorshift64* with Box–Muller normals (deterministic, no dependency).
pub struct Rng(u64, Option<f64>);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1, None)
    }
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    pub fn normal(&mut self) -> f64 {
        if let Some(v) = self.1.take() {
            return v;
        }
        let (u1, u2) = (self.uniform(), self.uniform());
        let r = (-2.0 * u1.ln()).sqrt();
        let t = 2.0 * core::f64::consts::PI * u2;
        self.1 = Some(r * t.sin());
        r * t.cos()
    }
}

/// Simulated scenario: `sats` satellites (satellite 0 is the reference), `freqs` carriers, true rover
/// position, true integer SD ambiguities, undifferenced noise σ (code, phase).
pub struct Scenario {
    pub sats: usize,
    pub wavelengths: Vec<f64>,
    pub truth_m: [f64; 3],
    /// True SD ambiguities [freq][sat], cycles (integers).
    pub n_sd: Vec<Vec<f64>>,
    pub sigma_code_m: f64,
    pub sigma_phase_m: f64,
    pub rng: Rng,
}

pub fn key(sat: usize, freq: usize) -> AmbiguityKey {
    AmbiguityKey((sat * 4 + freq) as u32)
}

impl Scenario {
    pub fn new(sats: usize, wavelengths: &[f64], seed: u64) -> Self {
        let mut rng = Rng::new(seed);
        let n_sd =
            wavelengths.iter().map(|_| (0..sats).map(|_| (rng.uniform() * 2e4 - 1e4).round()).collect()).collect();
        Self {
            sats,
            wavelengths: wavelengths.to_vec(),
            truth_m: [4_027_893.512, 307_045.815, 4_919_475.021],
            n_sd,
            sigma_code_m: 0.3,
            sigma_phase_m: 0.003,
            rng,
        }
    }

    /// Unit vectors rover → satellite at epoch k (slowly rotating constellation, elevations 15°–80°).
    pub fn los(&self, k: usize) -> Vec<[f64; 3]> {
        (0..self.sats)
            .map(|i| {
                let az = i as f64 * 2.0 * core::f64::consts::PI / self.sats as f64 + 0.002 * k as f64;
                let el = (15.0 + 65.0 * ((i * 5 % self.sats) as f64 / self.sats as f64)).to_radians()
                    + 0.001 * k as f64 * if i % 2 == 0 { 1.0 } else { -1.0 };
                [el.cos() * az.sin(), el.cos() * az.cos(), el.sin()]
            })
            .collect()
    }

    /// DD pairs (satellite, reference = satellite 0) per frequency.
    pub fn pairs(&self) -> Vec<DdAmbiguity> {
        let mut v = Vec::new();
        for f in 0..self.wavelengths.len() {
            for s in 1..self.sats {
                v.push(DdAmbiguity { satellite: key(s, f), reference: key(0, f), priority: s as f64 });
            }
        }
        v
    }

    /// True DD ambiguities in the order of [`Self::pairs`].
    pub fn true_dd(&self) -> Vec<f64> {
        let mut v = Vec::new();
        for f in 0..self.wavelengths.len() {
            for s in 1..self.sats {
                v.push(self.n_sd[f][s] - self.n_sd[f][0]);
            }
        }
        v
    }

    /// Adds the SD ambiguity states (float initial value from code − phase would be ±1e4 off; we start at the
    /// truth plus a large error, with variance 30² cycles²).
    pub fn add_ambiguities(&mut self, st: &mut FilterState) {
        for f in 0..self.wavelengths.len() {
            for s in 0..self.sats {
                let init = self.n_sd[f][s] + 20.0 * self.rng.normal();
                st.add_ambiguity(key(s, f), init.round(), 900.0).unwrap();
            }
        }
    }

    /// Fills the measurement model of epoch k: code and phase DDs per frequency, observed − computed at the
    /// state's current estimate, R = D Q_SD Dᵀ. The linear model is h(x) = −(u_s − u_r)·x (+ λ(N_s − N_r)).
    pub fn fill(&mut self, k: usize, st: &FilterState, meas: &mut MeasurementModel) {
        let los = self.los(k);
        let x = st.position_m();
        meas.begin(st.dim()).unwrap();
        let geo = |u: &[f64; 3], r: &[f64; 3], p: &[f64; 3]| -(0..3).map(|i| (u[i] - r[i]) * p[i]).sum::<f64>();
        let var_code_sd = 2.0 * self.sigma_code_m * self.sigma_code_m;
        let var_phase_sd = 2.0 * self.sigma_phase_m * self.sigma_phase_m;
        for f in 0..self.wavelengths.len() {
            let lam = self.wavelengths[f];
            // SD noise per satellite, differenced: DD noise with covariance D Q_SD Dᵀ exactly.
            let code_sd: Vec<f64> = (0..self.sats).map(|_| self.rng.normal() * var_code_sd.sqrt()).collect();
            let phase_sd: Vec<f64> = (0..self.sats).map(|_| self.rng.normal() * var_phase_sd.sqrt()).collect();
            let first = meas.rows();
            let ri = st.ambiguity_index(key(0, f)).unwrap();
            for s in 1..self.sats {
                let true_geo = geo(&los[s], &los[0], &self.truth_m);
                let comp_geo = geo(&los[s], &los[0], &x);
                let y_code = true_geo + code_sd[s] - code_sd[0];
                meas.push_double_difference(y_code - comp_geo, los[s], los[0], None).unwrap();
                let si = st.ambiguity_index(key(s, f)).unwrap();
                let n_dd_true = self.n_sd[f][s] - self.n_sd[f][0];
                let y_phase = true_geo + lam * n_dd_true + phase_sd[s] - phase_sd[0];
                let comp_phase = comp_geo + lam * (st.x()[si] - st.x()[ri]);
                meas.push_double_difference(
                    y_phase - comp_phase,
                    los[s],
                    los[0],
                    Some(DdAmbiguityColumns { satellite_index: si, reference_index: ri, wavelength_m: lam }),
                )
                .unwrap();
            }
            // R: rows alternate code, phase per satellite; same-type DDs share the reference's SD variance.
            let rows = meas.rows() - first;
            for i in 0..rows {
                for j in 0..rows {
                    if i % 2 != j % 2 {
                        continue;
                    }
                    let v = if i % 2 == 0 { var_code_sd } else { var_phase_sd };
                    meas.set_r(first + i, first + j, if i == j { 2.0 * v } else { v }).unwrap();
                }
            }
        }
    }
}

/// Dense inverse by Gauss–Jordan elimination with partial pivoting: an independent reference for the tests.
#[allow(dead_code)]
pub fn inverse(q: &faer::Mat<f64>) -> faer::Mat<f64> {
    let n = q.nrows();
    let mut a = q.clone();
    let mut inv = faer::Mat::<f64>::identity(n, n);
    for c in 0..n {
        let p = (c..n).max_by(|&i, &j| a[(i, c)].abs().total_cmp(&a[(j, c)].abs())).unwrap();
        for k in 0..n {
            let t = a[(c, k)];
            a[(c, k)] = a[(p, k)];
            a[(p, k)] = t;
            let t = inv[(c, k)];
            inv[(c, k)] = inv[(p, k)];
            inv[(p, k)] = t;
        }
        let d = a[(c, c)];
        for k in 0..n {
            a[(c, k)] /= d;
            inv[(c, k)] /= d;
        }
        for r in 0..n {
            if r != c {
                let f = a[(r, c)];
                for k in 0..n {
                    a[(r, k)] -= f * a[(c, k)];
                    inv[(r, k)] -= f * inv[(c, k)];
                }
            }
        }
    }
    inv
}
