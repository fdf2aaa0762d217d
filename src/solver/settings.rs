//! Settings of the SQP method and of its Clarabel QP subproblems, with documented defaults.

use std::time::Duration;
use thiserror::Error;

/// A setting out of its valid range.
#[derive(Clone, Debug, PartialEq, Error)]
#[error("invalid solver setting `{field}`: {reason}")]
pub struct SettingsError {
    /// Name of the offending field.
    pub field: &'static str,
    /// What is wrong with it.
    pub reason: &'static str,
}

fn check(ok: bool, field: &'static str, reason: &'static str) -> Result<(), SettingsError> {
    if ok {
        Ok(())
    } else {
        Err(SettingsError { field, reason })
    }
}

/// Settings of the Clarabel interior-point solves of the QP subproblems.
#[derive(Clone, Debug, PartialEq)]
pub struct QpSettings {
    /// Which interior point solves the QP. Default [`QpMethod::Clarabel`].
    pub method: QpMethod,
    /// Interior-point iteration cap per QP. Default 100.
    pub max_iterations: u32,
    /// Wall-time cap per QP. Default none (the SQP wall-time budget still caps it).
    pub time_limit: Option<Duration>,
    /// Clarabel's absolute duality-gap tolerance. Default 1e-9.
    pub tol_gap_abs: f64,
    /// Clarabel's relative duality-gap tolerance. Default 1e-9.
    pub tol_gap_rel: f64,
    /// Clarabel's primal/dual feasibility tolerance. Default 1e-9.
    pub tol_feas: f64,
    /// Ruiz equilibration of the QP data (computed once when the QP structure is built and
    /// reused by every data update). Default true.
    pub equilibrate: bool,
    /// ε ≥ 0 of a quadratic term ½ε‖slack‖² on the elastic slacks, if Clarabel needs it
    /// (it does not with its own static regularisation, so the default is 0; the diagonal
    /// is always in the sparsity pattern).
    pub slack_regularization: f64,
    /// Give Clarabel only the inequality rows that can be active somewhere in the step box
    /// (a row whose largest value over the box is negative has a zero slack and multiplier
    /// at the optimum, so dropping it leaves the QP's optimal value and optimal set
    /// unchanged). With a trust region most path rows are provably inactive: in the MPC
    /// about 11 of 105 rows on average are kept, and an interior-point iteration costs
    /// 2.5× less. Default false: where the optimal set is not a single point (flat
    /// directions of a Gauss–Newton Hessian), the interior point returns the centre of that
    /// set, which the dropped rows shift, so the SQP iterates, and a closed loop built on
    /// them, change.
    pub screen_inactive_rows: bool,
    /// Print Clarabel's iteration log. Default false.
    pub verbose: bool,
}

/// The solver of the elastic QP subproblems.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QpMethod {
    /// Clarabel (homogeneous-embedding interior point over a sparse LDLᵀ of the whole KKT
    /// system, with Ruiz equilibration).
    #[default]
    Clarabel,
    /// The dense primal-dual interior point of this crate: every elastic slack eliminated
    /// row by row, one n×n Cholesky factorisation per iteration, Mehrotra's
    /// predictor–corrector (`solver::ipm`). The same tolerances.
    DenseInteriorPoint,
}

impl Default for QpSettings {
    fn default() -> Self {
        Self {
            method: QpMethod::Clarabel,
            max_iterations: 100,
            time_limit: None,
            tol_gap_abs: 1e-9,
            tol_gap_rel: 1e-9,
            tol_feas: 1e-9,
            equilibrate: true,
            slack_regularization: 0.0,
            screen_inactive_rows: false,
            verbose: false,
        }
    }
}

impl QpSettings {
    /// Check ranges.
    pub fn validate(&self) -> Result<(), SettingsError> {
        check(self.max_iterations > 0, "qp.max_iterations", "must be > 0")?;
        for (v, name) in [
            (self.tol_gap_abs, "qp.tol_gap_abs"),
            (self.tol_gap_rel, "qp.tol_gap_rel"),
            (self.tol_feas, "qp.tol_feas"),
        ] {
            check(v > 0.0 && v < 1.0, name, "must be in (0, 1)")?;
        }
        check(
            self.slack_regularization >= 0.0 && self.slack_regularization.is_finite(),
            "qp.slack_regularization",
            "must be finite and ≥ 0",
        )?;
        Ok(())
    }
}

/// Settings of [`SqpSolver`](super::SqpSolver). Construct with `SqpSettings::default()` and
/// change fields; [`SqpSolver::new`](super::SqpSolver::new) validates them.
///
/// Norms: constraint violation is the max-norm (units of the constraints), the KKT residual
/// the max-norm of the Lagrangian gradient and complementarity products (units of the
/// objective per unit of x), step lengths the trust-region-scaled max-norm max |dᵢ|/scaleᵢ
/// (see [`Nlp::variable_scaling`](super::Nlp::variable_scaling)).
#[derive(Clone, Debug, PartialEq)]
pub struct SqpSettings {
    /// Cap on SQP (major) iterations, each one QP-based step proposal, accepted or not.
    /// Default 100.
    pub max_iterations: usize,
    /// Wall-time budget of one solve, checked before each iteration and passed on to
    /// Clarabel as its time limit. Default none.
    pub max_wall_time: Option<Duration>,
    /// Converged when the KKT residual ≤ this (and the violation ≤ `tol_constraint`).
    /// Default 1e-6.
    pub tol_kkt: f64,
    /// Feasible when the max-norm constraint violation ≤ this. Default 1e-6.
    pub tol_constraint: f64,
    /// A QP step (strictly inside the trust region) shorter than this at a feasible point
    /// ends the solve: `Converged` if the KKT test passes, else `AcceptableLevel` if the
    /// looser test does, else `NoProgress`. Default 1e-10.
    pub tol_step: f64,
    /// The looser KKT tolerance of [`SqpStatus::AcceptableLevel`](super::SqpStatus). Default 1e-3.
    pub acceptable_kkt: f64,
    /// Stop with `AcceptableLevel` after this many consecutive accepted iterates that are
    /// feasible and meet `acceptable_kkt`; 0 disables this early exit. Default 0.
    pub acceptable_iterations: usize,
    /// Stop with `AcceptableLevel` when two consecutive accepted steps from feasible iterates
    /// each decrease the objective by less than this fraction of 1 + |f| (the objective has
    /// stalled, as in a linearly converging tail); 0 disables the test. Default 0.
    pub tol_objective_stall: f64,
    /// Stop with [`SqpStatus::Stalled`](super::SqpStatus) when the iterates stay infeasible
    /// without becoming much less so: the max-norm violation is above `stall_violation` and
    /// more than (1 − `stall_fraction`) times what it was `stall_iterations` iterations
    /// before. The l1 merit function then decreases by steps too short to matter (a crawl
    /// at a tiny trust radius along a curved constraint), and the iteration cap would be
    /// reached at about the same point; 0 disables the test. Default 0.
    pub stall_iterations: usize,
    /// The least relative decrease of the violation over `stall_iterations` iterations.
    /// Default 0.05.
    pub stall_fraction: f64,
    /// The violation above which the stall test applies (units of the constraints).
    /// Default 1e-3.
    pub stall_violation: f64,
    /// Initial trust radius Δ₀ (scaled max-norm). Default 1.
    pub trust_radius_initial: f64,
    /// Largest trust radius. Default 1e3.
    pub trust_radius_max: f64,
    /// The solve stops with `NoProgress` when Δ falls below this. Default 1e-10.
    pub trust_radius_min: f64,
    /// A trial step is accepted when actual/predicted merit decrease ≥ this (η, N&W
    /// Algorithm 18.4). Default 1e-4.
    pub accept_ratio: f64,
    /// Initial penalty ν of the l1 merit function and of the elastic slacks. Default 10.
    pub penalty_initial: f64,
    /// Penalty cap. Default 1e9.
    pub penalty_max: f64,
    /// Factor of each penalty increase in the steering loop. Default 10.
    pub penalty_increase: f64,
    /// Steering ε₁ (N&W Algorithm 18.5): the step must achieve this fraction of the best
    /// achievable decrease of linearised infeasibility. Default 0.1.
    pub steering_fraction: f64,
    /// Steering ε₂ (N&W Algorithm 18.5): the predicted merit decrease must be at least this
    /// fraction of ν times the decrease of linearised infeasibility. Default 0.1.
    pub merit_fraction: f64,
    /// When the best linearised infeasibility achievable in the trust region is zero,
    /// require the penalty step to reach zero too (N&W Algorithm 18.5 as written); when
    /// false, require only the fraction `steering_fraction` of the best decrease, as in the
    /// case where zero is out of reach. Default true.
    pub exact_feasibility_steering: bool,
    /// Most QP solves of the steering loop per iteration (the first solve included).
    /// Default 6.
    pub max_steering_solves: usize,
    /// Locally infeasible when the point is infeasible and the best decrease of
    /// linearised l1 infeasibility within the trust region, divided by min(Δ, 1) and by
    /// max(1, current l1 infeasibility), is below this. Default 1e-7.
    pub tol_infeasibility: f64,
    /// Try a second-order correction (Fletcher's, N&W §18.5) when a step is rejected
    /// (counters the Maratos effect). Default true.
    pub second_order_correction: bool,
    /// Smallest relative shift δ_min: the QP Hessian is H + δI with
    /// δ ≥ δ_min·max(1, maxᵢ|Hᵢᵢ|), raised ×100 until a Cholesky factorisation succeeds.
    /// Default 1e-10.
    pub hessian_regularization: f64,
    /// How many QP structures (one per distinct [`NlpDims`](super::NlpDims)) to keep.
    /// Default 4.
    pub qp_cache_capacity: usize,
    /// Settings of the QP subproblems.
    pub qp: QpSettings,
}

impl Default for SqpSettings {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            max_wall_time: None,
            tol_kkt: 1e-6,
            tol_constraint: 1e-6,
            tol_step: 1e-10,
            acceptable_kkt: 1e-3,
            acceptable_iterations: 0,
            tol_objective_stall: 0.0,
            stall_iterations: 0,
            stall_fraction: 0.05,
            stall_violation: 1e-3,
            trust_radius_initial: 1.0,
            trust_radius_max: 1e3,
            trust_radius_min: 1e-10,
            accept_ratio: 1e-4,
            penalty_initial: 10.0,
            penalty_max: 1e9,
            penalty_increase: 10.0,
            steering_fraction: 0.1,
            merit_fraction: 0.1,
            exact_feasibility_steering: true,
            max_steering_solves: 6,
            tol_infeasibility: 1e-7,
            second_order_correction: true,
            hessian_regularization: 1e-10,
            qp_cache_capacity: 4,
            qp: QpSettings::default(),
        }
    }
}

impl SqpSettings {
    /// Check ranges and consistency.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let pos = |v: f64| v > 0.0 && v.is_finite();
        check(self.max_iterations > 0, "max_iterations", "must be > 0")?;
        check(pos(self.tol_kkt), "tol_kkt", "must be finite and > 0")?;
        check(
            pos(self.tol_constraint),
            "tol_constraint",
            "must be finite and > 0",
        )?;
        check(
            self.tol_step >= 0.0 && self.tol_step.is_finite(),
            "tol_step",
            "must be finite and ≥ 0",
        )?;
        check(
            pos(self.acceptable_kkt) && self.acceptable_kkt >= self.tol_kkt,
            "acceptable_kkt",
            "must be finite and ≥ tol_kkt",
        )?;
        check(
            self.stall_fraction > 0.0 && self.stall_fraction < 1.0,
            "stall_fraction",
            "must be in (0, 1)",
        )?;
        check(
            pos(self.stall_violation),
            "stall_violation",
            "must be finite and > 0",
        )?;
        check(
            pos(self.trust_radius_min),
            "trust_radius_min",
            "must be finite and > 0",
        )?;
        check(
            pos(self.trust_radius_initial) && self.trust_radius_initial >= self.trust_radius_min,
            "trust_radius_initial",
            "must be finite and ≥ trust_radius_min",
        )?;
        check(
            pos(self.trust_radius_max) && self.trust_radius_max >= self.trust_radius_initial,
            "trust_radius_max",
            "must be finite and ≥ trust_radius_initial",
        )?;
        check(
            self.accept_ratio > 0.0 && self.accept_ratio < 0.25,
            "accept_ratio",
            "must be in (0, 0.25)",
        )?;
        check(
            pos(self.penalty_initial),
            "penalty_initial",
            "must be finite and > 0",
        )?;
        check(
            pos(self.penalty_max) && self.penalty_max >= self.penalty_initial,
            "penalty_max",
            "must be finite and ≥ penalty_initial",
        )?;
        check(
            self.penalty_increase > 1.0 && self.penalty_increase.is_finite(),
            "penalty_increase",
            "must be finite and > 1",
        )?;
        check(
            self.steering_fraction > 0.0 && self.steering_fraction < 1.0,
            "steering_fraction",
            "must be in (0, 1)",
        )?;
        check(
            self.merit_fraction > 0.0 && self.merit_fraction < 1.0,
            "merit_fraction",
            "must be in (0, 1)",
        )?;
        check(
            self.max_steering_solves >= 1,
            "max_steering_solves",
            "must be ≥ 1",
        )?;
        check(
            self.tol_infeasibility >= 0.0 && self.tol_infeasibility.is_finite(),
            "tol_infeasibility",
            "must be finite and ≥ 0",
        )?;
        check(
            pos(self.hessian_regularization),
            "hessian_regularization",
            "must be finite and > 0",
        )?;
        check(
            self.qp_cache_capacity >= 1,
            "qp_cache_capacity",
            "must be ≥ 1",
        )?;
        if let Some(t) = self.max_wall_time {
            check(!t.is_zero(), "max_wall_time", "must be > 0")?;
        }
        self.qp.validate()
    }
}
