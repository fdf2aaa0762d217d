//! The nonlinear program of one MPC step.
//!
//! Decision vector z: the active basis coefficients of the four MPC joints (N·m); then, when
//! the foot that rolls over (the stance foot in single support, the lag foot in double support)
//! is flat at the step's start, its heel-off time t_ho (s); then the period's end time T (s)
//! when it is free. The prediction ([`Rollout`]) runs the current contact topology until t_ho
//! and the same topology with that foot on its toe from t_ho to T. The objective is a weighted
//! sum of
//!
//! * single support: (step length at T − target)² (Sun);
//! * double support: (pelvis forward velocity at T − target)² (Sun) and (upward − target)²
//!   (the thesis's DS target);
//! * dynamic effort Σ_k Σ_j τ_kj²·Δt_k (eq. 3.3, active torques: basis, base and PD);
//! * work on the COM Σ_k (E_{k+1} − E_k)², E = m g y_c + ½ m |v_c|² (eq. 3.1–3.2);
//! * fatigue Σ_k Σ_j |τ_kj/τ_max,j|³·Δt_k (Ackermann & van den Bogert 2010);
//!
//! with a Gauss–Newton Hessian (the exact Hessian of each term in its residual, which is
//! convex, times the residuals' Jacobians). Constraints:
//!
//! * end of period: single support, the swing heel at T `constraints.heel_strike_depth_m`
//!   below the ground (heel strike; the plant's strike comes as it crosses the ground), and
//!   optionally the step length; double support, the lag foot's vertical force zero at T
//!   (toe-off), and under the second rule the lead toe on the ground;
//! * heel-off: the rolling foot's heel force zero at t_ho, and t_ho before T;
//! * swing heel and toe above a clearance that ramps in after toe-off and (heel) out before
//!   heel strike; other free foot points above the ground (less a tolerance for the plant's
//!   compliant sink);
//! * pinned contact points pushing (vertical force ≥ f_min; ≥ 0 for the unloading lag foot)
//!   within friction (|F_x| ≤ μ F_y per foot);
//! * joint angles within their normal ranges and MPC-joint torques within their limits.

use crate::actuation::{JointVector, NJ, coordinate_of_joint};
use crate::contact::{heel_point, toe_point};
use crate::internal::{InternalModel, NX, State};
use crate::model::{NQ, eom};
use crate::mpc::config::{MpcConfig, ToeOffRule, VelocityReference};
use crate::mpc::law::{ControlLaw, joint_index, other};
use crate::mpc::rollout::{Rollout, RolloutInput, SegmentInput};
use crate::solver::{EvalLevel, EvaluationError, Nlp, NlpDims, NlpEval};
use crate::subject::{JointKind, Side};
use eom::Topology;

/// Which period.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum PeriodKind {
    /// Double support, ending at toe-off of the lag foot.
    DoubleSupport,
    /// Single support, ending at heel strike of the swing foot.
    SingleSupport,
}

/// Everything fixed about one period.
#[derive(Clone, Debug)]
pub struct PeriodSetup {
    /// DS or SS.
    pub kind: PeriodKind,
    /// DS: the leading foot; SS: the stance foot.
    pub lead: Side,
    /// Period start (s).
    pub start_time: f64,
    /// Latest end (s).
    pub latest_end: f64,
    /// Step length target (m).
    pub step_length: f64,
    /// Pelvis forward velocity target at toe-off (m/s).
    pub forward_velocity: f64,
    /// Pelvis upward velocity target at toe-off (m/s).
    pub upward_velocity: f64,
    /// Body mass (kg).
    pub body_mass: f64,
    /// Active torque limits (N·m).
    pub torque_limits: JointVector,
    /// Normal joint ranges [lo, hi] (rad, model convention).
    pub joint_ranges: [[f64; 2]; NJ],
    /// Ground height (m) of the period's end conditions and clearances: in double support the
    /// loaded lead heel's level (it sinks a few mm into the compliant ground; the lead toe
    /// comes down to it), in single support the plant's ground, 0, where the swing heel's
    /// contact begins.
    pub ground_y: f64,
    /// Guess of the rolling foot's heel-off time (s), used when it is flat.
    pub heel_off_guess: f64,
    /// The period's nominal duration (s): 10 % (DS) or 40 % (SS) of the cycle 2L/v.
    pub nominal_duration: f64,
    /// Hip, knee and ankle angles (model, rad) of the moving leg (DS: the lag leg; SS: the
    /// swing leg) at the period's event in normal gait: the end-posture target.
    pub end_posture: [f64; 3],
    /// Hip, knee and ankle angles (model, rad) of the leading leg at toe-off in normal gait
    /// (double support's `lead_knee` target; unused in single support).
    pub lead_toe_off_posture: [f64; 3],
    /// The plant state (q, q̇) at this period's event in the first stride, from the second
    /// stride on (`None` before, and for periods run alone): the single-support
    /// `first_stride_state` target.
    pub first_stride_event: Option<[f64; 2 * NQ]>,
}

/// A contact change inside the horizon, at a time that is a decision variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Switch {
    /// The heel (contact point index) of a flat foot leaves the ground: its vertical force is
    /// zero at the switch, so the release is smooth.
    HeelOff(usize),
    /// The toe (contact point index) of a foot on its heel comes down: at the switch it is on
    /// the ground with zero vertical velocity (a soft foot flat, no impact).
    ToeDown(usize),
}

/// The double-support contact change under the toe-off rule "lag toe unloaded" alone: the
/// lead foot is not required to come flat before toe-off, so a lead foot on its heel stays on
/// its heel in the prediction and only a flat lag foot's heel-off is planned (with the lead
/// foot already flat, as [`next_segment`]).
pub fn next_segment_lead_on_heel(topology: Topology) -> Option<(Switch, Topology)> {
    use Topology::*;
    let (heel_r, heel_l) = (0, 2);
    match topology {
        DoubleSupportLeftLeads | DoubleSupportRightLeads => None,
        DoubleSupportLeftLeadsLagFlat => Some((Switch::HeelOff(heel_r), DoubleSupportLeftLeads)),
        DoubleSupportRightLeadsLagFlat => Some((Switch::HeelOff(heel_l), DoubleSupportRightLeads)),
        other => next_segment(other),
    }
}

/// The contact change the prediction plans for, and the topology after it: in single support
/// the stance heel-off (a flat stance foot) or the stance foot flat (a stance foot on its heel);
/// in double support the lead foot flat (a lead foot on its heel) or the lag heel-off (a flat
/// lag foot).
pub fn next_segment(topology: Topology) -> Option<(Switch, Topology)> {
    use Topology::*;
    let (heel_r, toe_r, heel_l, toe_l) = (0, 1, 2, 3);
    match topology {
        SingleSupportLeft => Some((Switch::HeelOff(heel_l), SingleSupportLeftToe)),
        SingleSupportRight => Some((Switch::HeelOff(heel_r), SingleSupportRightToe)),
        SingleSupportLeftHeel => Some((Switch::ToeDown(toe_l), SingleSupportLeft)),
        SingleSupportRightHeel => Some((Switch::ToeDown(toe_r), SingleSupportRight)),
        DoubleSupportLeftLeads => Some((Switch::ToeDown(toe_l), DoubleSupportLeftLeadsFlat)),
        DoubleSupportRightLeads => Some((Switch::ToeDown(toe_r), DoubleSupportRightLeadsFlat)),
        DoubleSupportLeftLeadsLagFlat => {
            Some((Switch::ToeDown(toe_l), DoubleSupportLeftLeadsBothFlat))
        }
        DoubleSupportRightLeadsLagFlat => {
            Some((Switch::ToeDown(toe_r), DoubleSupportRightLeadsBothFlat))
        }
        DoubleSupportLeftLeadsBothFlat => {
            Some((Switch::HeelOff(heel_r), DoubleSupportLeftLeadsFlat))
        }
        DoubleSupportRightLeadsBothFlat => {
            Some((Switch::HeelOff(heel_l), DoubleSupportRightLeadsFlat))
        }
        _ => None,
    }
}

/// What a plan does at the end of its horizon (single support).
#[derive(Clone, Debug, serde::Serialize)]
pub struct TerminalDiagnostics {
    /// Swing heel x − stance heel x at the planned heel strike (m).
    pub step_length_m: f64,
    /// Swing heel height above the ground there (m): −`constraints.heel_strike_depth_m` when
    /// the plan meets its heel-strike row.
    pub heel_height_m: f64,
    /// Singular values (largest, smallest) of ∂(step length, heel height)/∂z with z scaled by
    /// the solver's variable scaling: how well the decision vector can move the end.
    pub sensitivity_singular_values: [f64; 2],
}

/// A plan's diagnostics (see [`MpcProblem::diagnostics`]).
#[derive(Clone, Debug, serde::Serialize)]
pub struct PlanDiagnostics {
    /// Planned end (s).
    pub end_time_s: f64,
    /// Terminal quantities (single support).
    pub terminal: Option<TerminalDiagnostics>,
    /// Σ τ² Δt over the MPC joints (N²·m²·s).
    pub effort: f64,
    /// Peak |τ| of each MPC joint (N·m).
    pub peak_torque_nm: Vec<f64>,
    /// The MPC joints.
    pub mpc_joints: Vec<&'static str>,
}

/// One constraint row of the step's NLP.
#[derive(Clone, Debug)]
enum RowSpec {
    /// `y_point(t_node) − ground = 0` (lead toe down; the toe down at a foot-flat switch).
    HeightAt { node: usize, point: usize },
    /// `y_heel(t_node) − ground + depth = 0`: the swing heel at heel strike, aimed
    /// `constraints.heel_strike_depth_m` below the ground.
    HeelStrikeHeight { node: usize, point: usize },
    /// `x_swing heel − x_stance heel − step length = 0`, both heels at `t_node`.
    StepLength { node: usize },
    /// The swing heel at least `fraction` of the step-length target ahead of the stance heel:
    /// fraction·L − (x_swing heel − x_stance heel) ≤ 0 (m).
    MinStepLength { node: usize, fraction: f64 },
    /// `Σ λ_rows − target = 0`.
    Force {
        node: usize,
        rows: Vec<usize>,
        target: f64,
    },
    /// `lower − Σ λ_rows ≤ 0`.
    ForceBelow {
        node: usize,
        rows: Vec<usize>,
        lower: f64,
    },
    /// `sign·Σ λ_x − μ Σ λ_y ≤ 0`.
    Friction {
        node: usize,
        x_rows: Vec<usize>,
        y_rows: Vec<usize>,
        sign: f64,
    },
    /// `floor − y_point ≤ 0`; `swing_heel` = Some(is heel) adds the swing clearance.
    Above {
        node: usize,
        point: usize,
        swing_heel: Option<bool>,
    },
    /// `(floor − y_heel)/SOFT_HEIGHT_SCALE_M ≤ 0` for the heel of a single support's stance
    /// foot while it is not pinned (the foot on its toe), soft: the compliant plant may put
    /// that heel down again, which the prediction (no toe-to-flat switch) cannot, so a hard
    /// row can make the plan locally infeasible.
    StanceHeelAbove { node: usize, point: usize },
    /// `sign·θ − bound ≤ 0` for the joint's normal range.
    JointAbove {
        node: usize,
        joint: usize,
        sign: f64,
    },
    /// `sign·τ − τ_max ≤ 0`.
    Torque {
        node: usize,
        joint: usize,
        sign: f64,
    },
    /// `(y_point(t_node) − ground)/SOFT_HEIGHT_SCALE_M = 0`, soft: the toe of a foot on its
    /// heel reaches the ground at the foot-flat switch (`constraints.soft_toe_down_height`; the
    /// hard form is `HeightAt`). A toe that cannot come down by then, behind a body that does
    /// not rotate forward, leaves the hard row unsatisfiable and no plan of the step usable.
    ToeDownHeight { node: usize, point: usize },
    /// `ẏ_point(t_node) = 0` (soft foot flat).
    VelocityAt { node: usize, point: usize },
    /// `sign·v_axis(point, t_node) − bound ≤ 0` (a soft heel strike).
    VelocityBound {
        node: usize,
        point: usize,
        axis: usize,
        sign: f64,
        bound: f64,
    },
    /// `sign·θ̇_joint(t_node) − bound ≤ 0` (rad/s; a soft heel strike of the swing knee).
    JointRateBound {
        node: usize,
        joint: usize,
        sign: f64,
        bound: f64,
    },
    /// `t_switch − T + margin ≤ 0`.
    SwitchBeforeEnd,
    /// `Σ λ_later − Σ λ_earlier ≤ 0`: the lag foot unloads monotonically in double support.
    Unloading {
        earlier: usize,
        earlier_rows: Vec<usize>,
        later: usize,
        later_rows: Vec<usize>,
    },
}

impl RowSpec {
    /// Whether the row is a soft constraint, penalised in the objective rather than imposed:
    /// the joints' normal ranges, the heel-strike speed, the monotone unloading and the soft
    /// foot flat (toe at rest when it lands) are preferences of normal gait that the plant may
    /// already violate at the step's start (a foot that slaps down cannot be brought to rest
    /// in a few milliseconds; an unsatisfiable hard constraint would stall the solve); the
    /// contact physics, the clearances and the period's events stay hard.
    fn is_soft(&self) -> bool {
        matches!(
            self,
            RowSpec::JointAbove { .. }
                | RowSpec::StanceHeelAbove { .. }
                | RowSpec::ToeDownHeight { .. }
                | RowSpec::VelocityBound { .. }
                | RowSpec::JointRateBound { .. }
                | RowSpec::Unloading { .. }
                | RowSpec::VelocityAt { .. }
        )
    }

    /// Whether the row is a force (scaled by body weight).
    fn is_force(&self) -> bool {
        matches!(
            self,
            RowSpec::Force { .. }
                | RowSpec::ForceBelow { .. }
                | RowSpec::Friction { .. }
                | RowSpec::Unloading { .. }
        )
    }
}

/// `sign·value − bound` with its gradient `sign·sensitivity` (empty without `derivatives`): a
/// joint angle, joint rate or torque against its bound.
fn signed_row(value: f64, sensitivity: &[f64], sign: f64, bound: f64, derivatives: bool) -> Row {
    let gradient = if derivatives {
        sensitivity.iter().map(|v| sign * v).collect()
    } else {
        Vec::new()
    };
    Row {
        value: sign * value - bound,
        gradient,
    }
}

/// One row being assembled: value and gradient.
struct Row {
    value: f64,
    gradient: Vec<f64>,
}

impl Row {
    /// The row divided by `scale` (value and gradient): a length in units of `scale`.
    fn divided_by(mut self, scale: f64) -> Row {
        self.value /= scale;
        self.gradient.iter_mut().for_each(|g| *g /= scale);
        self
    }

    /// The sum of two rows (values and gradients).
    fn plus(self, other: Row) -> Row {
        Row {
            value: self.value + other.value,
            gradient: self
                .gradient
                .iter()
                .zip(&other.gradient)
                .map(|(a, b)| a + b)
                .collect(),
        }
    }
}

/// The NLP of one MPC step.
pub struct MpcProblem<'a> {
    setup: &'a PeriodSetup,
    config: &'a MpcConfig,
    /// The internal models of the segments.
    models: Vec<InternalModel>,
    law: &'a ControlLaw,
    t0: f64,
    x0: State,
    /// Steps per segment.
    segment_steps: Vec<usize>,
    active: Vec<usize>,
    coefficients: Vec<f64>,
    end_time_guess: f64,
    switch_guess: f64,
    switch: Option<Switch>,
    /// The prediction at the last evaluated point.
    pub rollout: Rollout,
    last_z: Vec<f64>,
    last_derivatives: bool,
    eq_rows: Vec<RowSpec>,
    ineq_rows: Vec<RowSpec>,
    /// Soft rows, penalised in the objective: an inequality c ≤ 0 as `SOFT_WEIGHT·max(0, c)²`,
    /// an equality (flag true) as `SOFT_WEIGHT·c²`.
    soft_rows: Vec<(RowSpec, bool)>,
    /// The active torque the plant applies at t0 under the running law (N·m), which the
    /// torque-continuity cost holds the new plan's MPC-joint torques at t0 to; `None`: no
    /// such cost.
    torque_anchor: Option<JointVector>,
}

/// Weight of the squared-hinge penalty on soft inequality rows (per unit² of
/// the scaled row value).
const SOFT_WEIGHT: f64 = 1.0e3;

/// Length scale of the soft height rows (m): the stance heel 1 cm into the ground, or a
/// landing toe 1 cm above it at the predicted foot flat, costs `SOFT_WEIGHT` per node.
const SOFT_HEIGHT_SCALE_M: f64 = 0.01;

/// Contact point positions and Jacobians at one node, computed once per evaluation.
type PointCache = ([[f64; 2]; 4], [[f64; NQ]; 8]);

/// Smallest segment duration kept between heel-off and the end (s).
const SEGMENT_MARGIN_S: f64 = 0.01;

impl<'a> MpcProblem<'a> {
    /// The problem from `t0` at state `x0` (on `model`'s manifold; the model's topology is the
    /// plant's current contact), with the plan's current coefficients as the values of inactive
    /// coefficients and its end time as the guess of T.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        setup: &'a PeriodSetup,
        config: &'a MpcConfig,
        model: &InternalModel,
        law: &'a ControlLaw,
        t0: f64,
        x0: State,
        active: Vec<usize>,
    ) -> Self {
        let step = config.mpc.internal_step_s;
        let min_end = t0 + config.mpc.min_horizon_s;
        let end_time_guess = law.plan.end_time.max(min_end);
        let mut models = vec![model.clone()];
        let mut segment_steps = Vec::new();
        let mut switch_guess = f64::NAN;
        let mut switch = None;
        let earliest = t0 + 0.5 * SEGMENT_MARGIN_S + step;
        let latest = end_time_guess - SEGMENT_MARGIN_S - step;
        let planned_switch = match setup.kind {
            // Without single-support switches the stance heel-off is not predicted, but a
            // stance foot still on its heel (a short double support) must come flat: the
            // prediction pivoting on the heel alone falls over.
            PeriodKind::SingleSupport if !config.mpc.single_support_switches => {
                next_segment(model.topology())
                    .filter(|(switch, _)| matches!(switch, Switch::ToeDown(_)))
            }
            PeriodKind::DoubleSupport if !config.mpc.double_support_switches => None,
            PeriodKind::DoubleSupport
                if config.constraints.toe_off_rule == ToeOffRule::LagToeUnloaded =>
            {
                next_segment_lead_on_heel(model.topology())
            }
            _ => next_segment(model.topology()),
        };
        match planned_switch {
            Some((kind, after)) if latest > earliest => {
                let (q, _) = crate::internal::split(&x0);
                let mut second = model.clone();
                second.set_topology(after, &q);
                if let Switch::ToeDown(toe_point) = kind {
                    // The toe comes down to the ground: pin it there, not where it is now.
                    let mut anchors = *second.anchors();
                    for (r, &(p, axis)) in after.components().iter().enumerate() {
                        if p == toe_point && axis == 1 {
                            anchors[r] = setup.ground_y;
                        }
                    }
                    second.set_anchors(anchors);
                }
                models.push(second);
                let guess = match kind {
                    Switch::HeelOff(_) => setup.heel_off_guess,
                    Switch::ToeDown(_) => t0 + 0.3 * (end_time_guess - t0),
                };
                switch_guess = guess.clamp(earliest, latest);
                switch = Some(kind);
                let n1 = (((switch_guess - t0) / step).round() as usize).max(2);
                let n2 = (((end_time_guess - switch_guess) / step).round() as usize).max(2);
                segment_steps.push(n1);
                segment_steps.push(n2);
            }
            _ => segment_steps.push((((end_time_guess - t0) / step).round() as usize).max(2)),
        }
        let mut p = MpcProblem {
            setup,
            config,
            models,
            law,
            t0,
            x0,
            segment_steps,
            active,
            coefficients: law.plan.coefficients.clone(),
            end_time_guess,
            switch_guess,
            switch,
            rollout: Rollout::default(),
            last_z: Vec::new(),
            last_derivatives: false,
            eq_rows: Vec::new(),
            ineq_rows: Vec::new(),
            soft_rows: Vec::new(),
            torque_anchor: None,
        };
        let (eq, ineq) = p.plan_rows();
        let (soft_eq, hard_eq): (Vec<RowSpec>, Vec<RowSpec>) =
            eq.into_iter().partition(RowSpec::is_soft);
        let (soft, hard): (Vec<RowSpec>, Vec<RowSpec>) =
            ineq.into_iter().partition(RowSpec::is_soft);
        p.eq_rows = hard_eq;
        p.ineq_rows = hard;
        p.soft_rows = soft
            .into_iter()
            .map(|r| (r, false))
            .chain(soft_eq.into_iter().map(|r| (r, true)))
            .collect();
        p
    }

    /// Sets the torque the plant applies at t0 under the running law (N·m; `None`: none
    /// known), the target of the torque-continuity cost (the cached prediction does not
    /// depend on it; the objective is formed at every evaluation).
    pub fn set_torque_anchor(&mut self, torque: Option<JointVector>) {
        self.torque_anchor = torque;
    }

    fn free_end(&self) -> bool {
        match self.setup.kind {
            PeriodKind::SingleSupport => self.config.mpc.free_end_time_single_support,
            PeriodKind::DoubleSupport => self.config.mpc.free_end_time_double_support,
        }
    }

    fn has_switch(&self) -> bool {
        self.switch.is_some()
    }

    /// The planned contact change, if any.
    pub fn switch(&self) -> Option<Switch> {
        self.switch
    }

    /// Column of the switch time.
    fn switch_column(&self) -> Option<usize> {
        self.has_switch().then_some(self.active.len())
    }

    /// Column of T.
    fn end_column(&self) -> Option<usize> {
        self.free_end()
            .then_some(self.active.len() + usize::from(self.has_switch()))
    }

    /// The decision vector of the current plan.
    pub fn initial_point(&self) -> Vec<f64> {
        let mut z: Vec<f64> = self.active.iter().map(|&i| self.coefficients[i]).collect();
        if self.has_switch() {
            z.push(self.switch_guess);
        }
        if self.free_end() {
            z.push(self.end_time_guess);
        }
        z
    }

    /// Full coefficients, switch time (if any) and end time of a decision vector.
    pub fn decode(&self, z: &[f64]) -> (Vec<f64>, Option<f64>, f64) {
        let mut c = self.coefficients.clone();
        for (k, &i) in self.active.iter().enumerate() {
            c[i] = z[k];
        }
        let heel_off = self.switch_column().map(|col| z[col]);
        let end = self
            .end_column()
            .map(|col| z[col])
            .unwrap_or(self.end_time_guess);
        (c, heel_off, end)
    }

    /// Number of prediction steps over all segments.
    pub fn rollout_nodes(&self) -> usize {
        self.segment_steps.iter().sum()
    }

    /// The topology of the step's first segment.
    pub fn topology(&self) -> Topology {
        self.models[0].topology()
    }

    /// Number of nodes of the prediction.
    fn node_count(&self) -> usize {
        self.segment_steps.iter().map(|n| n + 1).sum()
    }

    /// (first node, steps, topology) of each segment.
    fn segments(&self) -> Vec<(usize, usize, Topology)> {
        let mut first = 0;
        self.segment_steps
            .iter()
            .zip(&self.models)
            .map(|(&n, m)| {
                let s = (first, n, m.topology());
                first += n + 1;
                s
            })
            .collect()
    }

    /// Whether torque limits need rows: a B-spline without base torques keeps its torque inside
    /// the hull of its coefficients, so bounds on the coefficients suffice.
    fn torque_limit_rows(&self) -> bool {
        let hull_bounds = self.config.mpc.basis == crate::mpc::BasisKind::Bspline
            && !self.config.mpc.base_torques;
        self.config.constraints.torque_limits && !hull_bounds
    }

    /// The constraint rows of this step, from the segments' pinned points.
    fn plan_rows(&self) -> (Vec<RowSpec>, Vec<RowSpec>) {
        let c = &self.config.constraints;
        let setup = self.setup;
        let mut eq = Vec::new();
        let mut ineq = Vec::new();
        let last = self.node_count() - 1;
        let pinned = |topology: Topology, point: usize, axis: usize| {
            topology
                .components()
                .iter()
                .position(|&(p, a)| p == point && a == axis)
        };
        let (swing, unloading_foot) = match setup.kind {
            PeriodKind::SingleSupport => (Some(other(setup.lead)), None),
            PeriodKind::DoubleSupport => (None, Some(other(setup.lead))),
        };
        let segments = self.segments();
        let final_topology = segments.last().expect("a segment").2;
        match setup.kind {
            PeriodKind::SingleSupport => {
                let swing = swing.expect("single support has a swing foot");
                eq.push(RowSpec::HeelStrikeHeight {
                    node: last,
                    point: heel_point(swing),
                });
                if c.step_length_equality {
                    eq.push(RowSpec::StepLength { node: last });
                }
                if c.min_step_fraction > 0.0 {
                    ineq.push(RowSpec::MinStepLength {
                        node: last,
                        fraction: c.min_step_fraction,
                    });
                }
                // A soft heel strike: the heel arrives slowly, as in normal gait, so the impact
                // the compliant plant absorbs stays small.
                let v = c.heel_strike_speed_mps;
                ineq.push(RowSpec::VelocityBound {
                    node: last,
                    point: heel_point(swing),
                    axis: 1,
                    sign: -1.0,
                    bound: v,
                });
                ineq.push(RowSpec::VelocityBound {
                    node: last,
                    point: heel_point(swing),
                    axis: 0,
                    sign: 1.0,
                    bound: v,
                });
                ineq.push(RowSpec::VelocityBound {
                    node: last,
                    point: heel_point(swing),
                    axis: 0,
                    sign: -1.0,
                    bound: v,
                });
                let knee_rate = c.swing_knee_rate_at_heel_strike_radps;
                if knee_rate > 0.0 {
                    for sign in [1.0, -1.0] {
                        ineq.push(RowSpec::JointRateBound {
                            node: last,
                            joint: joint_index(JointKind::Knee, swing),
                            sign,
                            bound: knee_rate,
                        });
                    }
                }
            }
            PeriodKind::DoubleSupport => {
                let lag = unloading_foot.expect("double support has a lag foot");
                let rows: Vec<usize> = [heel_point(lag), toe_point(lag)]
                    .iter()
                    .filter_map(|&p| pinned(final_topology, p, 1))
                    .collect();
                eq.push(RowSpec::Force {
                    node: last,
                    rows,
                    target: 0.0,
                });
                if c.toe_off_rule == ToeOffRule::LagToeUnloadedLeadToeDown
                    && pinned(final_topology, toe_point(setup.lead), 1).is_none()
                {
                    eq.push(RowSpec::HeightAt {
                        node: last,
                        point: toe_point(setup.lead),
                    });
                }
            }
        }
        if setup.kind == PeriodKind::SingleSupport && c.late_stance_force_fraction > 0.0 {
            // The stance foot keeps carrying the body up to heel strike (normal gait: about
            // one body weight; `late_stance_force_fraction`).
            let lower = c.late_stance_force_fraction
                * setup.body_mass
                * self.models[0].model().params.gravity;
            let window =
                (c.late_stance_window_s / self.config.mpc.internal_step_s).round() as usize;
            let (first, n, topology) = *segments.last().expect("a segment");
            let rows: Vec<usize> = [heel_point(setup.lead), toe_point(setup.lead)]
                .iter()
                .filter_map(|&p| pinned(topology, p, 1))
                .collect();
            for local in n.saturating_sub(window).max(1)..=n {
                ineq.push(RowSpec::ForceBelow {
                    node: first + local,
                    rows: rows.clone(),
                    lower,
                });
            }
        }
        if let Some(switch) = self.switch {
            let (first, n, topology) = segments[0];
            match switch {
                // The heel unloads at the end of the flat segment.
                Switch::HeelOff(point) => {
                    let row = pinned(topology, point, 1).expect("the flat foot's heel is pinned");
                    eq.push(RowSpec::Force {
                        node: first + n,
                        rows: vec![row],
                        target: 0.0,
                    });
                }
                // The toe reaches the ground at rest.
                Switch::ToeDown(point) => {
                    let node = first + n;
                    eq.push(if c.soft_toe_down_height {
                        RowSpec::ToeDownHeight { node, point }
                    } else {
                        RowSpec::HeightAt { node, point }
                    });
                    eq.push(RowSpec::VelocityAt {
                        node: first + n,
                        point,
                    });
                }
            }
            if self.free_end() {
                ineq.push(RowSpec::SwitchBeforeEnd);
            }
        }
        let stride = c.path_node_stride;
        for &(first, n, topology) in &segments {
            for local in (1..=n).filter(|k| k % stride == 0 || *k == 1 || *k == n) {
                let k = first + local;
                for point in 0..4 {
                    let side = if point < 2 { Side::Right } else { Side::Left };
                    if pinned(topology, point, 1).is_some() {
                        continue;
                    }
                    let clearance = match swing {
                        Some(s) if s == side => Some(point == heel_point(s)),
                        _ => None,
                    };
                    // At heel strike the heel's height is an equality; the toe stays up by
                    // its clearance, so the heel lands first.
                    if clearance == Some(true) && k == last {
                        continue;
                    }
                    if c.soft_stance_heel
                        && setup.kind == PeriodKind::SingleSupport
                        && point == heel_point(setup.lead)
                    {
                        ineq.push(RowSpec::StanceHeelAbove { node: k, point });
                        continue;
                    }
                    ineq.push(RowSpec::Above {
                        node: k,
                        point,
                        swing_heel: clearance,
                    });
                }
                for foot_side in [Side::Right, Side::Left] {
                    let points = [heel_point(foot_side), toe_point(foot_side)];
                    let y_rows: Vec<usize> = points
                        .iter()
                        .filter_map(|&p| pinned(topology, p, 1))
                        .collect();
                    if y_rows.is_empty() {
                        continue;
                    }
                    let rolling = match setup.kind {
                        PeriodKind::SingleSupport => setup.lead,
                        PeriodKind::DoubleSupport => other(setup.lead),
                    };
                    let heel_unloads = matches!(self.switch, Some(Switch::HeelOff(p)) if p == heel_point(foot_side))
                        && foot_side == rolling
                        && k <= segments[0].0 + segments[0].1;
                    for &p in &points {
                        let Some(r) = pinned(topology, p, 1) else {
                            continue;
                        };
                        let unloading = Some(foot_side) == unloading_foot
                            || (heel_unloads && p == heel_point(foot_side));
                        let lower = if unloading { 0.0 } else { c.min_normal_force_n };
                        ineq.push(RowSpec::ForceBelow {
                            node: k,
                            rows: vec![r],
                            lower,
                        });
                    }
                    let x_rows: Vec<usize> = points
                        .iter()
                        .filter_map(|&p| pinned(topology, p, 0))
                        .collect();
                    if !x_rows.is_empty() {
                        for sign in [1.0, -1.0] {
                            ineq.push(RowSpec::Friction {
                                node: k,
                                x_rows: x_rows.clone(),
                                y_rows: y_rows.clone(),
                                sign,
                            });
                        }
                    }
                }
            }
        }
        if let Some(lag) = unloading_foot {
            // Weight moves from the lag foot to the lead foot: the lag foot's vertical force
            // does not rise again before toe-off (normal gait, pre-swing), so the plan unloads
            // it progressively rather than at the last instant.
            let rows_at = |k: usize| -> Vec<usize> {
                let topology = segments
                    .iter()
                    .rev()
                    .find(|s| s.0 <= k)
                    .expect("a segment")
                    .2;
                [heel_point(lag), toe_point(lag)]
                    .iter()
                    .filter_map(|&p| pinned(topology, p, 1))
                    .collect()
            };
            let mut nodes: Vec<usize> = vec![0];
            for &(first, n, _) in &segments {
                nodes.extend(
                    (1..=n)
                        .filter(|k| k % stride == 0 || *k == n)
                        .map(|k| first + k),
                );
            }
            for pair in nodes.windows(2) {
                let (a, b) = (pair[0], pair[1]);
                ineq.push(RowSpec::Unloading {
                    earlier: a,
                    earlier_rows: rows_at(a),
                    later: b,
                    later_rows: rows_at(b),
                });
            }
        }
        let limit_stride = c.limit_node_stride;
        let limit_nodes: Vec<usize> = (1..=last)
            .filter(|k| k % limit_stride == 0 || *k == last)
            .collect();
        if c.joint_limits {
            for &k in &limit_nodes {
                for joint in 0..NJ {
                    ineq.push(RowSpec::JointAbove {
                        node: k,
                        joint,
                        sign: 1.0,
                    });
                    ineq.push(RowSpec::JointAbove {
                        node: k,
                        joint,
                        sign: -1.0,
                    });
                }
            }
        }
        if self.torque_limit_rows() {
            for &k in &limit_nodes {
                for &joint in &self.law.roles.mpc {
                    ineq.push(RowSpec::Torque {
                        node: k,
                        joint,
                        sign: 1.0,
                    });
                    ineq.push(RowSpec::Torque {
                        node: k,
                        joint,
                        sign: -1.0,
                    });
                }
            }
        }
        (eq, ineq)
    }

    /// Diagnostics of the plan `z` (evaluated with derivatives): in single support, the
    /// terminal step length and heel height and their sensitivities to the decision vector
    /// (the singular values of the 2 × n matrix, scaled by the variables' scaling), and for any
    /// period the effort Σ τ² Δt (N²·m²·s) and the peak |τ| (N·m) of each MPC joint.
    pub fn diagnostics(&mut self, z: &[f64]) -> Result<PlanDiagnostics, EvaluationError> {
        self.predict(z, true)?;
        let last = self.rollout.nodes() - 1;
        let nz = self.rollout.nz;
        let mut scaling = vec![1.0; nz];
        self.variable_scaling(&mut scaling);
        let terminal = (self.setup.kind == PeriodKind::SingleSupport).then(|| {
            let swing = other(self.setup.lead);
            let end_points = self.points(last);
            let (points, jac) = &end_points;
            let gx = self.row_gradient(last, &jac[2 * heel_point(swing)], true);
            let gy = self.row_gradient(last, &jac[2 * heel_point(swing) + 1], true);
            let m = nalgebra::DMatrix::from_fn(
                2,
                nz,
                |r, c| if r == 0 { gx[c] } else { gy[c] } * scaling[c],
            );
            let singular = m.singular_values();
            TerminalDiagnostics {
                step_length_m: self.heel_gap(last, &end_points, false).value,
                heel_height_m: points[heel_point(swing)][1] - self.setup.ground_y,
                sensitivity_singular_values: [
                    singular[0].max(singular[1]),
                    singular[0].min(singular[1]),
                ],
            }
        });
        let mut effort = 0.0;
        let mut peak = vec![0.0_f64; self.law.roles.mpc.len()];
        for k in 0..last {
            let dt = self.rollout.times[k + 1] - self.rollout.times[k];
            for (b, &joint) in self.law.roles.mpc.iter().enumerate() {
                let tau = self.rollout.torques[k][joint];
                effort += tau * tau * dt.max(0.0);
                peak[b] = peak[b].max(tau.abs());
            }
        }
        Ok(PlanDiagnostics {
            end_time_s: self.rollout.times[last],
            terminal,
            effort,
            peak_torque_nm: peak,
            mpc_joints: self
                .law
                .roles
                .mpc
                .iter()
                .map(|&j| crate::actuation::JOINT_NAMES[j])
                .collect(),
        })
    }

    /// Runs the prediction at z (cached).
    fn predict(&mut self, z: &[f64], derivatives: bool) -> Result<(), EvaluationError> {
        if self.last_z == z
            && (self.last_derivatives || !derivatives)
            && !self.rollout.states.is_empty()
        {
            return Ok(());
        }
        let (coefficients, heel_off, end_time) = self.decode(z);
        let mut segments = Vec::new();
        if let Some(t_ho) = heel_off {
            segments.push(SegmentInput {
                model: &self.models[0],
                steps: self.segment_steps[0],
                end_time: t_ho,
                end_column: self.switch_column(),
            });
            segments.push(SegmentInput {
                model: &self.models[1],
                steps: self.segment_steps[1],
                end_time,
                end_column: self.end_column(),
            });
        } else {
            segments.push(SegmentInput {
                model: &self.models[0],
                steps: self.segment_steps[0],
                end_time,
                end_column: self.end_column(),
            });
        }
        let input = RolloutInput {
            law: self.law,
            coefficients: &coefficients,
            active: &self.active,
            variables: self.dims().variables,
            t0: self.t0,
            x0: self.x0,
            segments,
        };
        // A run that fails part-way has overwritten the rollout: no point's cache survives it.
        self.last_z.clear();
        self.rollout
            .run(&input, derivatives)
            .map_err(|e| EvaluationError {
                message: e.to_string(),
            })?;
        self.last_z = z.to_vec();
        self.last_derivatives = derivatives;
        Ok(())
    }

    /// The prediction's node times and states at `z`, or `None` when it does not evaluate.
    pub fn predicted_path(&mut self, z: &[f64]) -> Option<(Vec<f64>, Vec<State>)> {
        self.predict(z, false).ok()?;
        Some((self.rollout.times.clone(), self.rollout.states.clone()))
    }

    /// Contact-point positions and Jacobians at node k.
    fn points(&self, k: usize) -> ([[f64; 2]; 4], [[f64; NQ]; 8]) {
        let x = &self.rollout.states[k];
        let q: [f64; NQ] = std::array::from_fn(|i| x[i]);
        let qd: [f64; NQ] = std::array::from_fn(|i| x[NQ + i]);
        let trig = eom::Trig::new(&q);
        let (mut p, mut v, mut j, mut jd) =
            ([[0.0; 2]; 4], [[0.0; 2]; 4], [[0.0; NQ]; 8], [[0.0; 2]; 4]);
        eom::contact_points(
            self.models[0].model(),
            &trig,
            &q,
            &qd,
            &mut p,
            &mut v,
            &mut j,
            &mut jd,
        );
        (p, j)
    }

    /// ∂(row·x_k)/∂z = Σᵢ rowᵢ ∂x_k,i/∂z over the first N state components (N = NQ: a row
    /// in q; N = NX: a row in (q, q̇)); empty without `derivatives`.
    fn row_gradient<const N: usize>(
        &self,
        k: usize,
        row: &[f64; N],
        derivatives: bool,
    ) -> Vec<f64> {
        let nz = self.rollout.nz;
        let mut g = vec![0.0; if derivatives { nz } else { 0 }];
        if derivatives {
            for (i, r) in row.iter().enumerate() {
                if *r != 0.0 {
                    for (gc, s) in g.iter_mut().zip(self.rollout.dstate(k, i)) {
                        *gc += r * s;
                    }
                }
            }
        }
        g
    }

    /// The step length at node `k` as the run's metrics measure it (DESIGN.md): the swing
    /// heel's x minus the stance heel's x, both at `t_k` (m). The stance heel moves once the
    /// stance foot rolls onto its toe; measuring against its position at the period's start
    /// would overstate the step by the roll (1–3 cm at heel strike).
    /// `points` are node k's contact points ([`Self::points`]).
    fn heel_gap(&self, k: usize, points: &PointCache, derivatives: bool) -> Row {
        let swing = other(self.setup.lead);
        let (p, j) = points;
        let mut gradient = self.row_gradient(k, &j[2 * heel_point(swing)], derivatives);
        if derivatives {
            let stance = self.row_gradient(k, &j[2 * heel_point(self.setup.lead)], derivatives);
            gradient.iter_mut().zip(&stance).for_each(|(g, s)| *g -= s);
        }
        Row {
            value: p[heel_point(swing)][0] - p[heel_point(self.setup.lead)][0],
            gradient,
        }
    }

    /// How far the swing heel is ahead of the whole-body centre of mass at node `k` (m):
    /// swing heel x − COM x, with ∂/∂z = (J_heel,x − J_com,x)·∂q/∂z.
    fn heel_ahead_of_com(&self, k: usize, points: &PointCache, derivatives: bool) -> Row {
        let swing = other(self.setup.lead);
        let (p, j) = points;
        let (com, _, com_jacobian, _) = self.com_kinematics(k);
        let mut relative = j[2 * heel_point(swing)];
        for (r, c) in relative.iter_mut().zip(&com_jacobian[0]) {
            *r -= c;
        }
        Row {
            value: p[heel_point(swing)][0] - com[0],
            gradient: self.row_gradient(k, &relative, derivatives),
        }
    }

    /// v_orbit − v at node k (m/s), v the walking speed: v_orbit = v + (ẋ_c² − ω²d² − v²)/(2v),
    /// ω² = g/z_c, d = x_c − x_heel (the lead heel), z_c the COM's height above the ground;
    /// v_orbit ≈ √(ẋ_c² − ω²d²), the linear inverted pendulum's speed over the heel
    /// (`DoubleSupportCosts::orbital_velocity`), linearised about v so that the row stays
    /// smooth where the pendulum would not reach the heel (ẋ_c² < ω²d²). Gradient:
    /// ∂/∂q = (2ẋ_c ∂ẋ_c/∂q − 2ω²d (J_c,x − J_heel,x) + ω²d²/z_c J_c,y)/(2v),
    /// ∂/∂q̇ = ẋ_c J_c,x / v.
    fn orbital_velocity(&self, k: usize, points: &PointCache, derivatives: bool) -> Row {
        let speed = self.setup.forward_velocity;
        let gravity = self.models[0].model().params.gravity;
        let (p, j) = points;
        let pivot = heel_point(self.setup.lead);
        let (com, com_velocity, com_jacobian, dcom_velocity) = self.com_kinematics(k);
        let behind = com[0] - p[pivot][0];
        let height = com[1] - self.setup.ground_y;
        let omega2 = gravity / height;
        let vx = com_velocity[0];
        let value = (vx * vx - omega2 * behind * behind - speed * speed) / (2.0 * speed);
        let mut gradient = Vec::new();
        if derivatives {
            let mut row = [0.0; NX];
            for i in 0..NQ {
                row[i] = (2.0 * vx * dcom_velocity[0][i]
                    - 2.0 * omega2 * behind * (com_jacobian[0][i] - j[2 * pivot][i])
                    + omega2 * behind * behind / height * com_jacobian[1][i])
                    / (2.0 * speed);
                row[NQ + i] = vx * com_jacobian[0][i] / speed;
            }
            gradient = self.row_gradient(k, &row, true);
        }
        Row { value, gradient }
    }

    fn state_gradient(&self, k: usize, i: usize, derivatives: bool) -> Vec<f64> {
        if derivatives {
            self.rollout.dstate(k, i).to_vec()
        } else {
            Vec::new()
        }
    }

    fn dtime(&self, k: usize) -> &[f64] {
        let nz = self.rollout.nz;
        &self.rollout.dtimes[k * nz..(k + 1) * nz]
    }

    /// The swing clearance (heel, toe) at node k with their gradients.
    fn clearance(&self, k: usize, end_time: f64, derivatives: bool) -> (Row, Row) {
        let c = &self.config.constraints;
        let t = self.rollout.times[k];
        let ramp = c.clearance_ramp_s.max(1e-9);
        let (up, dup_dt) = linear_ramp(t - self.setup.start_time, ramp);
        let (down, ddown) = linear_ramp(end_time - t, ramp);
        let mut toe = Row {
            value: c.toe_clearance_m * up,
            gradient: Vec::new(),
        };
        let mut heel_row = Row {
            value: c.heel_clearance_m * up * down,
            gradient: Vec::new(),
        };
        if derivatives {
            let dt = self.dtime(k);
            toe.gradient = dt.iter().map(|d| c.toe_clearance_m * dup_dt * d).collect();
            heel_row.gradient = dt
                .iter()
                .map(|d| c.heel_clearance_m * (dup_dt * down - up * ddown) * d)
                .collect();
            if let Some(col) = self.end_column() {
                heel_row.gradient[col] += c.heel_clearance_m * up * ddown;
            }
        }
        (heel_row, toe)
    }

    /// The clearance of a swing point that starts the step below it, ramped in again from
    /// the ground (`constraints.clearance_catch_up_s` = T_c > 0): c_k · s_k with
    /// s_k = min(1, (t_k − t₀)/T_c), t₀ the step's start (fixed), so the gradient is
    /// ∂c_k/∂z · s_k + c_k · ∂s_k/∂t_k · ∂t_k/∂z. It applies when the point's height at t₀
    /// (m above the ground) is below the full clearance there (the heel's as it ramps out
    /// toward heel strike), and not within the toe-off ramp, which is a catch-up already.
    /// The heel's ramp-out follows the iterate's end time, so a solve that moves the end can
    /// switch this on or off between iterations (a kink the gradient does not see).
    fn catch_up(
        &self,
        clearance: &mut Row,
        k: usize,
        is_heel: bool,
        start_height: f64,
        end_time: f64,
    ) {
        let c = &self.config.constraints;
        let t0 = self.rollout.times[0];
        if t0 - self.setup.start_time < c.clearance_ramp_s {
            return;
        }
        let start_clearance = if is_heel {
            c.heel_clearance_m * linear_ramp(end_time - t0, c.clearance_ramp_s.max(1e-9)).0
        } else {
            c.toe_clearance_m
        };
        let (share, rate) = linear_ramp(self.rollout.times[k] - t0, c.clearance_catch_up_s);
        if start_height >= start_clearance || share >= 1.0 {
            return;
        }
        if !clearance.gradient.is_empty() {
            // (Derivatives asked for: `clearance` gives gradients exactly then.)
            for (g, d) in clearance.gradient.iter_mut().zip(self.dtime(k)) {
                *g = *g * share + clearance.value * rate * d;
            }
        }
        clearance.value *= share;
    }

    fn fill(&mut self, level: EvalLevel, out: &mut NlpEval) {
        let derivatives = level == EvalLevel::ValuesAndDerivatives;
        let nz = self.rollout.nz;
        let n_nodes = self.rollout.nodes();
        let last = n_nodes - 1;
        let mut objective = 0.0;
        let mut gradient = vec![0.0; nz];
        let mut hessian = vec![0.0; nz * nz];
        // Adds w·r² to the objective with Gauss–Newton curvature.
        let least_squares =
            |w: f64, r: &Row, objective: &mut f64, gradient: &mut [f64], hessian: &mut [f64]| {
                if w == 0.0 {
                    return;
                }
                *objective += w * r.value * r.value;
                if derivatives {
                    for a in 0..nz {
                        let ga = r.gradient[a];
                        if ga == 0.0 {
                            continue;
                        }
                        gradient[a] += 2.0 * w * r.value * ga;
                        for b in 0..nz {
                            hessian[a * nz + b] += 2.0 * w * ga * r.gradient[b];
                        }
                    }
                }
            };
        let setup = self.setup;
        let weights = &self.config.costs;
        let (effort_w, work_w, fatigue_w) = match setup.kind {
            PeriodKind::SingleSupport => (
                weights.single_support.effort,
                weights.single_support.com_work,
                weights.single_support.fatigue,
            ),
            PeriodKind::DoubleSupport => (
                weights.double_support.effort,
                weights.double_support.com_work,
                weights.double_support.fatigue,
            ),
        };
        let end_time = self.rollout.times[last];
        // Contact points per node, computed once for the costs and the constraint rows.
        let mut cache: Vec<Option<PointCache>> = vec![None; n_nodes];
        // ---- targets ----
        match setup.kind {
            PeriodKind::SingleSupport => {
                let end_points = *cache[last].get_or_insert_with(|| self.points(last));
                let mut r = self.heel_gap(last, &end_points, derivatives);
                r.value -= setup.step_length;
                least_squares(
                    weights.single_support.step_length,
                    &r,
                    &mut objective,
                    &mut gradient,
                    &mut hessian,
                );
                if weights.single_support.foot_placement > 0.0 {
                    // A squared hinge (C¹): only a lead beyond the limit costs.
                    let mut r = self.heel_ahead_of_com(last, &end_points, derivatives);
                    r.value -= weights.single_support.foot_placement_max * setup.step_length;
                    if r.value > 0.0 {
                        least_squares(
                            weights.single_support.foot_placement,
                            &r,
                            &mut objective,
                            &mut gradient,
                            &mut hessian,
                        );
                    }
                }
                if weights.single_support.duration > 0.0 {
                    // (T − t_start − nominal)²: the single-support duration the step-length and
                    // speed targets imply (40 % of 2L/v).
                    let r = Row {
                        value: end_time - setup.start_time - setup.nominal_duration,
                        gradient: if derivatives {
                            self.dtime(last).to_vec()
                        } else {
                            Vec::new()
                        },
                    };
                    least_squares(
                        weights.single_support.duration,
                        &r,
                        &mut objective,
                        &mut gradient,
                        &mut hessian,
                    );
                }
                if weights.single_support.forward_velocity > 0.0 {
                    let mut r = self.reference_velocity(last, 0, derivatives);
                    r.value -= setup.forward_velocity;
                    least_squares(
                        weights.single_support.forward_velocity,
                        &r,
                        &mut objective,
                        &mut gradient,
                        &mut hessian,
                    );
                }
            }
            PeriodKind::DoubleSupport => {
                let mut r = self.reference_velocity(last, 0, derivatives);
                r.value -= setup.forward_velocity;
                least_squares(
                    weights.double_support.forward_velocity,
                    &r,
                    &mut objective,
                    &mut gradient,
                    &mut hessian,
                );
                let mut r = self.reference_velocity(last, 1, derivatives);
                r.value -= setup.upward_velocity;
                least_squares(
                    weights.double_support.upward_velocity,
                    &r,
                    &mut objective,
                    &mut gradient,
                    &mut hessian,
                );
                if weights.double_support.orbital_velocity > 0.0 {
                    let end_points = *cache[last].get_or_insert_with(|| self.points(last));
                    let r = self.orbital_velocity(last, &end_points, derivatives);
                    least_squares(
                        weights.double_support.orbital_velocity,
                        &r,
                        &mut objective,
                        &mut gradient,
                        &mut hessian,
                    );
                }
            }
        }
        // ---- torque continuity: the new plan starts from the torque the plant applies ----
        let continuity_w = weights.torque_continuity(setup.kind);
        if continuity_w > 0.0
            && let Some(anchor) = self.torque_anchor
        {
            for &j in &self.law.roles.mpc {
                let r = Row {
                    value: self.rollout.torques[0][j] - anchor[j],
                    gradient: if derivatives {
                        self.rollout.dtorque(0, j).to_vec()
                    } else {
                        Vec::new()
                    },
                };
                least_squares(
                    continuity_w,
                    &r,
                    &mut objective,
                    &mut gradient,
                    &mut hessian,
                );
            }
        }
        // ---- the moving leg's posture at the event ----
        let posture_w = match setup.kind {
            PeriodKind::SingleSupport => weights.single_support.end_posture,
            PeriodKind::DoubleSupport => weights.double_support.end_posture,
        };
        if posture_w > 0.0 {
            // The swing leg (single support) or the lag leg (double support).
            let moving = other(setup.lead);
            let joints = [JointKind::Hip, JointKind::Knee, JointKind::Ankle];
            for (kind, target) in joints.iter().zip(&setup.end_posture) {
                let i = coordinate_of_joint(joint_index(*kind, moving));
                let r = Row {
                    value: self.rollout.states[last][i] - target,
                    gradient: self.state_gradient(last, i, derivatives),
                };
                least_squares(posture_w, &r, &mut objective, &mut gradient, &mut hessian);
            }
        }
        // ---- the first stride's heel-strike state (from the second stride on) ----
        let single = &weights.single_support;
        if setup.kind == PeriodKind::SingleSupport
            && single.first_stride_state > 0.0
            && let Some(reference) = &setup.first_stride_event
        {
            // Every coordinate but the horizontal position, then every velocity.
            for i in 1..2 * NQ {
                let w = if i < NQ {
                    single.first_stride_state
                } else {
                    single.first_stride_state * single.first_stride_velocity_scale
                };
                let r = Row {
                    value: self.rollout.states[last][i] - reference[i],
                    gradient: self.state_gradient(last, i, derivatives),
                };
                least_squares(w, &r, &mut objective, &mut gradient, &mut hessian);
            }
        }
        // ---- the lead knee at toe-off (weight acceptance within normal gait's flexion) ----
        if setup.kind == PeriodKind::DoubleSupport && weights.double_support.lead_knee > 0.0 {
            let i = coordinate_of_joint(joint_index(JointKind::Knee, setup.lead));
            let r = Row {
                value: self.rollout.states[last][i] - setup.lead_toe_off_posture[1],
                gradient: self.state_gradient(last, i, derivatives),
            };
            least_squares(
                weights.double_support.lead_knee,
                &r,
                &mut objective,
                &mut gradient,
                &mut hessian,
            );
        }
        // ---- effort and fatigue: Σ over the intervals [t_k, t_{k+1}] within a segment ----
        if effort_w > 0.0 || fatigue_w > 0.0 {
            for k in 0..last {
                if self.rollout.segment[k] != self.rollout.segment[k + 1] {
                    continue;
                }
                let interval = self.rollout.times[k + 1] - self.rollout.times[k];
                let dinterval: Vec<f64> = if derivatives {
                    self.dtime(k + 1)
                        .iter()
                        .zip(self.dtime(k))
                        .map(|(a, b)| a - b)
                        .collect()
                } else {
                    Vec::new()
                };
                for j in 0..NJ {
                    let tau = self.rollout.torques[k][j];
                    let limit = setup.torque_limits[j].max(1.0);
                    let dtau: &[f64] = if derivatives {
                        self.rollout.dtorque(k, j)
                    } else {
                        &[]
                    };
                    if effort_w > 0.0 {
                        objective += effort_w * interval * tau * tau;
                        if derivatives {
                            for a in 0..nz {
                                gradient[a] += 2.0 * effort_w * interval * tau * dtau[a]
                                    + effort_w * dinterval[a] * tau * tau;
                                if dtau[a] != 0.0 {
                                    for b in 0..nz {
                                        hessian[a * nz + b] +=
                                            2.0 * effort_w * interval * dtau[a] * dtau[b];
                                    }
                                }
                            }
                        }
                    }
                    if fatigue_w > 0.0 {
                        let u = tau / limit;
                        objective += fatigue_w * interval * u.abs().powi(3);
                        if derivatives {
                            for a in 0..nz {
                                let du = dtau[a] / limit;
                                gradient[a] += 3.0 * fatigue_w * interval * u.abs() * u * du
                                    + fatigue_w * dinterval[a] * u.abs().powi(3);
                                if du != 0.0 {
                                    for b in 0..nz {
                                        hessian[a * nz + b] +=
                                            6.0 * fatigue_w * interval * u.abs() * du * dtau[b]
                                                / limit;
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        // ---- work on the COM ----
        if work_w > 0.0 {
            let energies: Vec<Row> = (0..n_nodes)
                .map(|k| self.com_energy(k, derivatives))
                .collect();
            for k in 0..last {
                let gradient_k = if derivatives {
                    energies[k + 1]
                        .gradient
                        .iter()
                        .zip(&energies[k].gradient)
                        .map(|(a, b)| a - b)
                        .collect()
                } else {
                    Vec::new()
                };
                let r = Row {
                    value: energies[k + 1].value - energies[k].value,
                    gradient: gradient_k,
                };
                least_squares(work_w, &r, &mut objective, &mut gradient, &mut hessian);
            }
        }
        out.objective = objective;
        if derivatives {
            out.gradient.copy_from_slice(&gradient);
            out.hessian.copy_from_slice(&hessian);
        }
        // ---- constraints ----
        let eq_rows = std::mem::take(&mut self.eq_rows);
        let ineq_rows = std::mem::take(&mut self.ineq_rows);
        for (rows, values, jacobian) in [
            (&eq_rows, &mut out.c_eq, &mut out.jac_eq),
            (&ineq_rows, &mut out.c_ineq, &mut out.jac_ineq),
        ] {
            for (r, spec) in rows.iter().enumerate() {
                let row = self.row(spec, end_time, derivatives, &mut cache);
                values[r] = row.value;
                if derivatives {
                    jacobian[r * nz..(r + 1) * nz].copy_from_slice(&row.gradient);
                }
            }
        }
        let soft_rows = std::mem::take(&mut self.soft_rows);
        for (spec, two_sided) in &soft_rows {
            let row = self.row(spec, end_time, derivatives, &mut cache);
            if *two_sided || row.value > 0.0 {
                out.objective += SOFT_WEIGHT * row.value * row.value;
                if derivatives {
                    for a in 0..nz {
                        let ga = row.gradient[a];
                        if ga == 0.0 {
                            continue;
                        }
                        out.gradient[a] += 2.0 * SOFT_WEIGHT * row.value * ga;
                        for b in 0..nz {
                            out.hessian[a * nz + b] += 2.0 * SOFT_WEIGHT * ga * row.gradient[b];
                        }
                    }
                }
            }
        }
        self.soft_rows = soft_rows;
        self.eq_rows = eq_rows;
        self.ineq_rows = ineq_rows;
    }

    /// The value and gradient of one constraint row; force rows in units of body weight.
    fn row(
        &self,
        spec: &RowSpec,
        end_time: f64,
        derivatives: bool,
        cache: &mut [Option<PointCache>],
    ) -> Row {
        let mut row = self.raw_row(spec, end_time, derivatives, cache);
        if spec.is_force() {
            let scale = 1.0 / (self.setup.body_mass * self.models[0].model().params.gravity);
            row.value *= scale;
            row.gradient.iter_mut().for_each(|g| *g *= scale);
        }
        row
    }

    /// The value and gradient of one constraint row in its natural unit (N, m, m/s, rad).
    fn raw_row(
        &self,
        spec: &RowSpec,
        end_time: f64,
        derivatives: bool,
        cache: &mut [Option<PointCache>],
    ) -> Row {
        let nz = self.rollout.nz;
        let zero = || vec![0.0; if derivatives { nz } else { 0 }];
        let setup = self.setup;
        let c = &self.config.constraints;
        let mut points = |k: usize| -> ([[f64; 2]; 4], [[f64; NQ]; 8]) {
            if cache[k].is_none() {
                cache[k] = Some(self.points(k));
            }
            cache[k].expect("cached")
        };
        let lambda_sum = |k: usize, rows: &[usize], scale: f64| -> Row {
            let mut r = Row {
                value: 0.0,
                gradient: zero(),
            };
            for &i in rows {
                r.value += scale * self.rollout.lambdas[k][i];
                if derivatives {
                    for (g, d) in r.gradient.iter_mut().zip(self.rollout.dlambda(k, i)) {
                        *g += scale * d;
                    }
                }
            }
            r
        };
        match spec {
            RowSpec::HeightAt { node, point } | RowSpec::HeelStrikeHeight { node, point } => {
                let depth = match spec {
                    RowSpec::HeelStrikeHeight { .. } => c.heel_strike_depth_m,
                    _ => 0.0,
                };
                let (p, j) = points(*node);
                Row {
                    value: p[*point][1] - setup.ground_y + depth,
                    gradient: self.row_gradient(*node, &j[2 * point + 1], derivatives),
                }
            }
            RowSpec::StepLength { node } => {
                let mut r = self.heel_gap(*node, &points(*node), derivatives);
                r.value -= setup.step_length;
                r
            }
            RowSpec::MinStepLength { node, fraction } => {
                let gap = self.heel_gap(*node, &points(*node), derivatives);
                Row {
                    value: fraction * setup.step_length - gap.value,
                    gradient: gap.gradient.iter().map(|g| -g).collect(),
                }
            }
            RowSpec::Force { node, rows, target } => {
                let mut r = lambda_sum(*node, rows, 1.0);
                r.value -= target;
                r
            }
            RowSpec::ForceBelow { node, rows, lower } => {
                let mut r = lambda_sum(*node, rows, -1.0);
                r.value += lower;
                r
            }
            RowSpec::Friction {
                node,
                x_rows,
                y_rows,
                sign,
            } => {
                let x = lambda_sum(*node, x_rows, *sign);
                x.plus(lambda_sum(*node, y_rows, -c.friction_coefficient))
            }
            RowSpec::Above {
                node,
                point,
                swing_heel,
            } => {
                let (p, j) = points(*node);
                let mut g = self.row_gradient(*node, &j[2 * point + 1], derivatives);
                g.iter_mut().for_each(|v| *v = -*v);
                // Points of a loaded foot may sink into the compliant ground; a swing point
                // may not (in the plant, any penetration is contact: a scuff).
                let mut value = setup.ground_y - c.ground_tolerance_m - p[*point][1];
                if let Some(is_heel) = swing_heel {
                    value = setup.ground_y - p[*point][1];
                    let (heel_c, toe_c) = self.clearance(*node, end_time, derivatives);
                    let mut clearance = if *is_heel { heel_c } else { toe_c };
                    if c.clearance_catch_up_s > 0.0 && *node > 0 {
                        let (start, _) = points(0);
                        let start_height = start[*point][1] - setup.ground_y;
                        self.catch_up(&mut clearance, *node, *is_heel, start_height, end_time);
                    }
                    if !*is_heel
                        && *node == self.rollout.nodes() - 1
                        && c.toe_height_at_heel_strike_m > clearance.value
                    {
                        // The foot lands on its heel, toe up (about 20° in normal gait); the
                        // catch-up relaxes the clearance only, not this landing posture.
                        clearance = Row {
                            value: c.toe_height_at_heel_strike_m,
                            gradient: if derivatives {
                                vec![0.0; self.rollout.nz]
                            } else {
                                Vec::new()
                            },
                        };
                    }
                    if clearance.value > 0.0 {
                        value = setup.ground_y + clearance.value - p[*point][1];
                        if derivatives {
                            for (a, b) in g.iter_mut().zip(&clearance.gradient) {
                                *a += b;
                            }
                        }
                    }
                }
                Row { value, gradient: g }
            }
            RowSpec::ToeDownHeight { node, point } => self
                .raw_row(
                    &RowSpec::HeightAt {
                        node: *node,
                        point: *point,
                    },
                    end_time,
                    derivatives,
                    cache,
                )
                .divided_by(SOFT_HEIGHT_SCALE_M),
            RowSpec::StanceHeelAbove { node, point } => self
                .raw_row(
                    &RowSpec::Above {
                        node: *node,
                        point: *point,
                        swing_heel: None,
                    },
                    end_time,
                    derivatives,
                    cache,
                )
                .divided_by(SOFT_HEIGHT_SCALE_M),
            RowSpec::JointAbove { node, joint, sign } => {
                let [lo, hi] = setup.joint_ranges[*joint];
                let bound = if *sign > 0.0 { hi } else { -lo };
                let i = coordinate_of_joint(*joint);
                let (value, sensitivity) =
                    (self.rollout.states[*node][i], self.rollout.dstate(*node, i));
                signed_row(value, sensitivity, *sign, bound, derivatives)
            }
            RowSpec::Torque { node, joint, sign } => signed_row(
                self.rollout.torques[*node][*joint],
                self.rollout.dtorque(*node, *joint),
                *sign,
                setup.torque_limits[*joint],
                derivatives,
            ),
            RowSpec::Unloading {
                earlier,
                earlier_rows,
                later,
                later_rows,
            } => lambda_sum(*earlier, earlier_rows, -1.0).plus(lambda_sum(*later, later_rows, 1.0)),
            RowSpec::VelocityBound {
                node,
                point,
                axis,
                sign,
                bound,
            } => {
                let r = self.point_velocity(*node, *point, *axis, derivatives);
                Row {
                    value: sign * r.value - bound,
                    gradient: r.gradient.iter().map(|g| sign * g).collect(),
                }
            }
            RowSpec::VelocityAt { node, point } => {
                self.point_velocity(*node, *point, 1, derivatives)
            }
            RowSpec::JointRateBound {
                node,
                joint,
                sign,
                bound,
            } => {
                let i = NQ + coordinate_of_joint(*joint);
                let (value, sensitivity) =
                    (self.rollout.states[*node][i], self.rollout.dstate(*node, i));
                signed_row(value, sensitivity, *sign, *bound, derivatives)
            }
            RowSpec::SwitchBeforeEnd => {
                let ho = self.switch_column().expect("switch column");
                let end = self.end_column().expect("end column");
                let t_ho = self.rollout.times[self.segment_steps[0]];
                let mut g = zero();
                if derivatives {
                    g[ho] = 1.0;
                    g[end] = -1.0;
                }
                Row {
                    value: t_ho - end_time + SEGMENT_MARGIN_S,
                    gradient: g,
                }
            }
        }
    }

    /// The velocity component `axis` of contact point `point` at node k, with its gradient:
    /// v = J(q)·q̇, so ∂v/∂z = ∂(J q̇)/∂q·S_q + J·S_q̇.
    fn point_velocity(&self, node: usize, point: usize, axis: usize, derivatives: bool) -> Row {
        let x = &self.rollout.states[node];
        let q: [f64; NQ] = std::array::from_fn(|i| x[i]);
        let qd: [f64; NQ] = std::array::from_fn(|i| x[NQ + i]);
        let trig = eom::Trig::new(&q);
        let (mut p, mut v, mut j, mut jd) =
            ([[0.0; 2]; 4], [[0.0; 2]; 4], [[0.0; NQ]; 8], [[0.0; 2]; 4]);
        let model = self.models[0].model();
        eom::contact_points(model, &trig, &q, &qd, &mut p, &mut v, &mut j, &mut jd);
        let mut g = vec![0.0; if derivatives { self.rollout.nz } else { 0 }];
        if derivatives {
            let (mut dv, mut djtf) = ([[0.0; NQ]; 8], [[0.0; NQ]; NQ]);
            eom::contact_point_derivatives(model, &trig, &qd, &[0.0; 8], &mut dv, &mut djtf);
            let row = 2 * point + axis;
            for i in 0..NQ {
                for (gc, s) in g.iter_mut().zip(self.rollout.dstate(node, i)) {
                    *gc += dv[row][i] * s;
                }
                for (gc, s) in g.iter_mut().zip(self.rollout.dstate(node, NQ + i)) {
                    *gc += j[row][i] * s;
                }
            }
        }
        Row {
            value: v[point][axis],
            gradient: g,
        }
    }

    /// The velocity the period's targets measure (`velocity_reference`) at node k along `axis`
    /// (0 forward, 1 upward), m/s: the pelvis's q̇ component, or the COM's v = J_com(q) q̇
    /// with ∂v/∂q = ∂(J_com q̇)/∂q and ∂v/∂q̇ = J_com.
    fn reference_velocity(&self, k: usize, axis: usize, derivatives: bool) -> Row {
        let reference = match self.setup.kind {
            PeriodKind::SingleSupport => self.config.costs.single_support.velocity_reference,
            PeriodKind::DoubleSupport => self.config.costs.double_support.velocity_reference,
        };
        if reference == VelocityReference::Pelvis {
            return Row {
                value: self.rollout.states[k][NQ + axis],
                gradient: self.state_gradient(k, NQ + axis, derivatives),
            };
        }
        let (_, v, j, dv) = self.com_kinematics(k);
        let row: [f64; NX] =
            std::array::from_fn(|i| if i < NQ { dv[axis][i] } else { j[axis][i - NQ] });
        Row {
            value: v[axis],
            gradient: self.row_gradient(k, &row, derivatives),
        }
    }

    /// COM position (m), velocity (m/s), Jacobian J_com and ∂(J_com q̇)/∂q at node k.
    #[allow(clippy::type_complexity)]
    fn com_kinematics(&self, k: usize) -> ([f64; 2], [f64; 2], [[f64; NQ]; 2], [[f64; NQ]; 2]) {
        let x = &self.rollout.states[k];
        let q: [f64; NQ] = std::array::from_fn(|i| x[i]);
        let qd: [f64; NQ] = std::array::from_fn(|i| x[NQ + i]);
        let trig = eom::Trig::new(&q);
        let (mut p, mut v, mut j, mut jd, mut dv) =
            ([0.0; 2], [0.0; 2], [[0.0; NQ]; 2], [0.0; 2], [[0.0; NQ]; 2]);
        eom::center_of_mass(
            self.models[0].model(),
            &trig,
            &q,
            &qd,
            &mut p,
            &mut v,
            &mut j,
            &mut jd,
            &mut dv,
        );
        (p, v, j, dv)
    }

    /// The COM's energy m g y + ½ m |v|² at node k, with its gradient.
    fn com_energy(&self, k: usize, derivatives: bool) -> Row {
        let (p, v, j, dv) = self.com_kinematics(k);
        let m = self.setup.body_mass;
        let g = self.models[0].model().params.gravity;
        let value = m * g * p[1] + 0.5 * m * (v[0] * v[0] + v[1] * v[1]);
        let mut gradient = Vec::new();
        if derivatives {
            // ∂E/∂q = m g J_y + m vᵀ ∂v/∂q; ∂E/∂q̇ = m vᵀ J.
            let mut row = [0.0; NX];
            for i in 0..NQ {
                row[i] = m * g * j[1][i] + m * (v[0] * dv[0][i] + v[1] * dv[1][i]);
                row[NQ + i] = m * (v[0] * j[0][i] + v[1] * j[1][i]);
            }
            gradient = self.row_gradient(k, &row, true);
        }
        Row { value, gradient }
    }

    /// The description of inequality row `r` (diagnostics).
    pub fn inequality_description(&self, r: usize) -> String {
        self.ineq_rows
            .get(r)
            .map(|spec| format!("{spec:?}"))
            .unwrap_or_default()
    }

    /// The largest constraint violations at `z` as (description, value), worst first; or the
    /// prediction's error. For diagnostics.
    pub fn violations(&mut self, z: &[f64], count: usize) -> Result<Vec<(String, f64)>, String> {
        self.predict(z, false).map_err(|e| e.message)?;
        let mut out = NlpEval::new(self.dims());
        self.fill(EvalLevel::Values, &mut out);
        let mut all: Vec<(String, f64)> = self
            .eq_rows
            .iter()
            .zip(&out.c_eq)
            .map(|(r, v)| (format!("{r:?}"), v.abs()))
            .chain(
                self.ineq_rows
                    .iter()
                    .zip(&out.c_ineq)
                    .map(|(r, v)| (format!("{r:?}"), *v)),
            )
            .chain({
                let soft = self.soft_rows.clone();
                let end = self.rollout.times[self.rollout.nodes() - 1];
                let mut cache = vec![None; self.rollout.nodes()];
                soft.into_iter()
                    .map(|(r, two_sided)| {
                        let value = self.row(&r, end, false, &mut cache).value;
                        let value = if two_sided { value.abs() } else { value };
                        (format!("soft {r:?}"), value)
                    })
                    .collect::<Vec<_>>()
            })
            .filter(|(_, v)| *v > 0.0)
            .collect();
        all.sort_by(|a, b| b.1.total_cmp(&a.1));
        all.truncate(count);
        Ok(all)
    }
}

/// A linear ramp from 0 to 1 over `span` (s > 0): its value after `elapsed` s,
/// clamp(elapsed/span, 0, 1), and its rate, 1/span while it rises (0 ≤ elapsed/span < 1)
/// and 0 outside.
fn linear_ramp(elapsed: f64, span: f64) -> (f64, f64) {
    let share = elapsed / span;
    let rate = if (0.0..1.0).contains(&share) {
        1.0 / span
    } else {
        0.0
    };
    (share.clamp(0.0, 1.0), rate)
}

impl Nlp for MpcProblem<'_> {
    fn dims(&self) -> NlpDims {
        NlpDims::new(
            self.active.len() + usize::from(self.has_switch()) + usize::from(self.free_end()),
            self.eq_rows.len(),
            self.ineq_rows.len(),
        )
    }

    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        for (k, &i) in self.active.iter().enumerate() {
            let joint = self.law.roles.mpc[i / self.law.plan.functions()];
            // The convex hull of a B-spline: |cᵢ| ≤ τ_max keeps |τ| ≤ τ_max; other bases get
            // loose bounds and explicit torque rows.
            let limit = if self.torque_limit_rows() || !self.config.constraints.torque_limits {
                2.0 * self.setup.torque_limits[joint]
            } else {
                self.setup.torque_limits[joint]
            };
            lower[k] = -limit;
            upper[k] = limit;
        }
        let min_end = self.t0 + self.config.mpc.min_horizon_s;
        if let Some(col) = self.switch_column() {
            lower[col] = self.t0 + 0.5 * SEGMENT_MARGIN_S;
            upper[col] = self.setup.latest_end;
        }
        if let Some(col) = self.end_column() {
            lower[col] = min_end;
            upper[col] = self.setup.latest_end.max(min_end + 1e-3);
        }
    }

    fn variable_scaling(&self, scaling: &mut [f64]) {
        for s in scaling.iter_mut() {
            *s = 20.0;
        }
        if let Some(col) = self.switch_column() {
            scaling[col] = 0.05;
        }
        if let Some(col) = self.end_column() {
            scaling[col] = 0.05;
        }
    }

    fn evaluate(
        &mut self,
        x: &[f64],
        level: EvalLevel,
        out: &mut NlpEval,
    ) -> Result<(), EvaluationError> {
        self.predict(x, level == EvalLevel::ValuesAndDerivatives)?;
        self.fill(level, out);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Under the "lag toe unloaded" rule (the airborne-lead recovery's) a lead foot on its
    /// heel plans no foot-flat switch; a flat lag foot still plans its heel-off. The default
    /// rule plans the lead foot flat in both.
    #[test]
    fn a_lead_foot_on_its_heel_stays_on_it_under_the_lag_toe_rule() {
        use Topology::*;
        let (heel_r, toe_r, heel_l, toe_l) = (0, 1, 2, 3);
        assert_eq!(next_segment_lead_on_heel(DoubleSupportLeftLeads), None);
        assert_eq!(next_segment_lead_on_heel(DoubleSupportRightLeads), None);
        assert_eq!(
            next_segment_lead_on_heel(DoubleSupportLeftLeadsLagFlat),
            Some((Switch::HeelOff(heel_r), DoubleSupportLeftLeads))
        );
        assert_eq!(
            next_segment_lead_on_heel(DoubleSupportRightLeadsLagFlat),
            Some((Switch::HeelOff(heel_l), DoubleSupportRightLeads))
        );
        assert_eq!(
            next_segment(DoubleSupportLeftLeads),
            Some((Switch::ToeDown(toe_l), DoubleSupportLeftLeadsFlat))
        );
        assert_eq!(
            next_segment(DoubleSupportRightLeadsLagFlat),
            Some((Switch::ToeDown(toe_r), DoubleSupportRightLeadsBothFlat))
        );
    }
}
