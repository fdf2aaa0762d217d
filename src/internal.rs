//! The internal models for prediction (thesis 3.2.1): double and single support with the
//! ground contacts as holonomic constraints, through the generated constraint Jacobians.
//!
//! With the constrained point coordinates φ(q) pinned at anchors φ₀:
//!
//! ```text
//! M(q)·q̈ + h(q, q̇) = Sᵀ(τ_passive(q, q̇) + τ) + J(q)ᵀ·λ
//! J(q)·q̈ = γ := −J̇·q̇ − 2α·J·q̇ − β²·(φ(q) − φ₀)        (Baumgarte stabilisation)
//! ```
//!
//! solved through the Schur complement of the generated LᵀDL factor of M:
//! `W = M⁻¹Jᵀ`, `a₀ = M⁻¹(Sᵀτ_total − h)`, `λ = (J W)⁻¹(γ − J a₀)`, `q̈ = a₀ + W λ`.
//! λ is the ground's force on the body at each constrained component (N): the normal force
//! of a pinned toe is its `y` component, and toe-off is predicted where it reaches zero.
//!
//! The derivatives with respect to the state and the torques follow from differentiating the
//! two residuals `R₁ = M q̈ + h − Sᵀτ_total − Jᵀλ` and `R₂ = J q̈ − γ` and solving the same
//! saddle-point system for all 24 right-hand sides, with the generated
//! ∂(M a + h)/∂q, ∂h/∂q̇, ∂(J a)/∂q, ∂(J̇ q̇)/∂(q, q̇) and ∂(Jᵀλ)/∂q. They are exact.
//!
//! Drift: Baumgarte's terms damp constraint violations in the dynamics; after each step the
//! closest-point map of [`InternalModel::transition_with_sensitivity`] removes what
//! integration error leaves (closest q on φ(q) = φ₀, then the M-orthogonal projection of q̇
//! onto J q̇ = 0), so a simulated period drifts by less than 10⁻⁹ m.
//! [`InternalModel::project`] (Gauss–Newton minimum-norm corrections) brings a measured
//! plant state, which may be far off the manifold, onto it.

use crate::actuation::{Actuation, JointVector, NJ, coordinate_of_joint};
use crate::model::{NQ, Vector, eom};
use eom::{MAX_CONSTRAINTS as MC, Topology};
use nalgebra::{Const, DMatrix, DVector, DimMin, SMatrix, SVector};

/// Length of the state x = (q, q̇).
pub const NX: usize = 2 * NQ;

/// A state (q, q̇).
pub type State = [f64; NX];

/// Default Baumgarte gains: α (1/s) and β (1/s), a critically damped 20 rad/s response.
pub const BAUMGARTE: (f64, f64) = (20.0, 20.0);

/// The dynamics of a constrained model at one state, with optional derivatives.
#[derive(Clone, Debug)]
pub struct Evaluation {
    /// ẋ = (q̇, q̈).
    pub xdot: State,
    /// Constraint forces λ (N), first `constraint_count` entries.
    pub lambda: [f64; MC],
    /// ∂ẋ/∂x (row-major, NX × NX).
    pub dxdot_dx: [[f64; NX]; NX],
    /// ∂ẋ/∂τ for the six joint torques.
    pub dxdot_dtau: [[f64; NJ]; NX],
    /// ∂λ/∂x.
    pub dlambda_dx: [[f64; NX]; MC],
    /// ∂λ/∂τ.
    pub dlambda_dtau: [[f64; NJ]; MC],
}

impl Default for Evaluation {
    fn default() -> Self {
        Evaluation {
            xdot: [0.0; NX],
            lambda: [0.0; MC],
            dxdot_dx: [[0.0; NX]; NX],
            dxdot_dtau: [[0.0; NJ]; NX],
            dlambda_dx: [[0.0; NX]; MC],
            dlambda_dtau: [[0.0; NJ]; MC],
        }
    }
}

/// A constrained internal model: one topology with its anchors.
#[derive(Clone, Debug)]
pub struct InternalModel {
    model: eom::Model,
    actuation: Actuation,
    topology: Topology,
    anchors: [f64; MC],
    /// Baumgarte gains (α, β) (1/s).
    pub baumgarte: (f64, f64),
}

/// Cholesky factorisation of a small symmetric positive definite matrix, in place (lower
/// triangle); returns false when it is not positive definite.
fn cholesky(a: &mut [[f64; MC]; MC], n: usize) -> bool {
    for j in 0..n {
        let mut d = a[j][j];
        for k in 0..j {
            d -= a[j][k] * a[j][k];
        }
        if d <= 0.0 || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        a[j][j] = d;
        for i in j + 1..n {
            let mut s = a[i][j];
            for k in 0..j {
                s -= a[i][k] * a[j][k];
            }
            a[i][j] = s / d;
        }
    }
    true
}

/// Solves L Lᵀ x = b with the factor of [`cholesky`].
fn cholesky_solve(l: &[[f64; MC]; MC], n: usize, b: &mut [f64]) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i][k] * b[k];
        }
        b[i] = s / l[i][i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k][i] * b[k];
        }
        b[i] = s / l[i][i];
    }
}

/// [`cholesky_solve`] for every column of `b` (its first `n` rows), each column through the
/// same operations in the same order, the loops along the rows.
fn cholesky_solve_columns(l: &[[f64; MC]; MC], n: usize, b: &mut [[f64; COLUMNS]; MC]) {
    for i in 0..n {
        let mut row = b[i];
        for k in 0..i {
            for (s, &v) in row.iter_mut().zip(&b[k]) {
                *s -= l[i][k] * v;
            }
        }
        for s in row.iter_mut() {
            *s /= l[i][i];
        }
        b[i] = row;
    }
    for i in (0..n).rev() {
        let mut row = b[i];
        for k in i + 1..n {
            for (s, &v) in row.iter_mut().zip(&b[k]) {
                *s -= l[k][i] * v;
            }
        }
        for s in row.iter_mut() {
            *s /= l[i][i];
        }
        b[i] = row;
    }
}

/// Number of right-hand sides of the derivative solve: 18 state and 6 torque columns.
const COLUMNS: usize = NX + NJ;

impl InternalModel {
    /// A model of `topology` with anchors at the constrained coordinates of `q`.
    pub fn new(model: eom::Model, actuation: Actuation, topology: Topology, q: &Vector) -> Self {
        let mut m = InternalModel {
            model,
            actuation,
            topology,
            anchors: [0.0; MC],
            baumgarte: BAUMGARTE,
        };
        m.anchor_at(q);
        m
    }

    /// The topology.
    pub fn topology(&self) -> Topology {
        self.topology
    }

    /// Number of constraints.
    pub fn constraint_count(&self) -> usize {
        self.topology.constraint_count()
    }

    /// The anchors φ₀ (m).
    pub fn anchors(&self) -> &[f64; MC] {
        &self.anchors
    }

    /// Sets the anchors φ₀; vertical components are normally 0 (the ground).
    pub fn set_anchors(&mut self, anchors: [f64; MC]) {
        self.anchors = anchors;
    }

    /// Pins the constrained points where they are at `q`.
    pub fn anchor_at(&mut self, q: &Vector) {
        let (position, _, _) = self.constraints(q, &[0.0; NQ]);
        self.anchors = position;
    }

    /// Switches topology (keeping the actuation) and anchors it at `q`.
    pub fn set_topology(&mut self, topology: Topology, q: &Vector) {
        self.topology = topology;
        self.anchor_at(q);
    }

    /// The equations-of-motion model.
    pub fn model(&self) -> &eom::Model {
        &self.model
    }

    /// The actuation.
    pub fn actuation(&self) -> &Actuation {
        &self.actuation
    }

    fn constraints(&self, q: &Vector, qd: &Vector) -> ([f64; MC], [[f64; NQ]; MC], [f64; MC]) {
        let trig = eom::Trig::new(q);
        let mut out = ([0.0; MC], [[0.0; NQ]; MC], [0.0; MC]);
        eom::constraints(
            self.topology,
            &self.model,
            &trig,
            q,
            qd,
            &mut out.0,
            &mut out.1,
            &mut out.2,
        );
        out
    }

    /// ẋ and λ at state `x` with active joint torques `tau` (N·m), and with `derivatives`
    /// also ∂ẋ/∂x, ∂ẋ/∂τ, ∂λ/∂x and ∂λ/∂τ. Returns false when J M⁻¹ Jᵀ is singular.
    pub fn evaluate(
        &self,
        x: &State,
        tau: &JointVector,
        derivatives: bool,
        out: &mut Evaluation,
    ) -> bool {
        let nc = self.constraint_count();
        let q: Vector = std::array::from_fn(|i| x[i]);
        let qd: Vector = std::array::from_fn(|i| x[NQ + i]);
        let trig = eom::Trig::new(&q);
        let mut mass = [[0.0; NQ]; NQ];
        let mut bias = [0.0; NQ];
        eom::mass_matrix_and_bias(&self.model, &trig, &qd, &mut mass, &mut bias);
        let factor = eom::ltdl_factor(&mass);
        let (mut phi, mut jac, mut jdot) = ([0.0; MC], [[0.0; NQ]; MC], [0.0; MC]);
        eom::constraints(
            self.topology,
            &self.model,
            &trig,
            &q,
            &qd,
            &mut phi,
            &mut jac,
            &mut jdot,
        );
        let (mut passive, mut dp_dtheta, mut dp_drate) = ([0.0; NJ], [0.0; NJ], [0.0; NJ]);
        self.actuation
            .passive(&q, &qd, &mut passive, &mut dp_dtheta, &mut dp_drate);
        // a₀ = M⁻¹(Sᵀτ − h).
        let mut a0: Vector = std::array::from_fn(|i| -bias[i]);
        for j in 0..NJ {
            a0[coordinate_of_joint(j)] += passive[j] + tau[j];
        }
        eom::ltdl_solve(&factor, &mut a0);
        // W = M⁻¹Jᵀ (NQ × nc).
        let mut w = [[0.0; MC]; NQ];
        for i in 0..NQ {
            for r in 0..nc {
                w[i][r] = jac[r][i];
            }
        }
        eom::ltdl_solve_columns(&factor, &mut w);
        // S = J W.
        let mut schur = [[0.0; MC]; MC];
        for r in 0..nc {
            for c in 0..nc {
                schur[r][c] = (0..NQ).map(|i| jac[r][i] * w[i][c]).sum();
            }
        }
        if !cholesky(&mut schur, nc) {
            return false;
        }
        let (alpha, beta) = self.baumgarte;
        let mut lambda = [0.0; MC];
        for r in 0..nc {
            let jqd: f64 = (0..NQ).map(|i| jac[r][i] * qd[i]).sum();
            let ja0: f64 = (0..NQ).map(|i| jac[r][i] * a0[i]).sum();
            let gamma = -jdot[r] - 2.0 * alpha * jqd - beta * beta * (phi[r] - self.anchors[r]);
            lambda[r] = gamma - ja0;
        }
        cholesky_solve(&schur, nc, &mut lambda[..nc]);
        let qdd: Vector =
            std::array::from_fn(|i| a0[i] + (0..nc).map(|r| w[i][r] * lambda[r]).sum::<f64>());
        out.xdot[..NQ].copy_from_slice(&qd);
        out.xdot[NQ..].copy_from_slice(&qdd);
        out.lambda = lambda;
        if !derivatives {
            return true;
        }
        // −∂R₁ and −∂R₂ for the columns (q, q̇, τ).
        let (mut dtau_dq, mut dtau_dqd) = ([[0.0; NQ]; NQ], [[0.0; NQ]; NQ]);
        eom::inverse_dynamics_derivatives(
            &self.model,
            &trig,
            &qd,
            &qdd,
            &mut dtau_dq,
            &mut dtau_dqd,
        );
        let a_prime: Vector = std::array::from_fn(|i| qdd[i] + 2.0 * alpha * qd[i]);
        let (mut dja_dq, mut djdot_dq, mut djdot_dqd, mut djtl_dq) = (
            [[0.0; NQ]; MC],
            [[0.0; NQ]; MC],
            [[0.0; NQ]; MC],
            [[0.0; NQ]; NQ],
        );
        eom::constraint_derivatives(
            self.topology,
            &self.model,
            &trig,
            &qd,
            &a_prime,
            &lambda,
            &mut dja_dq,
            &mut djdot_dq,
            &mut djdot_dqd,
            &mut djtl_dq,
        );
        let mut rhs1 = [[0.0; COLUMNS]; NQ];
        for i in 0..NQ {
            for k in 0..NQ {
                rhs1[i][k] = -(dtau_dq[i][k] - djtl_dq[i][k]);
                rhs1[i][NQ + k] = -dtau_dqd[i][k];
            }
        }
        for j in 0..NJ {
            let i = coordinate_of_joint(j);
            rhs1[i][i] += dp_dtheta[j];
            rhs1[i][NQ + i] += dp_drate[j];
            rhs1[i][NX + j] = 1.0;
        }
        let mut rhs2 = [[0.0; COLUMNS]; MC];
        for r in 0..nc {
            for k in 0..NQ {
                rhs2[r][k] = -(dja_dq[r][k] + djdot_dq[r][k] + beta * beta * jac[r][k]);
                rhs2[r][NQ + k] = -(djdot_dqd[r][k] + 2.0 * alpha * jac[r][k]);
            }
        }
        // δq̈ = M⁻¹B₁ + W δλ, δλ = S⁻¹(B₂ − J M⁻¹ B₁).
        let mut minv_b1 = rhs1;
        eom::ltdl_solve_columns(&factor, &mut minv_b1);
        // (The sums run along rows of all 24 columns at once, each entry's terms in the
        // order of a sequential sum from −0.0, as `Iterator::sum` adds them.)
        let mut dlambda = [[0.0; COLUMNS]; MC];
        for r in 0..nc {
            let mut sum = [-0.0; COLUMNS];
            for (&j, b1) in jac[r].iter().zip(&minv_b1) {
                for (total, &value) in sum.iter_mut().zip(b1) {
                    *total += j * value;
                }
            }
            for ((out, &b2), total) in dlambda[r].iter_mut().zip(&rhs2[r]).zip(sum) {
                *out = b2 - total;
            }
        }
        cholesky_solve_columns(&schur, nc, &mut dlambda);
        for row in out.dxdot_dx.iter_mut() {
            *row = [0.0; NX];
        }
        for i in 0..NQ {
            out.dxdot_dx[i][NQ + i] = 1.0;
            out.dxdot_dtau[i] = [0.0; NJ];
            let mut sum = [-0.0; COLUMNS];
            for (&weight, dl) in w[i].iter().zip(&dlambda).take(nc) {
                for (total, &value) in sum.iter_mut().zip(dl) {
                    *total += weight * value;
                }
            }
            for c in 0..COLUMNS {
                let v = minv_b1[i][c] + sum[c];
                if c < NX {
                    out.dxdot_dx[NQ + i][c] = v;
                } else {
                    out.dxdot_dtau[NQ + i][c - NX] = v;
                }
            }
        }
        for r in 0..MC {
            for c in 0..COLUMNS {
                let v = if r < nc { dlambda[r][c] } else { 0.0 };
                if c < NX {
                    out.dlambda_dx[r][c] = v;
                } else {
                    out.dlambda_dtau[r][c - NX] = v;
                }
            }
        }
        true
    }

    /// Projects `x` onto the constraint manifold: q by Gauss–Newton on φ(q) = φ₀ (minimum-norm
    /// corrections), then q̇ onto J q̇ = 0 by the M-orthogonal projection. Returns the largest
    /// constraint violation (m) before the projection.
    pub fn project(&self, x: &mut State) -> f64 {
        let nc = self.constraint_count();
        let mut q: Vector = std::array::from_fn(|i| x[i]);
        let mut qd: Vector = std::array::from_fn(|i| x[NQ + i]);
        let mut initial = None;
        for _ in 0..6 {
            let (phi, jac, _) = self.constraints(&q, &qd);
            let residual: Vec<f64> = (0..nc).map(|r| phi[r] - self.anchors[r]).collect();
            let worst = residual.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            initial.get_or_insert(worst);
            if worst < 1e-14 {
                break;
            }
            let j = DMatrix::from_fn(nc, NQ, |r, c| jac[r][c]);
            let jjt = &j * j.transpose();
            let Some(step) = jjt
                .cholesky()
                .map(|c| c.solve(&DVector::from_column_slice(&residual)))
            else {
                break;
            };
            let correction = j.transpose() * step;
            for i in 0..NQ {
                q[i] -= correction[i];
            }
        }
        // q̇ ← q̇ − W S⁻¹ J q̇.
        let trig = eom::Trig::new(&q);
        let mut mass = [[0.0; NQ]; NQ];
        eom::mass_matrix(&self.model, &trig, &mut mass);
        let factor = eom::ltdl_factor(&mass);
        let (_, jac, _) = self.constraints(&q, &qd);
        let mut w = [[0.0; MC]; NQ];
        for i in 0..NQ {
            for r in 0..nc {
                w[i][r] = jac[r][i];
            }
        }
        eom::ltdl_solve_columns(&factor, &mut w);
        let mut schur = [[0.0; MC]; MC];
        for r in 0..nc {
            for c in 0..nc {
                schur[r][c] = (0..NQ).map(|i| jac[r][i] * w[i][c]).sum();
            }
        }
        if cholesky(&mut schur, nc) {
            let mut v: Vec<f64> = (0..nc)
                .map(|r| (0..NQ).map(|i| jac[r][i] * qd[i]).sum())
                .collect();
            cholesky_solve(&schur, nc, &mut v);
            for i in 0..NQ {
                qd[i] -= (0..nc).map(|r| w[i][r] * v[r]).sum::<f64>();
            }
        }
        x[..NQ].copy_from_slice(&q);
        x[NQ..].copy_from_slice(&qd);
        initial.unwrap_or(0.0)
    }

    /// The transition onto this topology's manifold when a point comes down (a foot landing
    /// flat inside the prediction), with the exact sensitivity of the map.
    ///
    /// Positions: the closest point, q⁺ = argmin ½|q⁺ − q|² subject to φ(q⁺) = φ₀, solved by
    /// Newton's method on its optimality conditions q⁺ − q + J(q⁺)ᵀμ = 0, φ(q⁺) = φ₀.
    /// Velocities: a plastic impact, M(q⁺)(q̇⁺ − q̇) + J(q⁺)ᵀΛ = 0, J(q⁺) q̇⁺ = 0 (for a
    /// state already on the manifold both maps are the identity).
    ///
    /// `dx` (see [`SensitivityColumns`]) is the sensitivity of `x` before the transition
    /// and is replaced by the sensitivity after it, from the implicit-function theorem:
    /// [I + ∂(Jᵀμ)/∂q, Jᵀ; J, 0]·[dq⁺; dμ] = [dq; 0] and
    /// [M, Jᵀ; J, 0]·[dq̇⁺; dΛ] = [M dq̇ − (∂(M a)/∂q + ∂(JᵀΛ)/∂q)·dq⁺; −∂(J q̇⁺)/∂q·dq⁺]
    /// with a = q̇⁺ − q̇; the second derivatives come from the generated
    /// `contact_point_derivatives` and `inverse_dynamics_derivatives`.
    pub fn transition_with_sensitivity(&self, x: &mut State, dx: Option<SensitivityColumns<'_>>) {
        // The KKT systems are (NQ + nc)-square with nc ≤ MC: stack matrices of each size, so
        // the map allocates nothing (it runs after every RK4 step of every prediction).
        match self.constraint_count() {
            0 => {}
            // No topology of sagittal7 pins a single component; kept for other layouts.
            1 => self.transition_sized::<{ NQ + 1 }>(x, dx),
            2 => self.transition_sized::<{ NQ + 2 }>(x, dx),
            3 => self.transition_sized::<{ NQ + 3 }>(x, dx),
            4 => self.transition_sized::<{ NQ + 4 }>(x, dx),
            5 => self.transition_sized::<{ NQ + 5 }>(x, dx),
            6 => self.transition_sized::<{ NQ + 6 }>(x, dx),
            nc => unreachable!("{nc} constraints, at most {MC}"),
        }
    }

    /// [`transition_with_sensitivity`](Self::transition_with_sensitivity) with `N` = NQ + nc.
    fn transition_sized<const N: usize>(&self, x: &mut State, dx: Option<SensitivityColumns<'_>>)
    where
        Const<N>: DimMin<Const<N>, Output = Const<N>>,
    {
        let nc = N - NQ;
        debug_assert_eq!(nc, self.constraint_count());
        let components = self.topology.components();
        let expand = |values: &[f64]| -> [f64; 8] {
            let mut force = [0.0; 8];
            for (r, &(point, axis)) in components.iter().enumerate() {
                force[2 * point + axis] = values[r];
            }
            force
        };
        let q0: Vector = std::array::from_fn(|i| x[i]);
        let qd0: Vector = std::array::from_fn(|i| x[NQ + i]);
        // --- positions: Newton on the closest-point conditions.
        let mut q = q0;
        let mut mu = [0.0; MC];
        let mut kkt = SMatrix::<f64, N, N>::zeros();
        let mut factor = None;
        for _ in 0..12 {
            let (phi, jac, _) = self.constraints(&q, &[0.0; NQ]);
            let mut rhs = SVector::<f64, N>::zeros();
            for i in 0..NQ {
                rhs[i] = -(q[i] - q0[i] + (0..nc).map(|r| jac[r][i] * mu[r]).sum::<f64>());
            }
            for r in 0..nc {
                rhs[NQ + r] = -(phi[r] - self.anchors[r]);
            }
            let residual = rhs.amax();
            if residual < 1e-13 && dx.is_none() {
                // Converged, and no sensitivity asks for the factor at q⁺.
                break;
            }
            let trig = eom::Trig::new(&q);
            let (mut dvel, mut djtf) = ([[0.0; NQ]; 8], [[0.0; NQ]; NQ]);
            eom::contact_point_derivatives(
                &self.model,
                &trig,
                &[0.0; NQ],
                &expand(&mu[..nc]),
                &mut dvel,
                &mut djtf,
            );
            kkt.fill(0.0);
            for i in 0..NQ {
                kkt[(i, i)] = 1.0;
                for k in 0..NQ {
                    kkt[(i, k)] += djtf[i][k];
                }
                for r in 0..nc {
                    kkt[(i, NQ + r)] = jac[r][i];
                    kkt[(NQ + r, i)] = jac[r][i];
                }
            }
            let lu = kkt.lu();
            if residual < 1e-13 {
                factor = Some(lu);
                break;
            }
            let Some(step) = lu.solve(&rhs) else { return };
            for i in 0..NQ {
                q[i] += step[i];
            }
            for r in 0..nc {
                mu[r] += step[NQ + r];
            }
            // The last factor is kept in case Newton stops at its iteration cap.
            factor = Some(lu);
        }
        // --- velocities: the plastic impact at q⁺.
        let trig = eom::Trig::new(&q);
        let (_, jac, _) = self.constraints(&q, &qd0);
        let mut mass = [[0.0; NQ]; NQ];
        eom::mass_matrix(&self.model, &trig, &mut mass);
        let mut impact = SMatrix::<f64, N, N>::zeros();
        let mut rhs = SVector::<f64, N>::zeros();
        for i in 0..NQ {
            for k in 0..NQ {
                impact[(i, k)] = mass[i][k];
            }
            rhs[i] = (0..NQ).map(|k| mass[i][k] * qd0[k]).sum();
            for r in 0..nc {
                impact[(i, NQ + r)] = jac[r][i];
                impact[(NQ + r, i)] = jac[r][i];
            }
        }
        let impact_lu = impact.lu();
        let Some(solution) = impact_lu.solve(&rhs) else {
            return;
        };
        let qd: Vector = std::array::from_fn(|i| solution[i]);
        let big_lambda: [f64; MC] =
            std::array::from_fn(|r| if r < nc { solution[NQ + r] } else { 0.0 });
        x[..NQ].copy_from_slice(&q);
        x[NQ..].copy_from_slice(&qd);
        let Some(SensitivityColumns {
            values: dx,
            stride: nz,
            columns,
        }) = dx
        else {
            return;
        };
        let Some(position_lu) = factor else { return };
        // --- sensitivities, in blocks of BLOCK columns of dx (each column's systems involve
        // only that column; the zero columns from `columns` on stay zero).
        // ∂(M a)/∂q = ∂τ/∂q(a) − ∂τ/∂q(0) at zero velocity (the bias part cancels).
        let a: Vector = std::array::from_fn(|i| qd[i] - qd0[i]);
        let (mut with_a, mut without_a, mut unused) =
            ([[0.0; NQ]; NQ], [[0.0; NQ]; NQ], [[0.0; NQ]; NQ]);
        eom::inverse_dynamics_derivatives(
            &self.model,
            &trig,
            &[0.0; NQ],
            &a,
            &mut with_a,
            &mut unused,
        );
        eom::inverse_dynamics_derivatives(
            &self.model,
            &trig,
            &[0.0; NQ],
            &[0.0; NQ],
            &mut without_a,
            &mut unused,
        );
        let (mut dvel_new, mut djtf_lambda) = ([[0.0; NQ]; 8], [[0.0; NQ]; NQ]);
        eom::contact_point_derivatives(
            &self.model,
            &trig,
            &qd,
            &expand(&big_lambda[..nc]),
            &mut dvel_new,
            &mut djtf_lambda,
        );
        let Some(position) = BlockLu::new(&position_lu) else {
            return;
        };
        let Some(impact) = BlockLu::new(&impact_lu) else {
            return;
        };
        // The velocity right-hand side's coefficient of dq⁺: ∂(M a)/∂q + ∂(JᵀΛ)/∂q.
        let coupling: [[f64; NQ]; NQ] = std::array::from_fn(|i| {
            std::array::from_fn(|k| with_a[i][k] - without_a[i][k] + djtf_lambda[i][k])
        });
        let columns = columns.min(nz);
        for first in (0..columns).step_by(BLOCK) {
            let width = BLOCK.min(columns - first);
            let mut dpos = [[0.0; BLOCK]; N];
            for (i, row) in dpos.iter_mut().enumerate().take(NQ) {
                row[..width].copy_from_slice(&dx[i * nz + first..i * nz + first + width]);
            }
            position.solve(&mut dpos);
            // [M dq̇ − (∂(M a)/∂q + ∂(JᵀΛ)/∂q)·dq⁺; −∂(J q̇⁺)/∂q·dq⁺], each entry's terms in
            // the order of a sequential sum.
            let mut dvel = [[0.0; BLOCK]; N];
            for i in 0..NQ {
                let out = &mut dvel[i];
                *out = [-0.0; BLOCK];
                for k in 0..NQ {
                    let velocity = &dx[(NQ + k) * nz + first..(NQ + k) * nz + first + width];
                    let m = mass[i][k];
                    for (o, &v) in out.iter_mut().zip(velocity) {
                        *o += m * v;
                    }
                }
                for k in 0..NQ {
                    let a = coupling[i][k];
                    for (o, &d) in out.iter_mut().zip(&dpos[k]) {
                        *o -= a * d;
                    }
                }
            }
            for (r, &(point, axis)) in components.iter().enumerate() {
                let jacobian = &dvel_new[2 * point + axis];
                let mut sum = [-0.0; BLOCK];
                for k in 0..NQ {
                    for (o, &d) in sum.iter_mut().zip(&dpos[k]) {
                        *o += jacobian[k] * d;
                    }
                }
                for (o, v) in dvel[NQ + r].iter_mut().zip(sum) {
                    *o = -v;
                }
            }
            impact.solve(&mut dvel);
            for i in 0..NQ {
                dx[i * nz + first..i * nz + first + width].copy_from_slice(&dpos[i][..width]);
                dx[(NQ + i) * nz + first..(NQ + i) * nz + first + width]
                    .copy_from_slice(&dvel[i][..width]);
            }
        }
    }

    /// The largest violation |φ(q) − φ₀| (m) and |J q̇| (m/s) at `x`.
    pub fn violation(&self, x: &State) -> (f64, f64) {
        let nc = self.constraint_count();
        let q: Vector = std::array::from_fn(|i| x[i]);
        let qd: Vector = std::array::from_fn(|i| x[NQ + i]);
        let (phi, jac, _) = self.constraints(&q, &qd);
        let position = (0..nc)
            .map(|r| (phi[r] - self.anchors[r]).abs())
            .fold(0.0, f64::max);
        let velocity = (0..nc)
            .map(|r| (0..NQ).map(|i| jac[r][i] * qd[i]).sum::<f64>().abs())
            .fold(0.0, f64::max);
        (position, velocity)
    }

    /// One classical Runge–Kutta step of length `h` with torques `torque(t, x)`, followed by
    /// the closest-point map back onto the manifold (that of
    /// [`transition_with_sensitivity`](Self::transition_with_sensitivity), which the MPC's
    /// prediction applies after each of its steps); returns false if the dynamics became
    /// singular or not finite.
    pub fn step(
        &self,
        x: &mut State,
        t: f64,
        h: f64,
        torque: &dyn Fn(f64, &State) -> JointVector,
    ) -> bool {
        let mut e = Evaluation::default();
        let stage = |tt: f64, xx: &State, e: &mut Evaluation| -> Option<State> {
            let tau = torque(tt, xx);
            self.evaluate(xx, &tau, false, e).then_some(e.xdot)
        };
        let add =
            |a: &State, k: &State, s: f64| -> State { std::array::from_fn(|i| a[i] + s * k[i]) };
        let Some(k1) = stage(t, x, &mut e) else {
            return false;
        };
        let Some(k2) = stage(t + h / 2.0, &add(x, &k1, h / 2.0), &mut e) else {
            return false;
        };
        let Some(k3) = stage(t + h / 2.0, &add(x, &k2, h / 2.0), &mut e) else {
            return false;
        };
        let Some(k4) = stage(t + h, &add(x, &k3, h), &mut e) else {
            return false;
        };
        for i in 0..NX {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        if !x.iter().all(|v| v.is_finite()) {
            return false;
        }
        self.transition_with_sensitivity(x, None);
        true
    }
}

/// A state sensitivity carried through [`InternalModel::transition_with_sensitivity`]: NX
/// rows, row i at `values[i * stride..(i + 1) * stride]`; only the first `columns` columns
/// are transformed — the caller guarantees that the others are zero, and the map (linear in
/// each column) keeps them zero.
pub struct SensitivityColumns<'a> {
    /// NX × `stride` values, row-major.
    pub values: &'a mut [f64],
    /// Row length.
    pub stride: usize,
    /// How many leading columns may be non-zero.
    pub columns: usize,
}

/// Right-hand sides solved together by [`BlockLu::solve`].
const BLOCK: usize = 8;

/// nalgebra's LU factors of an N × N matrix, unpacked to solve [`BLOCK`] right-hand sides
/// at once. Each column goes through exactly the operations of `LU::solve` (the row
/// interchanges; forward substitution with the unit lower factor, bᵣ ← bᵣ + (−bᵢ)·Lᵣᵢ; back
/// substitution, bᵢ ← bᵢ / Uᵢᵢ then bᵣ ← bᵣ + (−bᵢ)·Uᵣᵢ), so the results are the same to
/// the bit; only the loops run across the columns, where they vectorise.
struct BlockLu<const N: usize> {
    /// Row r of the permuted right-hand side is row `rows[r]` of the original.
    rows: [usize; N],
    lower: [[f64; N]; N],
    upper: [[f64; N]; N],
}

impl<const N: usize> BlockLu<N>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    /// The unpacked factors, or `None` when a pivot is zero (where `LU::solve` fails).
    fn new(lu: &nalgebra::LU<f64, Const<N>, Const<N>>) -> Option<Self> {
        let mut order = SVector::<usize, N>::from_fn(|i, _| i);
        lu.p().permute_rows(&mut order);
        let (l, u) = (lu.l(), lu.u());
        let factors = Self {
            rows: std::array::from_fn(|r| order[r]),
            lower: std::array::from_fn(|r| std::array::from_fn(|c| l[(r, c)])),
            upper: std::array::from_fn(|r| std::array::from_fn(|c| u[(r, c)])),
        };
        (0..N)
            .all(|i| factors.upper[i][i] != 0.0)
            .then_some(factors)
    }

    /// Solves A X = B in place for the columns of `b` (rows of width [`BLOCK`]).
    fn solve(&self, b: &mut [[f64; BLOCK]; N]) {
        let original = *b;
        for (row, &from) in b.iter_mut().zip(&self.rows) {
            *row = original[from];
        }
        for i in 0..N.saturating_sub(1) {
            let pivot_row = b[i];
            for r in i + 1..N {
                let l = self.lower[r][i];
                for (value, &coefficient) in b[r].iter_mut().zip(&pivot_row) {
                    *value += -coefficient * l;
                }
            }
        }
        for i in (0..N).rev() {
            let diagonal = self.upper[i][i];
            for value in b[i].iter_mut() {
                *value /= diagonal;
            }
            let pivot_row = b[i];
            for r in 0..i {
                let u = self.upper[r][i];
                for (value, &coefficient) in b[r].iter_mut().zip(&pivot_row) {
                    *value += -coefficient * u;
                }
            }
        }
    }
}

/// Splits a state into (q, q̇).
pub fn split(x: &State) -> (Vector, Vector) {
    (
        std::array::from_fn(|i| x[i]),
        std::array::from_fn(|i| x[NQ + i]),
    )
}

/// Joins (q, q̇) into a state.
pub fn join(q: &Vector, qd: &Vector) -> State {
    std::array::from_fn(|i| if i < NQ { q[i] } else { qd[i - NQ] })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A seeded pseudo-random number in [−1, 1).
    fn uniform(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        2.0 * ((*seed >> 11) as f64 / (1u64 << 53) as f64) - 1.0
    }

    /// The block solve gives nalgebra's `LU::solve` to the bit, column for column, on
    /// KKT-shaped matrices (zero lower-right block) whose pivoting interchanges rows.
    #[test]
    fn block_lu_solves_like_nalgebra_to_the_bit() {
        const N: usize = NQ + 3;
        let mut seed = 7;
        let mut permuted = 0;
        for _ in 0..20 {
            let mut matrix = SMatrix::<f64, N, N>::zeros();
            for i in 0..NQ {
                for k in 0..NQ {
                    matrix[(i, k)] = uniform(&mut seed);
                }
                for r in NQ..N {
                    let v = uniform(&mut seed);
                    matrix[(i, r)] = v;
                    matrix[(r, i)] = v;
                }
            }
            let lu = matrix.lu();
            let block = BlockLu::new(&lu).expect("non-singular");
            if block.rows.iter().enumerate().any(|(r, &from)| r != from) {
                permuted += 1;
            }
            let mut rhs = [[0.0; BLOCK]; N];
            for row in rhs.iter_mut() {
                for v in row.iter_mut() {
                    *v = uniform(&mut seed);
                }
            }
            let mut solved = rhs;
            block.solve(&mut solved);
            for c in 0..BLOCK {
                let column = SVector::<f64, N>::from_fn(|r, _| rhs[r][c]);
                let expected = lu.solve(&column).expect("solvable");
                for r in 0..N {
                    assert_eq!(
                        solved[r][c].to_bits(),
                        expected[r].to_bits(),
                        "row {r} column {c}"
                    );
                }
            }
        }
        assert!(
            permuted >= 10,
            "only {permuted} of 20 factorisations pivoted"
        );
    }

    /// A zero pivot is refused, as `LU::solve` refuses it.
    #[test]
    fn block_lu_refuses_a_singular_matrix() {
        let matrix = SMatrix::<f64, 3, 3>::new(1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 0.0, 0.0);
        let lu = matrix.lu();
        assert!(lu.solve(&SVector::<f64, 3>::zeros()).is_none());
        assert!(BlockLu::new(&lu).is_none());
    }
}
