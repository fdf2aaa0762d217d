//! Integration tests of the SQP solver on textbook problems with known optima.
//!
//! Reference values: Hock & Schittkowski, *Test Examples for Nonlinear Programming Codes*
//! (1981), problems 35 and 71; the constrained Rosenbrock problem of the MATLAB
//! Optimization Toolbox documentation (unit disc).
#![allow(clippy::needless_range_loop)] // index loops read like the equations

use approx::assert_abs_diff_eq;
use gaitmpc::solver::{
    EvalLevel, EvaluationError, Multipliers, Nlp, NlpDims, NlpEval, QpMethod, QpSettings,
    SqpResult, SqpSettings, SqpSolver, SqpStatus,
};

fn solver() -> SqpSolver {
    SqpSolver::new(SqpSettings::default()).expect("default settings are valid")
}

/// A solver with the default settings but N&W's exact steering rule on or off (the fraction
/// rule) and the given QP method.
fn steering_solver(exact: bool, method: QpMethod) -> SqpSolver {
    let settings = SqpSettings {
        exact_feasibility_steering: exact,
        qp: QpSettings {
            method,
            ..QpSettings::default()
        },
        ..SqpSettings::default()
    };
    SqpSolver::new(settings).expect("valid settings")
}

fn report(name: &str, r: &SqpResult) {
    eprintln!(
        "{name}: status {:?}, {} SQP iterations, {} QP solves, {} QP iterations, f = {:.10}, \
         violation {:.2e}, KKT {:.2e}, penalty {:.3e}, QP time {:?}, total {:?}, x = {:?}",
        r.stats.status,
        r.stats.iterations,
        r.stats.qp_solves,
        r.stats.qp_iterations,
        r.stats.objective,
        r.stats.constraint_violation,
        r.stats.kkt_residual,
        r.stats.penalty,
        r.stats.qp_time,
        r.stats.total_time,
        r.x
    );
}

// ---------------------------------------------------------------------------------------
// Hock–Schittkowski 71
// min x1 x4 (x1 + x2 + x3) + x3
// s.t. x1 x2 x3 x4 ≥ 25, x1² + x2² + x3² + x4² = 40, 1 ≤ x ≤ 5; x0 = (1, 5, 5, 1).
// x* ≈ (1, 4.7429994, 3.8211503, 1.3794082), f* ≈ 17.0140173.

struct Hs71 {
    exact_hessian: bool,
}

impl Nlp for Hs71 {
    fn dims(&self) -> NlpDims {
        NlpDims::new(4, 1, 1)
    }
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(1.0);
        upper.fill(5.0);
    }
    fn evaluate(
        &mut self,
        x: &[f64],
        level: EvalLevel,
        out: &mut NlpEval,
    ) -> Result<(), EvaluationError> {
        let [x1, x2, x3, x4] = [x[0], x[1], x[2], x[3]];
        out.objective = x1 * x4 * (x1 + x2 + x3) + x3;
        out.c_eq[0] = x1 * x1 + x2 * x2 + x3 * x3 + x4 * x4 - 40.0;
        out.c_ineq[0] = 25.0 - x1 * x2 * x3 * x4;
        if level == EvalLevel::ValuesAndDerivatives {
            out.gradient.copy_from_slice(&[
                x4 * (2.0 * x1 + x2 + x3),
                x1 * x4,
                x1 * x4 + 1.0,
                x1 * (x1 + x2 + x3),
            ]);
            out.jac_eq
                .copy_from_slice(&[2.0 * x1, 2.0 * x2, 2.0 * x3, 2.0 * x4]);
            out.jac_ineq.copy_from_slice(&[
                -x2 * x3 * x4,
                -x1 * x3 * x4,
                -x1 * x2 * x4,
                -x1 * x2 * x3,
            ]);
            // Without the hook: a PSD stand-in (diagonal of the objective Hessian, + I).
            out.hessian.fill(0.0);
            for i in 0..4 {
                out.hessian[i * 4 + i] = 1.0;
            }
            out.hessian[0] += 2.0 * x4;
        }
        Ok(())
    }
    fn lagrangian_hessian(&mut self, x: &[f64], m: &Multipliers, h: &mut [f64]) -> bool {
        if !self.exact_hessian {
            return false;
        }
        let [x1, x2, x3, x4] = [x[0], x[1], x[2], x[3]];
        let (l, mu) = (m.eq[0], m.ineq[0]);
        // ∇²f
        let mut hh = [
            [2.0 * x4, x4, x4, 2.0 * x1 + x2 + x3],
            [x4, 0.0, 0.0, x1],
            [x4, 0.0, 0.0, x1],
            [2.0 * x1 + x2 + x3, x1, x1, 0.0],
        ];
        // + λ ∇²c_eq = 2λI
        for (i, row) in hh.iter_mut().enumerate() {
            row[i] += 2.0 * l;
        }
        // + μ ∇²(25 − x1x2x3x4)
        let p = [
            [0.0, x3 * x4, x2 * x4, x2 * x3],
            [x3 * x4, 0.0, x1 * x4, x1 * x3],
            [x2 * x4, x1 * x4, 0.0, x1 * x2],
            [x2 * x3, x1 * x3, x1 * x2, 0.0],
        ];
        for i in 0..4 {
            for j in 0..4 {
                h[i * 4 + j] = hh[i][j] - mu * p[i][j];
            }
        }
        true
    }
}

const HS71_X: [f64; 4] = [1.0, 4.742_999_4, 3.821_150_3, 1.379_408_2];
const HS71_F: f64 = 17.014_017_3;

/// `r` converged to the HS71 optimum: x within `x_tol`, f within `f_tol`.
fn assert_at_hs71_optimum(r: &SqpResult, x_tol: f64, f_tol: f64) {
    assert_eq!(r.stats.status, SqpStatus::Converged);
    for (x, xs) in r.x.iter().zip(HS71_X) {
        assert_abs_diff_eq!(*x, xs, epsilon = x_tol);
    }
    assert_abs_diff_eq!(r.stats.objective, HS71_F, epsilon = f_tol);
}

#[test]
fn hs71_exact_lagrangian_hessian() {
    let mut s = solver();
    let r = s.solve(
        &mut Hs71 {
            exact_hessian: true,
        },
        &[1.0, 5.0, 5.0, 1.0],
    );
    report("HS71 (exact Hessian)", &r);
    assert_at_hs71_optimum(&r, 1e-5, 1e-6);
    assert!(r.stats.constraint_violation <= 1e-6);
    // Lower bound on x1 active with a positive multiplier; both constraints active.
    assert!(r.multipliers.lower[0] > 0.1);
    assert!(r.multipliers.ineq[0] > 0.0);
    assert!(
        r.stats.iterations <= 20,
        "{} iterations",
        r.stats.iterations
    );
}

#[test]
fn hs71_psd_approximation() {
    let settings = SqpSettings {
        max_iterations: 200,
        ..SqpSettings::default()
    };
    let mut s = SqpSolver::new(settings).unwrap();
    let r = s.solve(
        &mut Hs71 {
            exact_hessian: false,
        },
        &[1.0, 5.0, 5.0, 1.0],
    );
    report("HS71 (PSD approximation)", &r);
    assert_at_hs71_optimum(&r, 1e-4, 1e-5);
}

// ---------------------------------------------------------------------------------------
// Hock–Schittkowski 35 (a convex QP)
// min 9 − 8x1 − 6x2 − 4x3 + 2x1² + 2x2² + x3² + 2x1x2 + 2x1x3
// s.t. x1 + x2 + 2x3 ≤ 3, x ≥ 0; x0 = (0.5, 0.5, 0.5). x* = (4/3, 7/9, 4/9), f* = 1/9.

struct Hs35;

impl Nlp for Hs35 {
    fn dims(&self) -> NlpDims {
        NlpDims::new(3, 0, 1)
    }
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(0.0);
        upper.fill(f64::INFINITY);
    }
    fn evaluate(
        &mut self,
        x: &[f64],
        level: EvalLevel,
        out: &mut NlpEval,
    ) -> Result<(), EvaluationError> {
        let [x1, x2, x3] = [x[0], x[1], x[2]];
        out.objective = 9.0 - 8.0 * x1 - 6.0 * x2 - 4.0 * x3
            + 2.0 * x1 * x1
            + 2.0 * x2 * x2
            + x3 * x3
            + 2.0 * x1 * x2
            + 2.0 * x1 * x3;
        out.c_ineq[0] = x1 + x2 + 2.0 * x3 - 3.0;
        if level == EvalLevel::ValuesAndDerivatives {
            out.gradient.copy_from_slice(&[
                -8.0 + 4.0 * x1 + 2.0 * x2 + 2.0 * x3,
                -6.0 + 4.0 * x2 + 2.0 * x1,
                -4.0 + 2.0 * x3 + 2.0 * x1,
            ]);
            out.hessian
                .copy_from_slice(&[4.0, 2.0, 2.0, 2.0, 4.0, 0.0, 2.0, 0.0, 2.0]);
            out.jac_ineq.copy_from_slice(&[1.0, 1.0, 2.0]);
        }
        Ok(())
    }
}

#[test]
fn hs35_convex_qp() {
    let mut s = solver();
    let r = s.solve(&mut Hs35, &[0.5, 0.5, 0.5]);
    report("HS35", &r);
    assert_eq!(r.stats.status, SqpStatus::Converged);
    assert_abs_diff_eq!(r.x[0], 4.0 / 3.0, epsilon = 1e-6);
    assert_abs_diff_eq!(r.x[1], 7.0 / 9.0, epsilon = 1e-6);
    assert_abs_diff_eq!(r.x[2], 4.0 / 9.0, epsilon = 1e-6);
    assert_abs_diff_eq!(r.stats.objective, 1.0 / 9.0, epsilon = 1e-8);
    // Multiplier of the linear constraint: ∇f + μ∇c = 0 gives μ = 2/9.
    assert_abs_diff_eq!(r.multipliers.ineq[0], 2.0 / 9.0, epsilon = 1e-6);
    // A QP with its exact Hessian: the first full step is optimal (Δ₀ = 1 covers it).
    assert!(r.stats.iterations <= 3, "{} iterations", r.stats.iterations);
}

// ---------------------------------------------------------------------------------------
// Rosenbrock on the unit disc: min (1 − x)² + 100 (y − x²)² s.t. x² + y² ≤ 1.
// x* ≈ (0.7864, 0.6177), f* ≈ 0.045674 (MATLAB fmincon documentation example).

struct RosenbrockDisc {
    exact_hessian: bool,
}

impl Nlp for RosenbrockDisc {
    fn dims(&self) -> NlpDims {
        NlpDims::new(2, 0, 1)
    }
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(f64::NEG_INFINITY);
        upper.fill(f64::INFINITY);
    }
    fn evaluate(
        &mut self,
        x: &[f64],
        level: EvalLevel,
        out: &mut NlpEval,
    ) -> Result<(), EvaluationError> {
        let (a, b) = (x[0], x[1]);
        // Residuals r = (1 − a, 10 (b − a²)); f = ‖r‖².
        let r = [1.0 - a, 10.0 * (b - a * a)];
        out.objective = r[0] * r[0] + r[1] * r[1];
        out.c_ineq[0] = a * a + b * b - 1.0;
        if level == EvalLevel::ValuesAndDerivatives {
            let j = [[-1.0, 0.0], [-20.0 * a, 10.0]];
            for c in 0..2 {
                out.gradient[c] = 2.0 * (r[0] * j[0][c] + r[1] * j[1][c]);
                for d in 0..2 {
                    out.hessian[c * 2 + d] = 2.0 * (j[0][c] * j[0][d] + j[1][c] * j[1][d]);
                }
            }
            out.jac_ineq.copy_from_slice(&[2.0 * a, 2.0 * b]);
        }
        Ok(())
    }
    fn lagrangian_hessian(&mut self, x: &[f64], m: &Multipliers, h: &mut [f64]) -> bool {
        if !self.exact_hessian {
            return false;
        }
        let (a, b) = (x[0], x[1]);
        let mu = m.ineq[0];
        h[0] = 2.0 - 400.0 * (b - a * a) + 800.0 * a * a + 2.0 * mu;
        h[1] = -400.0 * a;
        h[2] = -400.0 * a;
        h[3] = 200.0 + 2.0 * mu;
        true
    }
}

#[test]
fn rosenbrock_on_disc_gauss_newton_and_exact() {
    for exact in [false, true] {
        let mut s = solver();
        let r = s.solve(
            &mut RosenbrockDisc {
                exact_hessian: exact,
            },
            &[0.0, 0.0],
        );
        report(
            if exact {
                "Rosenbrock disc (exact Hessian)"
            } else {
                "Rosenbrock disc (Gauss-Newton)"
            },
            &r,
        );
        assert_eq!(r.stats.status, SqpStatus::Converged);
        assert_abs_diff_eq!(r.x[0], 0.786_415, epsilon = 1e-5);
        assert_abs_diff_eq!(r.x[1], 0.617_698, epsilon = 1e-5);
        assert_abs_diff_eq!(r.stats.objective, 0.045_674_8, epsilon = 1e-6);
        assert!(r.multipliers.ineq[0] > 0.0);
    }
}

// ---------------------------------------------------------------------------------------
// Starting infeasible: min (x − 2)² + (y − 1)² s.t. x² − y ≤ 0, x + y ≤ 2, from (3, −2)
// (violations 11 and –). x* = (1, 1), f* = 1, multipliers μ = (2/3, 2/3).

struct InfeasibleStart;

impl Nlp for InfeasibleStart {
    fn dims(&self) -> NlpDims {
        NlpDims::new(2, 0, 2)
    }
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(f64::NEG_INFINITY);
        upper.fill(f64::INFINITY);
    }
    fn evaluate(
        &mut self,
        x: &[f64],
        level: EvalLevel,
        out: &mut NlpEval,
    ) -> Result<(), EvaluationError> {
        let (a, b) = (x[0], x[1]);
        out.objective = (a - 2.0).powi(2) + (b - 1.0).powi(2);
        out.c_ineq[0] = a * a - b;
        out.c_ineq[1] = a + b - 2.0;
        if level == EvalLevel::ValuesAndDerivatives {
            out.gradient
                .copy_from_slice(&[2.0 * (a - 2.0), 2.0 * (b - 1.0)]);
            out.hessian.copy_from_slice(&[2.0, 0.0, 0.0, 2.0]);
            out.jac_ineq.copy_from_slice(&[2.0 * a, -1.0, 1.0, 1.0]);
        }
        Ok(())
    }
}

#[test]
fn starts_infeasible_reaches_feasible_optimum() {
    let mut s = solver();
    let r = s.solve(&mut InfeasibleStart, &[3.0, -2.0]);
    report("infeasible start", &r);
    assert!(r.history[0].constraint_violation > 10.0);
    assert_eq!(r.stats.status, SqpStatus::Converged);
    assert_abs_diff_eq!(r.x[0], 1.0, epsilon = 1e-6);
    assert_abs_diff_eq!(r.x[1], 1.0, epsilon = 1e-6);
    assert_abs_diff_eq!(r.stats.objective, 1.0, epsilon = 1e-6);
    assert_abs_diff_eq!(r.multipliers.ineq[0], 2.0 / 3.0, epsilon = 1e-5);
    assert_abs_diff_eq!(r.multipliers.ineq[1], 2.0 / 3.0, epsilon = 1e-5);
}

// ---------------------------------------------------------------------------------------
// Infeasible constraint sets.

/// x² + y² ≤ 1 and x ≥ 3 (as 3 − x ≤ 0): no feasible point; the l1 infeasibility
/// (x² + y² − 1)⁺ + (3 − x)⁺ is minimal at (1, 0) with value 2.
struct DiscAndHalfPlane;

impl Nlp for DiscAndHalfPlane {
    fn dims(&self) -> NlpDims {
        NlpDims::new(2, 0, 2)
    }
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(f64::NEG_INFINITY);
        upper.fill(f64::INFINITY);
    }
    fn evaluate(
        &mut self,
        x: &[f64],
        level: EvalLevel,
        out: &mut NlpEval,
    ) -> Result<(), EvaluationError> {
        out.objective = x[0] + x[1];
        out.c_ineq[0] = x[0] * x[0] + x[1] * x[1] - 1.0;
        out.c_ineq[1] = 3.0 - x[0];
        if level == EvalLevel::ValuesAndDerivatives {
            out.gradient.copy_from_slice(&[1.0, 1.0]);
            out.hessian.fill(0.0);
            out.jac_ineq
                .copy_from_slice(&[2.0 * x[0], 2.0 * x[1], -1.0, 0.0]);
        }
        Ok(())
    }
}

/// x² + 1 = 0 (impossible) with a free objective.
struct ImpossibleEquality;

impl Nlp for ImpossibleEquality {
    fn dims(&self) -> NlpDims {
        NlpDims::new(1, 1, 0)
    }
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(f64::NEG_INFINITY);
        upper.fill(f64::INFINITY);
    }
    fn evaluate(
        &mut self,
        x: &[f64],
        level: EvalLevel,
        out: &mut NlpEval,
    ) -> Result<(), EvaluationError> {
        out.objective = 0.5 * (x[0] - 3.0).powi(2);
        out.c_eq[0] = x[0] * x[0] + 1.0;
        if level == EvalLevel::ValuesAndDerivatives {
            out.gradient[0] = x[0] - 3.0;
            out.hessian[0] = 1.0;
            out.jac_eq[0] = 2.0 * x[0];
        }
        Ok(())
    }
}

/// Under both steering rules (the fraction rule skips the feasibility QP only when the
/// penalty step has already made progress, so the infeasibility stop still comes).
#[test]
fn infeasible_constraint_set_is_reported() {
    for exact in [true, false] {
        let mut s = steering_solver(exact, QpSettings::default().method);
        let r = s.solve(&mut DiscAndHalfPlane, &[0.0, 0.5]);
        report("disc and half-plane", &r);
        assert_eq!(r.stats.status, SqpStatus::Infeasible, "exact {exact}");
        assert!(r.stats.constraint_violation > 1.0);
        assert!(r.x.iter().all(|v| v.is_finite()));
        // The minimiser of the l1 infeasibility is (1, 0) (violation 2 of the half-plane).
        assert_abs_diff_eq!(r.x[0], 1.0, epsilon = 1e-3);
        assert_abs_diff_eq!(r.x[1], 0.0, epsilon = 1e-3);

        let r = s.solve(&mut ImpossibleEquality, &[1.0]);
        report("x² + 1 = 0", &r);
        assert_eq!(r.stats.status, SqpStatus::Infeasible, "exact {exact}");
        assert_abs_diff_eq!(r.x[0], 0.0, epsilon = 1e-3);
    }
}

// ---------------------------------------------------------------------------------------
// Failed evaluations.

/// min (x − 1.2)² + (y − 0.7)² with an underestimated Hessian (0.5 I instead of 2 I), so
/// the QP steps overshoot by 4×; evaluation fails ("simulation diverged") for x > 1.5 and
/// returns NaN for y > 1.5.
struct FailsFarOut {
    failures: usize,
}

impl Nlp for FailsFarOut {
    fn dims(&self) -> NlpDims {
        NlpDims::new(2, 0, 0)
    }
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(f64::NEG_INFINITY);
        upper.fill(f64::INFINITY);
    }
    fn evaluate(
        &mut self,
        x: &[f64],
        level: EvalLevel,
        out: &mut NlpEval,
    ) -> Result<(), EvaluationError> {
        if x[0] > 1.5 {
            self.failures += 1;
            return Err(EvaluationError::new("simulation diverged"));
        }
        if x[1] > 1.5 {
            self.failures += 1;
            out.objective = f64::NAN;
            return Ok(());
        }
        out.objective = (x[0] - 1.2).powi(2) + (x[1] - 0.7).powi(2);
        if level == EvalLevel::ValuesAndDerivatives {
            out.gradient
                .copy_from_slice(&[2.0 * (x[0] - 1.2), 2.0 * (x[1] - 0.7)]);
            out.hessian.copy_from_slice(&[0.5, 0.0, 0.0, 0.5]);
        }
        Ok(())
    }
}

#[test]
fn failed_evaluations_shrink_the_step() {
    let settings = SqpSettings {
        trust_radius_initial: 10.0,
        ..SqpSettings::default()
    };
    let mut s = SqpSolver::new(settings).unwrap();
    let mut nlp = FailsFarOut { failures: 0 };
    let r = s.solve(&mut nlp, &[0.0, 0.0]);
    report("failing evaluations", &r);
    assert_eq!(r.stats.status, SqpStatus::Converged);
    assert_abs_diff_eq!(r.x[0], 1.2, epsilon = 1e-6);
    assert_abs_diff_eq!(r.x[1], 0.7, epsilon = 1e-6);
    assert!(nlp.failures >= 1);
    assert!(
        r.history
            .iter()
            .any(|it| it.evaluation_failed && !it.accepted)
    );
    // Every failure was followed by a smaller trust region.
    for pair in r.history.windows(2) {
        if pair[0].evaluation_failed && !pair[0].accepted {
            assert!(pair[1].trust_radius < pair[0].trust_radius);
        }
    }
}

#[test]
fn failed_initial_evaluation_is_a_status_not_a_panic() {
    let mut s = solver();
    let mut nlp = FailsFarOut { failures: 0 };
    let r = s.solve(&mut nlp, &[2.0, 0.0]);
    assert_eq!(r.stats.status, SqpStatus::EvaluationFailed);
    assert_eq!(r.x, vec![2.0, 0.0]);
    let r = s.solve(&mut nlp, &[0.0]);
    assert_eq!(r.stats.status, SqpStatus::InvalidProblem);
    let r = s.solve(&mut nlp, &[f64::NAN, 0.0]);
    assert_eq!(r.stats.status, SqpStatus::InvalidProblem);
}

// ---------------------------------------------------------------------------------------
// Degenerate (redundant) equalities:
// min x² + y² + z² s.t. x + y + z = 1, 2x + 2y + 2z = 2, x y z-free, and the nonlinear
// duplicate (x − y)² = 0 whose Jacobian vanishes at the solution. x* = (1/3, 1/3, 1/3).

struct Redundant;

impl Nlp for Redundant {
    fn dims(&self) -> NlpDims {
        NlpDims::new(3, 3, 0)
    }
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(f64::NEG_INFINITY);
        upper.fill(f64::INFINITY);
    }
    fn evaluate(
        &mut self,
        x: &[f64],
        level: EvalLevel,
        out: &mut NlpEval,
    ) -> Result<(), EvaluationError> {
        out.objective = x.iter().map(|v| v * v).sum();
        let s: f64 = x.iter().sum();
        out.c_eq[0] = s - 1.0;
        out.c_eq[1] = 2.0 * s - 2.0;
        out.c_eq[2] = (x[0] - x[1]).powi(2);
        if level == EvalLevel::ValuesAndDerivatives {
            for i in 0..3 {
                out.gradient[i] = 2.0 * x[i];
            }
            out.hessian.fill(0.0);
            for i in 0..3 {
                out.hessian[i * 3 + i] = 2.0;
            }
            let d = 2.0 * (x[0] - x[1]);
            out.jac_eq
                .copy_from_slice(&[1.0, 1.0, 1.0, 2.0, 2.0, 2.0, d, -d, 0.0]);
        }
        Ok(())
    }
}

#[test]
fn redundant_equalities() {
    let mut s = solver();
    let r = s.solve(&mut Redundant, &[1.0, -0.5, 2.0]);
    report("redundant equalities", &r);
    assert!(r.stats.status.is_success(), "{:?}", r.stats.status);
    for v in &r.x {
        assert_abs_diff_eq!(*v, 1.0 / 3.0, epsilon = 1e-4);
    }
    assert_abs_diff_eq!(r.stats.objective, 1.0 / 3.0, epsilon = 1e-6);
    // λ₁ + 2λ₂ = −2/3 whichever split the QP chose.
    let m = &r.multipliers.eq;
    assert_abs_diff_eq!(m[0] + 2.0 * m[1], -2.0 / 3.0, epsilon = 1e-5);
}

// ---------------------------------------------------------------------------------------
// Nonlinear least squares with a Gauss-Newton Hessian: fit y = a·exp(b·t) to exact data
// (a = 2, b = −1.5), then with the bound b ≤ −1.6 active.

struct ExpFit {
    t: Vec<f64>,
    y: Vec<f64>,
    b_max: f64,
}

impl ExpFit {
    fn new(b_max: f64) -> Self {
        let t: Vec<f64> = (0..12).map(|k| 0.25 * k as f64).collect();
        let y = t.iter().map(|t| 2.0 * (-1.5 * t).exp()).collect();
        Self { t, y, b_max }
    }
}

impl Nlp for ExpFit {
    fn dims(&self) -> NlpDims {
        NlpDims::new(2, 0, 0)
    }
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(f64::NEG_INFINITY);
        upper[0] = f64::INFINITY;
        upper[1] = self.b_max;
    }
    fn evaluate(
        &mut self,
        x: &[f64],
        level: EvalLevel,
        out: &mut NlpEval,
    ) -> Result<(), EvaluationError> {
        let (a, b) = (x[0], x[1]);
        out.objective = 0.0;
        out.gradient.fill(0.0);
        out.hessian.fill(0.0);
        for (t, y) in self.t.iter().zip(&self.y) {
            let e = (b * t).exp();
            let r = a * e - y;
            out.objective += 0.5 * r * r;
            if level == EvalLevel::ValuesAndDerivatives {
                let j = [e, a * t * e];
                for c in 0..2 {
                    out.gradient[c] += r * j[c];
                    for d in 0..2 {
                        out.hessian[c * 2 + d] += j[c] * j[d];
                    }
                }
            }
        }
        Ok(())
    }
}

#[test]
fn gauss_newton_least_squares() {
    let mut s = solver();
    let r = s.solve(&mut ExpFit::new(f64::INFINITY), &[1.0, 0.0]);
    report("exponential fit (Gauss-Newton)", &r);
    assert_eq!(r.stats.status, SqpStatus::Converged);
    assert_abs_diff_eq!(r.x[0], 2.0, epsilon = 1e-7);
    assert_abs_diff_eq!(r.x[1], -1.5, epsilon = 1e-7);
    assert!(r.stats.objective < 1e-14);

    // Bound active: the multiplier of b ≤ −1.6 is the gradient there.
    let r = s.solve(&mut ExpFit::new(-1.6), &[1.0, -2.0]);
    report("exponential fit, b ≤ −1.6", &r);
    assert_eq!(r.stats.status, SqpStatus::Converged);
    assert_abs_diff_eq!(r.x[1], -1.6, epsilon = 1e-8);
    assert!(r.multipliers.upper[1] > 1e-3);
    assert_eq!(r.multipliers.lower[1], 0.0);
    assert!(r.stats.kkt_residual <= 1e-6);
}

// ---------------------------------------------------------------------------------------
// Structure reuse.

#[test]
fn same_dims_reuse_the_clarabel_structure() {
    let mut s = solver();
    let r1 = s.solve(&mut Hs35, &[0.5, 0.5, 0.5]);
    assert_eq!(r1.stats.qp_rebuilds, 1);
    assert_eq!(s.qp_builds(), 1);
    // Same dims, other start: values updated in place, no new Clarabel solver.
    let r2 = s.solve(&mut Hs35, &[2.0, 0.0, 1.0]);
    assert_eq!(r2.stats.status, SqpStatus::Converged);
    assert_eq!(r2.stats.qp_rebuilds, 0);
    assert_eq!(s.qp_builds(), 1);
    assert_abs_diff_eq!(r2.stats.objective, 1.0 / 9.0, epsilon = 1e-8);
    // Another size builds a second structure; coming back to HS35 reuses the first.
    let r3 = s.solve(&mut InfeasibleStart, &[3.0, -2.0]);
    assert_eq!(r3.stats.qp_rebuilds, 1);
    assert_eq!(s.qp_builds(), 2);
    assert_eq!(s.cached_structures(), 2);
    let mut out = r1.clone();
    s.solve_into(&mut Hs35, &[0.5, 0.5, 0.5], &mut out);
    assert_eq!(out.stats.qp_rebuilds, 0);
    assert_eq!(s.qp_builds(), 2);
    // The equilibration of a reused structure was computed from the first QP it saw, so
    // the results agree to solver accuracy rather than bit for bit.
    for (a, b) in out.x.iter().zip(&r1.x) {
        assert_abs_diff_eq!(*a, *b, epsilon = 1e-8);
    }
    assert_eq!(out.stats.iterations, r1.stats.iterations);
}

#[test]
fn history_is_consistent_with_totals() {
    let mut s = solver();
    let r = s.solve(
        &mut Hs71 {
            exact_hessian: true,
        },
        &[1.0, 5.0, 5.0, 1.0],
    );
    assert_eq!(r.history.len(), r.stats.iterations);
    let qp_solves: u32 = r.history.iter().map(|h| h.qp_solves).sum();
    let qp_iterations: u32 = r.history.iter().map(|h| h.qp_iterations).sum();
    assert_eq!(qp_solves as usize, r.stats.qp_solves);
    assert_eq!(qp_iterations as usize, r.stats.qp_iterations);
    assert!(
        r.history
            .iter()
            .all(|h| h.trust_radius > 0.0 && h.penalty > 0.0)
    );
    assert!(r.stats.qp_time <= r.stats.total_time);
    // Merit never increases between accepted iterates at a fixed penalty.
    for (a, b) in r.history.iter().zip(r.history.iter().skip(1)) {
        if a.accepted && a.penalty == b.penalty {
            assert!(b.merit <= a.merit + 1e-12);
        }
    }
}

#[test]
fn iteration_and_time_limits_give_statuses() {
    let settings = SqpSettings {
        max_iterations: 2,
        ..SqpSettings::default()
    };
    let mut s = SqpSolver::new(settings).unwrap();
    let r = s.solve(
        &mut Hs71 {
            exact_hessian: true,
        },
        &[1.0, 5.0, 5.0, 1.0],
    );
    assert_eq!(r.stats.status, SqpStatus::MaxIterations);
    assert_eq!(r.stats.iterations, 2);
    assert!(r.x.iter().all(|v| (1.0..=5.0).contains(v)));

    let settings = SqpSettings {
        max_wall_time: Some(std::time::Duration::from_nanos(1)),
        ..SqpSettings::default()
    };
    let mut s = SqpSolver::new(settings).unwrap();
    let r = s.solve(
        &mut Hs71 {
            exact_hessian: true,
        },
        &[1.0, 5.0, 5.0, 1.0],
    );
    assert_eq!(r.stats.status, SqpStatus::TimeLimit);

    let bad = SqpSettings {
        tol_kkt: -1.0,
        ..SqpSettings::default()
    };
    assert!(SqpSolver::new(bad).is_err());
}

// ---------------------------------------------------------------------------------------
// An MPC-sized problem: single-shooting swing-up of a pendulum, θ'' = u − sin θ, explicit
// Euler with dt = 0.1 over N = 50 steps; minimise ½ Σ dt·u² subject to θ_N = π, ω_N = 0,
// −1 ≤ θ_k ≤ 3.3 (k = 1..N, 100 inequalities) and |u| ≤ 2. Exact Jacobians by forward
// sensitivities; the Hessian of the objective is exact (dt·I) and that of the constraints
// is left out (Gauss-Newton-like).

struct Pendulum {
    theta0: f64,
    omega0: f64,
    theta: Vec<f64>,
    s_theta: Vec<f64>,
    s_omega: Vec<f64>,
}

const PEND_N: usize = 50;
const PEND_DT: f64 = 0.1;

impl Pendulum {
    fn new(theta0: f64, omega0: f64) -> Self {
        Self {
            theta0,
            omega0,
            theta: vec![0.0; PEND_N + 1],
            s_theta: vec![0.0; (PEND_N + 1) * PEND_N],
            s_omega: vec![0.0; (PEND_N + 1) * PEND_N],
        }
    }

    /// One Euler step of the plant.
    fn step(theta: f64, omega: f64, u: f64) -> (f64, f64) {
        (theta + PEND_DT * omega, omega + PEND_DT * (u - theta.sin()))
    }
}

impl Nlp for Pendulum {
    fn dims(&self) -> NlpDims {
        NlpDims::new(PEND_N, 2, 2 * PEND_N)
    }
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(-2.0);
        upper.fill(2.0);
    }
    fn evaluate(
        &mut self,
        u: &[f64],
        level: EvalLevel,
        out: &mut NlpEval,
    ) -> Result<(), EvaluationError> {
        let n = PEND_N;
        let (mut th, mut om) = (self.theta0, self.omega0);
        self.s_theta[..n].fill(0.0);
        self.s_omega[..n].fill(0.0);
        self.theta[0] = th;
        for k in 0..n {
            let c = th.cos();
            // Sensitivities of step k + 1 from those of step k (row k, columns j).
            for j in 0..n {
                let st = self.s_theta[k * n + j];
                let so = self.s_omega[k * n + j];
                self.s_theta[(k + 1) * n + j] = st + PEND_DT * so;
                self.s_omega[(k + 1) * n + j] =
                    so + PEND_DT * (if j == k { 1.0 } else { 0.0 } - c * st);
            }
            (th, om) = Self::step(th, om, u[k]);
            self.theta[k + 1] = th;
        }
        out.objective = 0.5 * PEND_DT * u.iter().map(|v| v * v).sum::<f64>();
        out.c_eq[0] = th - std::f64::consts::PI;
        out.c_eq[1] = om;
        for k in 0..n {
            out.c_ineq[2 * k] = -1.0 - self.theta[k + 1];
            out.c_ineq[2 * k + 1] = self.theta[k + 1] - 3.3;
        }
        if level == EvalLevel::ValuesAndDerivatives {
            for j in 0..n {
                out.gradient[j] = PEND_DT * u[j];
            }
            out.hessian.fill(0.0);
            for j in 0..n {
                out.hessian[j * n + j] = PEND_DT;
            }
            out.jac_eq[..n].copy_from_slice(&self.s_theta[n * n..(n + 1) * n]);
            out.jac_eq[n..].copy_from_slice(&self.s_omega[n * n..(n + 1) * n]);
            for k in 0..n {
                for j in 0..n {
                    let s = self.s_theta[(k + 1) * n + j];
                    out.jac_ineq[2 * k * n + j] = -s;
                    out.jac_ineq[(2 * k + 1) * n + j] = s;
                }
            }
        }
        Ok(())
    }
}

#[test]
fn pendulum_swing_up_and_receding_horizon_warm_start() {
    let mut s = solver();
    let mut nlp = Pendulum::new(0.0, 0.0);
    let r = s.solve(&mut nlp, &[0.0; PEND_N]);
    report("pendulum swing-up (50 variables, 2 eq, 100 ineq)", &r);
    assert_eq!(r.stats.status, SqpStatus::Converged);
    assert!(r.stats.constraint_violation <= 1e-6);
    // Terminal state reached, by simulating the returned controls.
    let (mut th, mut om) = (0.0, 0.0);
    for u in &r.x {
        assert!(u.abs() <= 2.0 + 1e-12);
        (th, om) = Pendulum::step(th, om, *u);
        assert!((-1.0 - 1e-6..=3.3 + 1e-6).contains(&th));
    }
    assert_abs_diff_eq!(th, std::f64::consts::PI, epsilon = 1e-6);
    assert_abs_diff_eq!(om, 0.0, epsilon = 1e-6);

    // Receding horizon: apply u₀, re-plan from the new state with the shifted plan.
    let (th1, om1) = Pendulum::step(0.0, 0.0, r.x[0]);
    let mut shifted: Vec<f64> = r.x[1..].to_vec();
    shifted.push(0.0);
    let mut next = Pendulum::new(th1, om1);
    let r2 = s.solve(&mut next, &shifted);
    report("pendulum, next MPC step (warm start)", &r2);
    assert_eq!(r2.stats.status, SqpStatus::Converged);
    assert_eq!(r2.stats.qp_rebuilds, 0);
    assert!(r2.stats.iterations < r.stats.iterations);
}

#[test]
fn acceptable_level_early_exit() {
    let settings = SqpSettings {
        acceptable_iterations: 2,
        acceptable_kkt: 1e-2,
        ..SqpSettings::default()
    };
    let mut s = SqpSolver::new(settings).unwrap();
    let r = s.solve(&mut Pendulum::new(0.0, 0.0), &[0.0; PEND_N]);
    report("pendulum, acceptable after 2 acceptable iterates", &r);
    assert_eq!(r.stats.status, SqpStatus::AcceptableLevel);
    assert!(r.stats.status.is_success());
    assert!(r.stats.constraint_violation <= 1e-6);
    assert!(r.stats.kkt_residual <= 1e-2 && r.stats.kkt_residual > 1e-6);
    let full = solver().solve(&mut Pendulum::new(0.0, 0.0), &[0.0; PEND_N]);
    assert!(r.stats.iterations < full.stats.iterations);
}

/// QP row screening (only rows that can be active inside the trust-region box go to
/// Clarabel) reaches the same optimum: the swing-up's Hessian is positive definite, so its
/// optimum is one point.
#[test]
fn screened_qp_rows_reach_the_same_swing_up() {
    let screened = SqpSettings {
        qp: QpSettings {
            screen_inactive_rows: true,
            ..QpSettings::default()
        },
        ..SqpSettings::default()
    };
    let r = SqpSolver::new(screened)
        .unwrap()
        .solve(&mut Pendulum::new(0.0, 0.0), &[0.0; PEND_N]);
    report("pendulum swing-up, screened QP rows", &r);
    let full = solver().solve(&mut Pendulum::new(0.0, 0.0), &[0.0; PEND_N]);
    assert_eq!(r.stats.status, SqpStatus::Converged);
    assert!(r.stats.constraint_violation <= 1e-6);
    assert_abs_diff_eq!(r.stats.objective, full.stats.objective, epsilon = 1e-6);
    for (a, b) in r.x.iter().zip(&full.x) {
        assert_abs_diff_eq!(*a, *b, epsilon = 1e-4);
    }
}

/// A Hessian hook that produces NaN ends the solve with a status, at the last good point.
struct NanHessian;

impl Nlp for NanHessian {
    fn dims(&self) -> NlpDims {
        NlpDims::new(1, 0, 0)
    }
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(f64::NEG_INFINITY);
        upper.fill(f64::INFINITY);
    }
    fn evaluate(
        &mut self,
        x: &[f64],
        _level: EvalLevel,
        out: &mut NlpEval,
    ) -> Result<(), EvaluationError> {
        out.objective = (x[0] - 1.0).powi(2);
        out.gradient[0] = 2.0 * (x[0] - 1.0);
        out.hessian[0] = 2.0;
        Ok(())
    }
    fn lagrangian_hessian(&mut self, _x: &[f64], _m: &Multipliers, h: &mut [f64]) -> bool {
        h[0] = f64::NAN;
        true
    }
}

#[test]
fn non_finite_hessian_is_a_status() {
    let r = solver().solve(&mut NanHessian, &[3.0]);
    assert_eq!(r.stats.status, SqpStatus::EvaluationFailed);
    assert_eq!(r.x, vec![3.0]);
}

#[test]
fn start_outside_bounds_is_clamped() {
    let r = solver().solve(
        &mut Hs71 {
            exact_hessian: true,
        },
        &[0.0, 7.0, 5.0, -1.0],
    );
    report("HS71 from outside the bounds", &r);
    assert_eq!(r.stats.status, SqpStatus::Converged);
    assert_abs_diff_eq!(r.stats.objective, HS71_F, epsilon = 1e-6);
    assert_eq!(r.history[0].objective, 1.0 * 1.0 * (1.0 + 5.0 + 5.0) + 5.0);
}

#[test]
fn solver_can_move_between_threads() {
    fn is_send<T: Send>(_: &T) {}
    let s = solver();
    is_send(&s);
    let handle = std::thread::spawn(move || {
        let mut s = s;
        s.solve(&mut Hs35, &[0.5, 0.5, 0.5]).stats.status
    });
    assert_eq!(handle.join().unwrap(), SqpStatus::Converged);
}

/// The SQP over the dense interior point (`QpMethod::DenseInteriorPoint`) reaches the same
/// optima as over Clarabel: HS71 (exact Hessian), HS35 (a convex QP, one SQP step) and the
/// pendulum swing-up (50 variables, 2 equalities, 100 inequalities, elastic rows active
/// early on), with and without screening.
#[test]
fn dense_interior_point_reaches_the_same_optima() {
    for screen in [false, true] {
        let settings = SqpSettings {
            qp: QpSettings {
                method: QpMethod::DenseInteriorPoint,
                screen_inactive_rows: screen,
                ..QpSettings::default()
            },
            ..SqpSettings::default()
        };
        let mut dense = SqpSolver::new(settings).unwrap();

        let hs71 = dense.solve(
            &mut Hs71 {
                exact_hessian: true,
            },
            &[1.0, 5.0, 5.0, 1.0],
        );
        report("HS71, dense interior point", &hs71);
        assert_at_hs71_optimum(&hs71, 1e-5, 1e-6);

        let hs35 = dense.solve(&mut Hs35, &[0.5, 0.5, 0.5]);
        assert_eq!(hs35.stats.status, SqpStatus::Converged);
        for (x, xs) in hs35.x.iter().zip([4.0 / 3.0, 7.0 / 9.0, 4.0 / 9.0]) {
            assert_abs_diff_eq!(*x, xs, epsilon = 1e-6);
        }

        let swing = dense.solve(&mut Pendulum::new(0.0, 0.0), &[0.0; PEND_N]);
        report("pendulum swing-up, dense interior point", &swing);
        let reference = solver().solve(&mut Pendulum::new(0.0, 0.0), &[0.0; PEND_N]);
        assert_eq!(swing.stats.status, SqpStatus::Converged);
        assert!(swing.stats.constraint_violation <= 1e-6);
        assert_abs_diff_eq!(
            swing.stats.objective,
            reference.stats.objective,
            epsilon = 1e-6
        );
        for (a, b) in swing.x.iter().zip(&reference.x) {
            assert_abs_diff_eq!(*a, *b, epsilon = 1e-4);
        }
    }
}

// ---------------------------------------------------------------------------------------
// The steering rule when full linearised feasibility is within reach.

/// min w (x² + y²) s.t. x + y = 1 from the origin (w = `weight`). The trust region admits a
/// step onto the line, so the best linearised infeasibility is 0. With w = 50 the first
/// penalty step, at ν = 10, reaches (0.1, 0.1): 20 % of the way. N&W's rule as written
/// demands all of it and raises ν; the fraction rule (ε₁ = 0.1 of the best decrease) keeps
/// ν = 10. Both converge to (0.5, 0.5).
struct SteepLine {
    weight: f64,
}

impl Nlp for SteepLine {
    fn dims(&self) -> NlpDims {
        NlpDims::new(2, 1, 0)
    }
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(f64::NEG_INFINITY);
        upper.fill(f64::INFINITY);
    }
    fn evaluate(
        &mut self,
        x: &[f64],
        level: EvalLevel,
        out: &mut NlpEval,
    ) -> Result<(), EvaluationError> {
        let w = self.weight;
        out.objective = w * (x[0] * x[0] + x[1] * x[1]);
        out.c_eq[0] = x[0] + x[1] - 1.0;
        if level == EvalLevel::ValuesAndDerivatives {
            out.gradient
                .copy_from_slice(&[2.0 * w * x[0], 2.0 * w * x[1]]);
            out.hessian.copy_from_slice(&[2.0 * w, 0.0, 0.0, 2.0 * w]);
            out.jac_eq.copy_from_slice(&[1.0, 1.0]);
        }
        Ok(())
    }
}

#[test]
fn the_fraction_steering_rule_keeps_the_penalty_when_feasibility_is_within_reach() {
    for method in [QpMethod::Clarabel, QpMethod::DenseInteriorPoint] {
        let solve = |exact: bool| {
            steering_solver(exact, method).solve(&mut SteepLine { weight: 50.0 }, &[0.0, 0.0])
        };
        let (exact, fraction) = (solve(true), solve(false));
        report("steep line, exact steering", &exact);
        report("steep line, fraction steering", &fraction);
        assert_eq!(fraction.history[0].penalty, 10.0, "{method:?}");
        assert!(exact.history[0].penalty >= 100.0, "{method:?}");
        // The fraction rule's first step removes 20 % ≥ ε₁ of the infeasibility: no
        // feasibility QP. The exact rule needs it (and the re-solves at higher ν).
        assert_eq!(fraction.history[0].qp_solves, 1, "{method:?}");
        assert!(exact.history[0].qp_solves >= 3, "{method:?}");
        for r in [&exact, &fraction] {
            assert_eq!(r.stats.status, SqpStatus::Converged, "{method:?}");
            assert_abs_diff_eq!(r.x[0], 0.5, epsilon = 1e-6);
            assert_abs_diff_eq!(r.x[1], 0.5, epsilon = 1e-6);
        }
    }
}

/// The fraction rule still measures the best achievable decrease when the first penalty step
/// falls short of ε₁ of the infeasibility: with w = 500 the step at ν = 10 reaches 2 % of the
/// way, so the feasibility QP runs and ν is raised (to 100, where the step reaches 20 %).
#[test]
fn the_fraction_steering_rule_raises_the_penalty_for_a_step_short_of_its_fraction() {
    for method in [QpMethod::Clarabel, QpMethod::DenseInteriorPoint] {
        let result =
            steering_solver(false, method).solve(&mut SteepLine { weight: 500.0 }, &[0.0, 0.0]);
        report("steeper line, fraction steering", &result);
        let first = &result.history[0];
        assert!(first.qp_solves >= 3, "{method:?}: {}", first.qp_solves);
        assert!(first.penalty >= 100.0, "{method:?}: {}", first.penalty);
        assert_eq!(result.stats.status, SqpStatus::Converged, "{method:?}");
        assert_abs_diff_eq!(result.x[0], 0.5, epsilon = 1e-6);
        assert_abs_diff_eq!(result.x[1], 0.5, epsilon = 1e-6);
    }
}

// ---------------------------------------------------------------------------------------
// The stall test: min x² s.t. x = 10 from x = 0, the trust radius held at `radius`, so each
// iteration removes at most `radius` of the violation.

struct FarEquality;

impl Nlp for FarEquality {
    fn dims(&self) -> NlpDims {
        NlpDims::new(1, 1, 0)
    }
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(f64::NEG_INFINITY);
        upper.fill(f64::INFINITY);
    }
    fn evaluate(
        &mut self,
        x: &[f64],
        level: EvalLevel,
        out: &mut NlpEval,
    ) -> Result<(), EvaluationError> {
        out.objective = x[0] * x[0];
        out.c_eq[0] = x[0] - 10.0;
        if level == EvalLevel::ValuesAndDerivatives {
            out.gradient[0] = 2.0 * x[0];
            out.hessian[0] = 2.0;
            out.jac_eq[0] = 1.0;
        }
        Ok(())
    }
}

fn far_equality(radius: f64, stall_iterations: usize, max_iterations: usize) -> SqpResult {
    far_equality_from(0.0, radius, stall_iterations, max_iterations)
}

fn far_equality_from(
    start: f64,
    radius: f64,
    stall_iterations: usize,
    max_iterations: usize,
) -> SqpResult {
    let settings = SqpSettings {
        trust_radius_initial: radius,
        trust_radius_max: radius,
        stall_iterations,
        max_iterations,
        ..SqpSettings::default()
    };
    let mut solver = SqpSolver::new(settings).expect("valid settings");
    solver.solve(&mut FarEquality, &[start])
}

#[test]
fn an_infeasible_crawl_stops_as_stalled() {
    // 1e-3 per iteration: 0.5 % of the violation in 50 iterations.
    let crawl = far_equality(1e-3, 50, 400);
    report("crawl", &crawl);
    assert_eq!(crawl.stats.status, SqpStatus::Stalled);
    assert_eq!(crawl.stats.iterations, 50);
    assert_abs_diff_eq!(
        crawl.history[49].constraint_violation,
        9.951,
        epsilon = 1e-6
    );
    // Off, the same crawl runs to its cap.
    let capped = far_equality(1e-3, 0, 400);
    assert_eq!(capped.stats.status, SqpStatus::MaxIterations);
    assert_eq!(capped.stats.iterations, 400);
    // 0.05 per iteration: a quarter of the violation in 50 iterations, more than 5 %, so the
    // same test lets it walk the whole way.
    let steady = far_equality(0.05, 50, 400);
    report("steady", &steady);
    assert_eq!(steady.stats.status, SqpStatus::Converged);
    assert_abs_diff_eq!(steady.x[0], 10.0, epsilon = 1e-6);
    // A crawl below `stall_violation` (1e-3 by default) is left alone: from 5e-4 short of the
    // target at 1e-7 per iteration (1 % in 50 iterations) it runs to its cap.
    let near = far_equality_from(10.0 - 5e-4, 1e-7, 50, 120);
    assert_eq!(near.stats.status, SqpStatus::MaxIterations);
    assert!(near.history[119].constraint_violation < 1e-3);
    // And a problem that converges at once is untouched.
    let free = far_equality(100.0, 50, 400);
    assert_eq!(free.stats.status, SqpStatus::Converged);
    assert!(free.stats.iterations < 10);
}

#[test]
fn stall_settings_are_validated() {
    for fraction in [0.0, 1.0, f64::NAN] {
        let settings = SqpSettings {
            stall_fraction: fraction,
            ..SqpSettings::default()
        };
        assert!(SqpSolver::new(settings).is_err(), "fraction {fraction}");
    }
    let settings = SqpSettings {
        stall_violation: 0.0,
        ..SqpSettings::default()
    };
    assert!(SqpSolver::new(settings).is_err());
}
