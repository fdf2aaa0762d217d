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
//! 16.4, for convex QP; §14.2 for the step rules), one factorisation and two solves per
//! iteration, a common primal-dual step with fraction to the boundary 0.995.
//!
//! The start is primal and dual feasible for the linear equations: d₀ is 0 moved inside the
//! box, t₀ = max(Ad₀ + b, 0) + 1, w₀ = t₀ − (Ad₀ + b), y₀ = z₀ = (ρ + ε t₀)/2, and the box
//! multipliers absorb the rest of the stationarity residual. Newton steps keep the linear
//! residuals at rounding level, so the iterates stay feasible and the duality gap is the
//! complementarity sum. Stopping: residuals within `tol_feas` (relative to the data) and the
//! complementarity sum within `tol_gap_abs + tol_gap_rel·|objective|`, the same tolerances
//! Clarabel is given.
//!
//! Nothing is allocated after [`DenseIpm::new`].

use super::dense::{cholesky_in_place, dot};
use std::time::Instant;

/// How a dense interior-point solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum IpmOutcome {
    /// Residuals and gap within tolerance.
    Solved,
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
    b: Vec<f64>,
    /// H (row-major n×n, full) and g.
    h: Vec<f64>,
    g: Vec<f64>,
    /// The box l ≤ d ≤ u.
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// The reduced matrix and its Cholesky factor (row-major, lower triangle).
    m: Vec<f64>,
    // Iterates.
    d: Vec<f64>,
    t: Vec<f64>,
    w: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    vu: Vec<f64>,
    vl: Vec<f64>,
    pu: Vec<f64>,
    pl: Vec<f64>,
    // Residuals.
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
    // Steps (affine, then combined).
    dd: Vec<f64>,
    dt: Vec<f64>,
    dw: Vec<f64>,
    dy: Vec<f64>,
    dz: Vec<f64>,
    dvu: Vec<f64>,
    dvl: Vec<f64>,
    dpu: Vec<f64>,
    dpl: Vec<f64>,
    // Complementarity right-hand sides (the targets' shifts).
    c_wy: Vec<f64>,
    c_tz: Vec<f64>,
    c_u: Vec<f64>,
    c_l: Vec<f64>,
    ad: Vec<f64>,
    rhs: Vec<f64>,
    rows: usize,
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

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |m, x| m.max(x.abs()))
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
            b: v(rows),
            h: v(n * n),
            g: v(n),
            lower: v(n),
            upper: v(n),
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
            ad: v(rows),
            rhs: v(n),
            rows: 0,
        }
    }

    /// Solve; the solution is read with [`write_solution`](Self::write_solution).
    pub(crate) fn solve(&mut self, data: &ElasticData, limits: IpmLimits) -> (IpmOutcome, u32) {
        let start = Instant::now();
        self.load(data);
        let rho = data.slack_cost;
        let eps = data.slack_regularization;
        self.initialise(rho, eps);
        let (n, m) = (self.n, self.rows);
        let pairs = (2 * m + 2 * n).max(1) as f64;
        let primal_scale = 1.0
            + inf_norm(&self.b[..m])
                .max(inf_norm(data.lower))
                .max(inf_norm(data.upper));
        let dual_scale = 1.0 + inf_norm(&self.g).max(rho);
        let mut short_steps = 0;
        let mut iterations = 0;
        loop {
            self.residuals(rho, eps);
            let gap = self.complementarity();
            let objective = self.objective(rho, eps);
            let primal = inf_norm(&self.r_p[..m])
                .max(inf_norm(&self.r_u))
                .max(inf_norm(&self.r_l));
            let dual = inf_norm(&self.r_d).max(inf_norm(&self.r_t[..m]));
            if !(gap.is_finite() && primal.is_finite() && dual.is_finite()) {
                return (IpmOutcome::NumericalError, iterations);
            }
            if primal <= limits.tol_feas * primal_scale
                && dual <= limits.tol_feas * dual_scale
                && gap <= limits.tol_gap_abs + limits.tol_gap_rel * objective.abs()
            {
                return (IpmOutcome::Solved, iterations);
            }
            if iterations >= limits.max_iterations {
                return (IpmOutcome::MaxIterations, iterations);
            }
            if start.elapsed().as_secs_f64() > limits.time_limit_s {
                return (IpmOutcome::TimeLimit, iterations);
            }
            iterations += 1;
            let mu = gap / pairs;

            // Predictor (affine scaling): complementarity targets 0.
            if !self.factorise(eps) {
                return (IpmOutcome::NumericalError, iterations);
            }
            self.set_complementarity_targets(0.0, false);
            self.direction(eps);
            let alpha_aff = self.step_length(1.0);
            let mu_aff = self.complementarity_after(alpha_aff) / pairs;
            let sigma = (mu_aff / mu).clamp(0.0, 1.0).powi(3);

            // Corrector: centring σμ and the second-order term Δ_aff∘Δ_aff.
            self.set_complementarity_targets(sigma * mu, true);
            self.direction(eps);
            let alpha = (0.995 * self.step_length(1.0 / 0.995)).min(1.0);
            if alpha < 1e-10 {
                short_steps += 1;
                if short_steps >= 3 {
                    return (IpmOutcome::InsufficientProgress, iterations);
                }
            } else {
                short_steps = 0;
            }
            self.take_step(alpha);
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
            y[me + mi + 2 * n + i] = self.z[i];
            y[me + mi + 2 * n + me + i] = self.z[me + i];
        }
        for (k, &r) in data.kept.iter().enumerate() {
            let row = 2 * me + k;
            z[n + 2 * me + r] = self.t[row];
            y[me + r] = self.y[row];
            y[t_dual + r] = self.z[row];
        }
        y[me + mi..me + mi + n].copy_from_slice(&self.pu);
        y[me + mi + n..me + mi + 2 * n].copy_from_slice(&self.pl);
    }

    /// Copy the data into the workspace: the elastic rows [J_eq; −J_eq; J_ineq(kept)].
    fn load(&mut self, data: &ElasticData) {
        let n = self.n;
        let me = data.c_eq.len();
        let rows = 2 * me + data.kept.len();
        assert!(rows <= self.max_rows, "more elastic rows than the workspace holds");
        self.rows = rows;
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
            let (l, u) = (data.lower[j], data.upper[j]);
            // d₀: 0 moved at least a tenth of the box width inside it.
            let margin = 0.1 * (u - l).max(0.0);
            self.d[j] = 0.0_f64.clamp(l + margin, u - margin).clamp(l, u);
            self.vu[j] = u - self.d[j];
            self.vl[j] = self.d[j] - l;
            self.upper[j] = u;
            self.lower[j] = l;
        }
    }

    /// The feasible start described in the module documentation.
    fn initialise(&mut self, rho: f64, eps: f64) {
        let (n, m) = (self.n, self.rows);
        // Keep the box slacks strictly positive even for a zero-width box.
        let tiny = 1e-12;
        for j in 0..n {
            self.vu[j] = self.vu[j].max(tiny);
            self.vl[j] = self.vl[j].max(tiny);
        }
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
        for j in 0..n {
            let mut q = self.g[j] + dot(&self.h[j * n..(j + 1) * n], &self.d);
            for i in 0..m {
                q += self.a[i * n + j] * self.y[i];
            }
            self.pu[j] = (-q).max(0.0) + row_mu / self.vu[j];
            self.pl[j] = q.max(0.0) + row_mu / self.vl[j];
        }
    }

    /// r_d, r_t, r_p, r_u, r_l at the current iterate.
    fn residuals(&mut self, rho: f64, eps: f64) {
        let (n, m) = (self.n, self.rows);
        for j in 0..n {
            self.r_d[j] = self.g[j] + dot(&self.h[j * n..(j + 1) * n], &self.d) + self.pu[j]
                - self.pl[j];
        }
        for i in 0..m {
            let row = &self.a[i * n..(i + 1) * n];
            let yi = self.y[i];
            for (r, a) in self.r_d.iter_mut().zip(row) {
                *r += a * yi;
            }
            self.r_t[i] = rho + eps * self.t[i] - self.y[i] - self.z[i];
            self.r_p[i] = dot(row, &self.d) + self.b[i] - self.t[i] + self.w[i];
        }
        for j in 0..n {
            self.r_u[j] = self.d[j] - self.upper[j] + self.vu[j];
            self.r_l[j] = self.lower[j] - self.d[j] + self.vl[j];
        }
    }

    fn complementarity(&self) -> f64 {
        let m = self.rows;
        dot(&self.w[..m], &self.y[..m])
            + dot(&self.t[..m], &self.z[..m])
            + dot(&self.vu, &self.pu)
            + dot(&self.vl, &self.pl)
    }

    fn objective(&self, rho: f64, eps: f64) -> f64 {
        let n = self.n;
        let quad: f64 = (0..n)
            .map(|i| self.d[i] * dot(&self.h[i * n..(i + 1) * n], &self.d))
            .sum();
        let slack: f64 = self.t[..self.rows]
            .iter()
            .map(|t| rho * t + 0.5 * eps * t * t)
            .sum();
        0.5 * quad + dot(&self.g, &self.d) + slack
    }

    /// M = H + Aᵀ D A + diag(π_u/v_u + π_l/v_l), factorised in place (lower triangle).
    fn factorise(&mut self, eps: f64) -> bool {
        let (n, m) = (self.n, self.rows);
        for i in 0..n {
            self.m[i * n..i * n + i + 1].copy_from_slice(&self.h[i * n..i * n + i + 1]);
            self.m[i * n + i] += self.pu[i] / self.vu[i] + self.pl[i] / self.vl[i];
        }
        for k in 0..m {
            let d1 = self.y[k] / self.w[k];
            let d2 = self.z[k] / self.t[k];
            let s = eps + d1 + d2;
            let weight = d1 * (eps + d2) / s;
            self.row_weight[k] = weight;
            let row = &self.a[k * n..(k + 1) * n];
            for i in 0..n {
                let wi = weight * row[i];
                if wi == 0.0 {
                    continue;
                }
                let dst = &mut self.m[i * n..i * n + i + 1];
                for (mij, aj) in dst.iter_mut().zip(&row[..=i]) {
                    *mij += wi * aj;
                }
            }
        }
        cholesky_in_place(&mut self.m, n)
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
        self.dd.copy_from_slice(&self.rhs);
        cholesky_solve(&self.m, n, &mut self.dd);
        for k in 0..m {
            let ad = dot(&self.a[k * n..(k + 1) * n], &self.dd);
            self.ad[k] = ad;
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
        shifted_products(&self.w[..m], &self.dw[..m], &self.y[..m], &self.dy[..m], alpha)
            + shifted_products(&self.t[..m], &self.dt[..m], &self.z[..m], &self.dz[..m], alpha)
            + shifted_products(&self.vu, &self.dvu, &self.pu, &self.dpu, alpha)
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
