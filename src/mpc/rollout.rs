//! Prediction over the horizon with exact forward sensitivities.
//!
//! The horizon is a sequence of segments, each with its own internal model (contact topology):
//! single support on a flat foot until heel-off and on the toe after it, double support with
//! the lag foot flat until its heel-off and on the toe until toe-off. Segment j runs from
//! t_{j−1} to t_j (t₋₁ = t₀, the plant's time) by N_j classical Runge–Kutta steps of
//! h_j = (t_j − t_{j−1})/N_j; each t_j may be a decision variable (heel-off time, the period's end
//! time T), so the grid stretches with it and the problem's structure stays fixed. The state is
//! continuous across a segment boundary (the topology change releases a contact whose force
//! the NLP drives to zero there, so no impact occurs).
//!
//! With z the decision vector (the active basis coefficients and the time variables) the
//! sensitivities S_k = ∂x_k/∂z follow the discrete chain rule of the same scheme: for stage s
//! with `x_s = x_k + a_s·h·K_{s−1}`, `t_s = t_{j−1} + (k + c_s)·h`,
//! `K_s = f(t_s, x_s, τ(t_s, x_s, z))`,
//!
//! ```text
//! ∂x_s/∂z = S_k + a_s·(∂h/∂z·K_{s−1} + h·∂K_{s−1}/∂z)
//! ∂K_s/∂z = A_s·∂x_s/∂z + B_s·(∂τ/∂x·∂x_s/∂z + ∂τ/∂c + ∂τ/∂t·∂t_s/∂z)
//! S_{k+1} = S_k + Σ_s b_s·(∂h/∂z·K_s + h·∂K_s/∂z)
//! ```
//!
//! with `A = ∂f/∂x`, `B = ∂f/∂τ` exact from the generated derivatives ([`InternalModel`]),
//! `∂h/∂z = (∂t_j/∂z − ∂t_{j−1}/∂z)/N_j` and `∂t_s/∂z = ∂t_{j−1}/∂z + (k + c_s)·∂h/∂z`. The
//! contact forces λ and the torques at every node get their sensitivities the same way. After
//! each step the state is carried back onto the constraint manifold by the closest-point map
//! of [`InternalModel::transition_with_sensitivity`] (positions: closest point; velocities:
//! M-orthogonal projection onto J q̇ = 0), and S_{k+1} by that map's exact derivative. (Taking
//! that derivative as the identity leaves an O(h⁴) error: the RK4 step's sensitivity is
//! tangent to the linearised manifold only up to the scheme's local error.)

use crate::actuation::{JointVector, NJ};
use crate::internal::{Evaluation, InternalModel, NX, SensitivityColumns, State};
use crate::model::NQ;
use crate::model::eom::{MAX_CONSTRAINTS as MC, Topology};
use crate::mpc::law::{ControlLaw, TorqueEvaluation};

/// One segment of the horizon.
pub struct SegmentInput<'a> {
    /// Its internal model (topology and anchors set).
    pub model: &'a InternalModel,
    /// Number of steps N_j.
    pub steps: usize,
    /// End time t_j (s).
    pub end_time: f64,
    /// The decision-variable column of t_j, if it is one.
    pub end_column: Option<usize>,
}

/// What the prediction is asked for.
pub struct RolloutInput<'a> {
    /// The law (its coefficients are replaced by `coefficients`).
    pub law: &'a ControlLaw,
    /// Full coefficient vector (4·n).
    pub coefficients: &'a [f64],
    /// Which coefficients are decision variables (their columns are 0..active.len()).
    pub active: &'a [usize],
    /// Total number of decision variables (coefficients and time variables).
    pub variables: usize,
    /// Start time (s).
    pub t0: f64,
    /// Initial state (on the first segment's manifold).
    pub x0: State,
    /// The segments, in order.
    pub segments: Vec<SegmentInput<'a>>,
}

/// Why a prediction failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RolloutError {
    /// The constrained dynamics became singular or not finite.
    #[error("the internal model failed at node {node} (t = {t:.4} s)")]
    ModelFailed {
        /// Node index.
        node: usize,
        /// Time (s).
        t: f64,
    },
    /// A segment has no positive duration.
    #[error("segment {segment} has non-positive duration {duration:.4} s")]
    EmptySegment {
        /// Segment index.
        segment: usize,
        /// Its duration (s).
        duration: f64,
    },
}

/// The predicted trajectory and its sensitivities; a reusable workspace.
///
/// Nodes are stored segment after segment; a segment's last node and the next segment's first
/// node hold the same state (their contact forces differ: different topologies).
#[derive(Default)]
pub struct Rollout {
    /// Number of decision variables with sensitivities (0 without derivatives).
    pub nz: usize,
    /// Node times.
    pub times: Vec<f64>,
    /// Node states.
    pub states: Vec<State>,
    /// Active torques at the nodes.
    pub torques: Vec<JointVector>,
    /// Contact forces at the nodes (in the node's topology).
    pub lambdas: Vec<[f64; MC]>,
    /// The segment of each node.
    pub segment: Vec<usize>,
    /// The topology of each node.
    pub topology: Vec<Topology>,
    /// ∂x_k/∂z, NX × nz per node.
    pub dstates: Vec<f64>,
    /// ∂τ_k/∂z, NJ × nz per node.
    pub dtorques: Vec<f64>,
    /// ∂λ_k/∂z, MC × nz per node.
    pub dlambdas: Vec<f64>,
    /// ∂t_k/∂z, nz per node.
    pub dtimes: Vec<f64>,
    /// Step of each segment (s).
    pub steps: Vec<f64>,
    /// Every column live from the start (the reference the live prefix is tested against).
    pub(crate) all_columns_live: bool,
    scratch: Scratch,
}

/// Work arrays of the sensitivity recursion. Their columns are in the *work order*
/// ([`Scratch::order`]): the time variables first, then the coefficients by the start of
/// their basis function's support. A coefficient's column is exactly zero until its basis
/// function first differs from zero at a stage time, and the columns become non-zero in that
/// order, so the recursion only touches a growing prefix of `live` columns (a B-spline plan
/// over the period leaves about a third of them zero on average over a horizon). Each entry
/// is computed by the same operations in the same order as with every column, so the results
/// do not depend on the order or the prefix — up to the sign of zero: a column that never
/// comes alive stays +0.0 where the full computation could leave −0.0.
#[derive(Default)]
struct Scratch {
    sk: Vec<f64>,
    dxs: Vec<f64>,
    dk: Vec<f64>,
    dk_prev: Vec<f64>,
    acc: Vec<f64>,
    v: Vec<f64>,
    dl: Vec<f64>,
    /// Work column → decision-variable column.
    order: Vec<usize>,
    /// Decision-variable column → work column.
    slot: Vec<usize>,
    /// Work column → basis function index (coefficients) or `usize::MAX` (time variables).
    function: Vec<usize>,
    /// Work column → the joint its coefficient drives (unused for time variables).
    joint: Vec<usize>,
}

const A: [f64; 4] = [0.0, 0.5, 0.5, 1.0];
const C: [f64; 4] = [0.0, 0.5, 0.5, 1.0];
const B: [f64; 4] = [1.0 / 6.0, 2.0 / 6.0, 2.0 / 6.0, 1.0 / 6.0];

/// A sparse vector of ≤ 2 time-variable columns.
type TimeDerivative = [(usize, f64); 2];

fn time_derivative(start: Option<usize>, end: Option<usize>) -> (TimeDerivative, TimeDerivative) {
    // (∂t_start/∂z, ∂t_end/∂z) as (column, coefficient) pairs; unused slots have coefficient 0.
    let s = [
        (start.unwrap_or(0), if start.is_some() { 1.0 } else { 0.0 }),
        (0, 0.0),
    ];
    let e = [
        (end.unwrap_or(0), if end.is_some() { 1.0 } else { 0.0 }),
        (0, 0.0),
    ];
    (s, e)
}

impl Rollout {
    /// ∂x_k/∂z row `i` of node `k`.
    pub fn dstate(&self, k: usize, i: usize) -> &[f64] {
        let start = (k * NX + i) * self.nz;
        &self.dstates[start..start + self.nz]
    }

    /// ∂τ_k/∂z row for joint `j`.
    pub fn dtorque(&self, k: usize, j: usize) -> &[f64] {
        let start = (k * NJ + j) * self.nz;
        &self.dtorques[start..start + self.nz]
    }

    /// ∂λ_k/∂z row `r`.
    pub fn dlambda(&self, k: usize, r: usize) -> &[f64] {
        let start = (k * MC + r) * self.nz;
        &self.dlambdas[start..start + self.nz]
    }

    /// Number of nodes.
    pub fn nodes(&self) -> usize {
        self.states.len()
    }

    fn resize(&mut self, nodes: usize, nz: usize) {
        self.nz = nz;
        self.times.resize(nodes, 0.0);
        self.states.resize(nodes, [0.0; NX]);
        self.torques.resize(nodes, [0.0; NJ]);
        self.lambdas.resize(nodes, [0.0; MC]);
        self.segment.resize(nodes, 0);
        self.topology.resize(nodes, Topology::Standing);
        self.dstates.resize(nodes * NX * nz, 0.0);
        self.dtorques.resize(nodes * NJ * nz, 0.0);
        self.dlambdas.resize(nodes * MC * nz, 0.0);
        self.dtimes.resize(nodes * nz, 0.0);
        let s = &mut self.scratch;
        for buffer in [&mut s.sk, &mut s.dxs, &mut s.dk, &mut s.dk_prev, &mut s.acc] {
            buffer.clear();
            buffer.resize(NX * nz, 0.0);
        }
        s.v.clear();
        s.v.resize(NJ * nz, 0.0);
        s.dl.clear();
        s.dl.resize(MC * nz, 0.0);
    }

    /// The work order of the columns (see [`Scratch`]) and the number of time-variable columns,
    /// which lead it and are live from the start.
    fn order_columns(&mut self, input: &RolloutInput) -> usize {
        let nz = self.nz;
        let functions = input.law.plan.functions();
        let coefficients = input.active.len().min(nz);
        let s = &mut self.scratch;
        s.order.clear();
        s.order.extend(coefficients..nz);
        s.order.extend(0..coefficients);
        let support_start = |c: usize| input.law.plan.basis.support(input.active[c] % functions).0;
        s.order[nz - coefficients..].sort_unstable_by(|&a, &b| {
            support_start(a)
                .total_cmp(&support_start(b))
                .then(a.cmp(&b))
        });
        s.slot.clear();
        s.slot.resize(nz, 0);
        s.function.clear();
        s.joint.clear();
        for (p, &c) in s.order.iter().enumerate() {
            s.slot[c] = p;
            let (function, joint) = if c < coefficients {
                let index = input.active[c];
                (index % functions, input.law.roles.mpc[index / functions])
            } else {
                (usize::MAX, 0)
            };
            s.function.push(function);
            s.joint.push(joint);
        }
        nz - coefficients
    }

    /// Runs the prediction; with `derivatives`, also every sensitivity.
    pub fn run(&mut self, input: &RolloutInput, derivatives: bool) -> Result<(), RolloutError> {
        let nz = if derivatives { input.variables } else { 0 };
        let nodes: usize = input.segments.iter().map(|s| s.steps.max(1) + 1).sum();
        self.resize(nodes, nz);
        self.steps.clear();
        // Work columns 0..live may be non-zero (see `Scratch`); the time variables always.
        let mut live = if derivatives {
            let time_columns = self.order_columns(input);
            if self.all_columns_live {
                nz
            } else {
                time_columns
            }
        } else {
            0
        };
        let mut x = input.x0;
        let mut eval = Evaluation::default();
        let mut torque = TorqueEvaluation::new();
        let mut node = 0usize;
        let mut t_start = input.t0;
        let mut start_column: Option<usize> = None;
        for (j, segment) in input.segments.iter().enumerate() {
            let n_steps = segment.steps.max(1);
            let duration = segment.end_time - t_start;
            if duration.is_nan() || duration <= 0.0 {
                return Err(RolloutError::EmptySegment {
                    segment: j,
                    duration,
                });
            }
            let h = duration / n_steps as f64;
            self.steps.push(h);
            let (dts, dte) = time_derivative(start_column, segment.end_column);
            // ∂h/∂z = (∂t_end − ∂t_start)/N as up to two (column, coefficient) pairs.
            let dh: [(usize, f64); 2] = [
                (dte[0].0, dte[0].1 / n_steps as f64),
                (dts[0].0, -dts[0].1 / n_steps as f64),
            ];
            // The same pairs in work columns, without the unused (zero) ones.
            let slot = &self.scratch.slot;
            let work = |pairs: [(usize, f64); 2]| -> ([(usize, f64); 2], usize) {
                let mut out = [(0, 0.0); 2];
                let mut count = 0;
                for (c, a) in pairs {
                    if a != 0.0 && derivatives {
                        out[count] = (slot[c], a);
                        count += 1;
                    }
                }
                (out, count)
            };
            let ((dts_work, dts_count), (dh_work, dh_count)) = (work(dts), work(dh));
            let (dts_work, dh_work) = (&dts_work[..dts_count], &dh_work[..dh_count]);
            let model = segment.model;
            let mut k_prev: State = [0.0; NX];
            for k in 0..=n_steps {
                let tk = t_start + k as f64 * h;
                self.times[node] = tk;
                self.states[node] = x;
                self.segment[node] = j;
                self.topology[node] = model.topology();
                if derivatives {
                    let row = &mut self.dtimes[node * nz..(node + 1) * nz];
                    row.iter_mut().for_each(|v| *v = 0.0);
                    for &(c, a) in &dts {
                        row[c] += a;
                    }
                    for &(c, a) in &dh {
                        row[c] += k as f64 * a;
                    }
                    let Scratch { sk, order, .. } = &self.scratch;
                    scatter_rows(
                        sk,
                        order,
                        &mut self.dstates[node * NX * nz..(node + 1) * NX * nz],
                    );
                    self.scratch.acc.iter_mut().for_each(|v| *v = 0.0);
                }
                let last = k == n_steps;
                let mut increment: State = [0.0; NX];
                let stages = if last { 1 } else { 4 };
                for s in 0..stages {
                    let ts = t_start + (k as f64 + C[s]) * h;
                    let xs: State = std::array::from_fn(|i| x[i] + A[s] * h * k_prev[i]);
                    let (q, qd) = xs.split_at(NQ);
                    input.law.evaluate(
                        ts,
                        q,
                        qd,
                        Some(input.coefficients),
                        derivatives,
                        &mut torque,
                    );
                    if !model.evaluate(&xs, &torque.tau, derivatives, &mut eval)
                        || !eval.xdot.iter().all(|v| v.is_finite())
                    {
                        if std::env::var_os("GAITMPC_DEBUG_ROLLOUT").is_some() {
                            eprintln!(
                                "rollout failed at node {node} stage {s} t {ts:.4}: x {:?}\n tau {:?}\n xdot {:?}",
                                xs, torque.tau, eval.xdot
                            );
                            for k in 0..node {
                                eprintln!(
                                    "  node {k} t {:.4} x {:?} tau {:?}",
                                    self.times[k], &self.states[k], self.torques[k]
                                );
                            }
                        }
                        return Err(RolloutError::ModelFailed { node, t: ts });
                    }
                    if derivatives {
                        let Scratch {
                            sk,
                            dxs,
                            dk,
                            dk_prev,
                            acc,
                            v,
                            dl,
                            order,
                            function,
                            joint,
                            ..
                        } = &mut self.scratch;
                        // A coefficient's column comes alive at the first stage where its
                        // basis function is non-zero (with it every earlier one in the order).
                        if let Some(last_nonzero) = (live..nz)
                            .rev()
                            .find(|&p| torque.basis_values[function[p]] != 0.0)
                        {
                            live = last_nonzero + 1;
                        }
                        // ∂x_s/∂z.
                        for i in 0..NX {
                            let row = i * nz..i * nz + live;
                            if s > 0 {
                                for ((value, sk), dk) in dxs[row.clone()]
                                    .iter_mut()
                                    .zip(&sk[row.clone()])
                                    .zip(&dk_prev[row])
                                {
                                    *value = sk + A[s] * h * dk;
                                }
                                for &(p, a) in dh_work {
                                    dxs[i * nz + p] += A[s] * a * k_prev[i];
                                }
                            } else {
                                dxs[row.clone()].copy_from_slice(&sk[row]);
                            }
                        }
                        // V = ∂τ/∂x·∂x_s/∂z + ∂τ/∂c + ∂τ/∂t·∂t_s/∂z.
                        // (Row by row, so that the inner loops run along contiguous columns;
                        // each entry still sums its terms in the order of i.)
                        for jn in 0..NJ {
                            combine_rows(
                                &mut v[jn * nz..jn * nz + live],
                                &[Terms::skipping_zeros(&torque.dtau_dx[jn], dxs)],
                                nz,
                            );
                            let rate = torque.dtau_dt[jn];
                            if rate != 0.0 {
                                for &(p, a) in dts_work {
                                    v[jn * nz + p] += rate * a;
                                }
                                for &(p, a) in dh_work {
                                    v[jn * nz + p] += rate * (k as f64 + C[s]) * a;
                                }
                            }
                        }
                        for p in 0..live {
                            let i = function[p];
                            if i != usize::MAX {
                                v[joint[p] * nz + p] += torque.basis_values[i];
                            }
                        }
                        // ∂K_s/∂z = A·∂x_s/∂z + B·V, with A's top half [0 I].
                        for i in 0..NQ {
                            let (top, _) = dk.split_at_mut(NQ * nz);
                            top[i * nz..i * nz + live]
                                .copy_from_slice(&dxs[(NQ + i) * nz..(NQ + i) * nz + live]);
                        }
                        for i in NQ..NX {
                            combine_rows(
                                &mut dk[i * nz..i * nz + live],
                                &[
                                    Terms::skipping_zeros(&eval.dxdot_dx[i], dxs),
                                    Terms::skipping_zeros(&eval.dxdot_dtau[i], v),
                                ],
                                nz,
                            );
                        }
                        if s == 0 {
                            // Node outputs: torque and λ sensitivities.
                            scatter_rows(
                                v,
                                order,
                                &mut self.dtorques[node * NJ * nz..(node + 1) * NJ * nz],
                            );
                            for r in 0..MC {
                                combine_rows(
                                    &mut dl[r * nz..r * nz + live],
                                    &[
                                        Terms::skipping_zeros(&eval.dlambda_dx[r], dxs),
                                        Terms::every(&eval.dlambda_dtau[r], v),
                                    ],
                                    nz,
                                );
                            }
                            scatter_rows(
                                dl,
                                order,
                                &mut self.dlambdas[node * MC * nz..(node + 1) * MC * nz],
                            );
                        }
                        if !last {
                            for i in 0..NX {
                                let row = i * nz..i * nz + live;
                                for (total, d) in acc[row.clone()].iter_mut().zip(&dk[row]) {
                                    *total += B[s] * h * d;
                                }
                                for &(p, a) in dh_work {
                                    acc[i * nz + p] += B[s] * a * eval.xdot[i];
                                }
                            }
                            std::mem::swap(dk, dk_prev);
                        }
                    }
                    if s == 0 {
                        self.torques[node] = torque.tau;
                        self.lambdas[node] = eval.lambda;
                    }
                    k_prev = eval.xdot;
                    for i in 0..NX {
                        increment[i] += B[s] * h * eval.xdot[i];
                    }
                }
                node += 1;
                if last {
                    break;
                }
                for i in 0..NX {
                    x[i] += increment[i];
                }
                if !x.iter().all(|v| v.is_finite()) {
                    return Err(RolloutError::ModelFailed { node, t: tk + h });
                }
                k_prev = [0.0; NX];
                if derivatives {
                    let Scratch { sk, acc, .. } = &mut self.scratch;
                    for (a, b) in sk.iter_mut().zip(acc.iter()) {
                        *a += b;
                    }
                }
                // Back onto the manifold by the closest-point map, differentiated exactly.
                model.transition_with_sensitivity(&mut x, self.scratch.live_columns(nz, live));
            }
            // The next segment starts where this one ends; carry the state onto its manifold.
            if let Some(next) = input.segments.get(j + 1) {
                next.model
                    .transition_with_sensitivity(&mut x, self.scratch.live_columns(nz, live));
            }
            t_start = segment.end_time;
            start_column = segment.end_column;
        }
        Ok(())
    }
}

impl Scratch {
    /// The state sensitivity's first `live` work columns, for the transition map (none
    /// without derivatives).
    fn live_columns(&mut self, nz: usize, live: usize) -> Option<SensitivityColumns<'_>> {
        (nz > 0).then(|| SensitivityColumns {
            values: &mut self.sk[..],
            stride: nz,
            columns: live,
        })
    }
}

/// One sum Σₘ cₘ·(row m of `sources`) of [`combine_rows`].
struct Terms<'a> {
    coefficients: &'a [f64],
    /// Row m starts at m·stride.
    sources: &'a [f64],
    /// Leave out the terms whose coefficient is zero (as the recursion always has, except
    /// for the contact forces' torque terms).
    skip_zeros: bool,
}

impl<'a> Terms<'a> {
    fn skipping_zeros(coefficients: &'a [f64], sources: &'a [f64]) -> Self {
        Self {
            coefficients,
            sources,
            skip_zeros: true,
        }
    }

    fn every(coefficients: &'a [f64], sources: &'a [f64]) -> Self {
        Self {
            coefficients,
            sources,
            skip_zeros: false,
        }
    }

    fn includes(&self, coefficient: f64) -> bool {
        !self.skip_zeros || coefficient != 0.0
    }
}

/// Most terms of one [`combine_rows`] call (a state row and a torque row).
const MAX_TERMS: usize = NX + NJ;

/// The recursion's row update `dst = Σ over the term sets, Σₘ cₘ·sources[m·stride ..][..len]`
/// (len = dst.len()): each entry starts from 0.0 and adds its products one at a time, in the
/// order of the sets and of m, as a sequence of `dst += c·row` passes would. The columns are
/// taken four at a time with the partial sums held in registers (AVX2, detected at run time,
/// or the portable code; no fused multiply-add, so the bits are the same on either path).
fn combine_rows(dst: &mut [f64], sets: &[Terms], stride: usize) {
    let len = dst.len();
    // The included terms, each with its source row cut to `len` entries.
    let mut coefficients = [0.0; MAX_TERMS];
    let mut rows: [&[f64]; MAX_TERMS] = [&[]; MAX_TERMS];
    let mut count = 0;
    for set in sets {
        for (m, &c) in set.coefficients.iter().enumerate() {
            if set.includes(c) {
                coefficients[count] = c;
                rows[count] = &set.sources[m * stride..m * stride + len];
                count += 1;
            }
        }
    }
    let (coefficients, rows) = (&coefficients[..count], &rows[..count]);
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        unsafe { combine_rows_avx2(dst, coefficients, rows) };
        return;
    }
    combine_rows_portable(dst, coefficients, rows);
}

/// Columns of [`combine_rows`] taken together.
const LANES: usize = 4;

/// `dst[col] = Σₜ coefficients[t]·rows[t][col]`, from 0.0 in the order of t; every row holds
/// `dst.len()` entries.
fn combine_rows_portable(dst: &mut [f64], coefficients: &[f64], rows: &[&[f64]]) {
    let whole = dst.len() / LANES * LANES;
    for c0 in (0..whole).step_by(LANES) {
        let mut acc = [0.0; LANES];
        for (&c, row) in coefficients.iter().zip(rows) {
            for (total, x) in acc.iter_mut().zip(&row[c0..c0 + LANES]) {
                *total += c * x;
            }
        }
        dst[c0..c0 + LANES].copy_from_slice(&acc);
    }
    combine_remainder(dst, coefficients, rows, whole);
}

/// [`combine_rows_portable`] four lanes wide.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn combine_rows_avx2(dst: &mut [f64], coefficients: &[f64], rows: &[&[f64]]) {
    use std::arch::x86_64::{
        _mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_set1_pd, _mm256_setzero_pd,
        _mm256_storeu_pd,
    };
    let len = dst.len();
    assert!(rows.iter().all(|row| row.len() == len));
    let whole = len / LANES * LANES;
    for c0 in (0..whole).step_by(LANES) {
        let mut acc = _mm256_setzero_pd();
        for (&c, row) in coefficients.iter().zip(rows) {
            // SAFETY: c0 + LANES ≤ len = row.len() (asserted above).
            let x = unsafe { _mm256_loadu_pd(row.as_ptr().add(c0)) };
            acc = _mm256_add_pd(acc, _mm256_mul_pd(_mm256_set1_pd(c), x));
        }
        // SAFETY: c0 + LANES ≤ len = dst.len().
        unsafe { _mm256_storeu_pd(dst.as_mut_ptr().add(c0), acc) };
    }
    combine_remainder(dst, coefficients, rows, whole);
}

/// The columns `from..` of [`combine_rows`], one at a time.
#[inline(always)]
fn combine_remainder(dst: &mut [f64], coefficients: &[f64], rows: &[&[f64]], from: usize) {
    for (col, value) in dst.iter_mut().enumerate().skip(from) {
        let mut total = 0.0;
        for (&c, row) in coefficients.iter().zip(rows) {
            total += c * row[col];
        }
        *value = total;
    }
}

/// Rows of `nz` work columns into rows of decision-variable columns: `to[r·nz + order[p]] =
/// from[r·nz + p]`.
fn scatter_rows(from: &[f64], order: &[usize], to: &mut [f64]) {
    let nz = order.len();
    for (to_row, from_row) in to.chunks_exact_mut(nz).zip(from.chunks_exact(nz)) {
        for (&c, &value) in order.iter().zip(from_row) {
            to_row[c] = value;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `combine_rows` gives the passes `dst += c·row` (from 0.0, zero coefficients skipped
    /// where the set says so) to the bit, on the dispatched path and the portable one, for
    /// every length around the lane width.
    #[test]
    fn combined_rows_match_the_row_by_row_passes() {
        let mut seed = 3u64;
        let mut uniform = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let stride = 11;
        let states: Vec<f64> = (0..NX * stride).map(|_| uniform()).collect();
        let torques: Vec<f64> = (0..NJ * stride).map(|_| uniform()).collect();
        let mut by_state: Vec<f64> = (0..NX).map(|_| uniform()).collect();
        let mut by_torque: Vec<f64> = (0..NJ).map(|_| uniform()).collect();
        by_state[2] = 0.0;
        by_state[7] = -0.0;
        by_torque[1] = 0.0;
        for skip_torque_zeros in [true, false] {
            for len in 0..=stride {
                let mut reference = vec![0.0; len];
                let passes = [
                    (&by_state, &states, true),
                    (&by_torque, &torques, skip_torque_zeros),
                ];
                for (coefficients, sources, skip) in passes {
                    for (m, &c) in coefficients.iter().enumerate() {
                        if skip && c == 0.0 {
                            continue;
                        }
                        for (value, x) in reference.iter_mut().zip(&sources[m * stride..]) {
                            *value += c * x;
                        }
                    }
                }
                let torque_terms = if skip_torque_zeros {
                    Terms::skipping_zeros(&by_torque, &torques)
                } else {
                    Terms::every(&by_torque, &torques)
                };
                let sets = [Terms::skipping_zeros(&by_state, &states), torque_terms];
                let mut dispatched = vec![f64::NAN; len];
                combine_rows(&mut dispatched, &sets, stride);
                let coefficients: Vec<f64> = [(&by_state, true), (&by_torque, skip_torque_zeros)]
                    .iter()
                    .flat_map(|(c, skip)| c.iter().filter(move |v| !skip || **v != 0.0))
                    .copied()
                    .collect();
                let rows: Vec<&[f64]> = [
                    (&by_state, &states, true),
                    (&by_torque, &torques, skip_torque_zeros),
                ]
                .into_iter()
                .flat_map(|(c, sources, skip)| {
                    c.iter()
                        .enumerate()
                        .filter(move |(_, v)| !skip || **v != 0.0)
                        .map(move |(m, _)| &sources[m * stride..m * stride + len])
                })
                .collect();
                let mut portable = vec![f64::NAN; len];
                combine_rows_portable(&mut portable, &coefficients, &rows);
                for col in 0..len {
                    for (path, got) in [("dispatched", &dispatched), ("portable", &portable)] {
                        assert_eq!(
                            got[col].to_bits(),
                            reference[col].to_bits(),
                            "{path}: length {len}, column {col}, skip {skip_torque_zeros}"
                        );
                    }
                }
            }
        }
    }
}
