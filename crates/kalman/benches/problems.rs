//! The benchmark problems, shared by `benches/kalman.rs` and `examples/profile.rs` (instruction counts under
//! callgrind): built deterministically (fixed geometry, no RNG crate).
#![allow(dead_code)]

use rtkwave_kalman::faer::Mat;
use rtkwave_kalman::{
    AmbiguityKey, DdAmbiguity, DdAmbiguityColumns, Dynamics, FilterConfig, FilterState, KalmanFilter, MeasurementModel,
    Prediction,
};

pub const L1_M: f64 = 0.190_293_672_798_364_9;
pub const L2_M: f64 = 0.244_210_213_424_568_2;

/// Unit line-of-sight vectors of `k` satellites spread in azimuth and elevation.
pub fn geometry(k: usize) -> Vec<[f64; 3]> {
    (0..k)
        .map(|i| {
            let az = i as f64 * 2.4;
            let el = 0.25 + 1.2 * ((i * 7 % k) as f64 / k as f64);
            [el.cos() * az.sin(), el.cos() * az.cos(), el.sin()]
        })
        .collect()
}

/// The `kf_update` problem: 9 satellites, kinematic, code + phase DDs on each carrier of `wavelengths`.
pub struct UpdateProblem {
    pub kf: KalmanFilter,
    pub st: FilterState,
    pub base: FilterState,
    pub meas: MeasurementModel,
    pub los: Vec<[f64; 3]>,
    pub wavelengths: Vec<f64>,
    pub sats: usize,
}

impl UpdateProblem {
    pub fn new(wavelengths: &[f64]) -> Self {
        let sats = 9;
        let los = geometry(sats);
        let mut cfg = FilterConfig::new(Dynamics::Kinematic { position_variance_m2: 900.0 });
        cfg.max_ambiguities = 2 * sats;
        cfg.max_measurements = 4 * sats;
        let kf = KalmanFilter::new(cfg).unwrap();
        let mut st = kf.initial_state([0.0; 3], 100.0).unwrap();
        for f in 0..wavelengths.len() {
            for s in 0..sats {
                st.add_ambiguity(AmbiguityKey((s * 4 + f) as u32), 0.0, 900.0).unwrap();
            }
        }
        let meas = kf.measurement_model();
        let base = st.clone();
        Self { kf, st, base, meas, los, wavelengths: wavelengths.to_vec(), sats }
    }

    /// One bench iteration: restore, predict, fill the model, update; returns the LOM statistic.
    pub fn run(&mut self) -> f64 {
        self.prepare();
        self.kf.update(&mut self.st, &self.meas).unwrap().lom
    }

    /// The iteration without the update (restore, predict, fill the model): its cost is the baseline to
    /// subtract from [`Self::run`] for the update alone.
    pub fn prepare(&mut self) {
        let Self { kf, st, base, meas, los, wavelengths, sats } = self;
        let sats = *sats;
        st.clone_from(base);
        kf.predict(st, &Prediction::new(1.0)).unwrap();
        meas.begin(st.dim()).unwrap();
        for (f, &lam) in wavelengths.iter().enumerate() {
            let ref_idx = st.ambiguity_index(AmbiguityKey(f as u32)).unwrap();
            let first = meas.rows();
            for s in 1..sats {
                let si = st.ambiguity_index(AmbiguityKey((s * 4 + f) as u32)).unwrap();
                meas.push_double_difference(0.01, los[s], los[0], None).unwrap();
                meas.push_double_difference(
                    0.002,
                    los[s],
                    los[0],
                    Some(DdAmbiguityColumns { satellite_index: si, reference_index: ref_idx, wavelength_m: lam }),
                )
                .unwrap();
            }
            // R = D Q_SD Dᵀ: code 0.3 m and phase 3 mm SD sigmas, correlated through the reference.
            let rows = meas.rows() - first;
            for i in 0..rows {
                for j in 0..rows {
                    if i % 2 != j % 2 {
                        continue;
                    }
                    let sd = if i % 2 == 0 { 2.0 * 0.09 } else { 2.0 * 9e-6 };
                    meas.set_r(first + i, first + j, if i == j { 2.0 * sd } else { sd }).unwrap();
                }
            }
        }
    }
}

/// A deterministic, strongly correlated SPD ambiguity covariance like a short-baseline float solution after a
/// few epochs: Q = G Gᵀ σ_p² + diag(1e-3 …) cycles², G the DD geometry in cycles per metre, σ_p = 0.1 m.
/// The float vector is consistent with Q: â = a + C ξ (C Cᵀ = Q, ξ deterministic standard normals), so the
/// search effort is the typical one, not that of a model error.
pub fn lambda_problem(n: usize) -> (Vec<f64>, Mat<f64>) {
    let los = geometry(n + 1);
    let g = Mat::from_fn(n, 3, |i, k| (los[i + 1][k] - los[0][k]) / L1_M);
    let mut q = &g * g.transpose() * 0.01;
    for i in 0..n {
        q[(i, i)] += 1e-3 + 1e-4 * i as f64;
    }
    let c = q.as_ref().llt(rtkwave_kalman::faer::Side::Lower).unwrap().L().to_owned();
    let mut seed = 0x2545_F491_4F6C_DD1Du64;
    let mut uniform = move || {
        seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        ((seed >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    let xi: Vec<f64> =
        (0..n).map(|_| (-2.0 * uniform().ln()).sqrt() * (2.0 * core::f64::consts::PI * uniform()).cos()).collect();
    let a: Vec<f64> = (0..n)
        .map(|i| (i as f64 * 3.7).sin().mul_add(20.0, 0.0).round() + (0..=i).map(|k| c[(i, k)] * xi[k]).sum::<f64>())
        .collect();
    (a, q)
}

/// The `resolve` problem: 16 DD ambiguities (9 satellites L1+L2 minus two references) on a static state.
pub fn resolve_problem() -> (KalmanFilter, FilterState, Vec<DdAmbiguity>) {
    let sats = 9;
    let mut cfg = FilterConfig::new(Dynamics::Static);
    cfg.max_ambiguities = 2 * sats;
    let kf = KalmanFilter::new(cfg).unwrap();
    let mut st = kf.initial_state([0.0; 3], 1e-4).unwrap();
    let (a, q) = lambda_problem(2 * sats);
    for i in 0..2 * sats {
        st.add_ambiguity(AmbiguityKey(i as u32), a[i], q[(i, i)]).unwrap();
    }
    let pairs: Vec<DdAmbiguity> = (1..sats)
        .map(|s| (s, 0))
        .chain((sats + 1..2 * sats).map(|s| (s, sats)))
        .map(|(s, r)| DdAmbiguity {
            satellite: AmbiguityKey(s as u32),
            reference: AmbiguityKey(r as u32),
            priority: 0.0,
        })
        .collect();
    (kf, st, pairs)
}

#[path = "engine_epoch.rs"]
pub mod engine_epoch;

/// The engine-shaped problem (`kf_update/engine_l1l2`, `resolve/engine_l1l2`): one real epoch of the engine
/// ([`engine_epoch`]: n = 17, m = 24, R in 4 blocks of 6 rows, q = 12) on a filter sized as the engine's
/// (99 states, 192 rows), partial fixing by priority as the engine configures it.
pub struct EngineProblem {
    pub kf: KalmanFilter,
    /// The predicted state of the epoch (restored before each update).
    pub base: FilterState,
    pub st: FilterState,
    pub meas: MeasurementModel,
    pub pairs: Vec<DdAmbiguity>,
}

impl EngineProblem {
    pub fn new() -> Self {
        use engine_epoch::{N, P, X};
        let mut cfg = FilterConfig::new(Dynamics::Kinematic { position_variance_m2: 900.0 });
        cfg.max_ambiguities = 96;
        cfg.max_measurements = 192;
        cfg.ambiguity.partial = rtkwave_kalman::PartialFixing::DropLowestPriority;
        let kf = KalmanFilter::new(cfg).unwrap();
        let mut st = kf.initial_state([0.0; 3], 900.0).unwrap();
        for a in 3..N {
            st.add_ambiguity(AmbiguityKey(a as u32), 0.0, 1.0).unwrap();
        }
        let p = Mat::from_fn(N, N, |i, j| P[i + j * N]);
        st.set_estimate(&X, p.as_ref()).unwrap();
        let pairs = engine_epoch::PAIRS
            .iter()
            .map(|&(s, r)| DdAmbiguity {
                satellite: AmbiguityKey(s as u32),
                reference: AmbiguityKey(r as u32),
                priority: s as f64,
            })
            .collect();
        let meas = kf.measurement_model();
        Self { kf, base: st.clone(), st, meas, pairs }
    }

    /// Restores the predicted state and fills the model as the engine does (rows, then H, then R by blocks),
    /// each row by one `push_dd_row`.
    pub fn fill(&mut self) {
        self.fill_with(true);
    }

    /// [`Self::fill`], the rows by `push_dd_row` (`one_call`) or by `push_row` + `set_h` ×3–5.
    pub fn fill_with(&mut self, one_call: bool) {
        use engine_epoch::{BLOCK, H_AMB, H_POS, M, N, R_BLOCKS, V};
        self.st.clone_from(&self.base);
        let meas = &mut self.meas;
        meas.begin(N).unwrap();
        for i in 0..M {
            if one_call {
                meas.push_dd_row(V[i], H_POS[i], H_AMB[i]).unwrap();
                continue;
            }
            let row = meas.push_row(V[i]).unwrap();
            for (k, &h) in H_POS[i].iter().enumerate() {
                meas.set_h(row, k, h).unwrap();
            }
            if let Some((s, hs, r, hr)) = H_AMB[i] {
                meas.set_h(row, s, hs).unwrap();
                meas.set_h(row, r, hr).unwrap();
            }
        }
        meas.set_r_with(|a, b| {
            if a / BLOCK == b / BLOCK {
                R_BLOCKS[a / BLOCK][(a % BLOCK) * BLOCK + b % BLOCK]
            } else {
                0.0
            }
        });
    }

    /// One `kf_update/engine_l1l2` iteration: [`Self::fill`] and the update; returns the LOM statistic.
    pub fn update(&mut self) -> f64 {
        self.fill();
        self.kf.update(&mut self.st, &self.meas).unwrap().lom
    }

    /// One `resolve/engine_l1l2` iteration on the updated state (call [`Self::update`] once first).
    pub fn resolve(&mut self) -> f64 {
        let f = self.kf.resolve(&self.st, &self.pairs).unwrap();
        f.ratio + f.fixed_state()[0]
    }
}

impl Default for EngineProblem {
    fn default() -> Self {
        Self::new()
    }
}
