//! A dense primal-dual interior point for the elastic QP, exploiting its structure.
//!
//! The elastic subproblem of [`ElasticQp`](super::ElasticQp) has n = 30–45 step variables and
//! up to a few hundred constraint rows, each with its own elastic slack. Handed to a general
//! sparse conic solver it is a KKT system of ~700 rows with dense blocks; here every slack is
//! eliminated row by row, so that each interior-point iteration factorises one dense n×n
//! matrix.
//!
//! # Formulation
//!
//! An equality row c + J d = s⁺ − s⁻ (s± ≥ 0, cost ρ(s⁺ + s⁻)) is the pair of elastic rows
//! c + J d ≤ s⁺ and −c − J d ≤ s⁻ with the same costs (at the optimum s⁺ = max(r, 0),
//! s⁻ = max(−r, 0) either way, and λ = y⁺ − y⁻). With all m elastic rows aᵢᵀd + bᵢ ≤ tᵢ:
//!
//! ```text
//! minimise   ½ dᵀHd + gᵀd + Σᵢ (ρ tᵢ + ½ε tᵢ²)
//! subject to A d + b − t + w = 0,   w ≥ 0, t ≥ 0         (multipliers y ≥ 0, z ≥ 0)
//!            d − u + v_u = 0,  l − d + v_l = 0,  v ≥ 0   (multipliers π_u, π_l ≥ 0)
//! ```
//!
//! Optimality: H d + g + Aᵀy + π_u − π_l = 0, ρ + ε t − y − z = 0, and the complementarity
//! pairs w∘y, t∘z, v_u∘π_u, v_l∘π_l driven to 0. Each Newton step eliminates Δw, Δy, Δt, Δz
//! per row and Δv, Δπ per variable, which leaves
//!
//! ```text
//! (H + Aᵀ D A + diag(π_u/v_u + π_l/v_l)) Δd = r,   D = D₁(ε + D₂)/(ε + D₁ + D₂),
//! D₁ = y/w, D₂ = z/t,
//! ```
//!
//! a positive definite n×n system (H is positive definite after the SQP's convexification;
//! the box terms are positive in any case), solved by Cholesky. The iteration is Mehrotra's
//! predictor–corrector (Nocedal & Wright, *Numerical Optimization*, 2nd ed., §16.6, Algorithm
//! 16.4, for convex QP; §14.2 for the step rules): per iteration one factorisation and two
//! directions (each a solve and one refinement step, four when M had to be regularised), a
//! common primal-dual step with fraction to the boundary 0.995. A variable whose box has no
//! width (l = u) is fixed: its Newton row is Δd_j = 0 and its box multipliers come from
//! stationarity at the end.
//!
//! The start is feasible for the linear equations: d₀ is 0 moved inside the box,
//! t₀ = max(Ad₀ + b, 0) + 1, w₀ = t₀ − (Ad₀ + b), y₀ = z₀ = (ρ + ε t₀)/2, and the box
//! multipliers take the two signs of the remaining stationarity residual plus one common
//! margin. Newton steps keep the linear residuals at rounding level, so the duality gap is
//! the complementarity sum.
//!
//! Stopping, by a test like Clarabel's (its `DefaultInfo`) with the same `tol_feas`,
//! `tol_gap_abs`, `tol_gap_rel`: the absolute or the relative gap within tolerance and both
//! residuals within `tol_feas` relative to the data and iterates — measured in max-norms
//! of this formulation's residuals and iterates (Clarabel: 2-norms of its own), the
//! relative gap over max(1, |primal objective|) (Clarabel: the smaller of the primal and
//! dual objectives). Near the end the weights D and π/v
//! span 10²⁰ and more, and the residuals of the back-substituted multipliers can stall a
//! little above 1e-9 while the gap keeps falling; once the gap is met and three iterations
//! have not halved the worst ratio to its tolerance, the solve returns its best iterate,
//! as *almost solved* if that is within Clarabel's reduced tolerances (gap 5e-5, residuals
//! 1e-4), as Clarabel would. M is factorised as it is; only when rounding makes it
//! indefinite is M + δI factorised (δ from 10⁻¹⁴·max Mᵢᵢ up), the direction then refined
//! against M.
//!
//! Nothing is allocated after [`DenseIpm::new`].

use super::dense::{
    BlockPattern, block_pattern, cholesky_in_place, dot, row_dots, weighted_gram_add,
};
use std::time::Instant;

/// How a dense interior-point solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum IpmOutcome {
    /// Residuals and gap within tolerance.
    Solved,
    /// Stopped early (any reason below) within Clarabel's reduced tolerances.
    AlmostSolved,
    /// The iteration cap was reached first.
    MaxIterations,
    /// The wall-time limit was reached first.
    TimeLimit,
    /// Steps became too short to make progress.
    InsufficientProgress,
    /// The reduced matrix was not positive definite or a value was not finite.
    NumericalError,
}

/// The data of one elastic QP, in the layout of [`ElasticQp`](super::ElasticQp).
pub(crate) struct ElasticData<'a> {
    /// Upper triangle of H in CSC column order (H(r, j), r ≤ j, at j(j+1)/2 + r); `None`
    /// for the feasibility QP (H = 0, g = 0).
    pub hessian_upper: Option<&'a [f64]>,
    /// g (length n); ignored when `hessian_upper` is `None`.
    pub gradient: &'a [f64],
    /// ρ: the cost per unit of every elastic slack.
    pub slack_cost: f64,
    /// ε ≥ 0 of ½ε‖slack‖².
    pub slack_regularization: f64,
    /// J_eq row-major (m_e × n) and c_eq.
    pub jac_eq: &'a [f64],
    pub c_eq: &'a [f64],
    /// J_ineq row-major (m_i × n) and c_ineq.
    pub jac_ineq: &'a [f64],
    pub c_ineq: &'a [f64],
    /// The inequality rows to include (the others are known inactive).
    pub kept: &'a [usize],
    /// The box l ≤ d ≤ u.
    pub lower: &'a [f64],
    pub upper: &'a [f64],
}

/// Clarabel's reduced tolerances (its defaults `reduced_tol_gap_abs/rel` 5e-5,
/// `reduced_tol_feas` 1e-4): an iterate that stops early within them is almost solved.
const REDUCED_TOL_GAP: f64 = 5e-5;
const REDUCED_TOL_FEAS: f64 = 1e-4;

/// A box narrower than this (relative to max(1, |l|, |u|)) fixes its variable.
const FIXED_WIDTH: f64 = 1e-9;

/// Relative residuals and gaps of an iterate.
#[derive(Clone, Copy, Debug)]
struct IpmError {
    primal: f64,
    dual: f64,
    gap: f64,
    gap_rel: f64,
}

impl IpmError {
    fn is_finite(&self) -> bool {
        self.primal.is_finite() && self.dual.is_finite() && self.gap.is_finite()
    }

    /// How far from the tolerances, as the largest ratio of a measure to its tolerance (the
    /// gap's being the smaller of its absolute and relative ratios): < 1 is solved.
    fn score(&self, limits: IpmLimits) -> f64 {
        let gap = (self.gap / limits.tol_gap_abs).min(self.gap_rel / limits.tol_gap_rel);
        gap.max(self.primal / limits.tol_feas)
            .max(self.dual / limits.tol_feas)
    }

    /// The gap (absolute or relative) within tolerance.
    fn gap_within(&self, limits: IpmLimits) -> bool {
        self.gap < limits.tol_gap_abs || self.gap_rel < limits.tol_gap_rel
    }

    /// Clarabel's test: (absolute gap or relative gap) and both residuals within tolerance.
    fn within(&self, tol_feas: f64, tol_gap_abs: f64, tol_gap_rel: f64) -> bool {
        (self.gap < tol_gap_abs || self.gap_rel < tol_gap_rel)
            && self.primal < tol_feas
            && self.dual < tol_feas
    }
}

/// Tolerances and caps of one solve.
#[derive(Clone, Copy, Debug)]
pub(crate) struct IpmLimits {
    pub max_iterations: u32,
    pub tol_feas: f64,
    pub tol_gap_abs: f64,
    pub tol_gap_rel: f64,
    /// Wall-time limit in seconds (infinite for none).
    pub time_limit_s: f64,
}

/// Workspace of the dense interior point for n variables and at most `max_rows` elastic rows
/// (2 m_e + m_i).
#[derive(Debug)]
pub(crate) struct DenseIpm {
    n: usize,
    max_rows: usize,
    /// Elastic rows' A (row-major, m × n) and b.
    a: Vec<f64>,
    /// The rows of A scaled by their weights D (the reduced matrix's factors).
    weighted_rows: Vec<f64>,
    /// The rows' non-zero patterns (for [`weighted_gram_add`]).
    row_patterns: Vec<BlockPattern>,
    b: Vec<f64>,
    /// H (row-major n×n, full) and g.
    h: Vec<f64>,
    g: Vec<f64>,
    /// The box l ≤ d ≤ u (a fixed variable's widened), and which variables are fixed.
    lower: Vec<f64>,
    upper: Vec<f64>,
    fixed: Vec<bool>,
    /// The reduced matrix (row-major, lower triangle) and its regularised Cholesky factor.
    reduced: Vec<f64>,
    m: Vec<f64>,
    // Iterates: the step d, per row the slack t, the row's own slack w and their
    // multipliers y, z; per variable the box slacks v and multipliers π.
    d: Vec<f64>,
    t: Vec<f64>,
    w: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    vu: Vec<f64>,
    vl: Vec<f64>,
    pu: Vec<f64>,
    pl: Vec<f64>,
    /// H d at the current iterate (set by `residuals`, used by `objective`).
    hd: Vec<f64>,
    // Residuals of stationarity in d and t, of the rows, of the two box sides.
    r_d: Vec<f64>,
    r_t: Vec<f64>,
    r_p: Vec<f64>,
    r_u: Vec<f64>,
    r_l: Vec<f64>,
    // Per-row elimination: D, γ, β/s, D₁/s.
    row_weight: Vec<f64>,
    gamma: Vec<f64>,
    beta_s: Vec<f64>,
    d1_s: Vec<f64>,
    // The Newton direction (the predictor's, then the corrector's).
    dd: Vec<f64>,
    dt: Vec<f64>,
    dw: Vec<f64>,
    dy: Vec<f64>,
    dz: Vec<f64>,
    dvu: Vec<f64>,
    dvl: Vec<f64>,
    dpu: Vec<f64>,
    dpl: Vec<f64>,
    // Complementarity right-hand sides x∘y − target (+ Δx_aff∘Δy_aff).
    c_wy: Vec<f64>,
    c_tz: Vec<f64>,
    c_u: Vec<f64>,
    c_l: Vec<f64>,
    /// Right-hand side of the reduced system and the refinement's residual.
    rhs: Vec<f64>,
    scratch: Vec<f64>,
    /// A Δd of each row.
    row_step: Vec<f64>,
    /// Elastic rows of the current problem (2 m_e + kept inequalities).
    rows: usize,
    /// δ of the last factorisation of M + δI.
    regularization: f64,
    /// The best iterate of the current solve (see `save_best`).
    best: Vec<f64>,
    has_best: bool,
}

/// Largest α ∈ (0, 1] with x + α dx ≥ 0 for every component.
fn max_step(x: &[f64], dx: &[f64], alpha: f64) -> f64 {
    x.iter()
        .zip(dx)
        .filter(|(_, d)| **d < 0.0)
        .fold(alpha, |a, (x, d)| a.min(-x / d))
}

/// Σ (x + α dx)(y + α dy).
fn shifted_products(x: &[f64], dx: &[f64], y: &[f64], dy: &[f64], alpha: f64) -> f64 {
    (0..x.len())
        .map(|i| (x[i] + alpha * dx[i]) * (y[i] + alpha * dy[i]))
        .sum()
}

/// max |vᵢ|, NaN if any entry is NaN (`f64::max` would drop it).
fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |m, x| {
        if x.is_nan() || m.is_nan() {
            f64::NAN
        } else {
            m.max(x.abs())
        }
    })
}

impl DenseIpm {
    /// Buffers for n variables, m_e equalities and m_i inequalities.
    pub(crate) fn new(n: usize, equalities: usize, inequalities: usize) -> Self {
        let rows = 2 * equalities + inequalities;
        let v = |len: usize| vec![0.0; len];
        Self {
            n,
            max_rows: rows,
            a: v(rows * n),
            weighted_rows: v(rows * n),
            row_patterns: vec![0; rows],
            b: v(rows),
            h: v(n * n),
            g: v(n),
            lower: v(n),
            upper: v(n),
            fixed: vec![false; n],
            reduced: v(n * n),
            m: v(n * n),
            d: v(n),
            t: v(rows),
            w: v(rows),
            y: v(rows),
            z: v(rows),
            vu: v(n),
            vl: v(n),
            pu: v(n),
            pl: v(n),
            hd: v(n),
            r_d: v(n),
            r_t: v(rows),
            r_p: v(rows),
            r_u: v(n),
            r_l: v(n),
            row_weight: v(rows),
            gamma: v(rows),
            beta_s: v(rows),
            d1_s: v(rows),
            dd: v(n),
            dt: v(rows),
            dw: v(rows),
            dy: v(rows),
            dz: v(rows),
            dvu: v(n),
            dvl: v(n),
            dpu: v(n),
            dpl: v(n),
            c_wy: v(rows),
            c_tz: v(rows),
            c_u: v(n),
            c_l: v(n),
            rhs: v(n),
            scratch: v(n),
            row_step: v(rows),
            rows: 0,
            regularization: 0.0,
            best: v(5 * n + 4 * rows),
            has_best: false,
        }
    }

    /// Solve; the solution is read with [`write_solution`](Self::write_solution).
    pub(crate) fn solve(&mut self, data: &ElasticData, limits: IpmLimits) -> (IpmOutcome, u32) {
        let start = Instant::now();
        let box_ok = data
            .lower
            .iter()
            .zip(data.upper)
            .all(|(l, u)| l.is_finite() && u.is_finite() && l <= u);
        if !box_ok {
            return (IpmOutcome::NumericalError, 0);
        }
        self.load(data);
        let rho = data.slack_cost;
        let eps = data.slack_regularization;
        self.initialise(rho, eps);
        let (n, m) = (self.n, self.rows);
        let pairs = (2 * m + 2 * n).max(1) as f64;
        let mut short_steps = 0;
        // The best iterate so far by `IpmError::score`, and how many iterations with the gap
        // within tolerance have passed without halving it: once the gap is met, further
        // iterations only trade rounding in the residuals (the weights D, π/v span 10²⁰ and
        // more), so the solve stops and returns the best iterate.
        let mut best_score = f64::INFINITY;
        let mut since_best = 0;
        let mut iterations = 0;
        loop {
            let error = self.error(rho, eps);
            if !error.is_finite() {
                return (
                    self.stop_at_best(IpmOutcome::NumericalError, rho, eps),
                    iterations,
                );
            }
            if error.within(limits.tol_feas, limits.tol_gap_abs, limits.tol_gap_rel) {
                return (IpmOutcome::Solved, iterations);
            }
            let score = error.score(limits);
            if score < 0.5 * best_score || !error.gap_within(limits) {
                since_best = 0;
            } else {
                since_best += 1;
            }
            if score < best_score {
                best_score = score;
                self.save_best();
            }
            let stop = if iterations >= limits.max_iterations {
                Some(IpmOutcome::MaxIterations)
            } else if start.elapsed().as_secs_f64() > limits.time_limit_s {
                Some(IpmOutcome::TimeLimit)
            } else if short_steps >= 3 || since_best >= 3 {
                Some(IpmOutcome::InsufficientProgress)
            } else if !self.factorise(eps) {
                Some(IpmOutcome::NumericalError)
            } else {
                None
            };
            if let Some(outcome) = stop {
                return (self.stop_at_best(outcome, rho, eps), iterations);
            }
            iterations += 1;
            let mu = error.gap / pairs;

            // Predictor (affine scaling): complementarity targets 0.
            self.set_complementarity_targets(0.0, false);
            self.direction(eps);
            let alpha_aff = self.step_length(1.0);
            let mu_aff = self.complementarity_after(alpha_aff) / pairs;
            let sigma = (mu_aff / mu).clamp(0.0, 1.0).powi(3);

            // Corrector: centring σμ and the second-order term Δ_aff∘Δ_aff.
            self.set_complementarity_targets(sigma * mu, true);
            self.direction(eps);
            let alpha = (0.995 * self.step_length(1.0 / 0.995)).min(1.0);
            if alpha < 1e-8 {
                short_steps += 1;
            } else {
                short_steps = 0;
            }
            self.take_step(alpha);
        }
    }

    /// Return to the best iterate and classify it: within Clarabel's reduced tolerances it
    /// counts as almost solved (as Clarabel's iterate would), otherwise `outcome`.
    fn stop_at_best(&mut self, outcome: IpmOutcome, rho: f64, eps: f64) -> IpmOutcome {
        if self.has_best {
            self.restore_best();
        }
        let error = self.error(rho, eps);
        if error.is_finite() && error.within(REDUCED_TOL_FEAS, REDUCED_TOL_GAP, REDUCED_TOL_GAP) {
            IpmOutcome::AlmostSolved
        } else {
            outcome
        }
    }

    /// The iterate's vectors in one buffer, in a fixed order.
    fn save_best(&mut self) {
        let m = self.rows;
        let mut offset = 0;
        for part in [
            &self.d[..],
            &self.vu,
            &self.vl,
            &self.pu,
            &self.pl,
            &self.t[..m],
            &self.w[..m],
            &self.y[..m],
            &self.z[..m],
        ] {
            self.best[offset..offset + part.len()].copy_from_slice(part);
            offset += part.len();
        }
        self.has_best = true;
    }

    fn restore_best(&mut self) {
        let m = self.rows;
        let mut offset = 0;
        for part in [
            &mut self.d[..],
            &mut self.vu,
            &mut self.vl,
            &mut self.pu,
            &mut self.pl,
            &mut self.t[..m],
            &mut self.w[..m],
            &mut self.y[..m],
            &mut self.z[..m],
        ] {
            part.copy_from_slice(&self.best[offset..offset + part.len()]);
            offset += part.len();
        }
    }

    /// Relative residuals and gap of the current iterate, after Clarabel's measures (its
    /// `DefaultInfo`) in max-norms of this formulation: primal ‖r_p, r_u, r_l‖ /
    /// max(1, ‖b, l, u‖ + ‖d, t, w, v‖), dual ‖r_d, r_t‖ / max(1, ‖g‖ + ρ + ‖d, t, w, v‖ +
    /// ‖y, z, π‖), gap Σ complementarity, relative to max(1, |primal objective|).
    fn error(&mut self, rho: f64, eps: f64) -> IpmError {
        self.residuals(rho, eps);
        let m = self.rows;
        let primal = inf_norm(&self.r_p[..m])
            .max(inf_norm(&self.r_u))
            .max(inf_norm(&self.r_l));
        let dual = inf_norm(&self.r_d).max(inf_norm(&self.r_t[..m]));
        let data_b = inf_norm(&self.b[..m])
            .max(inf_norm(&self.lower))
            .max(inf_norm(&self.upper));
        let primal_x = inf_norm(&self.d)
            .max(inf_norm(&self.t[..m]))
            .max(inf_norm(&self.w[..m]))
            .max(inf_norm(&self.vu))
            .max(inf_norm(&self.vl));
        let dual_z = inf_norm(&self.y[..m])
            .max(inf_norm(&self.z[..m]))
            .max(inf_norm(&self.pu))
            .max(inf_norm(&self.pl));
        let gap = self.complementarity();
        IpmError {
            primal: primal / (data_b + primal_x).max(1.0),
            dual: dual / (inf_norm(&self.g) + rho + primal_x + dual_z).max(1.0),
            gap,
            gap_rel: gap / self.objective(rho, eps).abs().max(1.0),
        }
    }

    /// The solution in [`ElasticQp`](super::ElasticQp)'s full layout: the primal
    /// z = [d | s⁺ | s⁻ | t] (m_i entries of t) and the dual y = [λ | μ | π_u | π_l | the
    /// multipliers of s⁺ ≥ 0, s⁻ ≥ 0, t ≥ 0]. A row left out (`kept`) reads t = 0, μ = 0
    /// and the slack's cost as the multiplier of its t ≥ 0.
    pub(crate) fn write_solution(&self, data: &ElasticData, z: &mut [f64], y: &mut [f64]) {
        let n = self.n;
        let me = data.c_eq.len();
        let mi = data.c_ineq.len();
        z.fill(0.0);
        y.fill(0.0);
        z[..n].copy_from_slice(&self.d);
        let t_dual = me + mi + 2 * n + 2 * me;
        y[t_dual..t_dual + mi].fill(data.slack_cost);
        for i in 0..me {
            z[n + i] = self.t[i];
            z[n + me + i] = self.t[me + i];
            y[i] = self.y[i] - self.y[me + i];
            // The multipliers of s⁺ ≥ 0 and s⁻ ≥ 0 in the unsplit form: ρ + εs⁺ − λ and
            // ρ + εs⁻ + λ, i.e. z⁺ + y⁻ and z⁻ + y⁺.
            y[me + mi + 2 * n + i] = self.z[i] + self.y[me + i];
            y[me + mi + 2 * n + me + i] = self.z[me + i] + self.y[i];
        }
        for (k, &r) in data.kept.iter().enumerate() {
            let row = 2 * me + k;
            z[n + 2 * me + r] = self.t[row];
            y[me + r] = self.y[row];
            y[t_dual + r] = self.z[row];
        }
        y[me + mi..me + mi + n].copy_from_slice(&self.pu);
        y[me + mi + n..me + mi + 2 * n].copy_from_slice(&self.pl);
        // A fixed variable's box multipliers: π_u − π_l = −(H d + g + Aᵀy)_j, each ≥ 0.
        for j in (0..n).filter(|&j| self.fixed[j]) {
            let mut q = self.g[j] + dot(&self.h[j * n..(j + 1) * n], &self.d);
            for i in 0..self.rows {
                q += self.a[i * n + j] * self.y[i];
            }
            y[me + mi + j] = (-q).max(0.0);
            y[me + mi + n + j] = q.max(0.0);
        }
    }

    /// Copy the data into the workspace: the elastic rows [J_eq; −J_eq; J_ineq(kept)].
    fn load(&mut self, data: &ElasticData) {
        let n = self.n;
        let me = data.c_eq.len();
        let rows = 2 * me + data.kept.len();
        assert!(
            rows <= self.max_rows,
            "more elastic rows than the workspace holds"
        );
        self.rows = rows;
        self.has_best = false;
        for i in 0..me {
            let src = &data.jac_eq[i * n..(i + 1) * n];
            self.a[i * n..(i + 1) * n].copy_from_slice(src);
            for (dst, s) in self.a[(me + i) * n..(me + i + 1) * n].iter_mut().zip(src) {
                *dst = -s;
            }
            self.b[i] = data.c_eq[i];
            self.b[me + i] = -data.c_eq[i];
        }
        for (k, &r) in data.kept.iter().enumerate() {
            let row = 2 * me + k;
            self.a[row * n..(row + 1) * n].copy_from_slice(&data.jac_ineq[r * n..(r + 1) * n]);
            self.b[row] = data.c_ineq[r];
        }
        for (pattern, row) in self.row_patterns[..rows]
            .iter_mut()
            .zip(self.a.chunks_exact(n))
        {
            *pattern = block_pattern(row);
        }
        match data.hessian_upper {
            Some(upper) => {
                for j in 0..n {
                    for r in 0..=j {
                        let v = upper[j * (j + 1) / 2 + r];
                        self.h[r * n + j] = v;
                        self.h[j * n + r] = v;
                    }
                }
                self.g.copy_from_slice(data.gradient);
            }
            None => {
                self.h.fill(0.0);
                self.g.fill(0.0);
            }
        }
        for j in 0..n {
            let (mut l, mut u) = (data.lower[j], data.upper[j]);
            // A variable whose box has (nearly) no width is fixed at its middle: the box is
            // widened by 1 on both sides (so its pair stays inactive, π → 0) and its
            // Newton row is Δd_j = 0; its box multipliers are recovered at the end
            // (`write_solution`). Without this, v → 0 with π ~ μ/v would grow without
            // bound and π_u − π_l lose all precision.
            self.fixed[j] = u - l <= FIXED_WIDTH * l.abs().max(u.abs()).max(1.0);
            if self.fixed[j] {
                let middle = 0.5 * (l + u);
                (l, u) = (middle - 1.0, middle + 1.0);
                self.d[j] = middle;
            } else {
                // d₀: 0 moved a tenth of the box width inside it.
                let margin = 0.1 * (u - l);
                self.d[j] = 0.0_f64.max(l + margin).min(u - margin);
            }
            self.vu[j] = u - self.d[j];
            self.vl[j] = self.d[j] - l;
            self.upper[j] = u;
            self.lower[j] = l;
        }
    }

    /// The feasible start described in the module documentation.
    fn initialise(&mut self, rho: f64, eps: f64) {
        let (n, m) = (self.n, self.rows);
        // (The box slacks are positive: `load` fixed every variable without box width.)
        for i in 0..m {
            let r = dot(&self.a[i * n..(i + 1) * n], &self.d) + self.b[i];
            self.t[i] = r.max(0.0) + 1.0;
            self.w[i] = self.t[i] - r;
            self.y[i] = 0.5 * (rho + eps * self.t[i]);
            self.z[i] = self.y[i];
        }
        // Stationarity residual without the box multipliers; they take its two signs.
        let row_mu = if m > 0 {
            (0..m)
                .map(|i| self.w[i] * self.y[i] + self.t[i] * self.z[i])
                .sum::<f64>()
                / (2 * m) as f64
        } else {
            1.0
        };
        row_dots(&self.h, n, &self.d, &mut self.hd);
        for j in 0..n {
            let mut q = self.g[j] + self.hd[j];
            for i in 0..m {
                q += self.a[i * n + j] * self.y[i];
            }
            // The same margin on both sides keeps π_u − π_l = −q exactly.
            let margin = row_mu / self.vu[j].min(self.vl[j]);
            self.pu[j] = (-q).max(0.0) + margin;
            self.pl[j] = q.max(0.0) + margin;
        }
    }

    /// r_d, r_t, r_p, r_u, r_l at the current iterate.
    fn residuals(&mut self, rho: f64, eps: f64) {
        let (n, m) = (self.n, self.rows);
        row_dots(&self.h, n, &self.d, &mut self.hd);
        for j in 0..n {
            self.r_d[j] = self.g[j] + self.hd[j] + self.pu[j] - self.pl[j];
        }
        row_dots(&self.a, n, &self.d, &mut self.r_p[..m]);
        for i in 0..m {
            let row = &self.a[i * n..(i + 1) * n];
            let yi = self.y[i];
            for (r, a) in self.r_d.iter_mut().zip(row) {
                *r += a * yi;
            }
            self.r_t[i] = rho + eps * self.t[i] - self.y[i] - self.z[i];
            self.r_p[i] = self.r_p[i] + self.b[i] - self.t[i] + self.w[i];
        }
        for j in 0..n {
            self.r_u[j] = self.d[j] - self.upper[j] + self.vu[j];
            self.r_l[j] = self.lower[j] - self.d[j] + self.vl[j];
            if self.fixed[j] {
                // Stationarity in a fixed variable is met by its box multipliers, set at
                // the end.
                self.r_d[j] = 0.0;
            }
        }
    }

    fn complementarity(&self) -> f64 {
        let m = self.rows;
        dot(&self.w[..m], &self.y[..m])
            + dot(&self.t[..m], &self.z[..m])
            + dot(&self.vu, &self.pu)
            + dot(&self.vl, &self.pl)
    }

    /// ½dᵀHd + gᵀd + Σ(ρt + ½εt²) at the current iterate (after `residuals`, whose H d it
    /// reuses).
    fn objective(&self, rho: f64, eps: f64) -> f64 {
        let quad: f64 = self.d.iter().zip(&self.hd).map(|(d, hd)| d * hd).sum();
        let slack: f64 = self.t[..self.rows]
            .iter()
            .map(|t| rho * t + 0.5 * eps * t * t)
            .sum();
        0.5 * quad + dot(&self.g, &self.d) + slack
    }

    /// M = H + Aᵀ D A + diag(π_u/v_u + π_l/v_l) (lower triangle), and the Cholesky factor of
    /// M + δI, δ = 0, else 10⁻¹⁴·max(1, max Mᵢᵢ) raised ×100 (to 10⁻⁴·max Mᵢᵢ) until it
    /// factorises:
    /// as the iterates converge the weights D, π/v spread over many orders of magnitude and M
    /// can lose definiteness to rounding. The direction is refined against M itself.
    fn factorise(&mut self, eps: f64) -> bool {
        let (n, m) = (self.n, self.rows);
        let reduced = &mut self.reduced;
        for i in 0..n {
            reduced[i * n..i * n + i + 1].copy_from_slice(&self.h[i * n..i * n + i + 1]);
            reduced[i * n + i] += self.pu[i] / self.vu[i] + self.pl[i] / self.vl[i];
        }
        for k in 0..m {
            let d1 = self.y[k] / self.w[k];
            let d2 = self.z[k] / self.t[k];
            let s = eps + d1 + d2;
            let weight = d1 * (eps + d2) / s;
            self.row_weight[k] = weight;
            let row = &self.a[k * n..(k + 1) * n];
            for (scaled, a) in self.weighted_rows[k * n..(k + 1) * n].iter_mut().zip(row) {
                *scaled = weight * a;
            }
        }
        weighted_gram_add(
            reduced,
            n,
            &self.a,
            &self.weighted_rows,
            &self.row_patterns[..m],
        );
        // A fixed variable's row and column: Δd_j = 0.
        for j in (0..n).filter(|&j| self.fixed[j]) {
            reduced[j * n..j * n + j].fill(0.0);
            for i in j + 1..n {
                reduced[i * n + j] = 0.0;
            }
            reduced[j * n + j] = 1.0;
        }
        let largest = (0..n).fold(1.0_f64, |a, i| a.max(reduced[i * n + i]));
        if !largest.is_finite() {
            return false;
        }
        let mut delta = 0.0;
        loop {
            self.m.copy_from_slice(&self.reduced);
            for i in 0..n {
                self.m[i * n + i] += delta;
            }
            if cholesky_in_place(&mut self.m, n) {
                self.regularization = delta;
                return true;
            }
            delta = if delta == 0.0 {
                1e-14 * largest
            } else {
                100.0 * delta
            };
            if delta > 1e-4 * largest {
                return false;
            }
        }
    }

    /// Complementarity right-hand sides: the Newton equations ask x∘Δy + y∘Δx = −c with
    /// c = x∘y − target (+ Δx_aff∘Δy_aff for the corrector).
    fn set_complementarity_targets(&mut self, target: f64, corrector: bool) {
        let (n, m) = (self.n, self.rows);
        for i in 0..m {
            self.c_wy[i] = self.w[i] * self.y[i] - target;
            self.c_tz[i] = self.t[i] * self.z[i] - target;
            if corrector {
                self.c_wy[i] += self.dw[i] * self.dy[i];
                self.c_tz[i] += self.dt[i] * self.dz[i];
            }
        }
        for j in 0..n {
            self.c_u[j] = self.vu[j] * self.pu[j] - target;
            self.c_l[j] = self.vl[j] * self.pl[j] - target;
            if corrector {
                self.c_u[j] += self.dvu[j] * self.dpu[j];
                self.c_l[j] += self.dvl[j] * self.dpl[j];
            }
        }
    }

    /// The Newton direction for the current residuals and complementarity right-hand sides
    /// (the reduced matrix already factorised).
    fn direction(&mut self, eps: f64) {
        let (n, m) = (self.n, self.rows);
        // Per row: α = (−c_wy + y r_p)/w, β = −r_t + α − c_tz/t; Δt = (β + D₁ AΔd)/s,
        // Δy = γ + D AΔd with γ = α − D₁β/s.
        for k in 0..m {
            let d1 = self.y[k] / self.w[k];
            let d2 = self.z[k] / self.t[k];
            let s = eps + d1 + d2;
            let alpha = (-self.c_wy[k] + self.y[k] * self.r_p[k]) / self.w[k];
            let beta = -self.r_t[k] + alpha - self.c_tz[k] / self.t[k];
            self.beta_s[k] = beta / s;
            self.d1_s[k] = d1 / s;
            self.gamma[k] = alpha - d1 * beta / s;
        }
        for j in 0..n {
            self.rhs[j] = -self.r_d[j] - (-self.c_u[j] + self.pu[j] * self.r_u[j]) / self.vu[j]
                + (-self.c_l[j] + self.pl[j] * self.r_l[j]) / self.vl[j];
        }
        for k in 0..m {
            let gk = self.gamma[k];
            for (r, a) in self.rhs.iter_mut().zip(&self.a[k * n..(k + 1) * n]) {
                *r -= a * gk;
            }
        }
        for j in (0..n).filter(|&j| self.fixed[j]) {
            self.rhs[j] = 0.0;
        }
        self.dd.copy_from_slice(&self.rhs);
        cholesky_solve(&self.m, n, &mut self.dd);
        // Iterative refinement against the unregularised M: one step, or four when the
        // factor is of M + δI (each step shrinks the error by about δ/λ_min(M)).
        let refinements = if self.regularization > 0.0 { 4 } else { 1 };
        for _ in 0..refinements {
            let residual = &mut self.scratch;
            residual.copy_from_slice(&self.rhs);
            symmetric_lower_gemv_sub(&self.reduced, n, &self.dd, residual);
            cholesky_solve(&self.m, n, residual);
            for (x, r) in self.dd.iter_mut().zip(residual.iter()) {
                *x += r;
            }
        }
        row_dots(&self.a, n, &self.dd, &mut self.row_step[..m]);
        for k in 0..m {
            let ad = self.row_step[k];
            self.dt[k] = self.beta_s[k] + self.d1_s[k] * ad;
            self.dy[k] = self.gamma[k] + self.row_weight[k] * ad;
            self.dw[k] = -self.r_p[k] - ad + self.dt[k];
            self.dz[k] = (-self.c_tz[k] - self.z[k] * self.dt[k]) / self.t[k];
        }
        for j in 0..n {
            self.dvu[j] = -self.r_u[j] - self.dd[j];
            self.dpu[j] = (-self.c_u[j] - self.pu[j] * self.dvu[j]) / self.vu[j];
            self.dvl[j] = -self.r_l[j] + self.dd[j];
            self.dpl[j] = (-self.c_l[j] - self.pl[j] * self.dvl[j]) / self.vl[j];
        }
    }

    /// Largest step ≤ `cap` keeping every positive variable positive.
    fn step_length(&self, cap: f64) -> f64 {
        let m = self.rows;
        let mut a = cap;
        a = max_step(&self.w[..m], &self.dw[..m], a);
        a = max_step(&self.y[..m], &self.dy[..m], a);
        a = max_step(&self.t[..m], &self.dt[..m], a);
        a = max_step(&self.z[..m], &self.dz[..m], a);
        a = max_step(&self.vu, &self.dvu, a);
        a = max_step(&self.pu, &self.dpu, a);
        a = max_step(&self.vl, &self.dvl, a);
        max_step(&self.pl, &self.dpl, a)
    }

    fn complementarity_after(&self, alpha: f64) -> f64 {
        let m = self.rows;
        shifted_products(
            &self.w[..m],
            &self.dw[..m],
            &self.y[..m],
            &self.dy[..m],
            alpha,
        ) + shifted_products(
            &self.t[..m],
            &self.dt[..m],
            &self.z[..m],
            &self.dz[..m],
            alpha,
        ) + shifted_products(&self.vu, &self.dvu, &self.pu, &self.dpu, alpha)
            + shifted_products(&self.vl, &self.dvl, &self.pl, &self.dpl, alpha)
    }

    fn take_step(&mut self, alpha: f64) {
        let m = self.rows;
        let axpy = |x: &mut [f64], dx: &[f64]| {
            for (v, d) in x.iter_mut().zip(dx) {
                *v += alpha * d;
            }
        };
        axpy(&mut self.d, &self.dd);
        axpy(&mut self.t[..m], &self.dt[..m]);
        axpy(&mut self.w[..m], &self.dw[..m]);
        axpy(&mut self.y[..m], &self.dy[..m]);
        axpy(&mut self.z[..m], &self.dz[..m]);
        axpy(&mut self.vu, &self.dvu);
        axpy(&mut self.vl, &self.dvl);
        axpy(&mut self.pu, &self.dpu);
        axpy(&mut self.pl, &self.dpl);
    }
}

/// y −= M x for the symmetric M whose lower triangle is in the row-major n×n `m`.
fn symmetric_lower_gemv_sub(m: &[f64], n: usize, x: &[f64], y: &mut [f64]) {
    for i in 0..n {
        let row = &m[i * n..i * n + i];
        y[i] -= dot(row, &x[..i]) + m[i * n + i] * x[i];
        for (j, mij) in row.iter().enumerate() {
            y[j] -= mij * x[i];
        }
    }
}

/// Solve L Lᵀ x = b in place, L the lower triangle of the row-major n×n `l`.
fn cholesky_solve(l: &[f64], n: usize, x: &mut [f64]) {
    for i in 0..n {
        let s = dot(&l[i * n..i * n + i], &x[..i]);
        x[i] = (x[i] - s) / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = x[i];
        for k in i + 1..n {
            s -= l[k * n + i] * x[k];
        }
        x[i] = s / l[i * n + i];
    }
}
