//! The Kalman filter engine: configuration, prediction (time update) and measurement update (Cholesky or
//! Joseph form), with the innovation statistics of Teunissen & Salzmann (1989).
//!
//! [`KalmanFilter`] holds the configuration and every scratch buffer (sized once at construction for the
//! maximum state and measurement counts); the estimate itself lives in a separate [`FilterState`] value so
//! that it can be snapshotted and restored. In steady state neither `predict` nor `update` allocates.
//!
//! # Measurement update
//!
//! With innovation v = y − h(x̂⁻), design matrix H (m × n) and measurement covariance R (its lower triangle
//! is read):
//!
//! - U = P⁻ Hᵀ, S = H U + R (innovation covariance, `Q_v` in the DIA literature), factorised S = L Lᵀ;
//! - Yᵀ = U L⁻ᵀ (so that K = P⁻ Hᵀ S⁻¹ = Yᵀ L⁻¹ and H P⁻ = L Y), z = L⁻¹ v;
//! - x̂⁺ = x̂⁻ + K v = x̂⁻ + Yᵀ z, and vᵀ S⁻¹ v = zᵀ z;
//! - P⁺ by [`FilterConfig::covariance_update`]:
//!   - [`CovarianceUpdate::Cholesky`] (default): P⁺ = P⁻ − Yᵀ Y, i.e. P⁻ − P⁻Hᵀ S⁻¹ H P⁻, computed as a
//!     symmetric rank-m downdate of the lower triangle and mirrored;
//!   - [`CovarianceUpdate::Joseph`]: P⁺ = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ (Bucy & Joseph 1968), lower
//!     triangle, mirrored.
//!
//! ## Why the Cholesky form is safe here
//!
//! The Joseph form's merit is first-order insensitivity to an error δK in the gain (P⁺ changes by
//! O(δK²)); the short form P − K S Kᵀ with a separately computed K is first-order sensitive. The Cholesky
//! form forms no gain: Y = L⁻¹ H P⁻ comes from a backward-stable triangular solve with the Cholesky factor
//! of S, and P⁻ − YᵀY is then a symmetric downdate whose rounding error is bounded by c·m·ε·‖P⁻‖ (exactly
//! symmetric: the lower triangle is computed and mirrored). It stays positive definite while
//! λ_min(P⁺) ≫ m ε ‖P⁻‖: with the 900 m² kinematic reseed and m = 32 that is ≫ 6e-12 m², against posterior
//! variances of 1e-6 m² and more (fixed, held ambiguities: 1e-4 cycles² and more). Every update checks the
//! diagonal of P⁺ (> 0, finite) and fails with [`KalmanError::NotPositiveDefinite`] rather than commit a
//! broken covariance. Measured on the simulated kinematic L1+L2 pipeline, the two forms differ by
//! 1.3e-11 m² after the first epoch (bound 5e-11) and by < 3e-8 σ in the states over 40 epochs, with the
//! same fixes (`tests/update_reference.rs`). The Cholesky form costs about half the arithmetic of the
//! Joseph form (no K, no I − KH, no K R Kᵀ).
//!
//! ## Sparse H, small dense kernels
//!
//! H is handled by rows of nonzeros (`sparse`): a double difference touches 3 position columns and, for
//! phase, 2 ambiguity columns. The columns present in most rows (the position) form a small dense block
//! that enters U and S through the register-blocked product of the private `kernels` module; the ambiguity pairs
//! (±λ) are applied as gathers. The dense factorisations and solves are hand-written (see
//! `kernels` for why not faer at these sizes), and the numerical core is compiled twice, for the
//! x86-64 baseline and with AVX2 (chosen at run time): both give the same numbers bit for bit.
//!
//! Of the [`UpdateOutput`], the w-tests (which need diag(S⁻¹), O(m³/6)) and the full S are computed on
//! first request after an update; the pipeline reads neither, and the update itself stays O(m² n + m³/3).
//!
//! # Local Overall Model test (LOM)
//!
//! We compute the LOM statistic in the **predicted-residual (innovation) form** of Teunissen & Salzmann
//! (1989, *Manuscripta Geodaetica* 14:383–390; Teunissen 1990):
//!
//! T = vᵀ S⁻¹ v / m  ~  χ²(m)/m under H0,
//!
//! with m the number of measurements of the epoch. It equals the a-posteriori form êᵀR⁻¹ê + Δxᵀ(P⁻)⁻¹Δx
//! divided by m (ê the post-fit residuals, Δx the state correction). H0 is rejected if T > χ²_{m,α}/m,
//! α = [`FilterConfig::lom_significance`].
//!
//! The w-test statistic of measurement i (data snooping on the innovations, Teunissen 1990) is
//! w_i = (S⁻¹v)_i / √((S⁻¹)_ii) ~ N(0, 1) under H0.

use std::sync::OnceLock;

use faer::MatRef;

use crate::dense::{gemm, pad4, Buf};
use crate::dynamics::Dynamics;
use crate::error::{check_finite, KalmanError, Result};
use crate::kernels::{
    all_finite, axpy_add, axpy_sub, cholesky_lower, cholesky_lower_pair, dot, gemm_nt, inverse_diagonal, mirror_lower,
    right_solve_lower, right_solve_lower_transpose, solve_lower, solve_lower_transpose, sub_syrk_lower, Base,
};
use crate::measurement::MeasurementModel;
use crate::resolve::{AmbiguityConfig, FixOutput, ResolveWorkspace};
use crate::sequential::{update_sequential, SeqScratch};
use crate::sparse::RowSparse;
use crate::state::FilterState;
use crate::stats::chi_square_quantile_upper;

/// Filter configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct FilterConfig {
    /// Rover dynamics model.
    pub dynamics: Dynamics,
    /// Maximum number of ambiguity states (e.g. 2 × 32 for GPS L1 + L2).
    pub max_ambiguities: usize,
    /// Maximum number of measurements in one update (e.g. 4 × 31 for GPS L1 + L2 code and phase DDs).
    pub max_measurements: usize,
    /// Significance level α of the LOM test (e.g. 0.01).
    pub lom_significance: f64,
    /// Random-walk process noise on every ambiguity, cycles²/s (0 = constant ambiguities).
    pub ambiguity_process_noise_cycles2_per_s: f64,
    /// Initial velocity variance per axis for the velocity states, m²/s².
    pub initial_velocity_variance_m2_s2: f64,
    /// Initial acceleration variance per axis for the acceleration states, m²/s⁴.
    pub initial_acceleration_variance_m2_s4: f64,
    /// Ambiguity resolution settings.
    pub ambiguity: AmbiguityConfig,
    /// How the update forms P⁺ (default [`CovarianceUpdate::Cholesky`]; see the module docs).
    pub covariance_update: CovarianceUpdate,
}

/// The formula of the covariance update (module docs, "Covariance update"). Both give the same P⁺ in exact
/// arithmetic and both are exactly symmetric; they differ in cost and in how rounding enters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CovarianceUpdate {
    /// P⁺ = P⁻ − Yᵀ Y with Y = L⁻¹ H P⁻, S = L Lᵀ: a symmetric rank-m downdate, no gain formed.
    #[default]
    Cholesky,
    /// Joseph form P⁺ = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ with K = P⁻ Hᵀ S⁻¹ (Bucy & Joseph 1968): about twice
    /// the arithmetic, first-order insensitive to errors in K.
    Joseph,
}

impl FilterConfig {
    /// Defaults for a given dynamics model: room for 64 ambiguities and 128 measurements, α = 0.01, constant
    /// ambiguities, initial velocity σ = 10 m/s, initial acceleration σ = 10 m/s², [`AmbiguityConfig::default`].
    pub fn new(dynamics: Dynamics) -> Self {
        Self {
            dynamics,
            max_ambiguities: 64,
            max_measurements: 128,
            lom_significance: 0.01,
            ambiguity_process_noise_cycles2_per_s: 0.0,
            initial_velocity_variance_m2_s2: 100.0,
            initial_acceleration_variance_m2_s4: 100.0,
            ambiguity: AmbiguityConfig::default(),
            covariance_update: CovarianceUpdate::default(),
        }
    }

    fn validate(&self) -> Result<()> {
        self.dynamics.validate()?;
        if !(self.lom_significance > 0.0 && self.lom_significance < 1.0) {
            return Err(KalmanError::InvalidParameter {
                what: "lom_significance",
                value: self.lom_significance,
                reason: "must be in (0, 1)",
            });
        }
        let nonneg = |what, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(KalmanError::InvalidParameter { what, value: v, reason: "must be finite and >= 0" })
            }
        };
        let pos = |what, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(KalmanError::InvalidParameter { what, value: v, reason: "must be finite and > 0" })
            }
        };
        nonneg("ambiguity_process_noise_cycles2_per_s", self.ambiguity_process_noise_cycles2_per_s)?;
        pos("initial_velocity_variance_m2_s2", self.initial_velocity_variance_m2_s2)?;
        pos("initial_acceleration_variance_m2_s4", self.initial_acceleration_variance_m2_s4)?;
        self.ambiguity.validate()
    }
}

/// Input of one prediction step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// Time since the previous epoch, s (≥ 0).
    pub dt_s: f64,
    /// ENU → ECEF rotation at the rover (columns: east, north, up in ECEF), for the process noise; see
    /// [`crate::enu_to_ecef_rotation`]. Ignored by the static and kinematic models.
    pub enu_to_ecef: [[f64; 3]; 3],
    /// Kinematic model only: position to re-initialise to (e.g. the single-point solution), ECEF m; `None`
    /// keeps the current estimate as the seed.
    pub position_seed_m: Option<[f64; 3]>,
}

impl Prediction {
    /// A prediction over `dt_s` with an identity rotation and no seed.
    pub fn new(dt_s: f64) -> Self {
        Self { dt_s, enu_to_ecef: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], position_seed_m: None }
    }
}

/// Result of one measurement update. Lives inside the [`KalmanFilter`] (no allocation per epoch).
#[derive(Debug, Clone)]
pub struct UpdateOutput {
    m: usize,
    innovation: Vec<f64>,
    residuals: Vec<f64>,
    /// Scratch of the Joseph-form path: S (lower), its Cholesky factor, L⁻¹ v.
    s: Buf,
    l: Buf,
    z: Vec<f64>,
    /// What the on-demand outputs are computed from: P⁻ (the buffer the update swapped out of the state;
    /// leading `prior_n` × `prior_n` block), H by rows, R's lower triangle (column j rows j..=`r_last[j]`,
    /// zero beyond) and its structure.
    prior: Buf,
    prior_n: usize,
    h: RowSparse,
    r: Buf,
    r_last: Vec<usize>,
    /// w-tests, computed on first request after each update (they need diag(S⁻¹), O(m³/6), and the
    /// pipeline does not read them): the update itself stays allocation-free.
    w: OnceLock<Vec<f64>>,
    /// S = H P⁻ Hᵀ + R (full, exactly symmetric), on demand.
    s_full: OnceLock<Vec<f64>>,
    /// LOM statistic T = vᵀ S⁻¹ v / m (predicted-residual form).
    pub lom: f64,
    /// Critical value χ²_{m,α}/m of the LOM test.
    pub lom_critical: f64,
    /// Degrees of freedom of the LOM test (= m).
    pub lom_dof: usize,
    /// vᵀ S⁻¹ v.
    pub innovation_norm2: f64,
}

impl UpdateOutput {
    fn new(m_max: usize, n_max: usize) -> Self {
        Self {
            m: 0,
            innovation: vec![0.0; m_max],
            residuals: vec![0.0; m_max],
            l: Buf::new(m_max, m_max),
            z: vec![0.0; m_max],
            prior: Buf::new_padded(n_max, n_max),
            prior_n: 0,
            h: RowSparse::new(m_max, n_max),
            r: Buf::new(m_max, m_max),
            r_last: vec![0; m_max],
            w: OnceLock::new(),
            s_full: OnceLock::new(),
            s: Buf::new(m_max, m_max),
            lom: 0.0,
            lom_critical: f64::NAN,
            lom_dof: 0,
            innovation_norm2: 0.0,
        }
    }

    /// Number of measurements m.
    pub fn len(&self) -> usize {
        self.m
    }

    /// Whether the update had no measurement.
    pub fn is_empty(&self) -> bool {
        self.m == 0
    }

    /// Whether the LOM test passed (T ≤ critical value).
    pub fn lom_passed(&self) -> bool {
        !(self.lom > self.lom_critical)
    }

    /// Innovations v = y − h(x̂⁻) (predicted residuals), per measurement.
    pub fn innovation(&self) -> &[f64] {
        &self.innovation[..self.m]
    }

    /// A-posteriori (post-fit) residuals ê = v − H (x̂⁺ − x̂⁻), per measurement, in the measurement's units.
    pub fn residuals(&self) -> &[f64] {
        &self.residuals[..self.m]
    }

    /// w-test statistic per measurement, w_i = (S⁻¹v)_i / √((S⁻¹)_ii).
    ///
    /// Computed on the first call after an update (S, its Cholesky factor and diag(S⁻¹); allocates).
    pub fn w_tests(&self) -> &[f64] {
        self.w.get_or_init(|| {
            let m = self.m;
            let mut l = self.s_full().to_vec();
            if cholesky_lower(&mut l, m, m, None).is_err() {
                return vec![f64::NAN; m];
            }
            let mut sv = self.innovation[..m].to_vec();
            solve_lower(&l, m, m, &mut sv);
            solve_lower_transpose(&l, m, m, &mut sv);
            let mut t = vec![0.0; m * m];
            let mut d = vec![0.0; m];
            inverse_diagonal(&l, m, m, &mut t, m, &mut d);
            (0..m).map(|i| sv[i] / d[i].sqrt()).collect()
        })
    }

    /// Innovation covariance S = H P⁻ Hᵀ + R (m × m), exactly symmetric.
    ///
    /// Computed on the first call after an update from the kept P⁻, H and R (one allocation).
    pub fn innovation_covariance(&self) -> MatRef<'_, f64> {
        MatRef::from_column_major_slice(self.s_full(), self.m, self.m)
    }

    /// S (full, column-major m × m), computed once per update: U = P⁻ Hᵀ by rows of H, S_ri = R_ri + H_r U_i
    /// for r ≥ i, mirrored.
    fn s_full(&self) -> &[f64] {
        self.s_full.get_or_init(|| {
            let (m, n) = (self.m, self.prior_n);
            let (pd, ldp) = (self.prior.as_slice(), self.prior.rows_max());
            let mut u = vec![0.0; n * m];
            for i in 0..m {
                let (cols, vals) = self.h.row(i);
                for (&c, &h) in cols.iter().zip(vals) {
                    axpy_add(&mut u[i * n..(i + 1) * n], h, &pd[c * ldp..c * ldp + n]);
                }
            }
            let mut f = vec![0.0; m * m];
            for i in 0..m {
                for r in i..m {
                    let (cols, vals) = self.h.row(r);
                    let mut acc = 0.0;
                    for (&c, &h) in cols.iter().zip(vals) {
                        acc += h * u[i * n + c];
                    }
                    let rv = if r <= self.r_last[i] { self.r.get(r, i) } else { 0.0 };
                    f[r + i * m] = rv + acc;
                    f[i + r * m] = rv + acc;
                }
            }
            f
        })
    }
}

/// Scratch buffers of the update (and of the prediction's Φ P Φᵀ).
#[derive(Debug)]
pub(crate) struct Workspace {
    /// H by rows.
    sp: RowSparse,
    /// R as given (m × m); its lower triangle is used (mirrored for the Joseph form).
    rsym: Buf,
    /// Cholesky factor of R (lower), for the positive-definiteness check.
    lr: Buf,
    /// P Hᵀ (n × m), then Yᵀ = P Hᵀ L⁻ᵀ in place.
    u: Buf,
    /// Δx = K v.
    dx: Vec<f64>,
    /// P⁺ before commit; swapped with the state's P on commit. Zero outside its leading
    /// `pn_extent × pn_extent` block.
    pn: Buf,
    pn_extent: usize,
    /// Joseph form: the gain K (n × m), I − K H, (I − K H) P, K R.
    k: Buf,
    a: Buf,
    b: Buf,
    kr: Buf,
    /// Prediction scratch.
    tmp: Buf,
    /// The block-sequential update's scratch and R's block structure.
    seq: SeqScratch,
}

impl Workspace {
    fn new(n_max: usize, m_max: usize) -> Self {
        Self {
            sp: RowSparse::new(m_max, n_max),
            rsym: Buf::new(m_max, m_max),
            lr: Buf::new(m_max, m_max),
            u: Buf::new_padded(n_max, m_max),
            dx: vec![0.0; pad4(n_max)],
            pn: Buf::new_padded(n_max, n_max),
            pn_extent: 0,
            k: Buf::new_padded(n_max, m_max),
            a: Buf::new(n_max, n_max),
            b: Buf::new(n_max, n_max),
            kr: Buf::new_padded(n_max, m_max),
            tmp: Buf::new(n_max, n_max),
            seq: SeqScratch::new(m_max, n_max),
        }
    }
}

/// The filter engine: configuration plus preallocated scratch; operates on a [`FilterState`].
#[derive(Debug)]
pub struct KalmanFilter {
    pub(crate) config: FilterConfig,
    pub(crate) ws: Workspace,
    pub(crate) out: UpdateOutput,
    pub(crate) hold_out: UpdateOutput,
    pub(crate) hold_meas: MeasurementModel,
    /// χ²_{m,α}/m for m = 0..=max_measurements (index m).
    pub(crate) lom_crit: Vec<f64>,
    pub(crate) resolve: ResolveWorkspace,
}

impl KalmanFilter {
    /// Builds the filter and all its buffers for the configured maxima.
    pub fn new(config: FilterConfig) -> Result<Self> {
        config.validate()?;
        let n_max = config.dynamics.dim() + config.max_ambiguities;
        let m_max = config.max_measurements.max(config.max_ambiguities).max(1);
        let mut lom_crit = vec![f64::NAN; m_max + 1];
        for (m, c) in lom_crit.iter_mut().enumerate().skip(1) {
            *c = chi_square_quantile_upper(config.lom_significance, m as u32) / m as f64;
        }
        Ok(Self {
            ws: Workspace::new(n_max, m_max),
            out: UpdateOutput::new(m_max, n_max),
            hold_out: UpdateOutput::new(config.max_ambiguities.max(1), n_max),
            hold_meas: MeasurementModel::with_capacity(config.max_ambiguities.max(1), n_max),
            lom_crit,
            resolve: ResolveWorkspace::new(n_max, config.max_ambiguities.max(1), &config.ambiguity),
            config,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &FilterConfig {
        &self.config
    }

    /// Maximum state dimension (dynamic states + `max_ambiguities`).
    pub fn max_states(&self) -> usize {
        self.config.dynamics.dim() + self.config.max_ambiguities
    }

    /// A fresh measurement model sized for this filter (allocate once, reuse every epoch).
    pub fn measurement_model(&self) -> MeasurementModel {
        MeasurementModel::with_capacity(self.config.max_measurements.max(1), self.max_states())
    }

    /// Critical value χ²_{m,α}/m of the LOM test for m measurements.
    pub fn lom_critical_value(&self, m: usize) -> f64 {
        self.lom_crit
            .get(m)
            .copied()
            .unwrap_or_else(|| chi_square_quantile_upper(self.config.lom_significance, m as u32) / m as f64)
    }

    /// A new state at `position_m` (ECEF) with isotropic variance, zero velocity/acceleration with the
    /// configured initial variances, no ambiguities.
    pub fn initial_state(&self, position_m: [f64; 3], position_variance_m2: f64) -> Result<FilterState> {
        let nd = self.config.dynamics.dim();
        let mut st = FilterState::new(nd, self.config.max_ambiguities);
        st.set_position(position_m, position_variance_m2)?;
        for i in 3..nd {
            let var = if i < 6 {
                self.config.initial_velocity_variance_m2_s2
            } else {
                self.config.initial_acceleration_variance_m2_s4
            };
            st.set_dynamic_state(i, 0.0, var)?;
        }
        Ok(st)
    }

    pub(crate) fn check_state(&self, state: &FilterState) -> Result<()> {
        let nd = self.config.dynamics.dim();
        if state.n_dyn != nd {
            return Err(KalmanError::DimensionMismatch {
                what: "state dynamics dimension vs filter dynamics model",
                expected: nd,
                got: state.n_dyn,
            });
        }
        if state.x.len() != self.max_states() || state.p.rows_max() != pad4(self.max_states()) {
            return Err(KalmanError::DimensionMismatch {
                what: "state capacity vs filter capacity",
                expected: self.max_states(),
                got: state.x.len(),
            });
        }
        Ok(())
    }

    /// Time update x̂⁻ = Φ x̂, P⁻ = Φ P Φᵀ + Q (see [`Dynamics`]); ambiguities are constant (plus the optional
    /// random walk). Kinematic: the position is re-seeded with the configured variance and decorrelated.
    pub fn predict(&mut self, state: &mut FilterState, input: &Prediction) -> Result<()> {
        self.check_state(state)?;
        if !(input.dt_s.is_finite() && input.dt_s >= 0.0) {
            return Err(KalmanError::InvalidParameter {
                what: "dt_s",
                value: input.dt_s,
                reason: "must be finite and >= 0",
            });
        }
        for row in &input.enu_to_ecef {
            check_finite("enu_to_ecef", row)?;
        }
        if let Some(seed) = input.position_seed_m {
            check_finite("position_seed_m", &seed)?;
        }
        let n = state.n;
        let nd = state.n_dyn;
        match self.config.dynamics {
            Dynamics::Static => {}
            Dynamics::Kinematic { position_variance_m2 } => {
                let seed = input.position_seed_m.unwrap_or_else(|| state.position_m());
                state.set_position(seed, position_variance_m2)?;
            }
            Dynamics::ConstantVelocity { .. } | Dynamics::ConstantAcceleration { .. } => {
                let mut phi = [[0.0; 9]; 9];
                let mut q = [[0.0; 9]; 9];
                self.config.dynamics.transition(input.dt_s, &input.enu_to_ecef, &mut phi, &mut q);
                let ws = &mut self.ws;
                // Φ into the top-left of `a`.
                for (i, row) in phi.iter().enumerate().take(nd) {
                    for (j, &v) in row.iter().enumerate().take(nd) {
                        ws.a.set(i, j, v);
                    }
                }
                // x_d ← Φ x_d.
                let mut xd = [0.0; 9];
                for (i, xi) in xd.iter_mut().enumerate().take(nd) {
                    *xi = (0..nd).map(|j| phi[i][j] * state.x[j]).sum();
                }
                state.x[..nd].copy_from_slice(&xd[..nd]);
                // Rows 0..nd of P ← Φ · P[0..nd, :].
                gemm(ws.tmp.view_mut(nd, n), false, ws.a.view(nd, nd), state.p.view(n, n).subrows(0, nd), 1.0);
                for j in 0..n {
                    for i in 0..nd {
                        state.p.set(i, j, ws.tmp.get(i, j));
                    }
                }
                // Columns 0..nd of P ← P[:, 0..nd] · Φᵀ.
                gemm(
                    ws.tmp.view_mut(n, nd),
                    false,
                    state.p.view(n, n).subcols(0, nd),
                    ws.a.view(nd, nd).transpose(),
                    1.0,
                );
                for j in 0..nd {
                    for i in 0..n {
                        state.p.set(i, j, ws.tmp.get(i, j));
                    }
                }
                for (i, row) in q.iter().enumerate().take(nd) {
                    for (j, &v) in row.iter().enumerate().take(nd) {
                        state.p.add(i, j, v);
                    }
                }
                state.p.symmetrise(n);
            }
        }
        let qa = self.config.ambiguity_process_noise_cycles2_per_s * input.dt_s;
        if qa > 0.0 {
            for i in nd..n {
                state.p.add(i, i, qa);
            }
        }
        Ok(())
    }

    /// Measurement update from a [`MeasurementModel`]; see [`Self::update_with`].
    pub fn update(&mut self, state: &mut FilterState, model: &MeasurementModel) -> Result<&UpdateOutput> {
        self.check_state(state)?;
        update_impl(
            &mut self.ws,
            &mut self.out,
            &self.lom_crit,
            self.config.lom_significance,
            self.config.covariance_update,
            state,
            model.innovation(),
            Design::Model(model),
            model.r(),
        )?;
        Ok(&self.out)
    }

    /// Measurement update (module docs) from innovations v (m), design matrix H (m × n, n = `state.dim()`;
    /// scanned for its nonzeros) and measurement covariance R (m × m, symmetric positive definite; its lower
    /// triangle is read).
    ///
    /// On error (dimension mismatch, NaN/∞ input, R or S not positive definite, capacity) the state is left
    /// unchanged and the contents of [`Self::last_update`] are unspecified. With m = 0 the state is unchanged
    /// and the output is empty.
    pub fn update_with(
        &mut self,
        state: &mut FilterState,
        innovation: &[f64],
        h: MatRef<'_, f64>,
        r: MatRef<'_, f64>,
    ) -> Result<&UpdateOutput> {
        self.check_state(state)?;
        update_impl(
            &mut self.ws,
            &mut self.out,
            &self.lom_crit,
            self.config.lom_significance,
            self.config.covariance_update,
            state,
            innovation,
            Design::Dense(h),
            r,
        )?;
        Ok(&self.out)
    }

    /// The output of the last successful [`Self::update`].
    pub fn last_update(&self) -> &UpdateOutput {
        &self.out
    }

    /// The output of the last [`Self::hold`] update (its innovations are ǎ − D x̂, its LOM tests the hold).
    pub fn last_hold(&self) -> &UpdateOutput {
        &self.hold_out
    }

    /// The output of the last resolve (see [`crate::resolve`]).
    pub fn last_fix(&self) -> &FixOutput {
        &self.resolve.out
    }
}

/// Largest block of R (rows) for which the update runs block by block (see `update_impl`).
const SEQUENTIAL_BLOCK_MAX: usize = 8;

/// Where the update takes H from.
#[derive(Clone, Copy)]
pub(crate) enum Design<'a> {
    /// A [`MeasurementModel`] with its recorded row patterns.
    Model(&'a MeasurementModel),
    /// A dense view (scanned for its nonzeros).
    Dense(MatRef<'a, f64>),
}

#[allow(clippy::too_many_arguments)]
pub(crate) fn update_impl(
    ws: &mut Workspace,
    out: &mut UpdateOutput,
    lom_crit: &[f64],
    alpha: f64,
    form: CovarianceUpdate,
    state: &mut FilterState,
    v: &[f64],
    h: Design<'_>,
    r: MatRef<'_, f64>,
) -> Result<()> {
    let n = state.n;
    let m = v.len();
    let (h_rows, h_cols) = match h {
        Design::Model(model) => (model.rows(), model.cols()),
        Design::Dense(h) => (h.nrows(), h.ncols()),
    };
    if h_rows != m {
        return Err(KalmanError::DimensionMismatch { what: "H rows vs innovation length", expected: m, got: h_rows });
    }
    if h_cols != n {
        return Err(KalmanError::DimensionMismatch { what: "H columns vs state dimension", expected: n, got: h_cols });
    }
    if r.nrows() != m || r.ncols() != m {
        return Err(KalmanError::DimensionMismatch {
            what: "R size vs innovation length",
            expected: m,
            got: if r.nrows() != m { r.nrows() } else { r.ncols() },
        });
    }
    if m > out.innovation.len() {
        return Err(KalmanError::CapacityExceeded {
            what: "measurements",
            capacity: out.innovation.len(),
            requested: m,
        });
    }
    check_finite("innovation", v)?;
    match h {
        Design::Model(model) => model.fill_sparse(&mut ws.sp)?,
        Design::Dense(h) => ws.sp.build_from_dense(h)?,
    }
    // R and its block structure: recorded by the model while it was filled, scanned from a dense R.
    let r_ext = match h {
        Design::Model(model) => {
            ws.seq.r_last[..m].copy_from_slice(model.r_last());
            Some(model.r_data())
        }
        Design::Dense(_) => {
            ws.rsym.copy_from(r);
            for j in 0..m {
                let c = ws.rsym.col(j, m);
                ws.seq.r_last[j] = (j..m).rev().find(|&a| c[a] != 0.0).unwrap_or(j);
            }
            None
        }
    };
    ws.seq.set_blocks(m);
    let (r_data, ldr) = r_ext.unwrap_or((ws.rsym.as_slice(), ws.rsym.rows_max()));
    // Only the lower triangle of R is used, and it is zero outside the blocks: it must be finite there
    // (first offender in column order reported).
    for &(s, e) in &ws.seq.blocks {
        for j in s..e {
            let c = &r_data[j * ldr + j..j * ldr + e];
            if !all_finite(c) {
                let i = c.iter().position(|v| !v.is_finite()).unwrap_or(0);
                return Err(KalmanError::NonFinite { what: "R", index: (j + i) * m + j });
            }
        }
    }
    out.m = m;
    out.innovation[..m].copy_from_slice(v);
    let _ = out.s_full.take();
    let _ = out.w.take();
    if m == 0 {
        out.lom = 0.0;
        out.lom_critical = f64::NAN;
        out.lom_dof = 0;
        out.innovation_norm2 = 0.0;
        return Ok(());
    }
    // The block-sequential form for an R of several small blocks (measured: ahead of the batch form for the
    // 7-row DD blocks of the UPC L1+L2 epochs, behind it for 16-row blocks, where the per-block overhead of
    // its small kernels dominates); the batch form otherwise, and always for the Joseph form.
    let sequential = ws.seq.blocks.len() > 1 && ws.seq.blocks.iter().all(|&(s, e)| e - s <= SEQUENTIAL_BLOCK_MAX);
    let norm2 = match form {
        CovarianceUpdate::Cholesky if sequential => {
            let Workspace { sp, pn, u, dx, seq, .. } = ws;
            numeric_sequential(seq, sp, &state.p, pn, u, dx, n, v, (r_data, ldr))?
        }
        _ => {
            ws.sp.finish();
            numeric(ws, out, &state.p, n, v, r_ext, form)?
        }
    };
    // Post-fit residuals ê = v − H Δx.
    let res = &mut out.residuals[..m];
    res.copy_from_slice(v);
    ws.sp.sub_mul_vec(&ws.dx[..n], res);
    out.innovation_norm2 = norm2;
    out.lom = norm2 / m as f64;
    out.lom_dof = m;
    out.lom_critical = match lom_crit.get(m) {
        Some(&c) => c,
        None => chi_square_quantile_upper(alpha, m as u32) / m as f64,
    };
    // Keep H and R for the on-demand outputs (R: column j rows j..=r_last[j], the rest is zero).
    out.h.copy_rows_from(&ws.sp);
    {
        let (r_data, ldr) = r_ext.unwrap_or((ws.rsym.as_slice(), ws.rsym.rows_max()));
        let ldo = out.r.rows_max();
        let od = out.r.as_mut_slice();
        for j in 0..m {
            let last = ws.seq.r_last[j];
            out.r_last[j] = last;
            for a in j..=last {
                od[a + j * ldo] = r_data[a + j * ldr];
            }
        }
    }

    // Commit.
    for (xi, d) in state.x[..n].iter_mut().zip(&ws.dx[..n]) {
        *xi += d;
    }
    // P ← P⁺ by swapping the buffers (same capacity). The state's P must stay zero outside n × n: clear
    // whatever an earlier, larger matrix left in `pn` there; the old P handed to `pn` is zero outside n × n.
    if ws.pn_extent > n {
        let (e, ld) = (ws.pn_extent, ws.pn.rows_max());
        let pd = ws.pn.as_mut_slice();
        for j in 0..e {
            let rows = if j < n { n..e } else { 0..e };
            pd[j * ld + rows.start..j * ld + rows.end].fill(0.0);
        }
    }
    core::mem::swap(&mut state.p, &mut ws.pn);
    // P⁻, now in `pn`, moves on to the output (for its on-demand S); `pn` takes the output's previous P⁻.
    core::mem::swap(&mut ws.pn, &mut out.prior);
    ws.pn_extent = out.prior_n;
    out.prior_n = n;
    state.updates += 1;
    Ok(())
}

/// [`update_sequential`] (AVX2 instantiation when the CPU has it, same results as the baseline one: see
/// [`crate::kernels`]) followed by the checks of P⁺ and Δx; returns vᵀ S⁻¹ v.
#[allow(clippy::too_many_arguments)]
fn numeric_sequential(
    seq: &mut SeqScratch,
    sp: &RowSparse,
    p: &Buf,
    pn: &mut Buf,
    u: &mut Buf,
    dx: &mut [f64],
    n: usize,
    v: &[f64],
    r: (&[f64], usize),
) -> Result<f64> {
    #[cfg(target_arch = "x86_64")]
    let norm2 = if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above), the only requirement of `sequential_avx2`.
        unsafe { sequential_avx2(seq, sp, p, pn, u, dx, n, v, r)? }
    } else {
        update_sequential(seq, sp, p, pn, u, dx, n, v, r)?
    };
    #[cfg(not(target_arch = "x86_64"))]
    let norm2 = update_sequential(seq, sp, p, pn, u, dx, n, v, r)?;
    check_posterior(pn, &dx[..n], n)?;
    Ok(norm2)
}

/// The checks of P⁺ (finite, positive diagonal) and Δx (finite) before the update is committed, common to the
/// batch and the block-sequential forms.
fn check_posterior(pn: &Buf, dx: &[f64], n: usize) -> Result<()> {
    pn.check_finite("updated covariance", n, n)?;
    check_finite("state correction", dx)?;
    for i in 0..n {
        if !(pn.get(i, i) > 0.0) {
            return Err(KalmanError::NotPositiveDefinite {
                matrix: "updated covariance P⁺ (diagonal)",
                pivot: i,
                dim: n,
            });
        }
    }
    Ok(())
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
unsafe fn sequential_avx2(
    seq: &mut SeqScratch,
    sp: &RowSparse,
    p: &Buf,
    pn: &mut Buf,
    u: &mut Buf,
    dx: &mut [f64],
    n: usize,
    v: &[f64],
    r: (&[f64], usize),
) -> Result<f64> {
    update_sequential(seq, sp, p, pn, u, dx, n, v, r)
}

/// The numerical part of the update, AVX2 instantiation when the CPU has it (bit-identical to the baseline
/// one: see [`crate::kernels`]). Returns vᵀ S⁻¹ v; fills `out` (S, residuals, w-tests) and `ws.dx`, `ws.pn`.
fn numeric(
    ws: &mut Workspace,
    out: &mut UpdateOutput,
    p: &Buf,
    n: usize,
    v: &[f64],
    r_ext: Option<(&[f64], usize)>,
    form: CovarianceUpdate,
) -> Result<f64> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above), the only requirement of `numeric_avx2`.
        return unsafe { numeric_avx2(ws, out, p, n, v, r_ext, form) };
    }
    numeric_inline(ws, out, p, n, v, r_ext, form)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn numeric_avx2(
    ws: &mut Workspace,
    out: &mut UpdateOutput,
    p: &Buf,
    n: usize,
    v: &[f64],
    r_ext: Option<(&[f64], usize)>,
    form: CovarianceUpdate,
) -> Result<f64> {
    numeric_inline(ws, out, p, n, v, r_ext, form)
}

/// See the module docs for the algebra; every step names its formula.
#[inline(always)]
fn numeric_inline(
    ws: &mut Workspace,
    out: &mut UpdateOutput,
    p: &Buf,
    n: usize,
    v: &[f64],
    r_ext: Option<(&[f64], usize)>,
    form: CovarianceUpdate,
) -> Result<f64> {
    let m = v.len();
    let Workspace { sp, rsym, lr, u, dx, pn, k, a, b, kr, .. } = ws;
    let UpdateOutput { s: s_out, l, z, .. } = out;
    let ldm = l.rows_max();
    // R: the model's buffer, or the copy in `rsym`.
    let (rd, ldr) = match r_ext {
        Some(x) => x,
        None => (rsym.as_slice(), rsym.rows_max()),
    };
    let ldn = u.rows_max();
    let ldp = p.rows_max();
    let pd = p.as_slice();
    let nd = sp.dense_cols();
    let (hd, ldh) = sp.dense();

    // U = P Hᵀ: the leading dense columns of H through gemm, U = P[:, ..nd] Hdᵀ, then for each row i the
    // sparse remainder, U[:, i] += H_ic P[:, c].
    {
        let ud = u.as_mut_slice();
        gemm_nt(ud, ldn, (0, 0), pd, ldp, 0, hd, (1, ldh), 0, (n, m), 0..nd, 1.0, Base::Zero);
        for i in 0..m {
            let (cols, vals) = sp.sparse_row(i);
            let ui = &mut ud[i * ldn..i * ldn + n];
            for (&c, &h) in cols.iter().zip(vals) {
                axpy_add(ui, h, &pd[c * ldp..c * ldp + n]);
            }
        }
    }

    // S = H U + R, lower triangle (r ≥ i) by panels of 4 columns: S_ri = R_ri + Σ_{c<nd} Hd_rc U_ci (gemm,
    // Y(i, c) = U[c, i]) + Σ_{c sparse in row r} H_rc U_ci; then mirrored (exactly symmetric) and copied to L.
    {
        let lds = s_out.rows_max();
        let (sd, ud) = (s_out.as_mut_slice(), u.as_slice());
        if nd == 3 {
            // The usual DD model (3 position columns): column i of S, rows i..m, in one pass,
            // R_ri + (Hd_r0 U_0i + Hd_r1 U_1i + Hd_r2 U_2i) — the same sums, in the same order, as the gemm.
            let (h0, h1, h2) = (&hd[..m], &hd[ldh..ldh + m], &hd[2 * ldh..2 * ldh + m]);
            for i in 0..m {
                let (u0, u1, u2) = (ud[i * ldn], ud[i * ldn + 1], ud[i * ldn + 2]);
                let si = &mut sd[i * lds + i..i * lds + m];
                let ri = &rd[i * ldr + i..i * ldr + m];
                for ((((sv, &rv), &a), &b), &c) in si.iter_mut().zip(ri).zip(&h0[i..]).zip(&h1[i..]).zip(&h2[i..]) {
                    *sv = rv + (a * u0 + b * u1 + c * u2);
                }
            }
        } else {
            let mut cb = 0;
            while cb < m {
                let w = 4.min(m - cb);
                let base = Base::From(rd, ldr, (cb, cb));
                gemm_nt(sd, lds, (cb, cb), hd, ldh, cb, ud, (ldn, 1), cb, (m - cb, w), 0..nd, 1.0, base);
                cb += w;
            }
        }
        if let Some((rows, pc, pv)) = sp.pairs() {
            // At most two sparse entries per row (a DD phase row: ±λ on two ambiguities), padded with zeros.
            assert!(rows.iter().all(|&r| r < m) && pc.iter().all(|c| c[0] < n && c[1] < n));
            let mut first = 0;
            for i in 0..m {
                while first < rows.len() && rows[first] < i {
                    first += 1;
                }
                let ui = &ud[i * ldn..i * ldn + n];
                let si = &mut sd[i * lds..i * lds + m];
                for ((&r, c), h) in rows[first..].iter().zip(&pc[first..]).zip(&pv[first..]) {
                    // SAFETY: r < m and c[·] < n (asserted above), the lengths of `si` and `ui`.
                    unsafe {
                        *si.get_unchecked_mut(r) += h[0] * *ui.get_unchecked(c[0]) + h[1] * *ui.get_unchecked(c[1]);
                    }
                }
            }
        } else {
            for r in 0..m {
                let (cols, vals) = sp.sparse_row(r);
                if cols.is_empty() {
                    continue;
                }
                for i in 0..=r {
                    let ui = &ud[i * ldn..i * ldn + n];
                    let mut acc = 0.0;
                    for (&c, &h) in cols.iter().zip(vals) {
                        acc += h * ui[c];
                    }
                    sd[r + i * lds] += acc;
                }
            }
        }
    }
    // R must be positive definite (Cholesky of its lower triangle, into `lr`), and S = L Lᵀ: the two
    // factorisations interleaved (independent dependency chains).
    let (r_ok, s_ok) = cholesky_lower_pair(
        (lr.as_mut_slice(), ldm, m, Some((rd, ldr))),
        (l.as_mut_slice(), ldm, m, Some((s_out.as_slice(), s_out.rows_max()))),
    );
    r_ok.map_err(|pivot| KalmanError::NotPositiveDefinite { matrix: "measurement covariance R", pivot, dim: m })?;
    s_ok.map_err(|pivot| KalmanError::NotPositiveDefinite {
        matrix: "innovation covariance S = H P Hᵀ + R",
        pivot,
        dim: m,
    })?;
    let ld = l.as_slice();

    // Yᵀ = U L⁻ᵀ (n × m, in place): then K = Yᵀ L⁻¹ and H P = L Y.
    right_solve_lower_transpose(ld, ldm, m, u.as_mut_slice(), ldn, |_| n);
    // z = L⁻¹ v, vᵀ S⁻¹ v = zᵀ z, S⁻¹ v = L⁻ᵀ z.
    let z = &mut z[..m];
    z.copy_from_slice(v);
    solve_lower(ld, ldm, m, z);
    let norm2 = dot(z, z);
    // Δx = K v = Yᵀ z.
    let dx = &mut dx[..n];
    gemm_nt(dx, n, (0, 0), u.as_slice(), ldn, 0, z, (0, 1), 0, (n, 1), 0..m, 1.0, Base::Zero);

    let ldpn = pn.rows_max();
    match form {
        CovarianceUpdate::Cholesky => {
            // P⁺ = P − Yᵀ Y (lower triangle, then mirrored).
            sub_syrk_lower(pn.as_mut_slice(), ldpn, pd, ldp, u.as_slice(), ldn, n, m);
        }
        CovarianceUpdate::Joseph => {
            // Full R from its lower triangle, in `lr` (free after the R check).
            let ldq = lr.rows_max();
            {
                let q = lr.as_mut_slice();
                for j in 0..m {
                    q[j * ldq + j..j * ldq + m].copy_from_slice(&rd[j * ldr + j..j * ldr + m]);
                }
                mirror_lower(q, ldq, m);
            }
            // K = Yᵀ L⁻¹.
            for j in 0..m {
                k.col_mut(j, n).copy_from_slice(u.col(j, n));
            }
            right_solve_lower(ld, ldm, m, k.as_mut_slice(), ldn, n);
            // A = I − K H: column c of A loses Σ_i H_ic K[:, i].
            for j in 0..n {
                let aj = a.col_mut(j, n);
                aj.fill(0.0);
                aj[j] = 1.0;
            }
            let lda = a.rows_max();
            {
                let ad = a.as_mut_slice();
                for i in 0..m {
                    let (cols, vals) = sp.row(i);
                    let ki = k.col(i, n);
                    for (&c, &h) in cols.iter().zip(vals) {
                        axpy_sub(&mut ad[c * lda..c * lda + n], h, ki);
                    }
                }
            }
            // B = A P: column j is Σ_c P_cj A[:, c].
            let ldb = b.rows_max();
            {
                let (ad, bd) = (a.as_slice(), b.as_mut_slice());
                for j in 0..n {
                    let bj = &mut bd[j * ldb..j * ldb + n];
                    bj.fill(0.0);
                    for c in 0..n {
                        let pcj = pd[c + j * ldp];
                        if pcj != 0.0 {
                            axpy_add(bj, pcj, &ad[c * lda..c * lda + n]);
                        }
                    }
                }
            }
            // K R (sym(R); zeros skipped: R is block-structured).
            let ldk = k.rows_max();
            {
                let (kd, krd) = (k.as_slice(), kr.as_mut_slice());
                for j in 0..m {
                    let krj = &mut krd[j * ldk..j * ldk + n];
                    krj.fill(0.0);
                    let rj = lr.col(j, m);
                    for (i, &rij) in rj.iter().enumerate() {
                        if rij != 0.0 {
                            axpy_add(krj, rij, &kd[i * ldk..i * ldk + n]);
                        }
                    }
                }
            }
            // P⁺ = B Aᵀ + (K R) Kᵀ, lower triangle: column j rows j..n.
            {
                let (ad, bd, kd, krd, pnd) =
                    (a.as_slice(), b.as_slice(), k.as_slice(), kr.as_slice(), pn.as_mut_slice());
                for j in 0..n {
                    let dj = &mut pnd[j * ldpn + j..j * ldpn + n];
                    dj.fill(0.0);
                    for c in 0..n {
                        let ajc = ad[j + c * lda];
                        if ajc != 0.0 {
                            axpy_add(dj, ajc, &bd[c * ldb + j..c * ldb + n]);
                        }
                    }
                    for i in 0..m {
                        let kji = kd[j + i * ldk];
                        if kji != 0.0 {
                            axpy_add(dj, kji, &krd[i * ldk + j..i * ldk + n]);
                        }
                    }
                }
            }
        }
    }
    mirror_lower(pn.as_mut_slice(), ldpn, n);
    check_posterior(pn, dx, n)?;
    // Post-fit residuals: in `update_impl`, for both forms; w-tests on demand (`UpdateOutput::w_tests`).
    Ok(norm2)
}
