//! The elastic QP subproblem of the SQP method and its Clarabel wrapper.
//!
//! For an NLP with n variables, m_e equalities and m_i inequalities, linearised at x, the
//! subproblem in the variables z = [d (n) | s⁺ (m_e) | s⁻ (m_e) | t (m_i)] is
//!
//! ```text
//! minimise   ½ dᵀHd + gᵀd + ρ·(Σ s⁺ + Σ s⁻ + Σ t) + ½ε‖(s⁺, s⁻, t)‖²
//! subject to c_eq + J_eq d = s⁺ − s⁻               (zero cone, m_e rows)
//!            c_ineq + J_ineq d ≤ t                  (m_i rows)
//!            l ≤ d ≤ u                              (2n rows: bounds and trust region)
//!            s⁺ ≥ 0, s⁻ ≥ 0, t ≥ 0                  (2m_e + m_i rows)
//! ```
//!
//! which is always feasible (d = 0 with large enough slacks) and bounded when l, u are finite
//! (H need only be positive semidefinite). Its optimum d minimises the l1-penalty model
//! q_ρ(d) = gᵀd + ½dᵀHd + ρ(‖c_eq + J_eq d‖₁ + ‖max(c_ineq + J_ineq d, 0)‖₁) over the box
//! (Nocedal & Wright, *Numerical Optimization*, 2nd ed., eq. 18.50/18.51, the Sl1QP
//! subproblem). In Clarabel's form min ½zᵀPz + qᵀz s.t. Az + s = b, s ∈ K the rows are
//! ordered [equalities | inequalities | d ≤ u | −d ≤ −l | −s⁺ ≤ 0 | −s⁻ ≤ 0 | −t ≤ 0] with
//! K = {0}^{m_e} × ℝ₊^{rest}, and its dual y satisfies Pz + q + Aᵀy = 0, so y on the
//! equality and inequality rows are the NLP multipliers λ, μ of L = f + λᵀc_eq + μᵀc_ineq.
//!
//! The CSC pattern is dense in every block that can be nonzero (J and the upper triangle of
//! H, explicit zeros kept), so it depends only on the sizes; a Clarabel solver is built from
//! real data at the first solve (its equilibration scaling is computed once, at setup) and
//! later subproblems only overwrite the values that changed through Clarabel's
//! `update_P/q/A/b` (presolve and zero-dropping are off so that updates are allowed).
//!
//! Optional screening (`QpSettings::screen_inactive_rows`): an inequality row whose largest
//! value over the box, c_i + Σ_j max(J_ij l_j, J_ij u_j), is negative holds strictly at every
//! feasible d, so t_i = 0 and μ_i = 0 at every optimum; such rows are left out of the problem
//! Clarabel solves and read back as zeros. The solver is kept while the kept set stays the
//! same and rebuilt when it changes.

use super::ipm::{DenseIpm, ElasticData, IpmLimits, IpmOutcome};
use super::problem::NlpDims;
use super::settings::{QpMethod, QpSettings};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use std::time::{Duration, Instant};

/// Outcome of one QP solve (mirrors Clarabel's status).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum QpStatus {
    /// Solved to the requested tolerances.
    Solved,
    /// Solved to Clarabel's reduced tolerances.
    AlmostSolved,
    /// Iteration cap reached; the iterate may still be a usable step.
    MaxIterations,
    /// Time limit reached; the iterate may still be a usable step.
    TimeLimit,
    /// Clarabel stopped for lack of progress.
    InsufficientProgress,
    /// Clarabel reported (near) primal infeasibility: cannot happen for the elastic QP
    /// unless the data are numerically broken.
    PrimalInfeasible,
    /// Clarabel reported (near) dual infeasibility (unbounded QP).
    DualInfeasible,
    /// Numerical error in Clarabel.
    NumericalError,
    /// Clarabel refused the problem data (setup failed).
    SetupFailed,
    /// Not solved (no solve yet, or an unexpected status).
    Unsolved,
}

impl QpStatus {
    fn from_clarabel(s: SolverStatus) -> Self {
        match s {
            SolverStatus::Solved => Self::Solved,
            SolverStatus::AlmostSolved => Self::AlmostSolved,
            SolverStatus::MaxIterations => Self::MaxIterations,
            SolverStatus::MaxTime => Self::TimeLimit,
            SolverStatus::InsufficientProgress => Self::InsufficientProgress,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                Self::PrimalInfeasible
            }
            SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
                Self::DualInfeasible
            }
            SolverStatus::NumericalError => Self::NumericalError,
            _ => Self::Unsolved,
        }
    }

    /// Solved or almost solved: the solution is optimal to tolerance.
    pub fn is_solved(self) -> bool {
        matches!(self, Self::Solved | Self::AlmostSolved)
    }

    /// Stopped early (iterations, time, progress): the iterate is not optimal but may be a
    /// descent step; the SQP method checks its predicted decrease before using it.
    pub fn is_inexact(self) -> bool {
        matches!(
            self,
            Self::MaxIterations | Self::TimeLimit | Self::InsufficientProgress
        )
    }
}

/// Statistics of one QP solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpSolveInfo {
    /// Outcome.
    pub status: QpStatus,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Wall time of the solve, data updates included.
    pub time: Duration,
}

/// Which objective the QP carries (the feasibility variant swaps P and q).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Loaded {
    Penalty,
    Feasibility,
}

/// The elastic SQP subproblem for one [`NlpDims`], solved by Clarabel or by the dense interior
/// point of `solver::ipm` ([`QpSettings::method`]; see the module documentation for the
/// formulation and layout).
///
/// Set the data with the `set_*` methods (they only write into the full-size buffers), then
/// call [`solve`](Self::solve) or [`solve_feasibility`](Self::solve_feasibility). The step and
/// multipliers of the last solve are read with [`step`](Self::step),
/// [`eq_multipliers`](Self::eq_multipliers), [`ineq_multipliers`](Self::ineq_multipliers),
/// [`upper_box_multipliers`](Self::upper_box_multipliers) and
/// [`lower_box_multipliers`](Self::lower_box_multipliers), always in the full layout.
///
/// Screening ([`QpSettings::screen_inactive_rows`]): an inequality row with
/// c_i + Σ_j max(J_ij l_j, J_ij u_j) < 0 holds strictly for every d in the box, so its
/// elastic slack is 0 and its multiplier 0 at the optimum; Clarabel is given only the other
/// rows (the solution is the same QP's) and the dropped rows read back as t = 0, μ = 0.
/// The solver built for a set of kept rows is reused, with in-place data updates, while the
/// set stays the same; a new set builds a new one.
pub struct ElasticQp {
    dims: NlpDims,
    settings: QpSettings,
    /// Upper triangle of H (+ shift), CSC column order, n(n+1)/2 values.
    hessian_upper: Vec<f64>,
    gradient: Vec<f64>,
    penalty: f64,
    jac_eq: Vec<f64>,
    jac_ineq: Vec<f64>,
    c_eq: Vec<f64>,
    c_ineq: Vec<f64>,
    step_lower: Vec<f64>,
    step_upper: Vec<f64>,
    /// The Clarabel problem of the last solve, for its kept rows.
    reduced: Option<Reduced>,
    /// The dense interior point's workspace ([`QpMethod::DenseInteriorPoint`]) and the
    /// inequality rows its last solve kept.
    dense: Option<Box<DenseIpm>>,
    dense_kept: Vec<usize>,
    /// Which data changed since the last solve (only those are pushed into Clarabel).
    dirty: Dirty,
    builds: usize,
    /// Primal z and dual y of the last solve, in the full layout.
    z: Vec<f64>,
    y: Vec<f64>,
    last: QpSolveInfo,
}

/// Which of Clarabel's P, q, A, b need an update.
#[derive(Clone, Copy, Debug, Default)]
struct Dirty {
    p: bool,
    q: bool,
    a: bool,
    b: bool,
}

/// The problem Clarabel sees: the equalities, the kept inequality rows, the box.
struct Reduced {
    /// The objective it carries.
    loaded: Loaded,
    /// Kept inequality rows, increasing.
    kept: Vec<usize>,
    colptr_p: Vec<usize>,
    rowval_p: Vec<usize>,
    colptr_a: Vec<usize>,
    rowval_a: Vec<usize>,
    cones: Vec<SupportedConeT<f64>>,
    p_values: Vec<f64>,
    q: Vec<f64>,
    a_values: Vec<f64>,
    b: Vec<f64>,
    solver: Option<DefaultSolver<f64>>,
    time_limit: f64,
}

impl Reduced {
    /// The dense-block CSC pattern for n variables, m_e equalities and k inequality rows.
    fn new(n: usize, me: usize, kept: Vec<usize>) -> Self {
        let k = kept.len();
        let nz = n + 2 * me + k;
        let rows = me + k + 2 * n + 2 * me + k;
        let (box_up, box_lo) = (me + k, me + k + n);
        let (sp_row, sm_row, t_row) =
            (me + k + 2 * n, me + k + 2 * n + me, me + k + 2 * n + 2 * me);

        // P: upper triangle; dense n×n triangle of H, then a diagonal over the slacks.
        let mut colptr_p = Vec::with_capacity(nz + 1);
        let mut rowval_p = Vec::with_capacity(n * (n + 1) / 2 + nz - n);
        colptr_p.push(0);
        for j in 0..n {
            rowval_p.extend(0..=j);
            colptr_p.push(rowval_p.len());
        }
        for j in n..nz {
            rowval_p.push(j);
            colptr_p.push(rowval_p.len());
        }

        // A: the d columns carry J_eq, J_ineq and the two box rows; slack columns two ±1 each.
        let mut colptr_a = Vec::with_capacity(nz + 1);
        let mut rowval_a = Vec::with_capacity(n * (me + k + 2) + 2 * (nz - n));
        let mut a_values = Vec::with_capacity(rowval_a.capacity());
        colptr_a.push(0);
        for j in 0..n {
            for r in 0..me + k {
                rowval_a.push(r);
                a_values.push(0.0);
            }
            rowval_a.push(box_up + j);
            a_values.push(1.0);
            rowval_a.push(box_lo + j);
            a_values.push(-1.0);
            colptr_a.push(rowval_a.len());
        }
        for i in 0..me {
            rowval_a.extend([i, sp_row + i]);
            a_values.extend([-1.0, -1.0]);
            colptr_a.push(rowval_a.len());
        }
        for i in 0..me {
            rowval_a.extend([i, sm_row + i]);
            a_values.extend([1.0, -1.0]);
            colptr_a.push(rowval_a.len());
        }
        for i in 0..k {
            rowval_a.extend([me + i, t_row + i]);
            a_values.extend([-1.0, -1.0]);
            colptr_a.push(rowval_a.len());
        }

        let mut cones = Vec::with_capacity(2);
        if me > 0 {
            cones.push(SupportedConeT::ZeroConeT(me));
        }
        cones.push(SupportedConeT::NonnegativeConeT(rows - me));
        Self {
            loaded: Loaded::Penalty,
            kept,
            p_values: vec![0.0; rowval_p.len()],
            colptr_p,
            rowval_p,
            colptr_a,
            rowval_a,
            cones,
            q: vec![0.0; nz],
            a_values,
            b: vec![0.0; rows],
            solver: None,
            time_limit: f64::INFINITY,
        }
    }

    fn matrices(&self) -> (CscMatrix<f64>, CscMatrix<f64>) {
        let nz = self.q.len();
        let p = CscMatrix::new(
            nz,
            nz,
            self.colptr_p.clone(),
            self.rowval_p.clone(),
            self.p_values.clone(),
        );
        let a = CscMatrix::new(
            self.b.len(),
            nz,
            self.colptr_a.clone(),
            self.rowval_a.clone(),
            self.a_values.clone(),
        );
        (p, a)
    }
}

impl std::fmt::Debug for ElasticQp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ElasticQp")
            .field("dims", &self.dims)
            .field("builds", &self.builds)
            .field("last", &self.last)
            .finish_non_exhaustive()
    }
}

impl ElasticQp {
    /// Zeroed data for `dims`; box bounds start at ±1 and the penalty at 1 so that the problem
    /// is well posed even before any data is set.
    pub fn new(dims: NlpDims, settings: QpSettings) -> Self {
        let (n, me, mi) = (dims.variables, dims.equalities, dims.inequalities);
        Self {
            dims,
            settings,
            hessian_upper: vec![0.0; n * (n + 1) / 2],
            gradient: vec![0.0; n],
            penalty: 1.0,
            jac_eq: vec![0.0; me * n],
            jac_ineq: vec![0.0; mi * n],
            c_eq: vec![0.0; me],
            c_ineq: vec![0.0; mi],
            step_lower: vec![-1.0; n],
            step_upper: vec![1.0; n],
            reduced: None,
            dense: None,
            dense_kept: Vec::with_capacity(mi),
            dirty: Dirty::default(),
            builds: 0,
            z: vec![0.0; n + 2 * me + mi],
            y: vec![0.0; me + mi + 2 * n + 2 * me + mi],
            last: QpSolveInfo {
                status: QpStatus::Unsolved,
                iterations: 0,
                time: Duration::ZERO,
            },
        }
    }

    /// The NLP sizes this QP was built for.
    pub fn dims(&self) -> NlpDims {
        self.dims
    }

    /// How many times a Clarabel solver (or the dense interior point's workspace, once) was
    /// created (1 after the first solve; more after
    /// [`invalidate`](Self::invalidate), a failed data update or a new set of kept rows).
    pub fn builds(&self) -> usize {
        self.builds
    }

    /// Number of structural nonzeros of (P, A) of the last solve's problem, explicit zeros
    /// included (of the unscreened problem before the first solve).
    pub fn nnz(&self) -> (usize, usize) {
        let (n, me) = (self.dims.variables, self.dims.equalities);
        let k = self.kept_rows();
        let slacks = 2 * me + k;
        (n * (n + 1) / 2 + slacks, n * (me + k + 2) + 2 * slacks)
    }

    /// Inequality rows given to the QP solver in the last solve (all before the first).
    pub fn kept_rows(&self) -> usize {
        match (&self.reduced, &self.dense) {
            (Some(r), _) => r.kept.len(),
            (None, Some(_)) => self.dense_kept.len(),
            (None, None) => self.dims.inequalities,
        }
    }

    /// Drop the Clarabel solver; the next solve builds a new one (fresh equilibration).
    /// (The dense interior point keeps nothing between solves but its buffers.)
    pub fn invalidate(&mut self) {
        self.reduced = None;
    }

    /// Set H (n×n row-major; only symmetrised, (Hᵢⱼ + Hⱼᵢ)/2 is used) plus `shift`·I.
    pub fn set_hessian(&mut self, hessian: &[f64], shift: f64) {
        let n = self.dims.variables;
        assert_eq!(hessian.len(), n * n, "Hessian must be n×n");
        let mut k = 0;
        for j in 0..n {
            for r in 0..=j {
                let mut v = 0.5 * (hessian[r * n + j] + hessian[j * n + r]);
                if r == j {
                    v += shift;
                }
                self.hessian_upper[k] = v;
                k += 1;
            }
        }
        self.dirty.p = true;
    }

    /// Set the objective gradient g (length n).
    pub fn set_gradient(&mut self, gradient: &[f64]) {
        self.gradient.copy_from_slice(gradient);
        self.dirty.q = true;
    }

    /// Set the elastic penalty ρ > 0 on all slacks.
    pub fn set_penalty(&mut self, rho: f64) {
        self.penalty = rho;
        self.dirty.q = true;
    }

    /// Set the constraint Jacobians (row-major, m_e × n and m_i × n).
    pub fn set_jacobians(&mut self, jac_eq: &[f64], jac_ineq: &[f64]) {
        self.jac_eq.copy_from_slice(jac_eq);
        self.jac_ineq.copy_from_slice(jac_ineq);
        self.dirty.a = true;
    }

    /// Set the constraint constants c_eq, c_ineq of the linearisation.
    pub fn set_constraint_values(&mut self, c_eq: &[f64], c_ineq: &[f64]) {
        self.c_eq.copy_from_slice(c_eq);
        self.c_ineq.copy_from_slice(c_ineq);
        self.dirty.b = true;
    }

    /// Set the box l ≤ d ≤ u (finite, l ≤ u; the caller merges bounds and trust region).
    pub fn set_step_box(&mut self, lower: &[f64], upper: &[f64]) {
        self.step_lower.copy_from_slice(lower);
        self.step_upper.copy_from_slice(upper);
        self.dirty.b = true;
    }

    /// Solve the penalty QP with the current data.
    pub fn solve(&mut self) -> QpSolveInfo {
        self.solve_loaded(Loaded::Penalty, None)
    }

    /// Solve the feasibility variant (ρ → ∞): minimise the linearised l1 infeasibility
    /// alone, Σs⁺ + Σs⁻ + Σt, over the same constraints (H and g replaced by zero).
    pub fn solve_feasibility(&mut self) -> QpSolveInfo {
        self.solve_loaded(Loaded::Feasibility, None)
    }

    /// [`solve`](Self::solve) with a wall-time limit for this solve (the tighter of it and
    /// the settings' limit applies).
    pub fn solve_within(&mut self, time_limit: Option<Duration>) -> QpSolveInfo {
        self.solve_loaded(Loaded::Penalty, time_limit)
    }

    /// [`solve_feasibility`](Self::solve_feasibility) with a wall-time limit.
    pub fn solve_feasibility_within(&mut self, time_limit: Option<Duration>) -> QpSolveInfo {
        self.solve_loaded(Loaded::Feasibility, time_limit)
    }

    /// The step d of the last solve (length n).
    pub fn step(&self) -> &[f64] {
        &self.z[..self.dims.variables]
    }

    /// All QP variables [d | s⁺ | s⁻ | t] of the last solve.
    pub fn primal(&self) -> &[f64] {
        &self.z
    }

    /// Multipliers λ of the linearised equalities (length m_e).
    pub fn eq_multipliers(&self) -> &[f64] {
        &self.y[..self.dims.equalities]
    }

    /// Multipliers μ ≥ 0 of the linearised inequalities (length m_i).
    pub fn ineq_multipliers(&self) -> &[f64] {
        let me = self.dims.equalities;
        &self.y[me..me + self.dims.inequalities]
    }

    /// Multipliers ≥ 0 of the rows d ≤ u (length n).
    pub fn upper_box_multipliers(&self) -> &[f64] {
        let o = self.dims.equalities + self.dims.inequalities;
        &self.y[o..o + self.dims.variables]
    }

    /// Multipliers ≥ 0 of the rows −d ≤ −l (length n).
    pub fn lower_box_multipliers(&self) -> &[f64] {
        let o = self.dims.equalities + self.dims.inequalities + self.dims.variables;
        &self.y[o..o + self.dims.variables]
    }

    /// Statistics of the last solve.
    pub fn last_solve(&self) -> QpSolveInfo {
        self.last
    }

    fn clarabel_settings(&self, time_limit: f64) -> DefaultSettings<f64> {
        let s = &self.settings;
        DefaultSettingsBuilder::default()
            .max_iter(s.max_iterations)
            .time_limit(time_limit)
            .verbose(s.verbose)
            .tol_gap_abs(s.tol_gap_abs)
            .tol_gap_rel(s.tol_gap_rel)
            .tol_feas(s.tol_feas)
            .equilibrate_enable(s.equilibrate)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .build()
            .expect("Clarabel settings built from validated QpSettings")
    }

    /// The inequality rows that can be active for some d in the box (all of them without
    /// screening). A row is dropped only when its largest value over the box,
    /// c_i + Σ_j max(J_ij l_j, J_ij u_j), is below −10⁻⁹·(1 + |c_i|).
    fn screen(&self) -> Vec<usize> {
        let mut kept = Vec::with_capacity(self.dims.inequalities);
        self.screen_into(&mut kept);
        kept
    }

    /// [`screen`](Self::screen) into a reused buffer.
    fn screen_into(&self, kept: &mut Vec<usize>) {
        let (n, mi) = (self.dims.variables, self.dims.inequalities);
        kept.clear();
        if !self.settings.screen_inactive_rows {
            kept.extend(0..mi);
            return;
        }
        kept.extend((0..mi).filter(|&r| {
            let row = &self.jac_ineq[r * n..(r + 1) * n];
            let c = self.c_ineq[r];
            let largest = row
                .iter()
                .zip(self.step_lower.iter().zip(&self.step_upper))
                .fold(c, |acc, (a, (l, u))| acc + (a * l).max(a * u));
            largest >= -1e-9 * (1.0 + c.abs())
        }));
    }

    /// Fill the reduced problem's values from the full buffers.
    fn fill(&self, reduced: &mut Reduced, which: Loaded) {
        let (n, me) = (self.dims.variables, self.dims.equalities);
        let k = reduced.kept.len();
        let triangle = n * (n + 1) / 2;
        match which {
            Loaded::Feasibility => reduced.p_values[..triangle].fill(0.0),
            _ => reduced.p_values[..triangle].copy_from_slice(&self.hessian_upper),
        }
        reduced.p_values[triangle..].fill(self.settings.slack_regularization);
        match which {
            Loaded::Feasibility => {
                reduced.q[..n].fill(0.0);
                reduced.q[n..].fill(1.0);
            }
            _ => {
                reduced.q[..n].copy_from_slice(&self.gradient);
                reduced.q[n..].fill(self.penalty);
            }
        }
        let stride = me + k + 2;
        for j in 0..n {
            let col = &mut reduced.a_values[j * stride..j * stride + me + k];
            for i in 0..me {
                col[i] = self.jac_eq[i * n + j];
            }
            for (i, &r) in reduced.kept.iter().enumerate() {
                col[me + i] = self.jac_ineq[r * n + j];
            }
        }
        reduced.b.fill(0.0);
        for i in 0..me {
            reduced.b[i] = -self.c_eq[i];
        }
        for (i, &r) in reduced.kept.iter().enumerate() {
            reduced.b[me + i] = -self.c_ineq[r];
        }
        let up = me + k;
        for j in 0..n {
            reduced.b[up + j] = self.step_upper[j];
            reduced.b[up + n + j] = -self.step_lower[j];
        }
    }

    /// Screen the rows, load the data into Clarabel (updating in place when the kept rows
    /// are those of the last solve, else building a solver), solve, and copy the solution
    /// back into the full layout.
    fn solve_loaded(&mut self, which: Loaded, time_limit: Option<Duration>) -> QpSolveInfo {
        let start = Instant::now();
        let limit = match (self.settings.time_limit, time_limit) {
            (Some(a), Some(b)) => a.min(b).as_secs_f64(),
            (Some(a), None) | (None, Some(a)) => a.as_secs_f64(),
            (None, None) => f64::INFINITY,
        };
        if self.settings.method == QpMethod::DenseInteriorPoint {
            return self.solve_dense(which, limit, start);
        }
        let (n, me, mi) = (
            self.dims.variables,
            self.dims.equalities,
            self.dims.inequalities,
        );
        let kept = self.screen();
        let mut reduced = match self.reduced.take() {
            Some(r) if r.kept == kept => r,
            _ => Reduced::new(n, me, kept),
        };
        self.fill(&mut reduced, which);
        let mut updated = false;
        let switched = reduced.loaded != which;
        if let Some(solver) = reduced.solver.as_mut()
            && solver.is_data_update_allowed()
        {
            let d = self.dirty;
            let mut ok = true;
            if d.p || switched {
                ok &= solver.update_P(&reduced.p_values).is_ok();
            }
            if d.q || switched {
                ok &= solver.update_q(&reduced.q).is_ok();
            }
            if d.a {
                ok &= solver.update_A(&reduced.a_values).is_ok();
            }
            if d.b {
                ok &= solver.update_b(&reduced.b).is_ok();
            }
            if ok && limit != reduced.time_limit {
                let mut s = solver.settings().clone();
                s.time_limit = limit;
                ok &= solver.update_settings(s).is_ok();
            }
            updated = ok;
        }
        if !updated {
            let (p, a) = reduced.matrices();
            let settings = self.clarabel_settings(limit);
            match DefaultSolver::new(&p, &reduced.q, &a, &reduced.b, &reduced.cones, settings) {
                Ok(solver) => {
                    reduced.solver = Some(solver);
                    self.builds += 1;
                }
                Err(_) => {
                    self.last = QpSolveInfo {
                        status: QpStatus::SetupFailed,
                        iterations: 0,
                        time: start.elapsed(),
                    };
                    return self.last;
                }
            }
        }
        reduced.time_limit = limit;
        reduced.loaded = which;
        self.dirty = Dirty::default();

        let solver = reduced.solver.as_mut().expect("solver built above");
        solver.solve();
        let sol = &solver.solution;
        // Back to the full layout: a dropped row has t = 0, μ = 0, and the multiplier of its
        // t ≥ 0 row is the slack's cost (ρ, or 1 in the feasibility QP).
        let k = reduced.kept.len();
        self.z.fill(0.0);
        self.y.fill(0.0);
        let slack_cost = match which {
            Loaded::Feasibility => 1.0,
            Loaded::Penalty => self.penalty,
        };
        self.y[me + mi + 2 * n + 2 * me..].fill(slack_cost);
        self.z[..n + 2 * me].copy_from_slice(&sol.x[..n + 2 * me]);
        self.y[..me].copy_from_slice(&sol.z[..me]);
        let (full_box, reduced_box) = (me + mi, me + k);
        self.y[full_box..full_box + 2 * n + 2 * me]
            .copy_from_slice(&sol.z[reduced_box..reduced_box + 2 * n + 2 * me]);
        let (full_t, reduced_t) = (me + mi + 2 * n + 2 * me, me + k + 2 * n + 2 * me);
        for (i, &r) in reduced.kept.iter().enumerate() {
            self.z[n + 2 * me + r] = sol.x[n + 2 * me + i];
            self.y[me + r] = sol.z[me + i];
            self.y[full_t + r] = sol.z[reduced_t + i];
        }
        let mut status = QpStatus::from_clarabel(sol.status);
        let iterations = sol.iterations;
        if (status.is_solved() || status.is_inexact()) && !self.z.iter().all(|v| v.is_finite()) {
            status = QpStatus::NumericalError;
        }
        self.reduced = Some(reduced);
        self.last = QpSolveInfo {
            status,
            iterations,
            time: start.elapsed(),
        };
        self.last
    }
}

impl ElasticQp {
    /// [`QpMethod::DenseInteriorPoint`]: the same subproblem (screened rows included) by
    /// `solver::ipm`, the solution written into the full layout.
    fn solve_dense(&mut self, which: Loaded, time_limit_s: f64, start: Instant) -> QpSolveInfo {
        let (n, me, mi) = (
            self.dims.variables,
            self.dims.equalities,
            self.dims.inequalities,
        );
        let mut kept = std::mem::take(&mut self.dense_kept);
        self.screen_into(&mut kept);
        let ipm = self.dense.get_or_insert_with(|| {
            self.builds += 1;
            Box::new(DenseIpm::new(n, me, mi))
        });
        let data = ElasticData {
            hessian_upper: match which {
                Loaded::Penalty => Some(&self.hessian_upper),
                Loaded::Feasibility => None,
            },
            gradient: &self.gradient,
            slack_cost: match which {
                Loaded::Penalty => self.penalty,
                Loaded::Feasibility => 1.0,
            },
            slack_regularization: self.settings.slack_regularization,
            jac_eq: &self.jac_eq,
            c_eq: &self.c_eq,
            jac_ineq: &self.jac_ineq,
            c_ineq: &self.c_ineq,
            kept: &kept,
            lower: &self.step_lower,
            upper: &self.step_upper,
        };
        let limits = IpmLimits {
            max_iterations: self.settings.max_iterations,
            tol_feas: self.settings.tol_feas,
            tol_gap_abs: self.settings.tol_gap_abs,
            tol_gap_rel: self.settings.tol_gap_rel,
            time_limit_s,
        };
        let (outcome, iterations) = ipm.solve(&data, limits);
        ipm.write_solution(&data, &mut self.z, &mut self.y);
        let mut status = match outcome {
            IpmOutcome::Solved => QpStatus::Solved,
            IpmOutcome::AlmostSolved => QpStatus::AlmostSolved,
            IpmOutcome::MaxIterations => QpStatus::MaxIterations,
            IpmOutcome::TimeLimit => QpStatus::TimeLimit,
            IpmOutcome::InsufficientProgress => QpStatus::InsufficientProgress,
            IpmOutcome::NumericalError => QpStatus::NumericalError,
        };
        if (status.is_solved() || status.is_inexact())
            && !self.z.iter().chain(&self.y).all(|v| v.is_finite())
        {
            status = QpStatus::NumericalError;
        }
        self.dense_kept = kept;
        self.last = QpSolveInfo {
            status,
            iterations,
            time: start.elapsed(),
        };
        self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// min ½‖d‖² + gᵀd s.t. d₁ + d₂ = 1, d₁ ≤ 0.25, |dᵢ| ≤ 10, with ρ = 100.
    fn small_qp(g: [f64; 2]) -> ElasticQp {
        small_qp_by(g, QpMethod::Clarabel)
    }

    fn small_qp_by(g: [f64; 2], method: QpMethod) -> ElasticQp {
        let settings = QpSettings {
            method,
            ..QpSettings::default()
        };
        let mut qp = ElasticQp::new(NlpDims::new(2, 1, 1), settings);
        qp.set_hessian(&[1.0, 0.0, 0.0, 1.0], 0.0);
        qp.set_gradient(&g);
        qp.set_jacobians(&[1.0, 1.0], &[1.0, 0.0]);
        qp.set_constraint_values(&[-1.0], &[-0.25]);
        qp.set_step_box(&[-10.0, -10.0], &[10.0, 10.0]);
        qp.set_penalty(100.0);
        qp
    }

    fn close(a: f64, b: f64) {
        assert!((a - b).abs() < 1e-7, "{a} vs {b}");
    }

    #[test]
    fn matches_hand_solution() {
        // g = (−2, −1): without d₁ ≤ 0.25 the optimum is (1, 0); with it d = (0.25, 0.75),
        // λ = 0.25 from d₂ − 1 + λ = 0 and μ = 1.5 from d₁ − 2 + λ + μ = 0.
        for method in [QpMethod::Clarabel, QpMethod::DenseInteriorPoint] {
            let mut qp = small_qp_by([-2.0, -1.0], method);
            let info = qp.solve();
            assert_eq!(info.status, QpStatus::Solved, "{method:?}");
            close(qp.step()[0], 0.25);
            close(qp.step()[1], 0.75);
            close(qp.eq_multipliers()[0], 0.25);
            close(qp.ineq_multipliers()[0], 1.5);
            // Elastic slacks are zero, box multipliers zero.
            assert!(qp.primal()[2..].iter().all(|s| s.abs() < 1e-7));
            assert!(qp.upper_box_multipliers().iter().all(|z| z.abs() < 1e-7));
            assert_eq!(qp.builds(), 1);
        }
    }

    /// A deterministic pseudo-random sequence in [−1, 1) (a 64-bit LCG, Knuth's MMIX
    /// constants), so that the comparison below needs no dependency.
    struct Lcg(u64);

    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
    }

    /// One random elastic QP of the MPC's shape (scaled down), set into `qp`: a positive
    /// definite H of condition ~10³, two equalities, rows of which some are violated at
    /// d = 0 and some cannot be met inside the box (so the elastic slacks are used), a
    /// trust-region box with some variables at a bound (l = 0 or u = 0).
    fn random_qp(qp: &mut ElasticQp, rng: &mut Lcg, penalty: f64, fixed_half_width: Option<f64>) {
        let NlpDims {
            variables: n,
            equalities: me,
            inequalities: mi,
        } = qp.dims();
        let factor: Vec<f64> = (0..n * n).map(|_| rng.next()).collect();
        let mut h = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                h[i * n + j] = (0..n).map(|k| factor[i * n + k] * factor[j * n + k]).sum();
            }
            h[i * n + i] += 1e-2 + (i as f64) / n as f64;
        }
        let g: Vec<f64> = (0..n).map(|_| 10.0 * rng.next()).collect();
        let jac_eq: Vec<f64> = (0..me * n).map(|_| rng.next()).collect();
        let jac_ineq: Vec<f64> = (0..mi * n).map(|_| rng.next()).collect();
        let c_eq: Vec<f64> = (0..me).map(|_| 0.5 * rng.next()).collect();
        let c_ineq: Vec<f64> = (0..mi)
            .map(|i| {
                if i % 7 == 0 {
                    3.0 + rng.next()
                } else {
                    0.5 * rng.next()
                }
            })
            .collect();
        // Variables 1, 6, … end at 0 above, 3, 8, … at 0 below; variable 10's box is
        // 0.05 ± `fixed_half_width` when given.
        let mut upper: Vec<f64> = (0..n)
            .map(|j| {
                if j % 5 == 1 {
                    0.0
                } else {
                    0.3 + 0.2 * rng.next().abs()
                }
            })
            .collect();
        let mut lower: Vec<f64> = (0..n)
            .map(|j| {
                if j % 5 == 3 {
                    0.0
                } else {
                    -0.3 - 0.2 * rng.next().abs()
                }
            })
            .collect();
        if let Some(half) = fixed_half_width {
            (lower[10], upper[10]) = (0.05 - half, 0.05 + half);
        }
        qp.set_hessian(&h, 0.0);
        qp.set_gradient(&g);
        qp.set_jacobians(&jac_eq, &jac_ineq);
        qp.set_constraint_values(&c_eq, &c_ineq);
        qp.set_step_box(&lower, &upper);
        qp.set_penalty(penalty);
    }

    /// The dense interior point solves the same QPs as Clarabel: the step (unique, H
    /// positive definite), the elastic slacks and the multipliers (λ, μ, the net box
    /// multipliers, those of the slacks' bounds) agree to 1e-6 relative, in the penalty and
    /// the feasibility variant, with and without screening. Also for 270 variables, beyond the
    /// 256 columns a row's block pattern records, with the agreement taken relative to n/12
    /// (the stopping tests' norms grow with n) and without the premise that the feasibility
    /// QP has work to do.
    #[test]
    fn dense_interior_point_matches_clarabel() {
        let mut rng = Lcg(7);
        let cases = (0..12).map(|trial| (trial, NlpDims::new(12, 2, 40)));
        for (trial, dims) in cases.chain([(12, NlpDims::new(270, 2, 60))]) {
            let penalty = [1.0, 1e2, 1e4][trial % 3];
            let seed = rng.0;
            let mut solutions = Vec::new();
            for (method, screen) in [
                (QpMethod::Clarabel, false),
                (QpMethod::DenseInteriorPoint, false),
                (QpMethod::DenseInteriorPoint, true),
            ] {
                let settings = QpSettings {
                    method,
                    screen_inactive_rows: screen,
                    ..QpSettings::default()
                };
                let mut qp = ElasticQp::new(dims, settings);
                let mut local = Lcg(seed);
                random_qp(&mut qp, &mut local, penalty, None);
                let penalty_info = qp.solve();
                let penalty_solution = (qp.primal().to_vec(), qp.ineq_multipliers().to_vec());
                // λ, the net box multipliers π_u − π_l (the pair itself is not unique for a
                // fixed variable) and the multipliers of the slacks' own bounds.
                let n = dims.variables;
                let net_box = qp
                    .upper_box_multipliers()
                    .iter()
                    .zip(qp.lower_box_multipliers())
                    .map(|(u, l)| u - l);
                let slack_bounds = qp.y[dims.equalities + dims.inequalities + 2 * n..].to_vec();
                let equality: Vec<f64> = qp
                    .eq_multipliers()
                    .iter()
                    .copied()
                    .chain(net_box)
                    .chain(slack_bounds)
                    .collect();
                let feasibility_info = qp.solve_feasibility();
                assert!(penalty_info.status.is_solved(), "{trial} {method:?}");
                assert!(feasibility_info.status.is_solved(), "{trial} {method:?}");
                // The feasibility QP's step need not be unique (H = 0); its optimal value,
                // the least l1 infeasibility Σ s⁺ + s⁻ + t, is.
                let infeasibility: f64 = qp.primal()[dims.variables..].iter().sum();
                solutions.push((penalty_solution, equality, infeasibility));
                rng = local;
            }
            let ((z_ref, mu_ref), lambda_ref, feasible_ref) = &solutions[0];
            let scale = 1.0 + penalty;
            // The stopping tests are relative to norms that grow with n (H's entries are sums
            // of n products), so the agreement is too.
            let size = (dims.variables as f64 / 12.0).max(1.0);
            for ((z, mu), lambda, feasible) in &solutions[1..] {
                for (a, b) in z.iter().zip(z_ref) {
                    assert!(
                        (a - b).abs() < 1e-6 * size,
                        "trial {trial}: primal {a} vs {b}"
                    );
                }
                for (a, b) in mu.iter().zip(mu_ref).chain(lambda.iter().zip(lambda_ref)) {
                    assert!(
                        (a - b).abs() < 1e-6 * scale * size,
                        "trial {trial}: dual {a} vs {b}"
                    );
                }
                assert!(
                    (feasible - feasible_ref).abs() < 1e-6 * (1.0 + feasible_ref),
                    "trial {trial}: infeasibility {feasible} vs {feasible_ref}"
                );
                // With 12 variables the random rows 0, 7, … cannot all hold in the box (the
                // feasibility QP has work to do); 270 variables may satisfy them all.
                assert!(
                    *feasible_ref > 1.0 || dims.variables > 12,
                    "the random rows 0, 7, … cannot all hold"
                );
            }
        }
    }

    #[test]
    fn data_update_keeps_pattern_and_solver() {
        let mut qp = small_qp([-2.0, -1.0]);
        qp.solve();
        let nnz = qp.nnz();
        // n = 2, m_e = 1, m_i = 1: P has 3 (triangle) + 3 (slack diagonal) entries, A has
        // 2·(1 + 1 + 2) + 3·2 = 14.
        assert_eq!(nnz, (6, 14));
        // New gradient g = (−1, −1): d = (0.25, 0.75), λ = 0.25, μ = 0.5.
        qp.set_gradient(&[-1.0, -1.0]);
        assert_eq!(qp.solve().status, QpStatus::Solved);
        close(qp.step()[0], 0.25);
        close(qp.step()[1], 0.75);
        close(qp.eq_multipliers()[0], 0.25);
        close(qp.ineq_multipliers()[0], 0.5);
        // Zero entries stay in the pattern: a Jacobian with a zero where there was a one
        // (d₂ ≤ 0.25 instead of d₁ ≤ 0.25) is an in-place update too.
        qp.set_jacobians(&[1.0, 1.0], &[0.0, 1.0]);
        assert_eq!(qp.solve().status, QpStatus::Solved);
        close(qp.step()[0], 0.75);
        close(qp.step()[1], 0.25);
        assert_eq!(qp.nnz(), nnz);
        assert_eq!(qp.builds(), 1);
        // Invalidation rebuilds once.
        qp.invalidate();
        assert_eq!(qp.solve().status, QpStatus::Solved);
        assert_eq!(qp.builds(), 2);
    }

    #[test]
    fn elastic_slacks_absorb_an_infeasible_linearisation() {
        // d₁ ≤ −20 cannot hold inside |d₁| ≤ 10: the QP stays feasible, d = (−10, 10) (with
        // d₁ + d₂ = 0), t = 10, and the multiplier sits at the penalty.
        let mut qp = small_qp([0.0, 0.0]);
        qp.set_constraint_values(&[0.0], &[20.0]);
        assert_eq!(qp.solve().status, QpStatus::Solved);
        close(qp.step()[0], -10.0);
        close(qp.step()[1], 10.0);
        close(qp.primal()[4], 10.0);
        close(qp.ineq_multipliers()[0], 100.0);
        // The feasibility variant finds the same least-infeasible step and restores the
        // penalty objective afterwards.
        assert_eq!(qp.solve_feasibility().status, QpStatus::Solved);
        close(qp.step()[0], -10.0);
        qp.set_constraint_values(&[-1.0], &[-0.25]);
        qp.set_gradient(&[-2.0, -1.0]);
        assert_eq!(qp.solve().status, QpStatus::Solved);
        close(qp.step()[0], 0.25);
        assert_eq!(qp.builds(), 1);
    }

    /// Screening drops the rows that hold everywhere in the box and gives the same optimum
    /// (H positive definite, so the optimum is a single point) and multipliers.
    #[test]
    fn screening_keeps_the_optimum() {
        // min ½‖d‖² + gᵀd over |dᵢ| ≤ 1 with d₁ + d₂ ≤ 0.5 (active), 10 rows d₁ − d₂ ≤ 3 + i
        // (at most 2 over the box: never active) and d₂ ≤ 1 (active only at the box edge).
        let solve = |screen: bool| {
            let settings = QpSettings {
                screen_inactive_rows: screen,
                ..QpSettings::default()
            };
            let mut qp = ElasticQp::new(NlpDims::new(2, 0, 12), settings);
            let mut jac = vec![1.0, 1.0];
            let mut c = vec![-0.5];
            for i in 0..10 {
                jac.extend([1.0, -1.0]);
                c.push(-(3.0 + i as f64));
            }
            jac.extend([0.0, 1.0]);
            c.push(-1.0);
            qp.set_hessian(&[1.0, 0.0, 0.0, 1.0], 0.0);
            qp.set_gradient(&[-1.0, -2.0]);
            qp.set_jacobians(&[], &jac);
            qp.set_constraint_values(&[], &c);
            qp.set_step_box(&[-1.0, -1.0], &[1.0, 1.0]);
            qp.set_penalty(100.0);
            assert_eq!(qp.solve().status, QpStatus::Solved);
            let first = (
                qp.step().to_vec(),
                qp.ineq_multipliers().to_vec(),
                qp.kept_rows(),
            );
            assert_eq!(qp.solve_feasibility().status, QpStatus::Solved);
            first
        };
        let (d_all, mu_all, kept_all) = solve(false);
        let (d, mu, kept) = solve(true);
        assert_eq!((kept_all, kept), (12, 2));
        // Unconstrained optimum (1, 2) projected onto d₁ + d₂ ≤ 0.5: d = (−0.25, 0.75), μ = 1.25.
        close(d[0], -0.25);
        close(d[1], 0.75);
        close(mu[0], 1.25);
        for (a, b) in d.iter().zip(&d_all) {
            close(*a, *b);
        }
        for (a, b) in mu.iter().zip(&mu_all) {
            close(*a, *b);
        }
        assert!(mu[1..11].iter().all(|m| *m == 0.0));
    }

    /// A variable with a zero-width box (l = u) is fixed by the dense interior point; its
    /// solution matches Clarabel's on the box widened to ±1e-8 (a problem with an interior)
    /// to within what the width allows, the net box multiplier included.
    #[test]
    fn dense_interior_point_fixes_a_zero_width_variable() {
        let dims = NlpDims::new(12, 2, 40);
        for seed in [3, 11, 29] {
            let solve = |method, half| {
                let settings = QpSettings {
                    method,
                    ..QpSettings::default()
                };
                let mut qp = ElasticQp::new(dims, settings);
                random_qp(&mut qp, &mut Lcg(seed), 1e2, Some(half));
                assert!(qp.solve().status.is_solved(), "{method:?} {half}");
                let net = qp.upper_box_multipliers()[10] - qp.lower_box_multipliers()[10];
                (qp.primal().to_vec(), net)
            };
            let (z_ref, net_ref) = solve(QpMethod::Clarabel, 1e-8);
            let (z, net) = solve(QpMethod::DenseInteriorPoint, 0.0);
            assert_eq!(z[10], 0.05);
            for (a, b) in z.iter().zip(&z_ref) {
                assert!((a - b).abs() < 1e-6, "seed {seed}: primal {a} vs {b}");
            }
            assert!(
                (net - net_ref).abs() < 1e-4 * (1.0 + net_ref.abs()),
                "seed {seed}: net box multiplier {net} vs {net_ref}"
            );
        }
    }

    #[test]
    fn hessian_is_symmetrised_and_shifted() {
        // Upper/lower triangles 1 and 3 average to 2: H = [[4, 2], [2, 4]] + 1·I.
        let mut qp = ElasticQp::new(NlpDims::new(2, 0, 0), QpSettings::default());
        qp.set_hessian(&[4.0, 1.0, 3.0, 4.0], 1.0);
        qp.set_gradient(&[-7.0, -7.0]);
        qp.set_step_box(&[-5.0, -5.0], &[5.0, 5.0]);
        assert_eq!(qp.solve().status, QpStatus::Solved);
        // (H + I) d = 7·1 gives d = (1, 1).
        close(qp.step()[0], 1.0);
        close(qp.step()[1], 1.0);
    }
}
