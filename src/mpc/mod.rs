//! Model predictive control of one gait period.
//!
//! At every MPC step the controller re-plans over its horizon from the plant's current state
//! and applies only the first control window to the plant:
//!
//! 1. the internal model of the period (double or single support, [`crate::internal`]) is
//!    pinned where the plant's contact points are, and the plant state is projected onto it;
//! 2. the step's NLP ([`problem::MpcProblem`]: the active basis coefficients and the end time
//!    as decision variables, prediction by [`rollout`] with exact sensitivities) is solved by
//!    SQP ([`crate::solver`]; its QPs by the dense interior point, or by Clarabel with
//!    `mpc.qp_method`), warm-started from the current plan, with caps on
//!    iterations and wall time;
//! 3. a converged solve replaces the plan; a solve that did not converge is never applied and
//!    the previous plan, which lives in absolute time, simply continues (for the B-spline
//!    basis that is the exact shifted plan);
//! 4. the plant runs for one control window under the plan's torques (basis + base on the
//!    MPC joints, PD on the others, evaluated on the plant's own state);
//! 5. the period ends when its event happens in the plant: toe-off of the lag foot (double
//!    support) or heel strike of the swing foot (single support).

pub mod base;
pub mod config;
pub mod law;
pub mod problem;
pub mod rollout;

pub use config::{
    BasisKind, DoubleSupportJoints, MpcConfig, PdSettings, RESOLVED_HEADER, ResolvedRun,
    ToeOffRule, VelocityReference,
};
pub use law::{ControlLaw, JointRoles, LawCommand, Plan, PlannedPath};
pub use problem::{MpcProblem, PeriodKind, PeriodSetup, PlanDiagnostics, TerminalDiagnostics};

use crate::actuation::JointVector;
use crate::basis::{
    BSplineBasis, BSplineKnots, LaguerreBasis, LaguerreInterpolation, TorqueBasis, refit,
};
use crate::contact::{NP, foot_of_point, foot_of_side, heel_point, toe_point};
use crate::internal::{InternalModel, State, join};
use crate::model::NQ;
use crate::model::eom::Topology;
use crate::plant::{
    ContactEvent, FootEvent, Plant, PlantSample, PlantState, TorqueCommand, foot_events,
};
use crate::solver::{Nlp, QpSettings, SqpSettings, SqpSolver, SqpStatus};
use crate::subject::Side;
use serde::Serialize;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Statistics of one MPC step.
#[derive(Clone, Debug, Serialize)]
pub struct StepStats {
    /// Time of the step (s).
    pub t: f64,
    /// Prediction steps N.
    pub horizon_steps: usize,
    /// Decision variables.
    pub variables: usize,
    /// SQP iterations.
    pub sqp_iterations: usize,
    /// QP (interior-point) iterations in total.
    pub qp_iterations: usize,
    /// Time in the QP solver (s).
    pub qp_time_s: f64,
    /// Time in predictions and sensitivities (s).
    pub evaluation_time_s: f64,
    /// Wall time of the step's solve (s).
    pub wall_time_s: f64,
    /// Constraint violation at the returned point.
    pub constraint_violation: f64,
    /// KKT residual at the returned point.
    pub kkt_residual: f64,
    /// Objective at the returned point.
    pub objective: f64,
    /// SQP status.
    pub status: String,
    /// Whether the solution was applied (else the previous plan continued).
    pub applied: bool,
    /// Whether the step did not re-plan because the planned event was too close.
    pub held: bool,
    /// Planned end of the period after the step (s).
    pub planned_end_s: f64,
    /// The internal model's contact forces at the step's start under the returned plan (N).
    pub predicted_forces: Vec<f64>,
    /// The plant's ground forces at the step's start, (F_x, F_y) per contact point (N).
    pub plant_forces: [[f64; 2]; NP],
}

/// How a period ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum PeriodEnd {
    /// Its event happened in the plant (toe-off or heel strike), at `time` (s).
    Event {
        /// Time (s).
        time: f64,
        /// Contact point that made the event (heel strike) or the last to leave (toe-off).
        point: usize,
    },
    /// The model fell.
    Fell {
        /// Time (s).
        time: f64,
        /// Why.
        reason: String,
        /// The contact point of the heel strike that ended the period, when the fall is a
        /// stumble found at it (`cycle::stumble_test`): the touchdown happened and is a gait
        /// event; `None` for the other falls.
        touchdown: Option<usize>,
    },
    /// The event did not come before the latest end.
    EventMissing {
        /// Time (s).
        time: f64,
    },
    /// The plant's state became not finite.
    Diverged {
        /// Time (s).
        time: f64,
    },
}

impl PeriodEnd {
    /// When the period ended (s), whatever the reason.
    pub fn time(&self) -> f64 {
        match self {
            PeriodEnd::Event { time, .. }
            | PeriodEnd::Fell { time, .. }
            | PeriodEnd::EventMissing { time }
            | PeriodEnd::Diverged { time } => *time,
        }
    }
}

/// The result of one period.
#[derive(Clone, Debug, Serialize)]
pub struct PeriodResult {
    /// The setup.
    pub kind: PeriodKind,
    /// DS leading foot / SS stance foot.
    pub lead: Side,
    /// Start (s).
    pub start_s: f64,
    /// How it ended.
    pub end: PeriodEnd,
    /// MPC steps.
    pub steps: Vec<StepStats>,
    /// Contact events in the plant during the period.
    pub contact_events: Vec<ContactEvent>,
    /// The plant state (q, q̇) the period started from.
    pub start_state: [f64; 2 * NQ],
    /// The plant state (q, q̇) the period ended at (at its event, when it had one).
    pub end_state: [f64; 2 * NQ],
    /// The period's first applied plan: basis coefficients and planned duration (s). The
    /// basis is fixed relative to the period's start, so the next period of the same kind
    /// (legs mirrored) can start a recovery from it.
    #[serde(skip)]
    pub first_plan: Option<(Vec<f64>, f64)>,
    /// The joints the MPC drove, in the order of the plan's coefficient blocks.
    #[serde(skip)]
    pub mpc_joints: Vec<usize>,
}

impl PeriodResult {
    /// Number of steps whose solve was not applied.
    pub fn failures(&self) -> usize {
        self.steps.iter().filter(|s| !s.applied && !s.held).count()
    }
}

/// The internal-model topology of a period, matching which points of the feet are on the
/// ground in the plant (`contacts` in heel_r, toe_r, heel_l, toe_l order): in double support
/// the lead foot on its heel or flat and the lag foot on its toe or flat; in single support the
/// stance foot on its heel, flat, or on its toe (after heel-off).
pub fn topology(kind: PeriodKind, lead: Side, contacts: &[bool; NP]) -> Topology {
    let heel = |s: Side| contacts[if s == Side::Right { 0 } else { 2 }];
    let toe = |s: Side| contacts[if s == Side::Right { 1 } else { 3 }];
    match kind {
        PeriodKind::DoubleSupport => {
            let lag = law::other(lead);
            let lead_flat = heel(lead) && toe(lead);
            let lag_flat = heel(lag) && toe(lag);
            match (lead, lead_flat, lag_flat) {
                (Side::Left, false, false) => Topology::DoubleSupportLeftLeads,
                (Side::Left, true, false) => Topology::DoubleSupportLeftLeadsFlat,
                (Side::Left, false, true) => Topology::DoubleSupportLeftLeadsLagFlat,
                (Side::Left, true, true) => Topology::DoubleSupportLeftLeadsBothFlat,
                (Side::Right, false, false) => Topology::DoubleSupportRightLeads,
                (Side::Right, true, false) => Topology::DoubleSupportRightLeadsFlat,
                (Side::Right, false, true) => Topology::DoubleSupportRightLeadsLagFlat,
                (Side::Right, true, true) => Topology::DoubleSupportRightLeadsBothFlat,
            }
        }
        PeriodKind::SingleSupport => match (lead, heel(lead), toe(lead)) {
            (Side::Left, false, true) => Topology::SingleSupportLeftToe,
            (Side::Left, true, false) => Topology::SingleSupportLeftHeel,
            (Side::Left, _, _) => Topology::SingleSupportLeft,
            (Side::Right, false, true) => Topology::SingleSupportRightToe,
            (Side::Right, true, false) => Topology::SingleSupportRightHeel,
            (Side::Right, _, _) => Topology::SingleSupportRight,
        },
    }
}

/// The period's name in the gait cycle: DS1 (left leads), SS1 (left stance), DS2, SS2.
pub fn period_label(kind: PeriodKind, lead: Side) -> &'static str {
    match (kind, lead) {
        (PeriodKind::DoubleSupport, Side::Left) => "DS1",
        (PeriodKind::SingleSupport, Side::Left) => "SS1",
        (PeriodKind::DoubleSupport, Side::Right) => "DS2",
        (PeriodKind::SingleSupport, Side::Right) => "SS2",
    }
}

/// Records plant samples at a fixed interval.
pub trait Recorder {
    /// Called after every plant step; records when due.
    fn record(&mut self, plant: &Plant, state: &PlantState, command: &LawCommand);
}

/// The controller of one period.
pub struct PeriodController<'a> {
    plant: &'a Plant,
    setup: PeriodSetup,
    config: &'a MpcConfig,
    law: ControlLaw,
    internal: InternalModel,
    solver: SqpSolver,
    heel_off_time: Option<f64>,
    /// The last solve's result when it was not applied: the next solve continues from it
    /// (B-spline coefficients live in absolute time, so they carry over unchanged).
    continuation: Option<(Vec<f64>, f64)>,
    /// The last solve's final trust radius and penalty parameter.
    solver_state: Option<(f64, f64)>,
    /// Whether the next solve records its plan's diagnostics (open-loop studies).
    diagnose: bool,
    diagnostics: Option<PlanDiagnostics>,
    /// The first plan of the previous period of the same kind (coefficients, planned
    /// duration in s): a recovery starting point.
    seed: Option<(Vec<f64>, f64)>,
    /// This period's first applied plan (coefficients, planned duration in s).
    first_plan: Option<(Vec<f64>, f64)>,
    /// Recovery solves still allowed in this period.
    recovery_solves_left: usize,
    /// The active torque the plant applied at this period's start under the previous
    /// period's law (N·m), if there was one: the torque-continuity target of the first step.
    previous_torque: Option<JointVector>,
    /// The first solve's starting coefficients when they differ from the running plan's
    /// (torque continuity: [`set_previous_torque`](Self::set_previous_torque)).
    first_guess: Option<Vec<f64>>,
    /// The torque-continuity target of the step being solved.
    step_torque: Option<JointVector>,
}

/// Largest constraint violation of an unconverged result that is still applied (scaled rows:
/// metres, body weights): a feasible plan that improves on the running one is used even when
/// its optimality test has not passed (sub-optimal MPC, as in real-time iteration schemes).
const USABLE_VIOLATION: f64 = 1e-3;

/// The origin label of the recovery candidate seeded by the previous same-kind period's first
/// plan (in step statuses, and the candidate `first_step_seed_start` compares).
const PREVIOUS_PERIOD: &str = "previous period";
/// The origin of the airborne-lead recovery candidate (`mpc.airborne_lead_recovery`).
const AIRBORNE_LEAD: &str = "running plan, lead foot on its heel";

fn sqp_settings(config: &MpcConfig, iterations: usize) -> SqpSettings {
    SqpSettings {
        max_iterations: iterations,
        max_wall_time: Some(Duration::from_secs_f64(config.mpc.step_wall_time_s)),
        tol_kkt: 1e-4,
        tol_constraint: 1e-5,
        acceptable_kkt: 1e-2,
        tol_objective_stall: 1e-3,
        stall_iterations: config.mpc.stall_iterations,
        stall_violation: USABLE_VIOLATION,
        trust_radius_min: config.mpc.trust_radius_min,
        exact_feasibility_steering: config.mpc.exact_feasibility_steering,
        qp: QpSettings {
            screen_inactive_rows: config.mpc.screen_qp_rows,
            method: config.mpc.qp_method,
            ..QpSettings::default()
        },
        ..SqpSettings::default()
    }
}

impl<'a> PeriodController<'a> {
    /// A controller for `setup` whose nominal end is `nominal_end` (s), starting from the
    /// plant state `state`, with base torques `base`.
    pub fn new(
        plant: &'a Plant,
        setup: PeriodSetup,
        config: &'a MpcConfig,
        base: law::BaseTorques,
        nominal_end: f64,
        state: &PlantState,
    ) -> Self {
        let roles = JointRoles::of_period(setup.kind, setup.lead, config, &setup.torque_limits);
        let functions = config.mpc.basis_functions;
        let blocks = roles.mpc.len();
        let mut coefficients = vec![config.mpc.initial_coefficient_nm; blocks * functions];
        let basis: Arc<dyn TorqueBasis> = match config.mpc.basis {
            BasisKind::Bspline => {
                let splines = BSplineBasis::new(
                    setup.start_time,
                    setup.latest_end,
                    functions,
                    BSplineKnots::Clamped,
                )
                .expect("validated basis settings");
                if config.mpc.initial_guess_normal_moments {
                    // A cubic B-spline whose coefficients are a smooth function's values at
                    // the Greville abscissae approximates that function to second order.
                    for (b, &joint) in roles.mpc.iter().enumerate() {
                        let limit = setup.torque_limits[joint];
                        for i in 0..functions {
                            let t = splines.greville(i).min(nominal_end);
                            coefficients[b * functions + i] =
                                base.eval(joint, t).0.clamp(-limit, limit);
                        }
                    }
                }
                Arc::new(splines)
            }
            BasisKind::Laguerre => Arc::new(laguerre(
                config,
                state.t,
                setup.latest_end - setup.start_time,
            )),
        };
        let plan = Plan {
            basis,
            coefficients,
            end_time: nominal_end,
            path: None,
        };
        let base = if config.mpc.base_torques {
            base
        } else {
            law::BaseTorques::zero()
        };
        let law = ControlLaw {
            roles,
            base: Arc::new(base),
            plan,
        };
        let p = &plant.model().params;
        let foot_inertia =
            |inertia: f64, mass: f64, cx: f64, cy: f64| inertia + mass * (cx * cx + cy * cy);
        let smallest = foot_inertia(
            p.foot_r_inertia,
            p.foot_r_mass,
            p.foot_r_com_x,
            p.foot_r_com_y,
        )
        .min(foot_inertia(
            p.foot_l_inertia,
            p.foot_l_mass,
            p.foot_l_com_x,
            p.foot_l_com_y,
        ));
        let internal = InternalModel::new(
            plant.model().clone(),
            plant
                .actuation
                .for_prediction(config.mpc.internal_step_s, smallest),
            topology(setup.kind, setup.lead, &state.contacts.map(|c| c.active)),
            &state.q,
        );
        let solver = SqpSolver::new(sqp_settings(config, config.mpc.first_step_iterations))
            .expect("valid SQP settings");
        PeriodController {
            plant,
            setup,
            config,
            law,
            internal,
            solver,
            heel_off_time: None,
            continuation: None,
            solver_state: None,
            diagnose: false,
            diagnostics: None,
            seed: None,
            first_plan: None,
            previous_torque: None,
            first_guess: None,
            step_torque: None,
            recovery_solves_left: config.mpc.recovery_solves,
        }
    }

    /// The current plan.
    pub fn plan(&self) -> &Plan {
        &self.law.plan
    }

    /// Runs the period from `state` until its event (or a failure), recording through
    /// `recorder`.
    pub fn run(&mut self, state: &mut PlantState, recorder: &mut dyn Recorder) -> PeriodResult {
        let start_state = join(&state.q, &state.qd);
        let mut steps = Vec::new();
        let mut all_events = Vec::new();
        let initial_contacts = state.contacts;
        let swing_or_lag = law::other(self.setup.lead);
        let window = self.config.mpc.control_window_s;
        // The fall test (`mpc.fall_hip_height_fraction`, `mpc.fall_trunk_tilt_rad`).
        let params = &self.plant.model().params;
        let leg_length = 0.5
            * ((params.thigh_r_length + params.shank_r_length)
                + (params.thigh_l_length + params.shank_l_length));
        let fall_hip_height = self.config.mpc.fall_hip_height_fraction * leg_length;
        let fall_trunk_tilt = self.config.mpc.fall_trunk_tilt_rad;
        let mut first = true;
        loop {
            let t0 = state.t;
            if t0 > self.setup.latest_end {
                return self.finish(
                    start_state,
                    PeriodEnd::EventMissing { time: t0 },
                    steps,
                    all_events,
                    state,
                );
            }
            // The second step meets the largest model–plant mismatch (just after an impact).
            let fresh = steps.len() == 1 && self.config.mpc.fresh_second_step;
            let stats = self.plan_step(state, first, fresh);
            first = false;
            steps.push(stats);
            // Apply one control window.
            let until = t0 + window;
            let command = LawCommand { law: &self.law };
            // The state at the window's start when a sample is due there: only the run's
            // initial state, with the torque its first step applies (every later due time is
            // met after the plant step that reaches it).
            recorder.record(self.plant, state, &command);
            while state.t < until - 1e-12 {
                let before = all_events.len();
                let step_start = state.t;
                if let Err(e) = self.plant.step(state, &command, &mut all_events) {
                    let _ = e;
                    return self.finish(
                        start_state,
                        PeriodEnd::Diverged { time: state.t },
                        steps,
                        all_events,
                        state,
                    );
                }
                recorder.record(self.plant, state, &command);
                if all_events.len() > before {
                    // Only this plant step's events: an earlier scuff stays a scuff.
                    let new_events = foot_events(&initial_contacts, &all_events)
                        .into_iter()
                        .filter(|e| e.0 >= step_start - 1e-12);
                    for (time, foot, event) in new_events {
                        let ended = match self.setup.kind {
                            PeriodKind::DoubleSupport => {
                                foot == foot_of_side(swing_or_lag) && event == FootEvent::ToeOff
                            }
                            // A swing foot that touches down behind the stance heel scuffs the
                            // ground early in swing: not a heel strike (the plant carries the
                            // contact; the period goes on).
                            PeriodKind::SingleSupport => {
                                foot == foot_of_side(swing_or_lag)
                                    && event == FootEvent::HeelStrike
                                    && self.swing_heel_ahead(state)
                            }
                        };
                        if ended {
                            let point = all_events
                                .iter()
                                .rev()
                                .find(|e| foot_of_point(e.point) == foot)
                                .map(|e| e.point)
                                .unwrap_or(0);
                            return self.finish(
                                start_state,
                                PeriodEnd::Event { time, point },
                                steps,
                                all_events,
                                state,
                            );
                        }
                    }
                }
                if state.q[1] < fall_hip_height || state.q[2].abs() > fall_trunk_tilt {
                    let reason = if state.q[1] < fall_hip_height {
                        format!(
                            "the hip fell below {:.0} % of leg length",
                            100.0 * self.config.mpc.fall_hip_height_fraction
                        )
                    } else {
                        format!(
                            "the trunk tilted beyond {:.0}°",
                            fall_trunk_tilt.to_degrees()
                        )
                    };
                    return self.finish(
                        start_state,
                        PeriodEnd::Fell {
                            time: state.t,
                            reason,
                            touchdown: None,
                        },
                        steps,
                        all_events,
                        state,
                    );
                }
            }
        }
    }

    /// Whether the swing heel is ahead of the stance heel (single support).
    fn swing_heel_ahead(&self, state: &PlantState) -> bool {
        let stance_heel = heel_point(self.setup.lead);
        let swing_heel = heel_point(law::other(self.setup.lead));
        let positions = self.plant.contact_positions(&state.q);
        positions[swing_heel][0] > positions[stance_heel][0]
    }

    fn finish(
        &self,
        start_state: [f64; 2 * NQ],
        end: PeriodEnd,
        steps: Vec<StepStats>,
        contact_events: Vec<ContactEvent>,
        state: &PlantState,
    ) -> PeriodResult {
        let end_state = join(&state.q, &state.qd);
        PeriodResult {
            kind: self.setup.kind,
            lead: self.setup.lead,
            start_s: self.setup.start_time,
            end,
            steps,
            contact_events,
            start_state,
            end_state,
            first_plan: self.first_plan.clone(),
            mpc_joints: self.law.roles.mpc.clone(),
        }
    }

    /// The joints the MPC drives in this period, in the order of the coefficient blocks
    /// (joint indices: `law::joint_index`); the others are on PD laws or have no role.
    pub fn mpc_joints(&self) -> &[usize] {
        &self.law.roles.mpc
    }

    /// The active torque the plant applied at this period's start under the previous
    /// period's law (N·m): the first plan's torque-continuity target. With torque continuity
    /// on for this period and the clamped B-spline basis (τ(t_start) = base + c₀), the plan
    /// the plant runs until a first plan is applied has each MPC joint's first coefficient
    /// set to `previous − base(t_start)` (within the coefficient bound |c| ≤ τ_max), so the
    /// torques run on continuously should the first solve fail. The period's first solve
    /// still starts from the unchanged guess (`first_guess`); after a failed first solve the
    /// next steps, and their running-plan recovery candidate, start from the running
    /// (continuous) plan, as any step does.
    pub fn set_previous_torque(&mut self, torque: Option<JointVector>) {
        self.previous_torque = torque;
        let Some(previous) = torque else {
            return;
        };
        if self.config.costs.torque_continuity(self.setup.kind) <= 0.0
            || self.config.mpc.basis != BasisKind::Bspline
        {
            return;
        }
        let n = self.law.plan.functions();
        let start = self.setup.start_time;
        if self.first_guess.is_none() {
            self.first_guess = Some(self.law.plan.coefficients.clone());
        }
        for (b, &joint) in self.law.roles.mpc.iter().enumerate() {
            let limit = self.setup.torque_limits[joint];
            let base = self.law.base.eval(joint, start).0;
            self.law.plan.coefficients[b * n] = (previous[joint] - base).clamp(-limit, limit);
        }
    }

    /// The plant sample at `state` under this period's law: what a recorder would keep there.
    pub fn sample(&self, state: &PlantState) -> PlantSample {
        self.plant.sample(state, &LawCommand { law: &self.law })
    }

    /// The active torque (N·m) the running law applies to the plant at `state`: base, plan
    /// and PD parts and the tracking term, after the plant's actuation switches and torque
    /// limits (`Actuation::breakdown`).
    pub fn applied_torque(&self, state: &PlantState) -> JointVector {
        let command = LawCommand { law: &self.law };
        let (base, control) = command.command(state.t, &state.q, &state.qd);
        let applied = self
            .plant
            .actuation
            .breakdown(&state.q, &state.qd, &base, &control);
        std::array::from_fn(|j| applied.base[j] + applied.control[j])
    }

    /// Gives each PD joint the decaying offset that makes its torque at the period's start
    /// the one the previous period's law applied (`pd.handover_time_constant_s`; nothing when
    /// that is 0 or no previous torque is known). The offsets stay on the law for the period.
    fn hand_over_pd_joints(&mut self, state: &PlantState) {
        let time_constant = self.config.pd.handover_time_constant_s;
        let Some(previous) = self.previous_torque else {
            return;
        };
        if time_constant <= 0.0 {
            return;
        }
        for pd in self.law.roles.pd.iter_mut() {
            pd.handover = None;
        }
        let pd_torque = self.applied_torque(state);
        for pd in self.law.roles.pd.iter_mut() {
            pd.handover = Some(law::Handover {
                offset_nm: previous[pd.joint] - pd_torque[pd.joint],
                start_s: state.t,
                time_constant_s: time_constant,
            });
        }
    }

    /// The plant state at this period's event in the first stride (`first_stride_state`;
    /// `cycle::simulate` sets it from the second stride on).
    pub fn set_first_stride_event(&mut self, state: Option<[f64; 2 * NQ]>) {
        self.setup.first_stride_event = state;
    }

    /// A recovery starting point: the first plan of the previous period of the same kind.
    pub fn set_seed(&mut self, plan: Option<(Vec<f64>, f64)>) {
        self.seed = plan;
    }

    /// Diagnostic (not MPC): one solve from `state` with the first step's iteration budget,
    /// the plan applied to the controller, and the plan's diagnostics at the result.
    pub fn open_loop(&mut self, state: &PlantState) -> (StepStats, Option<PlanDiagnostics>) {
        self.diagnose = true;
        let stats = self.plan_step(state, true, false);
        self.diagnose = false;
        (stats, self.diagnostics.take())
    }

    /// The internal model set to the topology of the plant's current contacts, pinned where
    /// its points are now, and the plant state projected onto its constraints.
    fn pinned_state(&mut self, state: &PlantState) -> State {
        let topology = topology(
            self.setup.kind,
            self.setup.lead,
            &state.contacts.map(|c| c.active),
        );
        self.internal.set_topology(topology, &state.q);
        let mut x0 = join(&state.q, &state.qd);
        self.internal.project(&mut x0);
        x0
    }

    /// The data of a first step's NLP from `state` (no solve): setup, law, projected initial
    /// state and every coefficient active.
    fn first_step_parts(
        &mut self,
        state: &PlantState,
    ) -> (PeriodSetup, ControlLaw, State, Vec<usize>) {
        let x0 = self.pinned_state(state);
        let coefficients = self.law.roles.mpc.len() * self.law.plan.functions();
        let mut setup = self.setup.clone();
        setup.heel_off_guess = self.heel_off_time.unwrap_or(setup.heel_off_guess);
        // The law the first solve starts from.
        let mut law = self.law.clone();
        if let Some(guess) = &self.first_guess {
            law.plan.coefficients.clone_from(guess);
        }
        (setup, law, x0, (0..coefficients).collect())
    }

    /// Diagnostic and test hook: the NLP of a first step from `state`, at its warm start with
    /// every coefficient moved by a seeded pseudo-random offset of up to ±`offset_nm` (N·m),
    /// checked against central differences. Returns the worst relative errors, worst first
    /// (see `finite_difference_errors`), or `None` when the point does not evaluate. A
    /// previous torque ([`set_previous_torque`](Self::set_previous_torque)) enters as in a
    /// first step: the PD joints' handover and the torque-continuity target.
    pub fn derivative_check(
        &mut self,
        state: &PlantState,
        offset_nm: f64,
        seed: u64,
    ) -> Option<Vec<(f64, String)>> {
        self.hand_over_pd_joints(state);
        let (setup, law, x0, active) = self.first_step_parts(state);
        let coefficients = active.len();
        let mut problem = MpcProblem::new(
            &setup,
            self.config,
            &self.internal,
            &law,
            state.t,
            x0,
            active,
        );
        problem.set_torque_anchor(self.previous_torque);
        let mut z = problem.initial_point();
        let mut random = seed;
        for value in z.iter_mut().take(coefficients) {
            random = random
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            *value += offset_nm * (2.0 * ((random >> 11) as f64 / (1u64 << 53) as f64) - 1.0);
        }
        finite_difference_errors(&mut problem, &z)
    }

    /// Benchmark hook: `repetitions` evaluations of a first step's NLP from `state` at each
    /// level — values only (a line-search trial: prediction, costs, constraints) and values
    /// with exact derivatives (the prediction with forward sensitivities). The points
    /// alternate between the initial point and one with every torque coefficient moved by
    /// 1 mN·m, so no evaluation is served from the problem's cache of its last prediction.
    /// Returns (prediction nodes, variables, wall times of the values-only evaluations,
    /// wall times of the evaluations with derivatives, in s).
    pub fn time_evaluations(
        &mut self,
        state: &PlantState,
        repetitions: usize,
    ) -> (usize, usize, Vec<f64>, Vec<f64>) {
        use crate::solver::{EvalLevel, NlpEval};
        let (setup, law, x0, active) = self.first_step_parts(state);
        let coefficients = active.len();
        let mut problem = MpcProblem::new(
            &setup,
            self.config,
            &self.internal,
            &law,
            state.t,
            x0,
            active,
        );
        let start = problem.initial_point();
        let mut moved = start.clone();
        for value in moved.iter_mut().take(coefficients) {
            *value += 1e-3;
        }
        let points = [start, moved];
        let dims = problem.dims();
        let mut evaluation = NlpEval::new(dims);
        let mut time = |level: EvalLevel| -> Vec<f64> {
            (0..repetitions)
                .map(|k| {
                    let started = Instant::now();
                    let _ = std::hint::black_box(problem.evaluate(
                        &points[k % 2],
                        level,
                        &mut evaluation,
                    ));
                    started.elapsed().as_secs_f64()
                })
                .collect()
        };
        let values = time(EvalLevel::Values);
        let derivatives = time(EvalLevel::ValuesAndDerivatives);
        (problem.rollout_nodes(), dims.variables, values, derivatives)
    }

    /// One MPC step at the plant's current state: re-plan and keep or replace the plan. The
    /// step is a period's `first`, a `fresh` one (solved like a first: default trust region,
    /// the recovery iteration cap, the first step's wall-time cap), or a continuing one.
    fn plan_step(&mut self, state: &PlantState, first: bool, fresh: bool) -> StepStats {
        let t0 = state.t;
        let config = self.config;
        // The torque-continuity target, only when the cost is on: the applied torque is one
        // law evaluation and one actuation breakdown per step.
        self.step_torque = if config.costs.torque_continuity(self.setup.kind) <= 0.0 {
            None
        } else if first {
            self.previous_torque
        } else {
            Some(self.applied_torque(state))
        };
        if first {
            self.hand_over_pd_joints(state);
        }
        let x0 = self.pinned_state(state);
        let min_end = t0 + config.mpc.min_horizon_s;
        let overdue = t0 > self.law.plan.end_time + config.mpc.control_window_s;
        if !first && self.law.plan.end_time < min_end && !overdue {
            // The planned event is less than a minimum horizon away: keep the plan and let the
            // plant reach its event (a receding end would postpone it step after step). Once
            // the plant has run a whole control window past the planned event without it,
            // the plan is stale: re-plan to an event a minimum horizon ahead.
            return StepStats {
                t: t0,
                horizon_steps: 0,
                variables: 0,
                sqp_iterations: 0,
                qp_iterations: 0,
                qp_time_s: 0.0,
                evaluation_time_s: 0.0,
                wall_time_s: 0.0,
                constraint_violation: 0.0,
                kkt_residual: 0.0,
                objective: 0.0,
                status: "Held".into(),
                applied: false,
                held: true,
                planned_end_s: self.law.plan.end_time,
                predicted_forces: Vec::new(),
                plant_forces: [[0.0; 2]; NP],
            };
        }
        // A plan whose event is past (or under a minimum horizon away) is re-planned to an
        // event at least a minimum horizon ahead (`MpcProblem` raises the end-time guess).
        // The running plan's own end stays: should this re-plan fail, the next step is still
        // overdue and re-plans again instead of holding the stale plan for another minimum
        // horizon.
        let planned_end = self.law.plan.end_time.max(min_end);
        // The thesis's Laguerre basis is re-anchored at every step; carry the plan over.
        if config.mpc.basis == BasisKind::Laguerre
            && (self.law.plan.basis.anchor() - t0).abs() > 1e-12
        {
            let new_basis: Arc<dyn TorqueBasis> =
                Arc::new(laguerre(config, t0, self.setup.latest_end - t0));
            let n = config.mpc.basis_functions;
            let blocks = self.law.roles.mpc.len();
            let mut coefficients = vec![0.0; blocks * n];
            let window = (t0, planned_end.max(t0 + 2.0 * config.mpc.internal_step_s));
            for b in 0..blocks {
                let old = &self.law.plan.coefficients[b * n..(b + 1) * n];
                if let Ok(c) = refit(
                    self.law.plan.basis.as_ref(),
                    old,
                    new_basis.as_ref(),
                    window,
                    4 * n + 8,
                ) {
                    coefficients[b * n..(b + 1) * n].copy_from_slice(&c);
                }
            }
            self.law.plan.basis = new_basis;
            self.law.plan.coefficients = coefficients;
        }
        let n = self.law.plan.functions();
        let latest = self.setup.latest_end;
        let active: Vec<usize> = (0..self.law.roles.mpc.len() * n)
            .filter(|&i| {
                let (lo, hi) = self.law.plan.basis.support(i % n);
                hi > t0 && lo < latest
            })
            .collect();
        let started = Instant::now();
        let iterations = if first {
            config.mpc.first_step_iterations
        } else if fresh {
            config
                .mpc
                .recovery_iterations
                .max(config.mpc.step_iterations)
        } else {
            config.mpc.step_iterations
        };
        let mut setup = self.setup.clone();
        setup.heel_off_guess = self.heel_off_time.unwrap_or(setup.heel_off_guess);
        // Starting points: the primary (an unapplied result carried over, else the running
        // plan), then the recovery candidates, tried only while no plan may be applied.
        let mut candidates: Vec<(Plan, &'static str)> = Vec::new();
        let mut primary = self.law.plan.clone();
        if let Some(guess) = self.first_guess.take() {
            primary.coefficients = guess;
        }
        let continued = config.mpc.basis == BasisKind::Bspline && self.continuation.is_some();
        if let Some((coefficients, end_time)) = self.continuation.take()
            && config.mpc.basis == BasisKind::Bspline
        {
            primary.coefficients = coefficients;
            primary.end_time = end_time;
        }
        candidates.push((primary, "primary"));
        if config.mpc.recovery_iterations > 0 && config.mpc.basis == BasisKind::Bspline {
            if continued {
                candidates.push((self.law.plan.clone(), "running plan"));
            }
            // Zero control is not a candidate: with a free end time its easiest feasible plan
            // is a foot put down at once, and in a 5-stride test over six cases it gave fewer
            // strides (9) than no recovery (10); without it, 14 (docs/mpc.md).
            if let Some((coefficients, duration)) = &self.seed
                && coefficients.len() == self.law.plan.coefficients.len()
            {
                let mut seeded = self.law.plan.clone();
                seeded.coefficients.clone_from(coefficients);
                seeded.end_time = (self.setup.start_time + duration).max(min_end);
                candidates.push((seeded, PREVIOUS_PERIOD));
            }
            // A lead foot off the ground after its heel strike (`mpc.airborne_lead_recovery`):
            // the prediction (`pinned_state`'s topology: the lead foot not flat) pins it on its
            // heel, and its foot-flat height may be out of reach, so one candidate keeps it on
            // the heel to the toe-off. Under the lag-toe-unloaded rule already, it would repeat
            // the running plan's solve.
            let lead = self.setup.lead;
            if self.setup.kind == PeriodKind::DoubleSupport
                && config.mpc.airborne_lead_recovery
                && config.constraints.toe_off_rule != ToeOffRule::LagToeUnloaded
                && !state.contacts[heel_point(lead)].active
                && !state.contacts[toe_point(lead)].active
            {
                candidates.push((self.law.plan.clone(), AIRBORNE_LEAD));
            }
        }
        let mut totals = (0usize, 0usize, 0.0f64, 0.0f64);
        let attempts = candidates.len();
        // With `first_step_seed_start`, a first step whose primary plan may be applied is also
        // solved from the previous same-kind period's first plan; of the two feasible plans
        // the lower objective wins (the comparison is not charged to the recovery budget).
        let compare_seed = first
            && config.mpc.first_step_seed_start
            && candidates.iter().any(|c| c.1 == PREVIOUS_PERIOD);
        // The primary's solve while it waits for the comparison, with its final trust radius
        // and penalty.
        let mut provisional: Option<(Solved, Option<(f64, f64)>)> = None;
        // Whether the primary solve stopped on the stall test (`mpc.stall_iterations`): said
        // in the note of the recovery that replaces it.
        let mut primary_stalled = false;
        for (attempt, (plan, origin)) in candidates.into_iter().enumerate() {
            let recovery = attempt > 0;
            let comparing = recovery && provisional.is_some();
            if recovery && !comparing {
                if self.recovery_solves_left == 0 {
                    break;
                }
                self.recovery_solves_left -= 1;
            }
            if comparing && origin != PREVIOUS_PERIOD {
                continue;
            }
            let mut settings = sqp_settings(
                config,
                if recovery {
                    config.mpc.recovery_iterations
                } else {
                    iterations
                },
            );
            if first || recovery || fresh {
                settings.max_wall_time =
                    Some(Duration::from_secs_f64(config.mpc.step_wall_time_s * 4.0));
            } else if let Some((radius, penalty)) = self.solver_state {
                // The previous step's trust region and penalty suit the next, nearby problem:
                // restarting from the defaults costs a few rejected steps every time.
                settings.trust_radius_initial =
                    (2.0 * radius).clamp(1e-3, settings.trust_radius_initial);
                settings.penalty_initial =
                    penalty.clamp(settings.penalty_initial, settings.penalty_max);
            }
            let solved = self.solve_candidate(&setup, x0, &active, t0, plan, settings, origin);
            let s = &solved.result.stats;
            if attempt == 0 {
                primary_stalled = s.status == SqpStatus::Stalled;
            }
            totals.0 += s.iterations;
            totals.1 += s.qp_iterations;
            totals.2 += s.qp_time.as_secs_f64();
            totals.3 += s.eval_time.as_secs_f64();
            let final_region =
                (s.trust_radius.is_finite() && s.penalty.is_finite() && s.trust_radius > 0.0)
                    .then_some((s.trust_radius, s.penalty));
            if final_region.is_some() && !comparing {
                self.solver_state = final_region;
            }
            let warm_violation = solved
                .result
                .history
                .first()
                .map(|h| h.constraint_violation)
                .unwrap_or(f64::INFINITY);
            let improves =
                config.mpc.apply_improving_plans && s.constraint_violation < 0.5 * warm_violation;
            let usable = (s.constraint_violation <= USABLE_VIOLATION || improves)
                && s.objective.is_finite()
                && solved.decoded.is_some();
            let applied = s.status.is_success() || usable;
            if comparing {
                let (best, best_region) = provisional
                    .take()
                    .expect("a provisional plan is being compared");
                let feasible = |v: f64| v <= USABLE_VIOLATION;
                let best_stats = &best.result.stats;
                let seed_wins = applied
                    && feasible(s.constraint_violation)
                    && (!feasible(best_stats.constraint_violation)
                        || s.objective < best_stats.objective);
                let (winner, region, note) = if seed_wins {
                    (
                        solved,
                        final_region,
                        Some("lower objective from previous period".into()),
                    )
                } else {
                    (best, best_region, None)
                };
                if region.is_some() {
                    self.solver_state = region;
                }
                return self.adopt(winner, true, note, false, t0, state, started, totals);
            }
            if applied && compare_seed && attempt == 0 {
                provisional = Some((solved, final_region));
                continue;
            }
            let last = attempt + 1 == attempts || self.recovery_solves_left == 0;
            if !(applied || last) {
                if attempt == 0 && s.objective.is_finite() {
                    // Remembered in case no candidate succeeds.
                    if let Some((coefficients, _, end_time)) = &solved.decoded {
                        self.continuation = Some((coefficients.clone(), *end_time));
                    }
                }
                continue;
            }
            let note = recovery.then(|| {
                if primary_stalled {
                    format!("recovery from {origin}; first solve Stalled")
                } else {
                    format!("recovery from {origin}")
                }
            });
            return self.adopt(
                solved,
                applied,
                note,
                attempt == 0,
                t0,
                state,
                started,
                totals,
            );
        }
        unreachable!("the last candidate always returns")
    }

    /// One SQP solve of the step's NLP from `plan`.
    #[allow(clippy::too_many_arguments)]
    fn solve_candidate(
        &mut self,
        setup: &PeriodSetup,
        x0: State,
        active: &[usize],
        t0: f64,
        plan: Plan,
        settings: SqpSettings,
        origin: &str,
    ) -> Solved {
        self.solver
            .set_settings(settings)
            .expect("valid SQP settings");
        let law = ControlLaw {
            roles: self.law.roles.clone(),
            base: self.law.base.clone(),
            plan,
        };
        // The airborne-lead candidate's problem: the lead foot stays on its heel to the toe-off.
        let lead_on_heel;
        let config = if origin == AIRBORNE_LEAD {
            let mut c = self.config.clone();
            c.constraints.toe_off_rule = ToeOffRule::LagToeUnloaded;
            lead_on_heel = c;
            &lead_on_heel
        } else {
            self.config
        };
        let mut problem =
            MpcProblem::new(setup, config, &self.internal, &law, t0, x0, active.to_vec());
        problem.set_torque_anchor(self.step_torque);
        let steps = problem.rollout_nodes();
        let z0 = problem.initial_point();
        if std::env::var_os("GAITMPC_DEBUG_FD").is_some() {
            fd_check(&mut problem, &z0);
        }
        let result = self.solver.solve(&mut problem, &z0);
        if std::env::var_os("GAITMPC_DEBUG_SQP").is_some() {
            debug_sqp(&mut problem, &z0, &result, t0, origin);
        }
        if std::env::var_os("GAITMPC_DEBUG_PLAN").is_some() {
            debug_plan(&mut problem, &result, t0);
        }
        if std::env::var_os("GAITMPC_DEBUG_LINE").is_some() {
            debug_line(&mut problem, &result);
        }
        let nc = self.internal.constraint_count();
        let predicted_forces = problem
            .rollout
            .lambdas
            .first()
            .map(|l| l[..nc].to_vec())
            .unwrap_or_default();
        let decoded = (!result.x.is_empty()).then(|| problem.decode(&result.x));
        let tracking = (
            self.config.mpc.tracking_kp_nm_per_rad,
            self.config.mpc.tracking_kd_nms_per_rad,
        );
        let path = if decoded.is_some() && (tracking.0 > 0.0 || tracking.1 > 0.0) {
            problem.predicted_path(&result.x).map(|(times, states)| {
                Arc::new(PlannedPath {
                    times,
                    states,
                    kp: tracking.0,
                    kd: tracking.1,
                })
            })
        } else {
            None
        };
        let heel_off_switch = matches!(problem.switch(), Some(problem::Switch::HeelOff(_)));
        let diagnostics = if self.diagnose && !result.x.is_empty() {
            // On the solve's own grid and segments, at its result.
            problem.diagnostics(&result.x).ok()
        } else {
            None
        };
        Solved {
            result,
            steps,
            variables: z0.len(),
            decoded,
            heel_off_switch,
            predicted_forces,
            diagnostics,
            path,
        }
    }

    /// Applies a solve's plan (when `applied`) or remembers it for the next step (a `primary`
    /// solve's), and returns the step's statistics, `note` in parentheses after the status.
    #[allow(clippy::too_many_arguments)]
    fn adopt(
        &mut self,
        solved: Solved,
        applied: bool,
        note: Option<String>,
        primary: bool,
        t0: f64,
        state: &PlantState,
        started: Instant,
        totals: (usize, usize, f64, f64),
    ) -> StepStats {
        let Solved {
            result,
            steps,
            variables,
            decoded,
            heel_off_switch,
            predicted_forces,
            diagnostics,
            path,
        } = solved;
        let s = &result.stats;
        let plant_forces = {
            let command = LawCommand { law: &self.law };
            self.plant
                .acceleration(t0, &state.q, &state.qd, &state.contacts, &command)
                .2
        };
        if applied {
            let (coefficients, heel_off, end_time) = decoded.expect("an applied plan has a result");
            self.law.plan.coefficients = coefficients;
            self.law.plan.end_time = end_time;
            self.law.plan.path = path;
            if heel_off_switch && heel_off.is_some() {
                self.heel_off_time = heel_off;
            }
            self.continuation = None;
            if self.first_plan.is_none() {
                self.first_plan = Some((
                    self.law.plan.coefficients.clone(),
                    end_time - self.setup.start_time,
                ));
            }
        } else if primary
            && s.objective.is_finite()
            && let Some((coefficients, _, end_time)) = decoded
        {
            self.continuation = Some((coefficients, end_time));
        }
        if self.diagnose {
            self.diagnostics = diagnostics;
        }
        let status = match note {
            Some(note) => format!("{} ({note})", status_name(&s.status)),
            None => status_name(&s.status),
        };
        StepStats {
            t: t0,
            horizon_steps: steps,
            variables,
            sqp_iterations: totals.0,
            qp_iterations: totals.1,
            qp_time_s: totals.2,
            evaluation_time_s: totals.3,
            wall_time_s: started.elapsed().as_secs_f64(),
            constraint_violation: s.constraint_violation,
            kkt_residual: s.kkt_residual,
            objective: s.objective,
            status,
            applied,
            held: false,
            planned_end_s: self.law.plan.end_time,
            predicted_forces,
            plant_forces,
        }
    }
}

/// The outcome of one SQP solve of a step's NLP.
struct Solved {
    result: crate::solver::SqpResult,
    steps: usize,
    variables: usize,
    /// The result's plan (coefficients, heel-off time, end time), when there is a result.
    decoded: Option<(Vec<f64>, Option<f64>, f64)>,
    heel_off_switch: bool,
    predicted_forces: Vec<f64>,
    diagnostics: Option<PlanDiagnostics>,
    /// The prediction at the result, for the plant's tracking (when its gains are set).
    path: Option<Arc<PlannedPath>>,
}

/// Debug trace of one solve (`GAITMPC_DEBUG_SQP`).
fn debug_sqp(
    problem: &mut MpcProblem,
    z0: &[f64],
    result: &crate::solver::SqpResult,
    t0: f64,
    origin: &str,
) {
    let s = &result.stats;
    eprintln!(
        "step t={t0:.3} from {origin}: {:?} dims {:?} topology {:?}",
        s.status,
        problem.dims(),
        problem.topology()
    );
    eprintln!(
        "  violations at the warm start: {:?}",
        problem.violations(z0, 5)
    );
    eprintln!(
        "  violations at the result: {:?}",
        problem.violations(&result.x, 5)
    );
    for h in &result.history {
        eprintln!(
            "  it {:2} f {:.5e} viol {:.2e} kkt {:.2e} nu {:.1e} radius {:.2e} step {:.2e} pred {:.2e} act {:.2e} ratio {:.2} acc {} soc {} qp {} qpit {} {:?}",
            h.iteration,
            h.objective,
            h.constraint_violation,
            h.kkt_residual,
            h.penalty,
            h.trust_radius,
            h.step_norm,
            h.predicted_decrease,
            h.actual_decrease,
            h.ratio,
            h.accepted,
            h.second_order_correction,
            h.qp_solves,
            h.qp_iterations,
            h.qp_status
        );
    }
}

/// Debug trace of a solve's plan (`GAITMPC_DEBUG_PLAN`): status, planned end, terminal step
/// length and heel height (single support) and forward velocity at the end.
fn debug_plan(problem: &mut MpcProblem, result: &crate::solver::SqpResult, t0: f64) {
    if result.x.is_empty() {
        return;
    }
    if let Ok(d) = problem.diagnostics(&result.x) {
        let x = &problem.rollout.states[problem.rollout.nodes() - 1];
        eprintln!(
            "plan t={t0:.3} {:?} viol {:.1e} T {:.3} step, heel {:?} pelvis vx {:.3}",
            result.stats.status,
            result.stats.constraint_violation,
            d.end_time_s,
            d.terminal.map(|t| (t.step_length_m, t.heel_height_m)),
            x[crate::model::NQ]
        );
    }
}

/// Debug probe of smoothness along a random direction (`GAITMPC_DEBUG_LINE`).
fn debug_line(problem: &mut MpcProblem, result: &crate::solver::SqpResult) {
    let dims = problem.dims();
    let mut e = crate::solver::NlpEval::new(dims);
    let mut seed = 12345u64;
    let direction: Vec<f64> = (0..dims.variables)
        .map(|_| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
                * if dims.variables > 0 { 20.0 } else { 0.0 }
        })
        .collect();
    {
        let mut full = crate::solver::NlpEval::new(dims);
        let _ = problem.evaluate(
            &result.x,
            crate::solver::EvalLevel::ValuesAndDerivatives,
            &mut full,
        );
        let _ = problem.evaluate(&result.x, crate::solver::EvalLevel::Values, &mut e);
        let dc = e
            .c_eq
            .iter()
            .zip(&full.c_eq)
            .chain(e.c_ineq.iter().zip(&full.c_ineq))
            .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
        eprintln!(
            "  values vs derivatives at x: df {:.3e} dc {:.3e}",
            e.objective - full.objective,
            dc
        );
    }
    for exponent in [-9, -8, -7, -6, -5, -4, -3] {
        let step = 10f64.powi(exponent);
        let z: Vec<f64> = result
            .x
            .iter()
            .zip(&direction)
            .map(|(a, d)| a + step * d)
            .collect();
        let ok = problem
            .evaluate(&z, crate::solver::EvalLevel::Values, &mut e)
            .is_ok();
        let worst = e
            .c_eq
            .iter()
            .map(|v| v.abs())
            .chain(e.c_ineq.iter().copied())
            .enumerate()
            .fold((0, f64::MIN), |m, (i, v)| if v > m.1 { (i, v) } else { m });
        eprintln!(
            "  line 1e{exponent}: ok {ok} f {:.9e} worst row {} = {:.9e}",
            e.objective, worst.0, worst.1
        );
    }
}

/// Diagnostic: the NLP's derivatives at `z` against central differences (prints the worst).
fn fd_check(problem: &mut MpcProblem, z: &[f64]) {
    let Some(worst) = finite_difference_errors(problem, z) else {
        eprintln!("fd check: evaluation failed");
        return;
    };
    for (e, text) in worst.iter().take(6) {
        eprintln!("  fd check {e:.2e}: {text}");
    }
}

/// Every entry of the objective gradient and the constraint Jacobians at `z` against central
/// differences (step 1e-4 in the coefficients, N·m; 1e-6 in the time variables, s), as
/// (|fd − exact| / (1 + |fd|), description), worst first; `None` when `z` does not evaluate.
fn finite_difference_errors(problem: &mut MpcProblem, z: &[f64]) -> Option<Vec<(f64, String)>> {
    use crate::solver::{EvalLevel, NlpEval};
    let dims = problem.dims();
    let n = dims.variables;
    let mut base = NlpEval::new(dims);
    problem
        .evaluate(z, EvalLevel::ValuesAndDerivatives, &mut base)
        .ok()?;
    let (mut plus, mut minus) = (NlpEval::new(dims), NlpEval::new(dims));
    let mut worst: Vec<(f64, String)> = Vec::new();
    for j in 0..n {
        let h = if j + 2 >= n { 1e-6 } else { 1e-4 };
        let mut zp = z.to_vec();
        zp[j] += h;
        let mut zm = z.to_vec();
        zm[j] -= h;
        if problem.evaluate(&zp, EvalLevel::Values, &mut plus).is_err()
            || problem
                .evaluate(&zm, EvalLevel::Values, &mut minus)
                .is_err()
        {
            continue;
        }
        let fd = (plus.objective - minus.objective) / (2.0 * h);
        worst.push((
            (fd - base.gradient[j]).abs() / (1.0 + fd.abs()),
            format!(
                "objective col {j}: fd {fd:.6e} exact {:.6e}",
                base.gradient[j]
            ),
        ));
        for r in 0..dims.equalities {
            let fd = (plus.c_eq[r] - minus.c_eq[r]) / (2.0 * h);
            let exact = base.jac_eq[r * n + j];
            worst.push((
                (fd - exact).abs() / (1.0 + fd.abs()),
                format!("eq row {r} col {j}: fd {fd:.6e} exact {exact:.6e}"),
            ));
        }
        for r in 0..dims.inequalities {
            let fd = (plus.c_ineq[r] - minus.c_ineq[r]) / (2.0 * h);
            let exact = base.jac_ineq[r * n + j];
            worst.push((
                (fd - exact).abs() / (1.0 + fd.abs()),
                format!(
                    "ineq row {r} ({}) col {j}: fd {fd:.6e} exact {exact:.6e}",
                    problem.inequality_description(r)
                ),
            ));
        }
    }
    worst.sort_by(|a, b| b.0.total_cmp(&a.0));
    let _ = problem.evaluate(z, EvalLevel::ValuesAndDerivatives, &mut base);
    Some(worst)
}

fn status_name(status: &SqpStatus) -> String {
    format!("{status:?}")
}

/// The thesis's Laguerre network anchored at `anchor`, tabulated over `span` seconds.
fn laguerre(config: &MpcConfig, anchor: f64, span: f64) -> LaguerreBasis {
    let dt = config.mpc.internal_step_s;
    let samples = ((span / dt).ceil() as usize + 8).max(8);
    LaguerreBasis::new(
        config.mpc.basis_functions,
        config.mpc.laguerre_scaling,
        dt,
        samples,
        LaguerreInterpolation::Linear,
    )
    .expect("validated Laguerre settings")
    .with_anchor(anchor)
}

/// A recorder that keeps every sample at a fixed interval.
pub struct IntervalRecorder {
    /// Interval (s).
    pub interval_s: f64,
    /// Next due time (s).
    pub next_s: f64,
    /// The samples.
    pub samples: Vec<PlantSample>,
}

impl IntervalRecorder {
    /// Records every `interval_s` from `start_s`.
    pub fn new(interval_s: f64, start_s: f64) -> Self {
        IntervalRecorder {
            interval_s,
            next_s: start_s,
            samples: Vec::new(),
        }
    }
}

impl Recorder for IntervalRecorder {
    fn record(&mut self, plant: &Plant, state: &PlantState, command: &LawCommand) {
        if state.t + 1e-9 >= self.next_s {
            self.samples.push(plant.sample(state, command));
            self.next_s += self.interval_s;
            while self.next_s <= state.t {
                self.next_s += self.interval_s;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The configuration's stall test reaches the solver, at the usable violation; off by
    /// default.
    #[test]
    fn the_stall_setting_reaches_the_solver() {
        let mut config = MpcConfig::default_preset();
        assert_eq!(sqp_settings(&config, 8).stall_iterations, 0);
        config.mpc.stall_iterations = 50;
        let settings = sqp_settings(&config, 8);
        assert_eq!(settings.stall_iterations, 50);
        assert_eq!(settings.stall_violation, USABLE_VIOLATION);
        assert!(SqpSolver::new(settings).is_ok());
    }

    /// Subject 2, normal gait, one cycle, under `config`.
    fn subject2_normal(config: MpcConfig) -> crate::run::Prepared {
        use crate::run::{self, Inputs};
        let subject = crate::subject::builtin_subject("subject2").expect("builtin subject");
        let condition = crate::subject::builtin_condition("normal").expect("normal condition");
        run::prepare(Inputs::new(subject, condition, config, 1)).expect("inputs resolve")
    }

    /// The first step's NLP of `controller` at `at`, evaluated (values only) at its initial
    /// point, handed with its evaluation to `inspect`.
    fn inspect_first_step<R>(
        controller: &mut PeriodController,
        config: &MpcConfig,
        at: &PlantState,
        inspect: impl FnOnce(&MpcProblem, crate::solver::NlpEval) -> R,
    ) -> R {
        use crate::solver::{EvalLevel, Nlp, NlpEval};
        let (setup, law, x0, active) = controller.first_step_parts(at);
        let mut problem =
            MpcProblem::new(&setup, config, &controller.internal, &law, at.t, x0, active);
        let z = problem.initial_point();
        let mut out = NlpEval::new(problem.dims());
        problem
            .evaluate(&z, EvalLevel::Values, &mut out)
            .expect("the point evaluates");
        inspect(&problem, out)
    }

    /// [`inspect_first_step`]'s evaluation and the prediction's end state.
    fn first_step_values(
        controller: &mut PeriodController,
        config: &MpcConfig,
        at: &PlantState,
    ) -> (crate::solver::NlpEval, crate::internal::State) {
        inspect_first_step(controller, config, at, |problem, out| {
            (out, *problem.rollout.states.last().expect("a prediction"))
        })
    }

    /// The clearance catch-up (`constraints.clearance_catch_up_s`) scales a swing point's
    /// clearance rows by min(1, (t_k − t₀)/T_c) when the point starts below its clearance,
    /// and leaves them alone otherwise. From the first Table 4.1 toe-off pose (the toe-off
    /// ramp off, so that the first step asks for the full clearance) the swing toe starts at
    /// the ground and its rows change by exactly c·(1 − s_k); the swing heel starts above its
    /// 1 cm and its rows do not change, unless its clearance is raised above its height.
    #[test]
    fn the_clearance_catch_up_ramps_in_the_rows_of_a_point_below_its_clearance() {
        use std::collections::HashMap;
        let rows = |heel_clearance: f64, catch_up_s: f64| {
            let mut config = MpcConfig::default_preset();
            config.constraints.clearance_ramp_s = 0.0;
            config.constraints.heel_clearance_m = heel_clearance;
            config.constraints.clearance_catch_up_s = catch_up_s;
            let prepared = subject2_normal(config.clone());
            let state = crate::study::first_table_4_1_toe_off(&prepared).expect("a pose");
            let mut controller = prepared.period_controller(1, &state);
            inspect_first_step(&mut controller, &config, &state, |problem, out| {
                let values: HashMap<String, f64> = (0..out.c_ineq.len())
                    .map(|r| (problem.inequality_description(r), out.c_ineq[r]))
                    .collect();
                (values, problem.rollout.times.clone())
            })
        };
        // Subject 2's first single support: the right foot swings (heel 0, toe 1).
        let swing_row = |node: usize, point: usize| {
            format!(
                "Above {{ node: {node}, point: {point}, swing_heel: Some({}) }}",
                point == 0
            )
        };
        for (heel_clearance, point, catches_up) in
            [(0.01, 1, true), (0.01, 0, false), (0.3, 0, true)]
        {
            let (off, times) = rows(heel_clearance, 0.0);
            let (on, _) = rows(heel_clearance, 0.03);
            let clearance = if point == 0 { heel_clearance } else { 0.01 };
            let (mut early, mut checked) = (0, 0);
            for (node, &t) in times.iter().enumerate().skip(1) {
                let Some(&without) = off.get(&swing_row(node, point)) else {
                    continue;
                };
                let with = on[&swing_row(node, point)];
                let share = ((t - times[0]) / 0.03).min(1.0);
                let expected = if catches_up {
                    clearance * (1.0 - share)
                } else {
                    0.0
                };
                assert!(
                    (without - with - expected).abs() < 1e-12,
                    "point {point} node {node}: {without} - {with} against {expected}"
                );
                checked += 1;
                early += usize::from(share < 1.0);
            }
            assert!(
                early >= 2 && checked > early,
                "point {point}: {early} of {checked} rows early"
            );
        }
    }

    /// The prediction's sensitivities over the live prefix of columns (`rollout::Scratch`)
    /// equal those with every column carried from the start, entry for entry (compared with
    /// `==`, so +0.0 and −0.0 count as equal), in the NLP's gradient, Gauss–Newton Hessian
    /// and constraint Jacobians: Subject 2's first double support and a single support from
    /// the first Table 4.1 pose (with the heel-off switch), at perturbed points.
    #[test]
    fn live_sensitivity_columns_equal_all_columns() {
        use crate::solver::{EvalLevel, Nlp, NlpEval};
        let mut config = MpcConfig::default_preset();
        config.mpc.single_support_switches = true;
        let prepared = subject2_normal(config);
        let single_support =
            crate::study::first_table_4_1_toe_off(&prepared).expect("a reachable pose");
        for (period, state) in [(0, &prepared.initial), (1, &single_support)] {
            let mut controller = prepared.period_controller(period, state);
            let (setup, law, x0, active) = controller.first_step_parts(state);
            let coefficients = active.len();
            // A problem per mode (a problem caches its last prediction).
            let mut evaluations = Vec::new();
            for all in [false, true] {
                let mut problem = MpcProblem::new(
                    &setup,
                    &prepared.inputs.config,
                    &controller.internal,
                    &law,
                    state.t,
                    x0,
                    active.clone(),
                );
                let mut z = problem.initial_point();
                for (k, value) in z.iter_mut().take(coefficients).enumerate() {
                    *value += 3.0 * ((k as f64) * 0.7).sin();
                }
                let mut out = NlpEval::new(problem.dims());
                problem.rollout.all_columns_live = all;
                problem
                    .evaluate(&z, EvalLevel::ValuesAndDerivatives, &mut out)
                    .expect("the point evaluates");
                evaluations.push(out);
            }
            let (live, all) = (&evaluations[0], &evaluations[1]);
            let live_columns_zero = live.jac_ineq.iter().filter(|v| **v == 0.0).count();
            assert!(live_columns_zero > 0, "no zero sensitivities to skip");
            for (name, a, b) in [
                ("gradient", &live.gradient, &all.gradient),
                ("hessian", &live.hessian, &all.hessian),
                ("jac_eq", &live.jac_eq, &all.jac_eq),
                ("jac_ineq", &live.jac_ineq, &all.jac_ineq),
            ] {
                let differing = a.iter().zip(b.iter()).filter(|(x, y)| x != y).count();
                assert_eq!(
                    differing, 0,
                    "period {period}: {name} differs in {differing} entries"
                );
            }
            assert_eq!(live.objective, all.objective);
        }
    }

    /// `costs.single_support.first_stride_state`: with a first-stride event state set, a
    /// single support's objective grows by exactly w Σ (qᵢ(T) − qᵢ*)² over every coordinate
    /// but x plus w·s Σ (q̇ᵢ(T) − q̇ᵢ*)², at the prediction's end state; without one, or in
    /// double support, nothing changes.
    #[test]
    fn the_first_stride_state_target_charges_the_end_state_distance() {
        let mut config = MpcConfig::default_preset();
        config.costs.single_support.first_stride_state = 1e3;
        config.costs.single_support.first_stride_velocity_scale = 0.01;
        let prepared = subject2_normal(config);
        let state = crate::study::first_table_4_1_toe_off(&prepared).expect("a reachable pose");
        let mut reference = [0.0; 2 * NQ];
        for (i, r) in reference.iter_mut().enumerate() {
            *r = 0.05 * ((i as f64) * 1.3).sin();
        }
        let objective_and_end = |period: usize, at: &PlantState, event: Option<[f64; 2 * NQ]>| {
            let mut controller = prepared.period_controller(period, at);
            controller.set_first_stride_event(event);
            let (out, end) = first_step_values(&mut controller, &prepared.inputs.config, at);
            (out.objective, end)
        };
        let (without, end) = objective_and_end(1, &state, None);
        let (with, end_with) = objective_and_end(1, &state, Some(reference));
        assert_eq!(end, end_with, "the prediction itself is unchanged");
        let expected: f64 = (1..2 * NQ)
            .map(|i| {
                let w = if i < NQ { 1e3 } else { 1e3 * 0.01 };
                w * (end[i] - reference[i]).powi(2)
            })
            .sum();
        assert!(expected > 1.0, "{expected}");
        assert!(
            ((with - without) - expected).abs() <= 1e-9 * expected,
            "{with} − {without} against {expected}"
        );
        // Double support: not charged.
        let (ds_without, _) = objective_and_end(0, &prepared.initial, None);
        let (ds_with, _) = objective_and_end(0, &prepared.initial, Some(reference));
        assert_eq!(ds_without, ds_with);
    }

    /// `constraints.heel_strike_depth_m` moves the single support's heel-strike equality by
    /// exactly that depth (the swing heel aimed below the ground) and changes no other row,
    /// no objective and no prediction; double support has no such row.
    #[test]
    fn the_heel_strike_depth_lowers_the_heel_strike_row_only() {
        let evaluate = |depth: f64, period: usize| {
            let mut config = MpcConfig::default_preset();
            config.constraints.heel_strike_depth_m = depth;
            let prepared = subject2_normal(config);
            let state = if period == 1 {
                crate::study::first_table_4_1_toe_off(&prepared).expect("a reachable pose")
            } else {
                prepared.initial.clone()
            };
            let mut controller = prepared.period_controller(period, &state);
            first_step_values(&mut controller, &prepared.inputs.config, &state).0
        };
        let (level, lowered) = (evaluate(0.0, 1), evaluate(0.004, 1));
        assert_eq!(level.objective, lowered.objective);
        assert_eq!(level.c_ineq, lowered.c_ineq);
        let moved: Vec<(usize, f64)> = level
            .c_eq
            .iter()
            .zip(&lowered.c_eq)
            .enumerate()
            .filter(|(_, (a, b))| a != b)
            .map(|(i, (a, b))| (i, b - a))
            .collect();
        assert_eq!(moved.len(), 1, "{moved:?}");
        assert!((moved[0].1 - 0.004).abs() < 1e-15, "{moved:?}");
        let (ds_level, ds_lowered) = (evaluate(0.0, 0), evaluate(0.004, 0));
        assert_eq!(ds_level.c_eq, ds_lowered.c_eq);
        assert_eq!(ds_level.objective, ds_lowered.objective);
    }

    /// With torque continuity on, the plan a period starts with (what the plant runs until
    /// a first plan is applied) applies the previous period's torque at the period's start
    /// on every MPC joint, while the first solve starts from the guess as it was; with it
    /// off nothing changes. Subject 2's first single support from the first Table 4.1 pose, a previous torque
    /// within the limits.
    #[test]
    fn the_starting_plan_runs_on_from_the_previous_torque_under_continuity() {
        let previous: JointVector = [-40.0, 25.0, 60.0, -15.0, 10.0, 35.0];
        for continuity in [0.0, 1e-3] {
            let mut config = MpcConfig::default_preset();
            config.costs.single_support.torque_continuity = continuity;
            let prepared = subject2_normal(config);
            let state = crate::study::first_table_4_1_toe_off(&prepared).expect("a reachable pose");
            let mut controller = prepared.period_controller(1, &state);
            let before = controller.applied_torque(&state);
            let plan_before = controller.plan().coefficients.clone();
            controller.set_previous_torque(Some(previous));
            let after = controller.applied_torque(&state);
            let mpc_joints = controller.law.roles.mpc.clone();
            for j in 0..previous.len() {
                if continuity > 0.0 && mpc_joints.contains(&j) {
                    assert!(
                        (after[j] - previous[j]).abs() < 1e-9,
                        "joint {j}: {} against the previous {}",
                        after[j],
                        previous[j]
                    );
                    assert!(
                        (before[j] - previous[j]).abs() > 1.0,
                        "joint {j} already there"
                    );
                } else {
                    assert_eq!(after[j], before[j], "joint {j} changed");
                }
            }
            if continuity == 0.0 {
                assert_eq!(controller.plan().coefficients, plan_before);
                assert!(controller.first_guess.is_none());
            } else {
                // The first solve starts from the guess as it was, also when the previous
                // torque is set twice.
                controller.set_previous_torque(Some(previous));
                assert_eq!(controller.first_guess.as_ref(), Some(&plan_before));
                let (_, law, _, _) = controller.first_step_parts(&state);
                assert_eq!(law.plan.coefficients, plan_before);
                // The first step uses it up: later steps start from the running plan.
                controller.plan_step(&state, true, false);
                assert!(controller.first_guess.is_none());
            }
        }
    }

    /// A plan whose event is less than a minimum horizon away is held (the plant is left to
    /// reach its event); once the plant has run a whole control window past the planned
    /// event without it, the plan is stale and is re-planned to an event at least a minimum
    /// horizon ahead. Subject 2's DS1 from its initial state, the state's clock moved (the
    /// overdue re-plan from that artificial state fails; its NLP's event guess is checked).
    #[test]
    fn a_near_plan_is_held_and_an_overdue_one_re_planned() {
        let prepared = subject2_normal(MpcConfig::default_preset());
        let config = &prepared.inputs.config;
        let mut state = prepared.initial.clone();
        let mut controller = prepared.period_controller(0, &state);
        let first = controller.plan_step(&state, true, false);
        assert!(first.applied, "first plan: {}", first.status);
        let planned_end = controller.plan().end_time;
        let window = config.mpc.control_window_s;
        let min_horizon = config.mpc.min_horizon_s;
        // Within a minimum horizon of the planned event, not yet overdue: held.
        state.t = planned_end - 0.5 * min_horizon;
        let near = controller.plan_step(&state, false, false);
        assert!(near.held && near.status == "Held", "{}", near.status);
        assert_eq!(controller.plan().end_time, planned_end);
        // Half a window past the event: still held.
        state.t = planned_end + 0.5 * window;
        assert!(controller.plan_step(&state, false, false).held);
        // A whole window and more past it: re-planned, the event a minimum horizon ahead.
        state.t = planned_end + 1.5 * window;
        let overdue = controller.plan_step(&state, false, false);
        assert!(!overdue.held, "{}", overdue.status);
        assert!(overdue.sqp_iterations > 0);
        // The re-plan's NLP puts the event at least a minimum horizon ahead.
        let (setup, law, x0, active) = controller.first_step_parts(&state);
        let problem = MpcProblem::new(
            &setup,
            config,
            &controller.internal,
            &law,
            state.t,
            x0,
            active,
        );
        let guessed_end = problem.decode(&problem.initial_point()).2;
        assert!(
            guessed_end >= state.t + min_horizon - 1e-12,
            "event guess {guessed_end} at t {}",
            state.t
        );
        if overdue.applied {
            assert!(overdue.planned_end_s >= state.t + min_horizon - 1e-12);
        } else {
            assert_eq!(controller.plan().end_time, planned_end);
        }
    }

    /// A failed overdue re-plan leaves the running plan's (past) event in place, so the next
    /// step re-plans again instead of holding the stale plan for another minimum horizon.
    /// One SQP iteration per step and no recovery solves, so the overdue re-plan from DS1's
    /// first plan 1.5 windows past its event is not applied.
    #[test]
    fn a_failed_overdue_re_plan_is_retried_at_the_next_step() {
        let mut config = MpcConfig::default_preset();
        config.mpc.step_iterations = 1;
        config.mpc.recovery_iterations = 0;
        let prepared = subject2_normal(config);
        let window = prepared.inputs.config.mpc.control_window_s;
        let mut state = prepared.initial.clone();
        let mut controller = prepared.period_controller(0, &state);
        assert!(controller.plan_step(&state, true, false).applied);
        let planned_end = controller.plan().end_time;
        state.t = planned_end + 1.5 * window;
        let failed = controller.plan_step(&state, false, false);
        assert!(
            !failed.held && !failed.applied && failed.sqp_iterations > 0,
            "{}",
            failed.status
        );
        assert_eq!(controller.plan().end_time, planned_end);
        state.t += window;
        let retried = controller.plan_step(&state, false, false);
        assert!(
            !retried.held && retried.sqp_iterations > 0,
            "{}",
            retried.status
        );
        if retried.applied {
            let min_horizon = prepared.inputs.config.mpc.min_horizon_s;
            assert!(retried.planned_end_s >= state.t + min_horizon - 1e-12);
        }
    }

    /// The configured trust-radius floor reaches the SQP settings of every step; the default
    /// preset's is 1e-6, the faithful one keeps the solver's own.
    #[test]
    fn trust_radius_min_reaches_the_solver() {
        let solver_default = SqpSettings::default().trust_radius_min;
        assert_eq!(MpcConfig::default_preset().mpc.trust_radius_min, 1e-6);
        assert_eq!(
            MpcConfig::faithful_preset().mpc.trust_radius_min,
            solver_default
        );
        for mut config in [MpcConfig::default_preset(), MpcConfig::faithful_preset()] {
            assert_eq!(
                sqp_settings(&config, 8).trust_radius_min,
                config.mpc.trust_radius_min
            );
            config.mpc.trust_radius_min = 1e-8;
            assert_eq!(sqp_settings(&config, 8).trust_radius_min, 1e-8);
        }
    }

    /// The steering rule and the QP solver reach the SQP settings of every step: the default
    /// preset's are the fraction rule and the dense interior point (since 0.2.0), the faithful
    /// one keeps N&W's exact rule, Clarabel and the heel aimed at the ground (and has no
    /// clearance catch-up, 0.5.0's default).
    #[test]
    fn the_steering_rule_and_the_qp_method_reach_the_solver() {
        use crate::solver::QpMethod;
        let default = MpcConfig::default_preset();
        assert!(!default.mpc.exact_feasibility_steering);
        assert_eq!(default.mpc.qp_method, QpMethod::DenseInteriorPoint);
        assert_eq!(default.constraints.heel_strike_depth_m, 0.004);
        let faithful = MpcConfig::faithful_preset();
        assert!(faithful.mpc.exact_feasibility_steering);
        assert_eq!(faithful.mpc.qp_method, QpMethod::Clarabel);
        assert_eq!(faithful.constraints.heel_strike_depth_m, 0.0);
        assert_eq!(default.constraints.clearance_catch_up_s, 0.03);
        assert_eq!(faithful.constraints.clearance_catch_up_s, 0.0);
        for mut config in [default, faithful] {
            for exact in [false, true] {
                config.mpc.exact_feasibility_steering = exact;
                assert_eq!(sqp_settings(&config, 8).exact_feasibility_steering, exact);
            }
            for method in [QpMethod::Clarabel, QpMethod::DenseInteriorPoint] {
                config.mpc.qp_method = method;
                assert_eq!(sqp_settings(&config, 8).qp.method, method);
            }
        }
    }
}
