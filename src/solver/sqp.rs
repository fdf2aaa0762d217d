//! The Sl1QP trust-region SQP method (see the module documentation of [`crate::solver`]).

use super::dense::{Convexified, convexify, dot, gemv_add, gemv_t_add, quadratic_form};
use super::problem::{EvalLevel, Nlp, NlpDims, NlpEval};
use super::qp::{ElasticQp, QpSolveInfo, QpStatus};
use super::settings::{SettingsError, SqpSettings};
use std::time::{Duration, Instant};

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum SqpStatus {
    /// Feasible (violation ≤ `tol_constraint`) and stationary (KKT residual ≤ `tol_kkt`).
    Converged,
    /// Feasible, and stationary only to `acceptable_kkt`: the solve stopped on a limit,
    /// on a tiny step, or after `acceptable_iterations` acceptable iterates.
    AcceptableLevel,
    /// `max_iterations` reached without meeting the acceptable level.
    MaxIterations,
    /// `max_wall_time` reached without meeting the acceptable level.
    TimeLimit,
    /// Locally infeasible: the point is infeasible and no step within the trust region can
    /// reduce the linearised l1 infeasibility (the elastic slacks stay > 0); `x` is a
    /// local minimiser of the infeasibility.
    Infeasible,
    /// A QP subproblem failed twice (the second time on a freshly built Clarabel solver).
    QpFailed(QpStatus),
    /// The trust region collapsed below `trust_radius_min` (every step rejected), or the QP
    /// predicts no decrease of the merit function at an infeasible or non-stationary point.
    /// This takes the place of a line-search failure in a line-search method.
    NoProgress,
    /// The iterates stayed infeasible without becoming much less so over the last
    /// `stall_iterations` iterations ([`SqpSettings::stall_iterations`]).
    Stalled,
    /// The NLP could not be evaluated at the initial point, or every trial point failed to
    /// evaluate until the trust region collapsed.
    EvaluationFailed,
    /// Bad input: wrong length of `x0`, non-finite `x0`, zero variables, `lower > upper`,
    /// or an evaluation that changed the lengths of the [`NlpEval`] buffers.
    InvalidProblem,
}

impl SqpStatus {
    /// `Converged` or `AcceptableLevel`: the point is feasible and (nearly) stationary.
    pub fn is_success(self) -> bool {
        matches!(self, Self::Converged | Self::AcceptableLevel)
    }
}

/// Lagrange multipliers of L = f + λᵀc_eq + μᵀc_ineq − z_Lᵀ(x − lower) + z_Uᵀ(x − upper).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Multipliers {
    /// λ, one per equality (free sign).
    pub eq: Vec<f64>,
    /// μ ≥ 0, one per inequality.
    pub ineq: Vec<f64>,
    /// z_L ≥ 0 of the lower variable bounds.
    pub lower: Vec<f64>,
    /// z_U ≥ 0 of the upper variable bounds.
    pub upper: Vec<f64>,
}

impl Multipliers {
    fn resize(&mut self, dims: NlpDims) {
        self.eq.resize(dims.equalities, 0.0);
        self.ineq.resize(dims.inequalities, 0.0);
        self.lower.resize(dims.variables, 0.0);
        self.upper.resize(dims.variables, 0.0);
    }

    fn fill_zero(&mut self) {
        for v in [
            &mut self.eq,
            &mut self.ineq,
            &mut self.lower,
            &mut self.upper,
        ] {
            v.fill(0.0);
        }
    }

    fn copy_from(&mut self, other: &Multipliers) {
        self.eq.copy_from_slice(&other.eq);
        self.ineq.copy_from_slice(&other.ineq);
        self.lower.copy_from_slice(&other.lower);
        self.upper.copy_from_slice(&other.upper);
    }
}

/// One SQP (major) iteration: a QP-based step proposal at the iterate x_k.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SqpIteration {
    /// Index k, from 0.
    pub iteration: usize,
    /// f(x_k).
    pub objective: f64,
    /// Max-norm constraint violation at x_k.
    pub constraint_violation: f64,
    /// KKT residual at x_k with the best multipliers known after this iteration's QP.
    pub kkt_residual: f64,
    /// l1 merit φ = f + ν·(‖c_eq‖₁ + ‖max(c_ineq, 0)‖₁) at x_k with this iteration's ν.
    pub merit: f64,
    /// Penalty ν after steering.
    pub penalty: f64,
    /// Trust radius Δ of this iteration's QP.
    pub trust_radius: f64,
    /// Scaled max-norm of the QP step.
    pub step_norm: f64,
    /// Predicted merit decrease q_ν(0) − q_ν(d).
    pub predicted_decrease: f64,
    /// Actual merit decrease φ(x_k) − φ(x_k + d) (NaN when the trial failed to evaluate).
    pub actual_decrease: f64,
    /// actual / predicted.
    pub ratio: f64,
    /// The trial point became the next iterate.
    pub accepted: bool,
    /// The accepted point came from a second-order correction.
    pub second_order_correction: bool,
    /// An evaluation failed (error or non-finite values) during this iteration.
    pub evaluation_failed: bool,
    /// Regularisation of the QP Hessian: δ of H + δI when H + δI was positive definite,
    /// else the largest eigenvalue change of the eigenvalue modification.
    pub hessian_shift: f64,
    /// QP solves in this iteration (steering, feasibility and correction QPs included).
    pub qp_solves: u32,
    /// Interior-point iterations summed over those solves.
    pub qp_iterations: u32,
    /// Status of the last QP solve of the iteration.
    pub qp_status: QpStatus,
    /// Wall time of this iteration's QP solves.
    pub qp_time: Duration,
}

/// Totals and final values of a solve.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SqpStats {
    /// How the solve ended.
    pub status: SqpStatus,
    /// SQP (major) iterations performed.
    pub iterations: usize,
    /// QP solves.
    pub qp_solves: usize,
    /// Interior-point iterations over all QP solves.
    pub qp_iterations: usize,
    /// Wall time inside Clarabel (data updates included).
    pub qp_time: Duration,
    /// NLP evaluations (both levels).
    pub evaluations: usize,
    /// Wall time inside [`Nlp::evaluate`].
    pub eval_time: Duration,
    /// Wall time of the whole solve.
    pub total_time: Duration,
    /// f at the returned x.
    pub objective: f64,
    /// Max over |c_eq|, max(c_ineq, 0) and bound violations at the returned x.
    pub constraint_violation: f64,
    /// Max-norm of the Lagrangian gradient (bounds' multipliers included) and of the
    /// complementarity products μᵢ·max(−c_ineq,ᵢ, 0), z_L·(x − lower), z_U·(upper − x), with
    /// the QP multipliers, divided by 1 + ‖∇f‖∞ (a relative measure); +∞ if no QP was solved.
    pub kkt_residual: f64,
    /// l1 merit at the returned x with the final penalty.
    pub merit: f64,
    /// Final penalty ν.
    pub penalty: f64,
    /// Final trust radius.
    pub trust_radius: f64,
    /// Clarabel solvers built during this solve (0 when a cached structure was reused).
    pub qp_rebuilds: usize,
}

/// Result of a solve: always a point that was evaluated successfully (unless the status is
/// `InvalidProblem` or `EvaluationFailed` at the start, when `x` is the clamped `x0`).
#[derive(Clone, Debug, PartialEq)]
pub struct SqpResult {
    /// The last accepted iterate, within the variable bounds.
    pub x: Vec<f64>,
    /// Multipliers at `x` (the QP multipliers that gave the reported KKT residual).
    pub multipliers: Multipliers,
    /// Totals and final values.
    pub stats: SqpStats,
    /// One record per SQP iteration.
    pub history: Vec<SqpIteration>,
}

impl SqpResult {
    fn empty() -> Self {
        Self {
            x: Vec::new(),
            multipliers: Multipliers::default(),
            stats: SqpStats {
                status: SqpStatus::InvalidProblem,
                iterations: 0,
                qp_solves: 0,
                qp_iterations: 0,
                qp_time: Duration::ZERO,
                evaluations: 0,
                eval_time: Duration::ZERO,
                total_time: Duration::ZERO,
                objective: f64::NAN,
                constraint_violation: f64::INFINITY,
                kkt_residual: f64::INFINITY,
                merit: f64::NAN,
                penalty: f64::NAN,
                trust_radius: f64::NAN,
                qp_rebuilds: 0,
            },
            history: Vec::new(),
        }
    }
}

/// Buffers of one problem size, reused across solves of that size.
struct Workspace {
    dims: NlpDims,
    lower: Vec<f64>,
    upper: Vec<f64>,
    scale: Vec<f64>,
    x: Vec<f64>,
    x_trial: Vec<f64>,
    current: NlpEval,
    trial: NlpEval,
    step: Vec<f64>,
    step_lower: Vec<f64>,
    step_upper: Vec<f64>,
    upper_is_bound: Vec<bool>,
    lower_is_bound: Vec<bool>,
    multipliers: Multipliers,
    candidate: Multipliers,
    residual: Vec<f64>,
    cholesky: Vec<f64>,
    corrected_eq: Vec<f64>,
    corrected_ineq: Vec<f64>,
    /// δ of the current QP Hessian H + δI.
    qp_shift: f64,
}

impl Workspace {
    fn new(dims: NlpDims) -> Self {
        let n = dims.variables;
        let mut multipliers = Multipliers::default();
        multipliers.resize(dims);
        Self {
            dims,
            lower: vec![0.0; n],
            upper: vec![0.0; n],
            scale: vec![1.0; n],
            x: vec![0.0; n],
            x_trial: vec![0.0; n],
            current: NlpEval::new(dims),
            trial: NlpEval::new(dims),
            step: vec![0.0; n],
            step_lower: vec![0.0; n],
            step_upper: vec![0.0; n],
            upper_is_bound: vec![false; n],
            lower_is_bound: vec![false; n],
            candidate: multipliers.clone(),
            multipliers,
            residual: vec![0.0; n],
            cholesky: vec![0.0; n * n],
            corrected_eq: vec![0.0; dims.equalities],
            corrected_ineq: vec![0.0; dims.inequalities],
            qp_shift: 0.0,
        }
    }
}

/// Linearised l1 infeasibility m(d) = ‖c_eq + J_eq d‖₁ + ‖max(c_ineq + J_ineq d, 0)‖₁.
fn linearized_infeasibility(e: &NlpEval, n: usize, d: &[f64]) -> f64 {
    let eq: f64 = e
        .c_eq
        .iter()
        .enumerate()
        .map(|(i, c)| (c + dot(&e.jac_eq[i * n..(i + 1) * n], d)).abs())
        .sum();
    let ineq: f64 = e
        .c_ineq
        .iter()
        .enumerate()
        .map(|(i, c)| (c + dot(&e.jac_ineq[i * n..(i + 1) * n], d)).max(0.0))
        .sum();
    eq + ineq
}

/// KKT residual at x (see [`SqpStats::kkt_residual`]), relative to 1 + ‖∇f(x)‖∞ so that the
/// tolerance does not depend on the objective's scale; `r` is scratch of length n.
fn kkt_residual(
    e: &NlpEval,
    x: &[f64],
    lower: &[f64],
    upper: &[f64],
    m: &Multipliers,
    r: &mut [f64],
) -> f64 {
    let n = x.len();
    r.copy_from_slice(&e.gradient);
    gemv_t_add(&e.jac_eq, e.c_eq.len(), n, &m.eq, r);
    gemv_t_add(&e.jac_ineq, e.c_ineq.len(), n, &m.ineq, r);
    let mut worst = 0.0_f64;
    for i in 0..n {
        r[i] += m.upper[i] - m.lower[i];
        worst = worst.max(r[i].abs());
        if m.lower[i] != 0.0 {
            worst = worst.max(m.lower[i] * (x[i] - lower[i]));
        }
        if m.upper[i] != 0.0 {
            worst = worst.max(m.upper[i] * (upper[i] - x[i]));
        }
    }
    for (mu, c) in m.ineq.iter().zip(&e.c_ineq) {
        worst = worst.max(mu * (-c).max(0.0));
    }
    let scale = 1.0 + e.gradient.iter().fold(0.0_f64, |a, g| a.max(g.abs()));
    if worst.is_nan() {
        f64::INFINITY
    } else {
        worst / scale
    }
}

/// Scaled max-norm max |dᵢ|/scaleᵢ.
fn scaled_norm(d: &[f64], scale: &[f64]) -> f64 {
    d.iter()
        .zip(scale)
        .fold(0.0_f64, |m, (di, si)| m.max(di.abs() / si))
}

/// Max violation of lower ≤ x ≤ upper.
fn bound_violation(x: &[f64], lower: &[f64], upper: &[f64]) -> f64 {
    (0..x.len()).fold(0.0_f64, |m, i| m.max(lower[i] - x[i]).max(x[i] - upper[i]))
}

/// A QP structure in the cache, with the tick of its last use (least recently used is
/// evicted).
struct CachedQp {
    qp: ElasticQp,
    last_used: u64,
}

/// Sequential quadratic programming over Clarabel, reusable across solves.
///
/// Keeps one [`ElasticQp`] (sparsity pattern, value buffers and a persistent Clarabel
/// solver) per distinct [`NlpDims`], up to `qp_cache_capacity`, and the work buffers of the
/// last problem size, so that repeated solves of the same size (an MPC loop) only update
/// values. Not thread-safe by design: use one solver per thread.
pub struct SqpSolver {
    settings: SqpSettings,
    cache: Vec<CachedQp>,
    tick: u64,
    workspace: Option<Workspace>,
    total_builds: usize,
}

impl std::fmt::Debug for SqpSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SqpSolver")
            .field("settings", &self.settings)
            .field("cached_structures", &self.cache.len())
            .field("qp_builds", &self.total_builds)
            .finish_non_exhaustive()
    }
}

/// Outcome of the QP phase of one iteration.
enum QpPhase {
    /// A usable step is in the workspace.
    Step { predicted: f64, inexact: bool },
    /// Stop with this status.
    Stop(SqpStatus),
}

impl SqpSolver {
    /// A solver with validated settings.
    pub fn new(settings: SqpSettings) -> Result<Self, SettingsError> {
        settings.validate()?;
        Ok(Self {
            settings,
            cache: Vec::new(),
            tick: 0,
            workspace: None,
            total_builds: 0,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &SqpSettings {
        &self.settings
    }

    /// Replace the settings. QP settings only take effect for structures built afterwards,
    /// so changing them clears the QP cache.
    pub fn set_settings(&mut self, settings: SqpSettings) -> Result<(), SettingsError> {
        settings.validate()?;
        if settings.qp != self.settings.qp {
            self.cache.clear();
        }
        self.settings = settings;
        Ok(())
    }

    /// Clarabel solvers built over the life of this `SqpSolver` (a structure is built once
    /// per problem size; later solves of that size update values in place).
    pub fn qp_builds(&self) -> usize {
        self.total_builds
    }

    /// Number of QP structures currently cached.
    pub fn cached_structures(&self) -> usize {
        self.cache.len()
    }

    /// Solve `nlp` from `x0` (clamped into the bounds first).
    pub fn solve(&mut self, nlp: &mut impl Nlp, x0: &[f64]) -> SqpResult {
        let mut result = SqpResult::empty();
        self.solve_into(nlp, x0, &mut result);
        result
    }

    /// [`solve`](Self::solve), writing into `result` and reusing its allocations.
    pub fn solve_into(&mut self, nlp: &mut impl Nlp, x0: &[f64], result: &mut SqpResult) {
        let start = Instant::now();
        let dims = nlp.dims();
        result.history.clear();
        result.history.reserve(self.settings.max_iterations);
        result.stats = SqpResult::empty().stats;
        result.multipliers.resize(dims);
        result.multipliers.fill_zero();
        result.x.clear();
        result.x.extend_from_slice(x0);

        if dims.variables == 0 || x0.len() != dims.variables || x0.iter().any(|v| !v.is_finite()) {
            result.stats.total_time = start.elapsed();
            return;
        }
        let mut work = match self.workspace.take() {
            Some(w) if w.dims == dims => w,
            _ => Workspace::new(dims),
        };
        let mut qp = self.take_qp(dims);
        let builds_before = qp.builds();
        self.run(nlp, x0, &mut work, &mut qp, result, start);
        let builds = qp.builds() - builds_before;
        result.stats.qp_rebuilds = builds;
        self.total_builds += builds;
        self.put_qp(qp);
        self.workspace = Some(work);
        result.stats.total_time = start.elapsed();
    }

    fn take_qp(&mut self, dims: NlpDims) -> ElasticQp {
        if let Some(i) = self.cache.iter().position(|c| c.qp.dims() == dims) {
            self.cache.swap_remove(i).qp
        } else {
            ElasticQp::new(dims, self.settings.qp.clone())
        }
    }

    fn put_qp(&mut self, qp: ElasticQp) {
        self.tick += 1;
        if self.cache.len() >= self.settings.qp_cache_capacity
            && let Some(oldest) = self
                .cache
                .iter()
                .enumerate()
                .min_by_key(|(_, c)| c.last_used)
                .map(|(i, _)| i)
        {
            self.cache.swap_remove(oldest);
        }
        self.cache.push(CachedQp {
            qp,
            last_used: self.tick,
        });
    }

    /// The SQP iteration proper.
    fn run(
        &self,
        nlp: &mut impl Nlp,
        x0: &[f64],
        w: &mut Workspace,
        qp: &mut ElasticQp,
        result: &mut SqpResult,
        start: Instant,
    ) {
        let s = self.settings.clone();
        let dims = w.dims;
        let n = dims.variables;
        let (me, mi) = (dims.equalities, dims.inequalities);
        let stats = &mut result.stats;

        // Bounds, scaling, starting point.
        nlp.variable_bounds(&mut w.lower, &mut w.upper);
        if (0..n).any(|i| w.lower[i].is_nan() || w.upper[i].is_nan() || w.lower[i] > w.upper[i]) {
            return;
        }
        nlp.variable_scaling(&mut w.scale);
        for v in &mut w.scale {
            if !(v.is_finite() && *v > 0.0) {
                *v = 1.0;
            }
        }
        for i in 0..n {
            w.x[i] = x0[i].clamp(w.lower[i], w.upper[i]);
        }
        result.x.copy_from_slice(&w.x);

        if !eval_point(
            nlp,
            &w.x,
            EvalLevel::ValuesAndDerivatives,
            &mut w.current,
            stats,
        ) {
            stats.status = if w.current.has_dims(dims) {
                SqpStatus::EvaluationFailed
            } else {
                SqpStatus::InvalidProblem
            };
            return;
        }

        let mut penalty = s.penalty_initial;
        let mut radius = s.trust_radius_initial;
        let mut kkt = f64::INFINITY;
        let mut have_multipliers = false;
        let mut acceptable_run = 0usize;
        let mut stalled_run = 0usize;
        let mut hessian_hook = true;
        w.multipliers.fill_zero();

        let status = 'outer: loop {
            let k = result.history.len();
            let violation = w.current.constraint_violation();
            if have_multipliers {
                kkt = kkt_residual(
                    &w.current,
                    &w.x,
                    &w.lower,
                    &w.upper,
                    &w.multipliers,
                    &mut w.residual,
                );
            }
            let feasible = violation <= s.tol_constraint;
            if feasible && kkt <= s.tol_kkt {
                break SqpStatus::Converged;
            }
            if s.acceptable_iterations > 0 && acceptable_run >= s.acceptable_iterations {
                break SqpStatus::AcceptableLevel;
            }
            if stalled_run >= 2 && feasible {
                break SqpStatus::AcceptableLevel;
            }
            if s.stall_iterations > 0
                && k >= s.stall_iterations
                && violation > s.stall_violation
                && violation
                    > (1.0 - s.stall_fraction)
                        * result.history[k - s.stall_iterations].constraint_violation
            {
                break SqpStatus::Stalled;
            }
            if k >= s.max_iterations {
                break SqpStatus::MaxIterations;
            }
            let remaining = match s.max_wall_time {
                Some(limit) => {
                    let used = start.elapsed();
                    if used >= limit {
                        break SqpStatus::TimeLimit;
                    }
                    Some(limit - used)
                }
                None => None,
            };

            let mut record = SqpIteration {
                iteration: k,
                objective: w.current.objective,
                constraint_violation: violation,
                kkt_residual: kkt,
                merit: f64::NAN,
                penalty,
                trust_radius: radius,
                step_norm: 0.0,
                predicted_decrease: 0.0,
                actual_decrease: f64::NAN,
                ratio: f64::NAN,
                accepted: false,
                second_order_correction: false,
                evaluation_failed: false,
                hessian_shift: 0.0,
                qp_solves: 0,
                qp_iterations: 0,
                qp_status: QpStatus::Unsolved,
                qp_time: Duration::ZERO,
            };

            // QP data at x_k.
            if hessian_hook {
                let t = Instant::now();
                hessian_hook = nlp.lagrangian_hessian(&w.x, &w.multipliers, &mut w.current.hessian);
                stats.eval_time += t.elapsed();
                if hessian_hook && w.current.hessian.iter().any(|v| !v.is_finite()) {
                    result.history.push(record);
                    break SqpStatus::EvaluationFailed;
                }
            }
            let h_scale = (0..n).fold(1.0_f64, |m, i| m.max(w.current.hessian[i * n + i].abs()));
            let Some(convex) = convexify(
                &w.current.hessian,
                n,
                s.hessian_regularization * h_scale,
                &mut w.cholesky,
            ) else {
                result.history.push(record);
                break SqpStatus::EvaluationFailed;
            };
            match convex {
                Convexified::Shift(shift) => {
                    record.hessian_shift = shift;
                    w.qp_shift = shift;
                    qp.set_hessian(&w.current.hessian, shift);
                }
                Convexified::Modified(change) => {
                    // The modified matrix replaces H in the QP and in the model.
                    record.hessian_shift = change;
                    w.current.hessian.copy_from_slice(&w.cholesky);
                    w.qp_shift = 0.0;
                    qp.set_hessian(&w.current.hessian, 0.0);
                }
            }
            qp.set_gradient(&w.current.gradient);
            qp.set_jacobians(&w.current.jac_eq, &w.current.jac_ineq);
            qp.set_constraint_values(&w.current.c_eq, &w.current.c_ineq);
            for i in 0..n {
                let tr = radius * w.scale[i];
                let to_upper = w.upper[i] - w.x[i];
                let to_lower = w.lower[i] - w.x[i];
                w.upper_is_bound[i] = to_upper <= tr;
                w.lower_is_bound[i] = to_lower >= -tr;
                w.step_upper[i] = to_upper.min(tr);
                w.step_lower[i] = to_lower.max(-tr);
            }
            qp.set_step_box(&w.step_lower, &w.step_upper);

            let m0 = w.current.l1_violation();
            let phase = self.qp_phase(
                qp,
                w,
                &mut record,
                &mut penalty,
                m0,
                radius,
                violation,
                remaining,
                stats,
            );
            record.penalty = penalty;
            let merit = w.current.objective + penalty * m0;
            record.merit = merit;
            let (predicted, inexact) = match phase {
                QpPhase::Stop(status) => {
                    result.history.push(record);
                    break 'outer status;
                }
                QpPhase::Step { predicted, inexact } => (predicted, inexact),
            };

            // KKT test at x_k with the new QP multipliers.
            let kkt_new = kkt_residual(
                &w.current,
                &w.x,
                &w.lower,
                &w.upper,
                &w.candidate,
                &mut w.residual,
            );
            if !inexact && kkt_new < kkt {
                kkt = kkt_new;
                w.multipliers.copy_from(&w.candidate);
                have_multipliers = true;
            }
            record.kkt_residual = kkt;
            let step_norm = scaled_norm(&w.step, &w.scale);
            record.step_norm = step_norm;
            record.predicted_decrease = predicted;
            if feasible && kkt <= s.tol_kkt {
                result.history.push(record);
                break SqpStatus::Converged;
            }
            if !inexact && step_norm <= s.tol_step && step_norm < 0.5 * radius && feasible {
                result.history.push(record);
                break if kkt <= s.acceptable_kkt {
                    SqpStatus::AcceptableLevel
                } else {
                    SqpStatus::NoProgress
                };
            }
            let tiny = 1e-14 * (1.0 + merit.abs());
            if predicted <= tiny {
                if inexact {
                    // An unfinished QP gave no descent step: try a smaller region.
                    radius = 0.25 * radius.min(step_norm.max(s.trust_radius_min));
                    result.history.push(record);
                    if radius < s.trust_radius_min {
                        break SqpStatus::NoProgress;
                    }
                    continue;
                }
                result.history.push(record);
                break SqpStatus::NoProgress;
            }

            // Trial point.
            for i in 0..n {
                w.x_trial[i] = (w.x[i] + w.step[i]).clamp(w.lower[i], w.upper[i]);
            }
            let mut ok = eval_point(nlp, &w.x_trial, EvalLevel::Values, &mut w.trial, stats);
            if !w.trial.has_dims(dims) {
                result.history.push(record);
                break SqpStatus::InvalidProblem;
            }
            let mut ratio = f64::NAN;
            if ok {
                let actual = merit - (w.trial.objective + penalty * w.trial.l1_violation());
                record.actual_decrease = actual;
                ratio = actual / predicted;
            } else {
                record.evaluation_failed = true;
            }
            let mut accepted = ok && ratio >= s.accept_ratio;

            // Second-order correction: the same QP with the constraint constants
            // c(x_k + d) − J d, i.e. linearised at x_k but shifted to the curvature seen at
            // the trial point (Fletcher; N&W §18.5).
            if !accepted && ok && s.second_order_correction && me + mi > 0 {
                for i in 0..me {
                    w.corrected_eq[i] = w.trial.c_eq[i];
                }
                for i in 0..mi {
                    w.corrected_ineq[i] = w.trial.c_ineq[i];
                }
                subtract_jd(&w.current.jac_eq, me, n, &w.step, &mut w.corrected_eq);
                subtract_jd(&w.current.jac_ineq, mi, n, &w.step, &mut w.corrected_ineq);
                qp.set_constraint_values(&w.corrected_eq, &w.corrected_ineq);
                let info = qp.solve_within(remaining);
                account(&mut record, stats, info);
                if info.status.is_solved() {
                    let d = qp.step();
                    for i in 0..n {
                        let di = d[i].clamp(w.step_lower[i], w.step_upper[i]);
                        w.x_trial[i] = (w.x[i] + di).clamp(w.lower[i], w.upper[i]);
                    }
                    let ok_soc =
                        eval_point(nlp, &w.x_trial, EvalLevel::Values, &mut w.trial, stats);
                    if ok_soc {
                        let actual = merit - (w.trial.objective + penalty * w.trial.l1_violation());
                        let ratio_soc = actual / predicted;
                        if ratio_soc >= s.accept_ratio {
                            accepted = true;
                            ratio = ratio_soc;
                            record.actual_decrease = actual;
                            record.second_order_correction = true;
                            copy_qp_multipliers(qp, w);
                        }
                    } else {
                        record.evaluation_failed = true;
                    }
                }
            }
            record.ratio = ratio;

            if accepted {
                ok = eval_point(
                    nlp,
                    &w.x_trial,
                    EvalLevel::ValuesAndDerivatives,
                    &mut w.trial,
                    stats,
                );
                if !w.trial.has_dims(dims) {
                    result.history.push(record);
                    break SqpStatus::InvalidProblem;
                }
                if !ok {
                    accepted = false;
                    record.evaluation_failed = true;
                }
            }
            let last_rejection_was_evaluation = record.evaluation_failed && !accepted;
            record.accepted = accepted;

            if accepted && s.tol_objective_stall > 0.0 {
                let was_feasible = violation <= s.tol_constraint;
                let now_feasible = w.trial.constraint_violation() <= s.tol_constraint;
                let decrease = w.current.objective - w.trial.objective;
                if was_feasible
                    && now_feasible
                    && decrease.abs() <= s.tol_objective_stall * (1.0 + w.current.objective.abs())
                {
                    stalled_run += 1;
                } else {
                    stalled_run = 0;
                }
            }
            if accepted {
                std::mem::swap(&mut w.current, &mut w.trial);
                std::mem::swap(&mut w.x, &mut w.x_trial);
                w.multipliers.copy_from(&w.candidate);
                have_multipliers = true;
                if ratio >= 0.75 && step_norm >= 0.8 * radius {
                    radius = (2.0 * radius).min(s.trust_radius_max);
                } else if ratio < 0.25 {
                    radius = 0.5 * radius.min(step_norm);
                }
            } else {
                radius = 0.25 * radius.min(step_norm);
            }
            result.history.push(record);

            if accepted {
                let v = w.current.constraint_violation();
                let kkt_here = kkt_residual(
                    &w.current,
                    &w.x,
                    &w.lower,
                    &w.upper,
                    &w.multipliers,
                    &mut w.residual,
                );
                if v <= s.tol_constraint && kkt_here <= s.acceptable_kkt {
                    acceptable_run += 1;
                } else {
                    acceptable_run = 0;
                }
            }
            if radius < s.trust_radius_min {
                break if last_rejection_was_evaluation {
                    SqpStatus::EvaluationFailed
                } else {
                    SqpStatus::NoProgress
                };
            }
        };

        // Final classification and statistics.
        let violation = w
            .current
            .constraint_violation()
            .max(bound_violation(&w.x, &w.lower, &w.upper));
        if have_multipliers {
            kkt = kkt.min(kkt_residual(
                &w.current,
                &w.x,
                &w.lower,
                &w.upper,
                &w.multipliers,
                &mut w.residual,
            ));
        }
        let feasible = violation <= s.tol_constraint;
        stats.status = match status {
            SqpStatus::Infeasible
            | SqpStatus::QpFailed(_)
            | SqpStatus::InvalidProblem
            | SqpStatus::Converged => status,
            _ if feasible && kkt <= s.tol_kkt => SqpStatus::Converged,
            _ if feasible && kkt <= s.acceptable_kkt => SqpStatus::AcceptableLevel,
            other => other,
        };
        stats.iterations = result.history.len();
        stats.objective = w.current.objective;
        stats.constraint_violation = violation;
        stats.kkt_residual = kkt;
        stats.penalty = penalty;
        stats.merit = w.current.objective + penalty * w.current.l1_violation();
        stats.trust_radius = radius;
        result.x.copy_from_slice(&w.x);
        result.multipliers.copy_from(&w.multipliers);
    }

    /// Solve the QP at x_k with the steering penalty update of N&W Algorithm 18.5 and
    /// return the step (in `w.step`, multipliers in `w.candidate`) and predicted decrease.
    #[allow(clippy::too_many_arguments)]
    fn qp_phase(
        &self,
        qp: &mut ElasticQp,
        w: &mut Workspace,
        record: &mut SqpIteration,
        penalty: &mut f64,
        m0: f64,
        radius: f64,
        violation: f64,
        remaining: Option<Duration>,
        stats: &mut SqpStats,
    ) -> QpPhase {
        let s = &self.settings;
        let n = w.dims.variables;
        let has_constraints = w.dims.equalities + w.dims.inequalities > 0;
        let zero = 0.1 * s.tol_constraint + 1e-6 * m0;

        let mut inexact = match penalty_solve(qp, w, record, *penalty, remaining, stats) {
            Ok(inexact) => inexact,
            Err(status) => return QpPhase::Stop(status),
        };
        let mut m_step = linearized_infeasibility(&w.current, n, &w.step);

        // A step that already removes the fraction ε₁ of the current linearised
        // infeasibility meets the fraction rule's steering test for any best achievable
        // m ≥ 0; if its decrease is also above the local-infeasibility threshold, the best
        // step's (at least as large) is too. Then the feasibility QP cannot change the
        // outcome, and it is skipped (not under the exact rule, which tests m(d) ≤ zero).
        let first_decrease = m0 - m_step;
        let steering_met = !s.exact_feasibility_steering
            && first_decrease >= s.steering_fraction * m0
            && first_decrease > s.tol_infeasibility * radius.min(1.0) * m0.max(1.0);
        if has_constraints && m_step > zero && !steering_met {
            // The best linearised feasibility achievable in the trust region.
            let info = qp.solve_feasibility_within(remaining);
            account(record, stats, info);
            if info.status.is_solved() {
                // The residual buffer holds the clamped feasibility step.
                let d = qp.step();
                for i in 0..n {
                    w.residual[i] = d[i].clamp(w.step_lower[i], w.step_upper[i]);
                }
                let best = linearized_infeasibility(&w.current, n, &w.residual);
                let reduction = m0 - best;
                if violation > s.tol_constraint
                    && reduction <= s.tol_infeasibility * radius.min(1.0) * m0.max(1.0)
                {
                    return QpPhase::Stop(SqpStatus::Infeasible);
                }
                let good = |m: f64| {
                    if best <= zero && s.exact_feasibility_steering {
                        m <= zero
                    } else {
                        m0 - m >= s.steering_fraction * (m0 - best)
                    }
                };
                let mut solves = 1;
                while !good(m_step) && *penalty < s.penalty_max && solves < s.max_steering_solves {
                    *penalty = (*penalty * s.penalty_increase).min(s.penalty_max);
                    solves += 1;
                    inexact = match penalty_solve(qp, w, record, *penalty, remaining, stats) {
                        Ok(inexact) => inexact,
                        Err(status) => return QpPhase::Stop(status),
                    };
                    m_step = linearized_infeasibility(&w.current, n, &w.step);
                }
            }
        }

        // Make the predicted merit decrease a fair share of the infeasibility decrease:
        // q_ν(0) − q_ν(d) ≥ ε₂ ν (m(0) − m(d)) (N&W Algorithm 18.5, last step).
        let quad = dot(&w.current.gradient, &w.step)
            + 0.5
                * (quadratic_form(&w.current.hessian, n, &w.step)
                    + w.qp_shift * dot(&w.step, &w.step));
        let decrease = m0 - m_step;
        if decrease > 0.0 && quad > (1.0 - s.merit_fraction) * *penalty * decrease {
            *penalty = (quad / ((1.0 - s.merit_fraction) * decrease)).min(s.penalty_max);
        }
        QpPhase::Step {
            predicted: -quad + *penalty * decrease,
            inexact,
        }
    }
}

/// One penalty QP solve (with one rebuild-and-retry on failure); copies the step and
/// multipliers into the workspace. Ok(inexact) or Err(status to stop with).
fn penalty_solve(
    qp: &mut ElasticQp,
    w: &mut Workspace,
    record: &mut SqpIteration,
    penalty: f64,
    remaining: Option<Duration>,
    stats: &mut SqpStats,
) -> Result<bool, SqpStatus> {
    qp.set_penalty(penalty);
    let mut info = qp.solve_within(remaining);
    account(record, stats, info);
    if !(info.status.is_solved() || info.status.is_inexact()) {
        qp.invalidate();
        info = qp.solve_within(remaining);
        account(record, stats, info);
    }
    if !(info.status.is_solved() || info.status.is_inexact()) {
        return Err(SqpStatus::QpFailed(info.status));
    }
    let n = w.dims.variables;
    let d = qp.step();
    for i in 0..n {
        w.step[i] = d[i].clamp(w.step_lower[i], w.step_upper[i]);
    }
    copy_qp_multipliers(qp, w);
    Ok(!info.status.is_solved())
}

/// Evaluate `nlp` at `x`, timing and counting it; false on `Err`, wrong buffer sizes or
/// non-finite results.
fn eval_point<N: Nlp + ?Sized>(
    nlp: &mut N,
    x: &[f64],
    level: EvalLevel,
    out: &mut NlpEval,
    stats: &mut SqpStats,
) -> bool {
    let dims = nlp.dims();
    let t = Instant::now();
    let ok = nlp.evaluate(x, level, out).is_ok() && out.has_dims(dims) && out.is_finite(level);
    stats.eval_time += t.elapsed();
    stats.evaluations += 1;
    ok
}

/// y −= J d.
fn subtract_jd(j: &[f64], rows: usize, n: usize, d: &[f64], y: &mut [f64]) {
    for v in y.iter_mut() {
        *v = -*v;
    }
    gemv_add(j, rows, n, d, y);
    for v in y.iter_mut() {
        *v = -*v;
    }
}

/// Candidate multipliers from the last QP solve: λ, μ from the constraint rows, bound
/// multipliers from the box rows that are variable bounds (not trust-region limits).
fn copy_qp_multipliers(qp: &ElasticQp, w: &mut Workspace) {
    w.candidate.eq.copy_from_slice(qp.eq_multipliers());
    for (m, v) in w.candidate.ineq.iter_mut().zip(qp.ineq_multipliers()) {
        *m = v.max(0.0);
    }
    let up = qp.upper_box_multipliers();
    let lo = qp.lower_box_multipliers();
    for i in 0..w.dims.variables {
        w.candidate.upper[i] = if w.upper_is_bound[i] {
            up[i].max(0.0)
        } else {
            0.0
        };
        w.candidate.lower[i] = if w.lower_is_bound[i] {
            lo[i].max(0.0)
        } else {
            0.0
        };
    }
}

fn account(record: &mut SqpIteration, stats: &mut SqpStats, info: QpSolveInfo) {
    record.qp_solves += 1;
    record.qp_iterations += info.iterations;
    record.qp_status = info.status;
    record.qp_time += info.time;
    stats.qp_solves += 1;
    stats.qp_iterations += info.iterations as usize;
    stats.qp_time += info.time;
}
