//! A sequential quadratic programming (SQP) solver over Clarabel or a dense interior point;
//! it knows nothing about gait.
//!
//! # Problem
//!
//! Small dense nonlinear programs (tens of variables, a few equalities, hundreds of
//! inequalities), solved hundreds of times per simulated second by the MPC:
//!
//! ```text
//! minimise f(x)  subject to  c_eq(x) = 0,  c_ineq(x) ≤ 0,  lower ≤ x ≤ upper
//! ```
//!
//! with values and dense first derivatives from the problem ([`Nlp`]) and a symmetric
//! positive semidefinite Hessian approximation (Gauss-Newton for least-squares costs, or the
//! exact Hessian of the Lagrangian when it is PSD; an indefinite matrix is shifted by a
//! multiple of the identity until its Cholesky factorisation succeeds).
//!
//! # Method: Sl1QP, a trust-region SQP on the l1 exact penalty (N&W §18.5)
//!
//! At the iterate x_k, the QP subproblem ([`ElasticQp`]) minimises the l1-penalty model
//!
//! ```text
//! q_ν(d) = gᵀd + ½dᵀ(H + δI)d + ν·m(d),   m(d) = ‖c_eq + J_eq d‖₁ + ‖max(c_ineq + J_ineq d, 0)‖₁
//! ```
//!
//! over the box `max(lower − x, −Δs) ≤ d ≤ min(upper − x, Δs)` (variable bounds merged with
//! the scaled max-norm trust region of radius Δ, scale s from [`Nlp::variable_scaling`]),
//! written with elastic slacks so that it is always feasible and, H being PSD and the box
//! finite, always bounded. Its solution is judged by the l1 merit function
//! `φ_ν(x) = f(x) + ν·(‖c_eq(x)‖₁ + ‖max(c_ineq(x), 0)‖₁)` (Nocedal & Wright, *Numerical
//! Optimization*, 2nd ed., §18.5; Fletcher's Sl1QP): the ratio ρ = (φ(x) − φ(x + d)) /
//! (q_ν(0) − q_ν(d)) accepts the step when ρ ≥ η (`accept_ratio`), doubles Δ when ρ ≥ ¾ and
//! the step reached the boundary, halves it when ρ < ¼, and sets Δ ← ¼·min(Δ, ‖d‖) on
//! rejection. A rejected step first gets one second-order correction (the same QP with the
//! constraint constants `c(x + d) − J d`, Fletcher; N&W §18.5), against the Maratos effect.
//!
//! The penalty ν follows the steering rules of N&W Algorithm 18.5 (Byrd, Nocedal & Waltz):
//! if the step leaves linearised infeasibility, a feasibility QP (ν → ∞: minimise m(d)
//! alone) measures the best achievable m; ν is raised ×`penalty_increase` until the step
//! reaches linearised feasibility when that is possible, or else achieves a fraction ε₁ of
//! the best decrease; finally ν is raised so that `q_ν(0) − q_ν(d) ≥ ε₂ ν (m(0) − m(d))`.
//! With the fraction rule alone (`exact_feasibility_steering` false), a step that already
//! removes the fraction ε₁ of m(0), and more than the local-infeasibility threshold below,
//! meets the rule for any best m ≥ 0 and shows the point is not locally infeasible: the
//! feasibility QP is skipped.
//! When even the feasibility QP cannot reduce m at an infeasible point the problem is
//! declared locally [`SqpStatus::Infeasible`].
//!
//! ## Why a trust region rather than a line search or a filter
//!
//! - The QP must carry a step limit anyway: with a PSD (Gauss-Newton) Hessian and elastic
//!   slacks the QP is bounded only because of the box, and a trust region turns that box
//!   into the globalisation itself instead of a fixed safeguard beside a line search.
//! - Failed evaluations (a simulation that produced NaN) are handled naturally: the trial
//!   point is rejected and Δ shrinks, so the next step is a new QP step in a smaller
//!   region, not a scaled-down copy of a direction that pointed into the failure.
//! - The l1 penalty model q_ν(d) is exactly the elastic QP objective, so the predicted
//!   decrease needs no extra computation, the elastic slacks, the penalty and the merit
//!   function are one object, and infeasible linearisations need no separate restoration
//!   phase (which a filter method needs).
//! - Every evaluated trial point is either accepted or rejected by one scalar test, which
//!   keeps the state machine small and auditable: the solver never returns a point that did
//!   not evaluate successfully.
//!
//! ## Convergence tests
//!
//! KKT residual with the QP multipliers (λ, μ ≥ 0 and the multipliers of the box rows that
//! are variable bounds): max-norm of ∇f + J_eqᵀλ + J_ineqᵀμ + z_U − z_L and of the
//! complementarity products, tested both at x_k with the multipliers of its own QP (so a
//! warm start that is already optimal converges after one QP) and at x_{k+1} with the
//! multipliers of the QP that produced it (so convergence needs no final QP).
//! [`SqpStatus::Converged`] needs violation ≤ `tol_constraint` and KKT ≤ `tol_kkt`;
//! [`SqpStatus::AcceptableLevel`] relaxes the KKT test to `acceptable_kkt` when a limit or a
//! tiny step ends the solve.
//!
//! # Performance
//!
//! The QP structure (CSC pattern, dense blocks with explicit zeros) is built once per
//! [`NlpDims`] and cached in the [`SqpSolver`]; later QPs only overwrite values through
//! Clarabel's `update_P/q/A/b` (presolve and zero-dropping off). Clarabel cannot be warm
//! started, so each QP costs its interior-point iterations (typically 8–20) but no setup.
//! The SQP loop itself does not allocate after the first solve of a size except for the
//! Clarabel settings clone when the per-QP time limit changes and the eigenvalue
//! modification of an indefinite Hessian.
//!
//! The cost of a QP is dominated by Clarabel's sparse LDLᵀ of the KKT system, whose dense
//! J block makes each interior-point iteration O(m·n²). Measured (release build, one core):
//! n = 24, m_i = 86: 0.12 ms per IPM iteration, about 1.1 ms per QP; n = 32, m_i = 172:
//! 0.3 ms, about 3.3 ms per QP; n = 60, m_e = 10, m_i = 400: 1.5 ms, about 21 ms per QP. The
//! elastic slacks cost little (hard inequality rows measure the same per iteration).
//!
//! [`QpMethod::DenseInteriorPoint`] solves the same QP with `ipm`: the elastic slacks are
//! eliminated row by row and each iteration factorises one dense n×n matrix; in the MPC's
//! QPs (n = 33–41, up to 190 rows) an iteration costs about 33–36 µs instead of Clarabel's
//! 214 µs and a QP needs 14.5 iterations on average instead of 21.4 (BENCHMARKS.md).

mod dense;
mod ipm;
mod problem;
mod qp;
mod settings;
mod sqp;

pub use problem::{EvalLevel, EvaluationError, Nlp, NlpDims, NlpEval};
pub use qp::{ElasticQp, QpSolveInfo, QpStatus};
pub use settings::{QpMethod, QpSettings, SettingsError, SqpSettings};
pub use sqp::{Multipliers, SqpIteration, SqpResult, SqpSolver, SqpStats, SqpStatus};
