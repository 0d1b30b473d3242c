//! The Kalman filter engine: configuration, prediction (time update) and measurement update (Joseph form),
//! with the innovation statistics of Teunissen & Salzmann (1989).
//!
//! [`KalmanFilter`] holds the configuration and every scratch buffer (sized once at construction for the
//! maximum state and measurement counts); the estimate itself lives in a separate [`FilterState`] value so
//! that it can be snapshotted and restored. In steady state neither `predict` nor `update` allocates.
//!
//! # Measurement update (Joseph form)
//!
//! With innovation v = y − h(x̂⁻), design matrix H and measurement covariance R:
//!
//! - S = H P⁻ Hᵀ + R (innovation covariance, `Q_v` in the DIA literature), factorised S = L Lᵀ;
//! - K = P⁻ Hᵀ S⁻¹, x̂⁺ = x̂⁻ + K v;
//! - P⁺ = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ (Joseph form: symmetric, positive semi-definite by construction
//!   whatever the rounding of K; Bucy & Joseph 1968), then symmetrised (P + Pᵀ)/2.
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

use faer::MatRef;

use crate::dense::{check_finite_view, cholesky_solve, gemm, lower_solve, Buf, Cholesky};
use crate::dynamics::Dynamics;
use crate::error::{check_finite, KalmanError, Result};
use crate::measurement::MeasurementModel;
use crate::resolve::{AmbiguityConfig, FixOutput, ResolveWorkspace};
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
    w_tests: Vec<f64>,
    s: Buf,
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
    fn new(m_max: usize) -> Self {
        Self {
            m: 0,
            innovation: vec![0.0; m_max],
            residuals: vec![0.0; m_max],
            w_tests: vec![0.0; m_max],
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
    pub fn w_tests(&self) -> &[f64] {
        &self.w_tests[..self.m]
    }

    /// Innovation covariance S = H P⁻ Hᵀ + R (m × m).
    pub fn innovation_covariance(&self) -> MatRef<'_, f64> {
        self.s.view(self.m, self.m)
    }
}

/// Scratch buffers of the update.
#[derive(Debug)]
pub(crate) struct Workspace {
    pht: Buf,
    l: Buf,
    lr: Buf,
    kt: Buf,
    kr: Buf,
    sv: Buf,
    dx: Buf,
    a: Buf,
    b: Buf,
    pn: Buf,
    linv: Buf,
    tmp: Buf,
    chol: Cholesky,
}

impl Workspace {
    fn new(n_max: usize, m_max: usize) -> Self {
        Self {
            pht: Buf::new(n_max, m_max),
            l: Buf::new(m_max, m_max),
            lr: Buf::new(m_max, m_max),
            kt: Buf::new(m_max, n_max),
            kr: Buf::new(n_max, m_max),
            sv: Buf::new(m_max, 1),
            dx: Buf::new(n_max, 1),
            a: Buf::new(n_max, n_max),
            b: Buf::new(n_max, n_max),
            pn: Buf::new(n_max, n_max),
            linv: Buf::new(m_max, m_max),
            tmp: Buf::new(n_max, n_max),
            chol: Cholesky::new(m_max.max(n_max)),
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
            out: UpdateOutput::new(m_max),
            hold_out: UpdateOutput::new(config.max_ambiguities.max(1)),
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
        if state.x.len() != self.max_states() || state.p.rows_max() != self.max_states() {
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
            state,
            model.innovation(),
            model.h(),
            model.r(),
        )?;
        Ok(&self.out)
    }

    /// Measurement update (Joseph form, module docs) from innovations v (m), design matrix H (m × n, n =
    /// `state.dim()`) and full measurement covariance R (m × m, symmetric positive definite).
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
            state,
            innovation,
            h,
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

#[allow(clippy::too_many_arguments)]
pub(crate) fn update_impl(
    ws: &mut Workspace,
    out: &mut UpdateOutput,
    lom_crit: &[f64],
    alpha: f64,
    state: &mut FilterState,
    v: &[f64],
    h: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
) -> Result<()> {
    let n = state.n;
    let m = v.len();
    if h.nrows() != m {
        return Err(KalmanError::DimensionMismatch {
            what: "H rows vs innovation length",
            expected: m,
            got: h.nrows(),
        });
    }
    if h.ncols() != n {
        return Err(KalmanError::DimensionMismatch {
            what: "H columns vs state dimension",
            expected: n,
            got: h.ncols(),
        });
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
    check_finite_view("H", h)?;
    check_finite_view("R", r)?;
    out.m = m;
    out.innovation[..m].copy_from_slice(v);
    if m == 0 {
        out.lom = 0.0;
        out.lom_critical = f64::NAN;
        out.lom_dof = 0;
        out.innovation_norm2 = 0.0;
        return Ok(());
    }
    // R must be SPD (symmetrised copy).
    ws.lr.copy_from(r);
    ws.lr.symmetrise(m);
    ws.chol.factor(&mut ws.lr, m, "measurement covariance R")?;

    let p = state.p.view(n, n);
    // PHᵀ (n × m).
    gemm(ws.pht.view_mut(n, m), false, p, h.transpose(), 1.0);
    // S = H PHᵀ + R.
    out.s.copy_from(r);
    gemm(out.s.view_mut(m, m), true, h, ws.pht.view(n, m), 1.0);
    out.s.symmetrise(m);
    ws.l.copy_from(out.s.view(m, m));
    ws.chol.factor(&mut ws.l, m, "innovation covariance S = H P Hᵀ + R")?;

    // Kᵀ = S⁻¹ (PHᵀ)ᵀ (m × n).
    ws.kt.copy_from(ws.pht.view(n, m).transpose());
    cholesky_solve(&ws.l, m, ws.kt.view_mut(m, n));
    // S⁻¹ v.
    ws.sv.col_mut(0, m).copy_from_slice(v);
    cholesky_solve(&ws.l, m, ws.sv.view_mut(m, 1));
    let norm2: f64 = v.iter().zip(ws.sv.col(0, m)).map(|(a, b)| a * b).sum();
    // Δx = K v = PHᵀ S⁻¹ v.
    gemm(ws.dx.view_mut(n, 1), false, ws.pht.view(n, m), ws.sv.view(m, 1), 1.0);

    // Joseph form. A = I − K H.
    gemm(ws.a.view_mut(n, n), false, ws.kt.view(m, n).transpose(), h, -1.0);
    for i in 0..n {
        ws.a.add(i, i, 1.0);
    }
    // B = A P; P⁺ = B Aᵀ + (K R) Kᵀ.
    gemm(ws.b.view_mut(n, n), false, ws.a.view(n, n), p, 1.0);
    gemm(ws.pn.view_mut(n, n), false, ws.b.view(n, n), ws.a.view(n, n).transpose(), 1.0);
    gemm(ws.kr.view_mut(n, m), false, ws.kt.view(m, n).transpose(), r, 1.0);
    gemm(ws.pn.view_mut(n, n), true, ws.kr.view(n, m), ws.kt.view(m, n), 1.0);
    ws.pn.symmetrise(n);
    ws.pn.check_finite("updated covariance", n, n)?;
    ws.dx.check_finite("state correction", n, 1)?;
    for i in 0..n {
        if !(ws.pn.get(i, i) > 0.0) {
            return Err(KalmanError::NotPositiveDefinite {
                matrix: "updated covariance P⁺ (diagonal)",
                pivot: i,
                dim: n,
            });
        }
    }

    // Post-fit residuals ê = v − H Δx.
    {
        let res = &mut out.residuals[..m];
        res.copy_from_slice(v);
        let resm = faer::MatMut::from_column_major_slice_mut(res, m, 1);
        gemm(resm, true, h, ws.dx.view(n, 1), -1.0);
    }
    // w-tests: diag(S⁻¹)_i = Σ_k (L⁻¹)_{ki}².
    ws.linv.zero(m, m);
    for i in 0..m {
        ws.linv.set(i, i, 1.0);
    }
    lower_solve(&ws.l, m, ws.linv.view_mut(m, m));
    for i in 0..m {
        let d: f64 = ws.linv.col(i, m)[i..].iter().map(|x| x * x).sum();
        out.w_tests[i] = ws.sv.get(i, 0) / d.sqrt();
    }
    out.innovation_norm2 = norm2;
    out.lom = norm2 / m as f64;
    out.lom_dof = m;
    out.lom_critical = match lom_crit.get(m) {
        Some(&c) => c,
        None => chi_square_quantile_upper(alpha, m as u32) / m as f64,
    };

    // Commit.
    for (i, xi) in state.x[..n].iter_mut().enumerate() {
        *xi += ws.dx.get(i, 0);
    }
    for j in 0..n {
        state.p.col_mut(j, n).copy_from_slice(ws.pn.col(j, n));
    }
    state.updates += 1;
    Ok(())
}
