//! The epoch loop: one [`Engine`] value owns everything that changes from epoch to epoch (filter state,
//! ambiguity lock bookkeeping, the differencer's references and slip detectors, the wavelet windows), and
//! [`Engine::process`] maps (state, base epoch, rover epoch) → (state, [`EpochSolution`]).
//!
//! Per epoch (de Souza, Monico & Pagamisse 2009, §2–3; RTKLIB `relpos` for the bookkeeping):
//! 1. the epoch's satellite states, one exact evaluation per satellite (`rtkwave_orbit::EpochStates`, shared
//!    with step 3), and the rover single point position from them (code, seeded with the previous epoch's
//!    position and clock): the kinematic seed and the rover clock;
//! 2. Kalman prediction (`rtkwave-kalman`): static, kinematic (position re-seeded at the SPP) or constant
//!    velocity;
//! 3. double differences at the predicted rover position (`rtkwave-differencing`): paper eqs. 2.4–2.5, with
//!    the correlated covariance R = D Q_SD Dᵀ and slip flags;
//! 4. ambiguity bookkeeping: one single-difference ambiguity per satellite and frequency, added on a new
//!    channel, re-initialised on a slip from (Φ_SD − P_SD/λ), removed when the satellite is lost;
//! 5. float update (EKF, Cholesky form), a-posteriori DD residuals per pair and the LOM statistic; with the
//!    opt-in WAV code weighting (`multipath.code_weighting`) the code DD variances are inflated first from the
//!    low-frequency part of their float-residual series (`Engine::code_weights`);
//! 6. WAV only: the estimated multipath per pair is subtracted from the DD observables. The series are fed
//!    either with the residuals of the uncorrected observables against the fixed solution after step 7, the
//!    estimate correcting the next epoch (`multipath.residuals = "fixed"`, default; `"cmc"` takes the code's
//!    from the code-minus-carrier series), or with this epoch's float residuals correcting this epoch
//!    (`"float"`, the paper's literal step, which trades the multipath estimate off against the float
//!    ambiguities). With `"float"` the update of step 5 is re-run from the snapshot taken before it with the
//!    corrected observables (the paper's §3 step 4); with `"fixed"`/`"cmc"` the corrections are known before
//!    step 5, whose single update uses them (the same state a re-run would give, one update less);
//! 7. LAMBDA on the DD ambiguities of satellites locked long enough and above the fix mask, ratio test and
//!    bootstrapped success rate, then the validation of [`crate::fix_validation`] (carrier-phase redundancy,
//!    fixed-solution residuals with exclusion of the worst pair, confirmation); the fixed solution by the
//!    conditional update, optionally held (fix-and-hold).
//!
//! Epochs where something is missing (no SPP, no common satellites, too few for a solution) give no solution
//! and are counted by reason in [`EpochOutcome`]; the run goes on.

use crate::config::{Config, Freq, Mode, MultipathMethod};
use crate::fix_validation::{
    fixed_redundancy, fixed_residual, max_normalized_fixed_residual_sparse, FixConfirmation, SparseRow,
};
use crate::multipath::{MultipathCorrector, SeriesKey};
use rtkwave_core::{coords::ecef_to_enu_rotation, Ecef, Geodetic, GpsTime, KlobucharParams, ObsEpoch, SatId};
use rtkwave_differencing::{
    CachedEphemerides, DdConfig, DdEpoch, DdKind, Differencer, DifferencingError, FreqId, NoiseModel, PairId,
    ReceiverInput, SignalSpec,
};
use rtkwave_kalman::{
    AmbiguityKey, DdAmbiguity, Dynamics, FilterConfig, FilterState, FixStatus, KalmanFilter, MeasurementModel,
    PartialFixing, Prediction,
};
use rtkwave_orbit::{EphemerisStore, EpochStates, SppConfig, SppSeed, SppSolver};

/// Initial standard deviation of a new single-difference ambiguity, cycles (RTKLIB `std[0]` = 30).
const AMBIGUITY_INIT_STD_CYCLES: f64 = 30.0;
/// Kinematic re-seed variance of the position, m² (RTKLIB `VAR_POS` = 30²).
const KINEMATIC_POSITION_VAR_M2: f64 = 30.0 * 30.0;
/// Largest state: 9 dynamic states + ambiguities for 32 satellites × 3 frequencies.
const MAX_AMBIGUITIES: usize = 96;
/// Largest update: code and phase DDs of 32 satellites × 3 frequencies.
const MAX_MEASUREMENTS: usize = 192;
/// A phase innovation larger than this (after the first fix of an ambiguity) is rejected as an outlier, m.
const MAX_PHASE_INNOVATION_M: f64 = 5.0;
/// A code innovation larger than this is rejected as an outlier, m (RTKLIB `maxinno` is 30 m).
const MAX_CODE_INNOVATION_M: f64 = 30.0;

/// WAV code weighting: the multiple k of the estimate's white-noise standard deviation below which m̂ is noise
/// (≈ 95 % for a Gaussian m̂). S1 seeds 1–3: k = 2 gives no wrong fix and leaves S0 at Standard's error; k = 3
/// let enough of the bias through for wrong fixes in 2 seeds (6 and 2 epochs). Over seeds 1–10, k = 2 still
/// gives 2–3 wrong epochs in one seed (during the rover's move); restarting the series when the rover moves made
/// it worse (4 seeds), so it is not done; the confirmation below removes them.
const CODE_WEIGHTING_GATE_SIGMA: f64 = 2.0;
/// WAV code weighting takes code information out of the float: a fix must then hold the same integers over this
/// many consecutive epochs (`ambiguity.confirm_epochs` is raised to it). S1 seeds 1–10: the wrong fixed epochs
/// (2–3 in one seed, single epochs while the rover moved) disappear, first fix +2 s.
const CODE_WEIGHTING_CONFIRM_EPOCHS: u32 = 3;

/// `fix_reason` of a validated fix still waiting for `confirm_epochs` consecutive consistent epochs.
const UNCONFIRMED: &str = "validated fix not yet confirmed";

/// Errors that stop a run (per-epoch problems are counted, not raised).
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// The filter could not be configured.
    #[error("filter configuration: {0}")]
    Filter(#[from] rtkwave_kalman::KalmanError),
    /// The differencer could not be configured.
    #[error("double-difference configuration: {0}")]
    Differencing(#[from] DifferencingError),
    /// The wavelet options are invalid.
    #[error("wavelet configuration: {0}")]
    Wavelet(String),
}

/// Why an epoch has no solution (or which kind it has).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EpochOutcome {
    /// Integer ambiguities fixed.
    Fixed,
    /// Float solution.
    Float,
    /// The rover single point position failed (fewer than 4 satellites with ephemeris, singular geometry).
    NoSpp,
    /// The double differences could not be formed (no common satellites, fewer than 4, epochs too far apart).
    NoDoubleDifferences,
    /// The filter update failed numerically (the state was kept; the epoch is skipped).
    FilterFailure,
}

/// The DD residual of one pair at one epoch, with the multipath estimate when the WAV strategy ran.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairResidual {
    /// Stable pair identity (reference, satellite, frequency).
    pub pair: PairId,
    /// Code or phase.
    pub kind: DdKind,
    /// A-posteriori float residual of the uncorrected observable, m: of the first update (Standard, WAV
    /// `"float"`), or against the single corrected update (WAV `"fixed"`/`"cmc"`: `corrected_residual_m +
    /// multipath_m`).
    pub residual_m: f64,
    /// Multipath estimate subtracted from the observable (0 without WAV), m.
    pub multipath_m: f64,
    /// A-posteriori float residual after the corrected re-run (equals `residual_m` without WAV), m.
    pub corrected_residual_m: f64,
}

/// The result of one epoch.
#[derive(Debug, Clone)]
pub struct EpochSolution {
    /// Epoch: the rover's time tag, GPST.
    pub time: GpsTime,
    /// What happened.
    pub outcome: EpochOutcome,
    /// Rover position (fixed when fixed, float otherwise), ECEF m; meaningless without a solution.
    pub pos_m: Ecef,
    /// Float rover position, ECEF m.
    pub float_pos_m: Ecef,
    /// Position covariance, ECEF m².
    pub cov_ecef_m2: [[f64; 3]; 3],
    /// Satellites used (distinct, references included).
    pub nsat: usize,
    /// Ratio test value of the last LAMBDA search (0 if none).
    pub ratio: f64,
    /// Bootstrapped success rate of the last LAMBDA search (0 if none).
    pub success_rate: f64,
    /// DD ambiguities passed to LAMBDA.
    pub n_ambiguities: usize,
    /// LOM statistic T = vᵀ Q⁻¹ v / q of the (final) float update.
    pub lom: f64,
    /// Its critical value χ²_{q,α}/q.
    pub lom_critical: f64,
    /// Why the fix was or was not accepted.
    pub fix_reason: &'static str,
    /// Largest fixed-solution DD carrier-phase residual of the last validated search, in σ of the stochastic
    /// model (`fix_validation` rule 2; NaN when no search reached the test).
    pub fixed_residual_sigma: f64,
    /// Reference satellite per frequency.
    pub references: Vec<(FreqId, SatId)>,
    /// Residuals per pair.
    pub residuals: Vec<PairResidual>,
    /// Measurements rejected as outliers.
    pub rejected: usize,
}

impl EpochSolution {
    fn empty(time: GpsTime, outcome: EpochOutcome) -> Self {
        EpochSolution {
            time,
            outcome,
            pos_m: Ecef::zeros(),
            float_pos_m: Ecef::zeros(),
            cov_ecef_m2: [[0.0; 3]; 3],
            nsat: 0,
            ratio: 0.0,
            success_rate: 0.0,
            n_ambiguities: 0,
            lom: f64::NAN,
            lom_critical: f64::NAN,
            fix_reason: "",
            fixed_residual_sigma: f64::NAN,
            references: Vec::new(),
            residuals: Vec::with_capacity(64),
            rejected: 0,
        }
    }

    /// Whether the epoch has a position (fixed or float).
    pub fn has_solution(&self) -> bool {
        matches!(self.outcome, EpochOutcome::Fixed | EpochOutcome::Float)
    }
}

/// Continuous-lock bookkeeping of one single-difference ambiguity.
#[derive(Debug, Clone, Copy)]
struct Lock {
    key: AmbiguityKey,
    epochs: u32,
}

/// The engine: configuration, orbits, and all epoch-to-epoch state.
#[derive(Debug)]
pub struct Engine {
    cfg: Config,
    store: EphemerisStore,
    klobuchar: Option<KlobucharParams>,
    base_pos_m: Ecef,
    spp: SppSolver,
    last_spp: Option<SppSeed>,
    /// This epoch's satellite states, evaluated once for the SPP and both receivers' geometry.
    states: EpochStates,
    differencer: Differencer,
    dd: DdEpoch,
    filter: KalmanFilter,
    state: Option<FilterState>,
    /// The state before this epoch's update, for the literal WAV re-run (`residuals = "float"` only).
    snapshot: Option<FilterState>,
    /// The predicted state vector x⁻ of this epoch (the fixed-residual test and the `"fixed"` WAV feed).
    prior_x: Vec<f64>,
    model: MeasurementModel,
    locks: Vec<Lock>,
    amb: Vec<DdAmbiguity>,
    used_rows: Vec<usize>,
    /// The nonzero entries of each row of the last float update's design matrix (index as `used_rows`).
    rows_h: Vec<SparseRow>,
    last_time: Option<GpsTime>,
    multipath: Option<MultipathCorrector>,
    corrections_m: Vec<f64>,
    /// WAV code weighting (`multipath.code_weighting`): the code DDs' float residual series.
    code_weighting: Option<MultipathCorrector>,
    /// Variance added to each DD observable of the epoch, m² (index as `dd.obs`).
    inflation_m2: Vec<f64>,
    confirmation: FixConfirmation,
    solution: EpochSolution,
}

/// The ambiguity key of a satellite's single difference on a frequency.
pub fn ambiguity_key(sat: SatId, freq: FreqId) -> AmbiguityKey {
    AmbiguityKey(((sat.constellation as u32) << 16) | ((freq.band as u32) << 8) | sat.prn as u32)
}

impl Engine {
    /// A new engine for one base/rover pair.
    pub fn new(
        mut cfg: Config,
        store: EphemerisStore,
        klobuchar: Option<KlobucharParams>,
        base_pos_m: Ecef,
    ) -> Result<Engine, EngineError> {
        if cfg.multipath.method == MultipathMethod::Wavelet && cfg.multipath.code_weighting {
            cfg.ambiguity.confirm_epochs = cfg.ambiguity.confirm_epochs.max(CODE_WEIGHTING_CONFIRM_EPOCHS);
        }
        let mut dd_cfg = match cfg.freq {
            Freq::L1 => DdConfig { signals: vec![SignalSpec::gps_l1()], ..DdConfig::default() },
            Freq::L1l2 => DdConfig::gps_l1_l2(),
        };
        dd_cfg.elevation_mask_rad = cfg.elev_mask_deg.to_radians();
        dd_cfg.weighting.phase = NoiseModel { a_m: cfg.noise.phase_a_m, b_m: cfg.noise.phase_b_m };
        dd_cfg.weighting.code = NoiseModel { a_m: cfg.noise.code_a_m, b_m: cfg.noise.code_b_m };
        let differencer = Differencer::new(dd_cfg)?;
        let dynamics = match cfg.mode {
            Mode::Static => Dynamics::Static,
            Mode::Kinematic => Dynamics::Kinematic { position_variance_m2: KINEMATIC_POSITION_VAR_M2 },
            Mode::ConstantVelocity => {
                let (h, v) = (cfg.noise.accel_h_m_s2.powi(2), cfg.noise.accel_v_m_s2.powi(2));
                Dynamics::ConstantVelocity { acceleration_psd_enu_m2_s3: [h, h, v] }
            }
        };
        let mut fcfg = FilterConfig::new(dynamics);
        fcfg.max_ambiguities = MAX_AMBIGUITIES;
        fcfg.max_measurements = MAX_MEASUREMENTS;
        fcfg.lom_significance = cfg.lom_alpha;
        fcfg.ambiguity_process_noise_cycles2_per_s = cfg.noise.ambiguity_process_cycles.powi(2);
        fcfg.ambiguity.ratio_threshold = cfg.ambiguity.ratio_threshold;
        fcfg.ambiguity.partial = PartialFixing::DropLowestPriority;
        let filter = KalmanFilter::new(fcfg)?;
        let model = filter.measurement_model();
        let multipath = match cfg.multipath.method {
            MultipathMethod::None => None,
            MultipathMethod::Wavelet => {
                Some(MultipathCorrector::new(&cfg.multipath).map_err(|e| EngineError::Wavelet(e.to_string()))?)
            }
        };
        let code_weighting = match (cfg.multipath.method, cfg.multipath.code_weighting) {
            (MultipathMethod::Wavelet, true) => {
                Some(MultipathCorrector::new(&cfg.multipath).map_err(|e| EngineError::Wavelet(e.to_string()))?)
            }
            _ => None,
        };
        // The engine reads the SPP's position and clock only (the seed of steps 2 and 3, σ 30 m and the emission
        // times): no post-fit pass (its residuals and DOPs), which leaves position, clock and outcome bit for bit
        // the same (`SppConfig::post_fit`), and a step below 1 m from the previous epoch's solution is the last
        // (`SppConfig::accept_step_below_m`: ≈ 10⁻⁶ m from the fully iterated solution; one linearisation per
        // epoch instead of two).
        let spp = SppSolver::new(SppConfig {
            elevation_mask_rad: 10f64.to_radians(),
            post_fit: false,
            accept_step_below_m: Some(rtkwave_orbit::spp::ATMOSPHERE_REUSE_M),
            ..SppConfig::default()
        });
        Ok(Engine {
            cfg,
            store,
            klobuchar,
            base_pos_m,
            spp,
            last_spp: None,
            states: EpochStates::with_capacity(64),
            differencer,
            dd: DdEpoch::with_capacity(MAX_MEASUREMENTS),
            filter,
            state: None,
            snapshot: None,
            prior_x: Vec::with_capacity(9 + MAX_AMBIGUITIES),
            model,
            locks: Vec::with_capacity(MAX_AMBIGUITIES),
            amb: Vec::with_capacity(MAX_AMBIGUITIES),
            used_rows: Vec::with_capacity(MAX_MEASUREMENTS),
            rows_h: Vec::with_capacity(MAX_MEASUREMENTS),
            last_time: None,
            multipath,
            corrections_m: Vec::with_capacity(MAX_MEASUREMENTS),
            code_weighting,
            inflation_m2: Vec::with_capacity(MAX_MEASUREMENTS),
            confirmation: FixConfirmation::with_capacity(MAX_AMBIGUITIES),
            solution: EpochSolution::empty(GpsTime::EPOCH, EpochOutcome::NoSpp),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// The filter state (None before the first solution).
    pub fn filter_state(&self) -> Option<&FilterState> {
        self.state.as_ref()
    }

    /// The solution of the last processed epoch.
    pub fn solution(&self) -> &EpochSolution {
        &self.solution
    }

    /// The double differences of the last epoch.
    pub fn last_double_differences(&self) -> &DdEpoch {
        &self.dd
    }

    /// The last LAMBDA search (the fixed set and integers when the epoch is fixed).
    pub fn last_fix(&self) -> &rtkwave_kalman::FixOutput {
        self.filter.last_fix()
    }

    /// Processes one matched base/rover epoch pair. The returned solution is valid until the next call.
    pub fn process(&mut self, base: &ObsEpoch, rover: &ObsEpoch) -> &EpochSolution {
        let t = rover.time;
        self.solution.time = t;
        self.solution.residuals.clear();
        self.solution.references.clear();
        self.solution.rejected = 0;
        self.solution.ratio = 0.0;
        self.solution.success_rate = 0.0;
        self.solution.n_ambiguities = 0;
        self.solution.lom = f64::NAN;
        self.solution.lom_critical = f64::NAN;
        self.solution.fix_reason = "";
        self.solution.fixed_residual_sigma = f64::NAN;
        self.solution.nsat = 0;
        let outcome = self.process_inner(base, rover);
        self.solution.outcome = outcome;
        if matches!(outcome, EpochOutcome::Fixed | EpochOutcome::Float) {
            self.last_time = Some(t);
        }
        &self.solution
    }

    fn process_inner(&mut self, base: &ObsEpoch, rover: &ObsEpoch) -> EpochOutcome {
        // 1. Rover single point position (the satellite states of the epoch evaluated once, for steps 1 and 3).
        self.states.fill(&self.store, rover);
        let spp = match self.spp.solve_with_states(
            rover,
            &self.store,
            &self.states,
            self.klobuchar.as_ref(),
            self.last_spp.as_ref(),
        ) {
            Ok(s) => s,
            Err(_) => {
                self.solution.fix_reason = "no single point position";
                return EpochOutcome::NoSpp;
            }
        };
        self.last_spp = Some(SppSeed { pos_m: spp.pos_m, clock_bias_s: Some(spp.clock_bias_s) });

        // 2. Prediction.
        let mut state = match self.state.take() {
            Some(s) => s,
            None => match self.filter.initial_state(spp.pos_m.into(), KINEMATIC_POSITION_VAR_M2) {
                Ok(s) => s,
                Err(_) => return EpochOutcome::FilterFailure,
            },
        };
        let dt_s = self.last_time.map(|t0| rover.time.diff_s(t0)).unwrap_or(0.0).max(0.0);
        // The local frame only for the model whose process noise is given per ENU axis (the static and kinematic
        // models ignore it, `Prediction::enu_to_ecef`).
        let mut prediction = Prediction::new(dt_s);
        match self.cfg.mode {
            Mode::ConstantVelocity => {
                let rot = ecef_to_enu_rotation(&Geodetic::from_ecef(&spp.pos_m)).transpose();
                prediction.enu_to_ecef = std::array::from_fn(|i| std::array::from_fn(|j| rot[(i, j)]));
            }
            Mode::Kinematic => prediction.position_seed_m = Some(spp.pos_m.into()),
            Mode::Static => {}
        }
        if self.filter.predict(&mut state, &prediction).is_err() {
            self.state = Some(state);
            return EpochOutcome::FilterFailure;
        }
        let predicted = Ecef::from(state.position_m());

        // 3. Double differences at the predicted position.
        let base_in = ReceiverInput::new(base, self.base_pos_m);
        let rover_in = ReceiverInput { epoch: rover, position_m: predicted, clock_bias_s: Some(spp.clock_bias_s) };
        let source = CachedEphemerides { store: &self.store, states: &self.states };
        if self.differencer.form(&base_in, &rover_in, &source, &mut self.dd).is_err() || self.dd.is_empty() {
            self.state = Some(state);
            self.solution.fix_reason = "no double differences";
            return EpochOutcome::NoDoubleDifferences;
        }
        let sats = &self.dd.sats;
        let n_sats = (0..sats.len()).filter(|&i| !sats[..i].iter().any(|x| x.sat == sats[i].sat)).count();
        self.solution.nsat = n_sats;
        for g in &self.dd.groups {
            if g.kind == DdKind::Phase {
                self.solution.references.push((g.freq, g.reference));
            }
        }

        // 4. Ambiguity bookkeeping.
        if self.update_ambiguities(&mut state).is_err() {
            self.state = Some(state);
            return EpochOutcome::FilterFailure;
        }

        // 5. Float update (with the predicted state the validation and WAV need).
        self.corrections_m.clear();
        self.corrections_m.resize(self.dd.obs.len(), 0.0);
        self.code_weights();
        self.prior_x.clear();
        self.prior_x.extend_from_slice(state.x());
        // "cmc": code from the code-minus-carrier series, phase as "fixed".
        let cmc_code = self.cfg.multipath.residuals == "cmc";
        let fixed_residuals = matches!(self.cfg.multipath.residuals.as_str(), "fixed" | "cmc");
        if self.multipath.is_some() && !fixed_residuals {
            // the whole state (covariance included) only where step 6 re-runs the update from it
            let snapshot = self.snapshot.get_or_insert_with(|| state.clone());
            snapshot.clone_from(&state);
        }
        if let (Some(mp), true) = (self.multipath.as_mut(), fixed_residuals) {
            // 6 (before 5). WAV with the estimates of the previous (fixed) epoch, or the code-minus-carrier
            // series: the corrections are known before the update, so one corrected update is the whole step.
            mp.begin_epoch(&self.dd);
            for (i, o) in self.dd.obs.iter().enumerate() {
                let key = SeriesKey { sat: o.pair.sat, freq: o.pair.freq, kind: o.kind };
                self.corrections_m[i] = if cmc_code && o.kind == DdKind::Code {
                    match self.dd.find(o.pair, DdKind::Phase) {
                        Some(ph) => mp.push_cmc(key, o.pair.reference, o.observed_m - ph.observed_m, ph.slip),
                        None => 0.0,
                    }
                } else {
                    mp.held_correction(key)
                };
            }
            if self.float_update(&mut state).is_err() {
                self.state = Some(state);
                return EpochOutcome::FilterFailure;
            }
            self.record_residuals(false);
            for (k, &i) in self.used_rows.iter().enumerate() {
                let r = &mut self.solution.residuals[k];
                r.multipath_m = self.corrections_m[i];
                r.residual_m = r.corrected_residual_m + r.multipath_m;
            }
        } else {
            if self.float_update(&mut state).is_err() {
                self.state = Some(state);
                return EpochOutcome::FilterFailure;
            }
            self.record_residuals(false);
        }

        // 6. WAV, the paper's literal step: this epoch's float residuals estimate the multipath, the corrected
        // observables are re-run from the snapshot.
        if let (Some(mp), false) = (self.multipath.as_mut(), fixed_residuals) {
            mp.begin_epoch(&self.dd);
            let mut any = false;
            for (i, r) in self.solution.residuals.iter_mut().enumerate() {
                let key = SeriesKey { sat: r.pair.sat, freq: r.pair.freq, kind: r.kind };
                let obs_index = self.used_rows[i];
                let m = mp.push(key, r.pair.reference, r.residual_m, self.dd.obs[obs_index].slip);
                any |= m != 0.0;
                r.multipath_m = m;
                self.corrections_m[obs_index] = m;
            }
            mp.end_epoch();
            if any {
                if let Some(snap) = self.snapshot.as_ref() {
                    state.clone_from(snap);
                }
                if self.float_update(&mut state).is_err() {
                    self.state = Some(state);
                    return EpochOutcome::FilterFailure;
                }
                self.record_residuals(true);
            }
        }
        self.feed_code_weighting();
        let out = self.filter.last_update();
        self.solution.lom = out.lom;
        self.solution.lom_critical = out.lom_critical;
        self.solution.float_pos_m = Ecef::from(state.position_m());
        self.solution.pos_m = self.solution.float_pos_m;
        self.solution.cov_ecef_m2 = state.position_covariance_m2();

        // 7. Integer ambiguity resolution.
        let outcome = self.resolve(&mut state);
        if fixed_residuals && self.multipath.is_some() {
            self.feed_fixed_residuals(outcome == EpochOutcome::Fixed);
        }
        self.state = Some(state);
        outcome
    }

    /// WAV with `residuals = "fixed"`: feeds every pair's residual of the uncorrected observable against the
    /// fixed solution, v̌ᵢ = (yᵢ − h(x⁻))ᵢ − Hᵢ (x̌ − x⁻), into its series (the estimate corrects the next epoch).
    /// On a float epoch nothing is fed, so every series restarts at the next fix.
    fn feed_fixed_residuals(&mut self, fixed: bool) {
        let cmc_code = self.cfg.multipath.residuals == "cmc";
        let Some(mp) = self.multipath.as_mut() else { return };
        if fixed {
            {
                let x_pred = &self.prior_x[..];
                let x_fix = self.filter.last_fix().fixed_state();
                let innovation = self.model.innovation();
                // Every row's columns are < the model's column count (the state dimension it was filled for).
                let n = self.model.cols();
                if x_pred.len() < n || x_fix.len() < n {
                    mp.end_epoch();
                    return;
                }
                for (row, (&i, h_row)) in self.used_rows.iter().zip(&self.rows_h).enumerate() {
                    let o = &self.dd.obs[i];
                    if cmc_code && o.kind == DdKind::Code {
                        continue;
                    }
                    let v = fixed_residual(innovation[row] + self.corrections_m[i], h_row, x_pred, x_fix);
                    let key = SeriesKey { sat: o.pair.sat, freq: o.pair.freq, kind: o.kind };
                    // estimated with the other series at `end_epoch` (one `SeriesBank` flush)
                    mp.push_deferred(key, o.pair.reference, v, o.slip);
                }
            }
        }
        mp.end_epoch();
    }

    /// WAV code weighting, before the update: each code DD's variance inflation τ·(m̂² − k²σ²_m̂)₊/r̄², m², from
    /// the estimate m̂ its float-residual series made at the previous epoch (`MultipathConfig::code_weighting`);
    /// σ²_m̂ = r̄·R_ii/2^levels, the white residual noise through the approximation, k =
    /// [`CODE_WEIGHTING_GATE_SIGMA`].
    fn code_weights(&mut self) {
        self.inflation_m2.clear();
        self.inflation_m2.resize(self.dd.obs.len(), 0.0);
        let Some(cw) = self.code_weighting.as_mut() else { return };
        cw.begin_epoch(&self.dd);
        let n_code = self.dd.obs.iter().filter(|o| o.kind == DdKind::Code).count();
        if n_code <= 3 {
            return;
        }
        let redundancy = (n_code - 3) as f64 / n_code as f64;
        // A bias persistent over the window averages down like one sample per window, not per epoch: the
        // equivalent white-noise variance of an error correlated over T is σ²·2T/Δt (T = τΔt/2, the band the
        // estimator keeps), so the inflation is τ·(m̂/r̄)². Without the factor, S1 had wrong fixes (5 epochs).
        let correlation = self.cfg.multipath.tau as f64;
        let levels = self.cfg.multipath.levels as i32;
        let gate = CODE_WEIGHTING_GATE_SIGMA;
        for (i, o) in self.dd.obs.iter().enumerate() {
            if o.kind == DdKind::Code {
                let m = cw.held_correction(SeriesKey { sat: o.pair.sat, freq: o.pair.freq, kind: o.kind });
                // White residual noise leaks into m̂ through the approximation (≈ a 2^levels-sample mean):
                // only the part of m̂² above k² times that variance counts as a persistent error.
                let noise_m2 = self.dd.cov(i, i) * redundancy / 2f64.powi(levels);
                let excess_m2 = (m * m - gate * gate * noise_m2).max(0.0);
                self.inflation_m2[i] = correlation * excess_m2 / (redundancy * redundancy);
            }
        }
    }

    /// WAV code weighting, after the update: the code DDs' float residuals into their series.
    fn feed_code_weighting(&mut self) {
        let Some(cw) = self.code_weighting.as_mut() else { return };
        for r in self.solution.residuals.iter().filter(|r| r.kind == DdKind::Code) {
            let key = SeriesKey { sat: r.pair.sat, freq: r.pair.freq, kind: r.kind };
            cw.push(key, r.pair.reference, r.corrected_residual_m, false);
        }
        cw.end_epoch();
    }

    /// Adds, re-initialises and removes single-difference ambiguities (step 4) and advances the lock counts.
    fn update_ambiguities(&mut self, state: &mut FilterState) -> Result<(), rtkwave_kalman::KalmanError> {
        for &(sat, freq) in &self.dd.lost {
            let key = ambiguity_key(sat, freq);
            if state.has_ambiguity(key) {
                state.remove_ambiguity(key)?;
            }
            self.locks.retain(|l| l.key != key);
        }
        let var = AMBIGUITY_INIT_STD_CYCLES * AMBIGUITY_INIT_STD_CYCLES;
        let (mut phase_hint, mut code_hint) = (0, 0);
        for s in &self.dd.sats {
            let key = ambiguity_key(s.sat, s.freq);
            let (Some((ip, phase)), Some((ic, code))) = (
                self.dd.sd_from(phase_hint, s.sat, s.freq, DdKind::Phase),
                self.dd.sd_from(code_hint, s.sat, s.freq, DdKind::Code),
            ) else {
                continue;
            };
            (phase_hint, code_hint) = (ip + 1, ic + 1);
            let Some(lambda) = s.freq.wavelength_m() else { continue };
            // Φ_SD − P_SD/λ: the receiver clocks and the geometry cancel, the SD ambiguity remains (cycles).
            let init = (phase.omc_m - code.omc_m) / lambda;
            let slipped = s.slipped() || s.joined;
            if !state.has_ambiguity(key) {
                if state.ambiguity_keys().len() >= MAX_AMBIGUITIES {
                    continue;
                }
                state.add_ambiguity(key, init, var)?;
                self.locks.retain(|l| l.key != key);
                self.locks.push(Lock { key, epochs: 0 });
            } else if slipped {
                state.reset_ambiguity(key, init, var)?;
                if let Some(l) = self.locks.iter_mut().find(|l| l.key == key) {
                    l.epochs = 0;
                }
            }
            if let Some(l) = self.locks.iter_mut().find(|l| l.key == key) {
                l.epochs = l.epochs.saturating_add(1);
            } else {
                self.locks.push(Lock { key, epochs: 1 });
            }
        }
        Ok(())
    }

    /// Fills the measurement model from the DD epoch (with `corrections_m` subtracted) and updates `state`.
    fn float_update(&mut self, state: &mut FilterState) -> Result<(), rtkwave_kalman::KalmanError> {
        let n = state.dim();
        self.model.begin(n)?;
        self.used_rows.clear();
        self.rows_h.clear();
        let x = state.x();
        for (i, o) in self.dd.obs.iter().enumerate() {
            let observed = o.observed_m - self.corrections_m[i];
            let mut innovation = observed - o.computed_m;
            let mut cols = None;
            if o.kind == DdKind::Phase {
                let (Some(si), Some(ri)) = (
                    state.ambiguity_index(ambiguity_key(o.pair.sat, o.pair.freq)),
                    state.ambiguity_index(ambiguity_key(o.pair.reference, o.pair.freq)),
                ) else {
                    continue;
                };
                innovation -= o.wavelength_m * (x[si] - x[ri]);
                cols = Some((si, ri));
                // A huge phase innovation on an ambiguity already known to better than a cycle is an outlier.
                let var_s = state.covariance()[(si, si)];
                if innovation.abs() > MAX_PHASE_INNOVATION_M && var_s < 1.0 {
                    self.solution.rejected += 1;
                    continue;
                }
            } else if innovation.abs() > MAX_CODE_INNOVATION_M {
                self.solution.rejected += 1;
                continue;
            }
            let amb = cols.map(|(si, ri)| (si, o.wavelength_m, ri, -o.wavelength_m));
            self.model.push_dd_row(innovation, o.design, amb)?;
            self.used_rows.push(i);
            self.rows_h.push(SparseRow::dd(o.design, amb));
        }
        // R = D Q_SD Dᵀ of the rows used (symmetric: the lower triangle, mirrored), plus the code weighting's
        // inflation on the diagonal.
        let (dd, rows, inflation) = (&self.dd, &self.used_rows, &self.inflation_m2);
        let mut cov = |a: usize, b: usize| {
            let v = dd.cov(rows[a], rows[b]);
            if a == b {
                v + inflation[rows[a]]
            } else {
                v
            }
        };
        // R is zero between DD groups (`DdEpoch::covariance_m2`: one block per carrier and kind), and the rows
        // of a group are consecutive model rows (`used_rows` ascends; groups come in `obs` order): one block
        // per group, 144 instead of 528 evaluated pairs on an L1 + L2 epoch, the same R. Any other layout
        // takes the full fill.
        let mut k0 = 0;
        for g in &dd.groups {
            if rows.get(k0).is_some_and(|&i| i < g.start) {
                break;
            }
            let mut k1 = k0;
            while rows.get(k1).is_some_and(|&i| i < g.start + g.len) {
                k1 += 1;
            }
            if k1 > k0 {
                self.model.set_r_block_with(k0..k1, &mut cov)?;
            }
            k0 = k1;
        }
        if k0 != rows.len() {
            self.model.set_r_with(cov);
        }
        self.filter.update(state, &self.model)?;
        Ok(())
    }

    /// Stores the a-posteriori residuals of the last update per pair (`corrected` = the WAV re-run).
    fn record_residuals(&mut self, corrected: bool) {
        let out = self.filter.last_update();
        let v = out.residuals();
        if !corrected {
            self.solution.residuals.clear();
            for (k, &i) in self.used_rows.iter().enumerate() {
                let o = &self.dd.obs[i];
                self.solution.residuals.push(PairResidual {
                    pair: o.pair,
                    kind: o.kind,
                    residual_m: v[k],
                    multipath_m: 0.0,
                    corrected_residual_m: v[k],
                });
            }
        } else {
            // The re-run uses the same rows (same state dimension, same outlier decisions up to the
            // corrections); match by pair to be safe.
            for (k, &i) in self.used_rows.iter().enumerate() {
                let o = &self.dd.obs[i];
                if let Some(r) = self.solution.residuals.iter_mut().find(|r| r.pair == o.pair && r.kind == o.kind) {
                    r.corrected_residual_m = v[k];
                }
            }
        }
    }

    /// Step 7: LAMBDA on the eligible DD ambiguities, ratio test, fixed solution, optional hold.
    fn resolve(&mut self, state: &mut FilterState) -> EpochOutcome {
        self.amb.clear();
        let min_lock = self.cfg.ambiguity.min_lock_epochs;
        let fix_mask = self.cfg.ambiguity.fix_elev_mask_deg.to_radians();
        let locked = |locks: &[Lock], key: AmbiguityKey| locks.iter().any(|l| l.key == key && l.epochs >= min_lock);
        for g in &self.dd.groups {
            if g.kind != DdKind::Phase || g.reference_elevation_rad < fix_mask {
                continue;
            }
            let rkey = ambiguity_key(g.reference, g.freq);
            if !state.has_ambiguity(rkey) || !locked(&self.locks, rkey) {
                continue;
            }
            for o in &self.dd.obs[g.range()] {
                let skey = ambiguity_key(o.pair.sat, o.pair.freq);
                if o.elevation_sat_rad < fix_mask || !state.has_ambiguity(skey) || !locked(&self.locks, skey) {
                    continue;
                }
                self.amb.push(DdAmbiguity { satellite: skey, reference: rkey, priority: o.elevation_sat_rad });
            }
        }
        self.solution.n_ambiguities = self.amb.len();
        let outcome = self.search_and_validate(state);
        if outcome != EpochOutcome::Fixed && self.solution.fix_reason != UNCONFIRMED {
            self.confirmation.reset();
        }
        outcome
    }

    /// LAMBDA with the ratio test and the success-rate gate, then the validation rules of
    /// [`crate::fix_validation`] (redundancy, fixed-solution residuals with exclusion and retry, confirmation).
    fn search_and_validate(&mut self, state: &mut FilterState) -> EpochOutcome {
        let acfg = self.cfg.ambiguity;
        let mut exclusions = 0;
        loop {
            if self.amb.len() < 2 {
                self.solution.fix_reason = "too few locked ambiguities";
                return EpochOutcome::Float;
            }
            let fix = match self.filter.resolve(state, &self.amb) {
                Ok(f) => f,
                Err(_) => {
                    self.solution.fix_reason = "lambda failed";
                    return EpochOutcome::Float;
                }
            };
            self.solution.ratio = fix.ratio;
            self.solution.success_rate = fix.bootstrap_success_rate;
            if fix.status != FixStatus::Fixed {
                self.solution.fix_reason = match fix.status {
                    FixStatus::TooFewAmbiguities => "too few ambiguities",
                    _ => "ratio test failed",
                };
                return EpochOutcome::Float;
            }
            if fix.bootstrap_success_rate < acfg.min_success_rate {
                self.solution.fix_reason = "ratio test passed but success rate too low";
                return EpochOutcome::Float;
            }
            // Rule 1: the fixed carrier phases must be redundant beyond the position.
            if fixed_redundancy(fix.ambiguities().len()) < i64::from(acfg.min_fix_redundancy) {
                self.solution.fix_reason = "too few fixed ambiguities to validate the fix";
                return EpochOutcome::Float;
            }
            // Rule 2: fixed-solution residuals (RTKLIB valpos), excluding the worst pair and searching again.
            if acfg.fixed_residual_sigma > 0.0 {
                if self.prior_x.is_empty() {
                    self.solution.fix_reason = "no prior state for the residual test";
                    return EpochOutcome::Float;
                }
                let (dd, rows) = (&self.dd, &self.used_rows);
                let worst = max_normalized_fixed_residual_sparse(
                    self.model.innovation(),
                    self.model.r(),
                    &self.prior_x,
                    fix.fixed_state(),
                    &self.rows_h,
                    |i| rows.get(i).is_some_and(|&k| dd.obs[k].kind == DdKind::Phase),
                );
                if let Some((z, row)) = worst {
                    self.solution.fixed_residual_sigma = z;
                    if z > acfg.fixed_residual_sigma {
                        let o = &self.dd.obs[self.used_rows[row]];
                        let key = ambiguity_key(o.pair.sat, o.pair.freq);
                        let before = self.amb.len();
                        self.amb.retain(|a| a.satellite != key);
                        if self.amb.len() == before || exclusions >= acfg.max_residual_exclusions {
                            self.solution.fix_reason = "fixed-solution residual test failed";
                            return EpochOutcome::Float;
                        }
                        exclusions += 1;
                        continue;
                    }
                }
            }
            break;
        }
        let fix = self.filter.last_fix();
        // Rule 3: consistent integers over consecutive epochs.
        let streak = self.confirmation.push(fix.ambiguities(), fix.fixed_ambiguities_cycles());
        if streak < acfg.confirm_epochs {
            self.solution.fix_reason = UNCONFIRMED;
            return EpochOutcome::Float;
        }
        self.solution.pos_m = Ecef::from(fix.fixed_position_m());
        self.solution.cov_ecef_m2 = fix.fixed_position_covariance_m2();
        self.solution.fix_reason = "ratio test passed";
        if acfg.fix_and_hold && self.filter.hold(state).is_ok() {
            self.solution.fix_reason = "ratio test passed; held";
        }
        EpochOutcome::Fixed
    }
}
