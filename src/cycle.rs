//! The gait cycle: periods in sequence, DS1 → SS1 → DS2 → SS2 (legs mirrored), each starting
//! exactly from the previous period's end state (the plant runs continuously; a period is the
//! controller's view of it), for one or more strides.
//!
//! The initial state is at left heel strike: normative joint angles (the left leg at 0 % of its
//! cycle, the right at 50 %) and the subject's walking speed, adjusted by inverse kinematics so
//! that the left heel and the right toe touch the ground, with velocities from the normative
//! angle rates made consistent with both contacts (minimum change, keeping the pelvis speed).

use crate::internal::InternalModel;
use crate::model::eom::{self, Topology};
use crate::model::{NQ, Vector};
use crate::mpc::base::base_torques;
use crate::mpc::law::JointRoles;
use crate::mpc::{
    IntervalRecorder, MpcConfig, PeriodController, PeriodEnd, PeriodKind, PeriodResult, PeriodSetup,
};
use crate::plant::{Plant, PlantSample, PlantState};
use crate::subject::normative::AngleBands;
use crate::subject::{
    ClinicalOptions, JointKind, Side, clinical_deg_to_model, clinical_range_to_model,
};
use nalgebra::{DMatrix, DVector};

/// What a cycle aims at.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct GaitTargets {
    /// Step length (m).
    pub step_length_m: f64,
    /// Walking speed (m/s).
    pub speed_mps: f64,
    /// Pelvis upward velocity at toe-off (m/s).
    pub upward_velocity_mps: f64,
    /// Hip, knee, ankle (model, rad) of a leg at its toe-off in normal gait.
    pub toe_off_posture: [f64; 3],
    /// Hip, knee, ankle (model, rad) of a leg at its heel strike in normal gait.
    pub heel_strike_posture: [f64; 3],
    /// Hip, knee, ankle (model, rad) of the leading leg at the other leg's toe-off in normal
    /// gait (the leading leg at the double-support fraction of its own cycle).
    pub lead_toe_off_posture: [f64; 3],
}

/// Hip, knee and ankle angles (model, rad) of the normative mean curves at `percent` of the
/// leg's own gait cycle.
pub fn normative_posture(bands: &AngleBands, clinical: &ClinicalOptions, percent: f64) -> [f64; 3] {
    [JointKind::Hip, JointKind::Knee, JointKind::Ankle]
        .map(|joint| clinical_deg_to_model(joint, bands.joint(joint).mean_at(percent), clinical))
}

impl GaitTargets {
    /// Targets for a step length (m) and speed (m/s): the upward velocity and the event
    /// postures from the normative curves (toe-off at 50 % + the double-support fraction of
    /// the leg's cycle, heel strike at 0 %, the leading leg at the other's toe-off at the
    /// double-support fraction).
    pub fn new(
        plant: &Plant,
        bands: &AngleBands,
        clinical: &ClinicalOptions,
        step_length_m: f64,
        speed_mps: f64,
    ) -> Self {
        let mut targets = GaitTargets {
            step_length_m,
            speed_mps,
            upward_velocity_mps: 0.0,
            toe_off_posture: normative_posture(
                bands,
                clinical,
                100.0 * (0.5 + DOUBLE_SUPPORT_FRACTION),
            ),
            heel_strike_posture: normative_posture(bands, clinical, 0.0),
            lead_toe_off_posture: normative_posture(
                bands,
                clinical,
                100.0 * DOUBLE_SUPPORT_FRACTION,
            ),
        };
        targets.upward_velocity_mps =
            upward_velocity_at_toe_off(plant, bands, clinical, targets.cycle_time_s());
        targets
    }

    /// Nominal cycle time 2·L/v (s).
    pub fn cycle_time_s(&self) -> f64 {
        2.0 * self.step_length_m / self.speed_mps
    }
}

/// Fraction of the cycle of each double-support period: opposite toe-off at 10 % GC in normal
/// gait (Schwartz et al. 2008, free speed: 10 ± 2 %), so single support lasts 40 %.
pub const DOUBLE_SUPPORT_FRACTION: f64 = 0.10;

/// The four periods of a cycle: (kind, DS leading foot or SS stance foot).
pub const CYCLE: [(PeriodKind, Side); 4] = [
    (PeriodKind::DoubleSupport, Side::Left),
    (PeriodKind::SingleSupport, Side::Left),
    (PeriodKind::DoubleSupport, Side::Right),
    (PeriodKind::SingleSupport, Side::Right),
];

fn contact_points(model: &eom::Model, q: &Vector, qd: &Vector) -> ([[f64; 2]; 4], [[f64; NQ]; 8]) {
    let trig = eom::Trig::new(q);
    let (mut p, mut v, mut j, mut jd) =
        ([[0.0; 2]; 4], [[0.0; 2]; 4], [[0.0; NQ]; 8], [[0.0; 2]; 4]);
    eom::contact_points(model, &trig, q, qd, &mut p, &mut v, &mut j, &mut jd);
    (p, j)
}

/// The pelvis's upward velocity at opposite toe-off (10 % GC) implied by normative kinematics:
/// the hip height of a leg standing on a flat foot, `F_H + S_L cos φ_shank + T_L cos φ_thigh`
/// with φ_shank = −ankle and φ_thigh = φ_shank − knee (model angles from the normative ankle and
/// knee curves), differentiated over ±1 % GC and scaled by the cycle time (m/s). The thesis
/// takes this target "published by Winter" (3.3.2); computing it from the normative angle
/// curves keeps it consistent with the band the reports draw.
pub fn upward_velocity_at_toe_off(
    plant: &Plant,
    bands: &AngleBands,
    clinical: &ClinicalOptions,
    cycle_time_s: f64,
) -> f64 {
    let p = &plant.model().params;
    let height = |percent: f64| {
        let ankle = clinical_deg_to_model(
            JointKind::Ankle,
            bands.joint(JointKind::Ankle).mean_at(percent),
            clinical,
        );
        let knee = clinical_deg_to_model(
            JointKind::Knee,
            bands.joint(JointKind::Knee).mean_at(percent),
            clinical,
        );
        let shank = -ankle;
        let thigh = shank - knee;
        p.foot_l_ankle_height
            + p.shank_l_length * libm::cos(shank)
            + p.thigh_l_length * libm::cos(thigh)
    };
    let percent = 100.0 * DOUBLE_SUPPORT_FRACTION;
    (height(percent + 1.0) - height(percent - 1.0)) / 2.0 * 100.0 / cycle_time_s
}

/// The initial state at left heel strike (see the module docs).
pub fn initial_state(
    plant: &Plant,
    targets: &GaitTargets,
    bands: &AngleBands,
    clinical: &ClinicalOptions,
) -> PlantState {
    let model = plant.model();
    let cycle = targets.cycle_time_s();
    let mut q: Vector = [0.0; NQ];
    let mut qd: Vector = [0.0; NQ];
    let legs = [(Side::Right, 50.0, 3usize), (Side::Left, 0.0, 6usize)];
    for (_, percent, offset) in legs {
        for (k, kind) in [JointKind::Hip, JointKind::Knee, JointKind::Ankle]
            .into_iter()
            .enumerate()
        {
            let band = bands.joint(kind);
            q[offset + k] = clinical_deg_to_model(kind, band.mean_at(percent), clinical);
            // d/dt = d/d%GC · 100 / T_cycle, by central differences over ±1 %.
            let rate_deg =
                (band.mean_at(percent + 1.0) - band.mean_at(percent - 1.0)) / 2.0 * 100.0 / cycle;
            qd[offset + k] = kind.clinical_sign() * rate_deg.to_radians();
        }
    }
    let p = &model.params;
    q[1] = p.thigh_l_length + p.shank_l_length + p.foot_l_ankle_height;
    // Inverse kinematics: left heel and right toe on the ground by the smallest change of the
    // joint angles and the hip height (Gauss–Newton, minimum weighted norm), HAT kept upright.
    let weights: [f64; NQ] = [0.0, 0.05, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0];
    for _ in 0..20 {
        let (points, jac) = contact_points(model, &q, &qd);
        let residual = [points[2][1], points[1][1]];
        if residual.iter().all(|r| r.abs() < 1e-13) {
            break;
        }
        // Vertical rows of heel_l (point 2) and toe_r (point 1).
        let rows = [jac[5], jac[3]];
        let j = DMatrix::from_fn(2, NQ, |r, c| rows[r][c] * weights[c].sqrt());
        let jjt = &j * j.transpose();
        let Some(chol) = jjt.cholesky() else { break };
        let step = j.transpose() * chol.solve(&DVector::from_column_slice(&residual));
        for i in 0..NQ {
            q[i] -= weights[i].sqrt() * step[i];
        }
    }
    // Left heel at x = 0.
    let (points, _) = contact_points(model, &q, &qd);
    q[0] -= points[2][0];
    // Velocities: the pelvis at the walking speed, the normative joint rates, changed as little
    // as possible so that the left heel and right toe do not move.
    let qd = consistent_velocities(model, &q, &qd, &[4, 5, 2, 3], targets.speed_mps);
    plant.state_at(0.0, q, qd)
}

/// The velocities closest to `guess` (min ‖q̇ − q̇_guess‖²) for which the contact-point
/// components `rows` (indices 2·point + axis) do not move, the pelvis moves forward at `speed`
/// (m/s) and the HAT does not rotate.
pub fn consistent_velocities(
    model: &eom::Model,
    q: &Vector,
    guess: &Vector,
    rows: &[usize],
    speed: f64,
) -> Vector {
    let mut qd = *guess;
    qd[0] = speed;
    qd[1] = 0.0;
    qd[2] = 0.0;
    let (_, jac) = contact_points(model, q, &qd);
    let m = rows.len() + 2;
    let mut a = DMatrix::zeros(m, NQ);
    let mut b = DVector::zeros(m);
    for (r, &row) in rows.iter().enumerate() {
        for c in 0..NQ {
            a[(r, c)] = jac[row][c];
        }
    }
    a[(rows.len(), 0)] = 1.0;
    b[rows.len()] = speed;
    a[(rows.len() + 1, 2)] = 1.0;
    // KKT of min ½‖q̇ − q̇ₙ‖² s.t. A q̇ = b.
    let mut kkt = DMatrix::zeros(NQ + m, NQ + m);
    let mut rhs = DVector::zeros(NQ + m);
    for i in 0..NQ {
        kkt[(i, i)] = 1.0;
        rhs[i] = qd[i];
    }
    for r in 0..m {
        for c in 0..NQ {
            kkt[(NQ + r, c)] = a[(r, c)];
            kkt[(c, NQ + r)] = a[(r, c)];
        }
        rhs[NQ + r] = b[r];
    }
    if let Some(solution) = kkt.lu().solve(&rhs) {
        for i in 0..NQ {
            qd[i] = solution[i];
        }
    }
    qd
}

/// The largest lift (m) of the stance toe that [`toe_off_state`] admits when a flat stance
/// foot cannot reach the asked pelvis position: the foot then pivots on its heel, a posture of
/// the loading response (in normal gait the foot is flat at ≈ 8 % of the cycle, just before
/// the other foot's toe-off at ≈ 10 %). 5 cm is ≈ 14° of foot rotation for Subject 4's
/// 0.21 m rocker; the Table 4.1 positions beyond the flat foot's reach need at most 2.2 cm.
pub const STANCE_TOE_LIFT_MAX_M: f64 = 0.05;

/// A state at right toe-off (the start of SS1) with the pelvis at (`pelvis_x`, `pelvis_y`)
/// relative to the left (stance) heel and moving forward at `speed` (m/s), as the thesis's
/// initial-condition study builds them (Table 4.1): the left heel at the origin, the right toe
/// on the ground one step length behind the left heel plus the foot's heel-to-toe length, the
/// HAT upright; joint angles the closest (least squares) to the normative ones at the event
/// (left leg at 50 % + DS of its cycle is 10 %, right at 60 %), found by Gauss–Newton;
/// velocities as in [`consistent_velocities`] (both feet at rest). The left foot is flat when
/// it can be; when the pelvis is beyond (or within 0.1 mm of) a flat foot's reach (farther
/// from the flat foot's ankle than thigh plus shank) and the flat solve fails, the foot pivots
/// on its heel by the least toe lift, up to [`STANCE_TOE_LIFT_MAX_M`], that reaches (bisection
/// to 0.1 mm; the stance knee ends nearly straight). Bisection finds the least lift because
/// the reachable lifts form an interval above it: raising the toe turns the ankle about the
/// heel toward the hip as long as the hip's direction from the heel is steeper than the
/// ankle's plus the rotation (≥ 76° against ≤ 61° for Subject 4's grid of positions).
/// A deviation from the thesis, whose inverse kinematics used "fixed foot positions": three
/// of its Table 4.1 positions are 3–9 mm beyond our Subject 4's flat-footed reach (leg
/// 1.03 m). `None` when the Gauss–Newton solves do not converge: out of reach, or (deep
/// crouch) not found from the normative angles.
pub fn toe_off_state(
    plant: &Plant,
    bands: &AngleBands,
    clinical: &ClinicalOptions,
    step_length_m: f64,
    pelvis: [f64; 2],
    speed: f64,
    cycle_time_s: f64,
) -> Option<PlantState> {
    let model = plant.model();
    let p = &model.params;
    let mut q: Vector = [0.0; NQ];
    let mut qd: Vector = [0.0; NQ];
    let toe_off_pct = 100.0 * DOUBLE_SUPPORT_FRACTION;
    for (percent, offset) in [(toe_off_pct + 50.0, 3usize), (toe_off_pct, 6usize)] {
        for (k, kind) in [JointKind::Hip, JointKind::Knee, JointKind::Ankle]
            .into_iter()
            .enumerate()
        {
            let band = bands.joint(kind);
            q[offset + k] = clinical_deg_to_model(kind, band.mean_at(percent), clinical);
            let rate_deg = (band.mean_at(percent + 1.0) - band.mean_at(percent - 1.0)) / 2.0
                * 100.0
                / cycle_time_s;
            qd[offset + k] = kind.clinical_sign() * rate_deg.to_radians();
        }
    }
    q[0] = pelvis[0];
    q[1] = pelvis[1];
    let swing_toe_x = -step_length_m + p.foot_r_heel_back + p.foot_r_toe_forward;
    // The stance hip-to-ankle distance with the left foot flat, against the straight leg.
    let flat_ankle_distance = libm::hypot(
        pelvis[0] - p.foot_l_heel_back,
        pelvis[1] - p.foot_l_ankle_height,
    );
    let beyond_flat_reach = flat_ankle_distance > p.thigh_l_length + p.shank_l_length - 1e-4;
    let q = match toe_off_pose(model, q, swing_toe_x, 0.0) {
        Some(q) => q,
        None if !beyond_flat_reach => return None,
        None => {
            // The least toe lift that reaches (the reachable lifts are an interval above it).
            let mut reached = toe_off_pose(model, q, swing_toe_x, STANCE_TOE_LIFT_MAX_M)?;
            let (mut low, mut high) = (0.0, STANCE_TOE_LIFT_MAX_M);
            while high - low > 1e-4 {
                let mid = 0.5 * (low + high);
                match toe_off_pose(model, q, swing_toe_x, mid) {
                    Some(found) => {
                        reached = found;
                        high = mid;
                    }
                    None => low = mid,
                }
            }
            reached
        }
    };
    let qd = consistent_velocities(model, &q, &qd, &[4, 5, 7, 2, 3], speed);
    let mut state = plant.state_at(0.0, q, qd);
    // At toe-off the swing toe has just left the ground: it is not in contact, though it sits
    // on the ground to rounding (the plant registers a lift-off only when a point crosses
    // from below the ground, so a point flagged in contact that starts a hair above it would
    // keep the flag while it flies).
    state.contacts[1].active = false;
    Some(state)
}

/// The joint angles of a toe-off pose by Gauss–Newton minimum-norm steps from `start` (its
/// pelvis position and HAT angle fixed): left heel at the origin, left toe `stance_toe_lift`
/// (m) above the ground, right toe on the ground at `swing_toe_x` (m). `None` when 50
/// iterations do not bring the residuals below 1e-12 m or the Jacobian loses rank (out of
/// reach, or not found from `start`).
fn toe_off_pose(
    model: &eom::Model,
    start: Vector,
    swing_toe_x: f64,
    stance_toe_lift: f64,
) -> Option<Vector> {
    let mut q = start;
    let qd: Vector = [0.0; NQ];
    // Residuals: heel_l x, heel_l y, toe_l y, toe_r x, toe_r y; unknowns: the six joints.
    for _ in 0..50 {
        let (points, jac) = contact_points(model, &q, &qd);
        let residual = [
            points[2][0],
            points[2][1],
            points[3][1] - stance_toe_lift,
            points[1][0] - swing_toe_x,
            points[1][1],
        ];
        if residual.iter().all(|r| r.abs() < 1e-12) {
            return Some(q);
        }
        let rows = [jac[4], jac[5], jac[7], jac[2], jac[3]];
        let j = DMatrix::from_fn(5, 6, |r, c| rows[r][3 + c]);
        let jjt = &j * j.transpose();
        let chol = jjt.cholesky()?;
        let step = j.transpose() * chol.solve(&DVector::from_column_slice(&residual));
        for c in 0..6 {
            q[3 + c] -= step[c];
        }
    }
    None
}

/// A whole simulation's result.
#[derive(Clone, Debug)]
pub struct CycleResult {
    /// The periods in order.
    pub periods: Vec<PeriodResult>,
    /// Plant samples: every `record_interval_s` from the start, then the final state (unless
    /// the recorder kept that step already).
    pub samples: Vec<PlantSample>,
    /// The initial state.
    pub initial: PlantState,
    /// The last state reached.
    pub last: PlantState,
    /// Whether every period ended by its event.
    pub completed: bool,
    /// The largest state jump between the end of one period and the start of the next.
    pub max_state_jump: f64,
}

/// Simulation settings outside the MPC configuration.
#[derive(Clone, Copy, Debug)]
pub struct CycleSettings {
    /// Number of strides (cycles).
    pub strides: usize,
    /// Recording interval (s).
    pub record_interval_s: f64,
    /// The period to start with, an index into [`CYCLE`] (0: DS1 from left heel strike).
    pub first_period: usize,
    /// Number of periods to run; `None`: four per stride.
    pub periods: Option<usize>,
}

impl CycleSettings {
    /// `strides` full cycles from left heel strike, recorded every `record_interval_s`.
    pub fn strides(strides: usize, record_interval_s: f64) -> Self {
        CycleSettings {
            strides,
            record_interval_s,
            first_period: 0,
            periods: None,
        }
    }

    /// Only period `index` of the cycle (0 = DS1, 1 = SS1, …) from the state it is given,
    /// recorded every `record_interval_s`.
    pub fn period(index: usize, record_interval_s: f64) -> Self {
        CycleSettings {
            strides: 1,
            record_interval_s,
            first_period: index,
            periods: Some(1),
        }
    }
}

/// Runs `settings.strides` cycles from `initial`; `progress(done, total)` after each period.
pub fn simulate(
    plant: &Plant,
    config: &MpcConfig,
    targets: &GaitTargets,
    initial: PlantState,
    settings: &CycleSettings,
    progress: &mut dyn FnMut(usize, usize),
) -> CycleResult {
    let mut state = initial.clone();
    let mut recorder = IntervalRecorder::new(settings.record_interval_s, state.t);
    let mut periods = Vec::new();
    let total = settings.periods.unwrap_or(4 * settings.strides);
    let mut completed = true;
    let max_state_jump = 0.0f64;
    // The torque the plant applied at the end of the last period, under its law.
    let mut previous_torque = None;
    // The state the run's last period ended in, sampled under its law.
    let mut final_sample = None;
    for index in 0..total {
        let (kind, lead) = CYCLE[(settings.first_period + index) % 4];
        let mut controller = period_controller(plant, config, targets, &state, kind, lead);
        // The last period of this kind whose coefficient blocks mean the same joints (legs
        // mirrored): on a passive stance ankle single support drives the stance knee instead.
        let joints = crate::mpc::law::lead_relative(controller.mpc_joints(), lead);
        controller.set_seed(
            periods
                .iter()
                .rev()
                .find(|p: &&PeriodResult| {
                    p.kind == kind
                        && crate::mpc::law::lead_relative(&p.mpc_joints, p.lead) == joints
                })
                .and_then(|p| p.first_plan.clone()),
        );
        controller.set_previous_torque(previous_torque);
        // From the second stride on: the same period's event state in the first stride.
        if index >= 4 {
            controller.set_first_stride_event(Some(periods[index % 4].end_state));
        }
        let mut result = controller.run(&mut state, &mut recorder);
        previous_torque = Some(controller.applied_torque(&state));
        if settings.periods.is_none() {
            stumble_test(plant, config, targets, &mut result);
        }
        let ok = matches!(result.end, PeriodEnd::Event { .. });
        if !ok || index + 1 == total {
            final_sample = Some(controller.sample(&state));
        }
        periods.push(result);
        progress(index + 1, total);
        if !ok {
            completed = false;
            break;
        }
    }
    // The plant state carries over untouched from one period to the next, so the jump should
    // be 0; it is measured from what each period recorded as its end and the next as its start.
    let max_state_jump = periods
        .windows(2)
        .map(|pair| {
            pair[0]
                .end_state
                .iter()
                .zip(&pair[1].start_state)
                .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()))
        })
        .fold(max_state_jump, f64::max);
    // The run's last state, the end of the plant step that found the last event (or the
    // failure), appended unless the recorder kept that step already.
    let mut samples = recorder.samples;
    if let Some(last) = final_sample
        && samples.last().is_none_or(|s| last.t > s.t)
    {
        samples.push(last);
    }
    CycleResult {
        periods,
        samples,
        initial,
        last: state,
        completed,
        max_state_jump,
    }
}

/// A single support that ended by a heel strike with a step shorter than
/// `mpc.stumble_step_fraction` of the step-length target ends the walk as a fall (a stumble):
/// the step is the swing heel's x minus the stance heel's x at heel strike, as the stride
/// metrics measure it, at the period's end state. [`simulate`] applies it to walks of whole
/// strides.
pub fn stumble_test(
    plant: &Plant,
    config: &MpcConfig,
    targets: &GaitTargets,
    result: &mut PeriodResult,
) {
    let fraction = config.mpc.stumble_step_fraction;
    let PeriodEnd::Event { time, point } = result.end else {
        return;
    };
    if result.kind != PeriodKind::SingleSupport || fraction <= 0.0 {
        return;
    }
    let (right, left) = heels_at_end(plant, result);
    let swing = crate::mpc::law::other(result.lead);
    let step = match swing {
        Side::Right => right[0] - left[0],
        Side::Left => left[0] - right[0],
    };
    if step < fraction * targets.step_length_m {
        result.end = PeriodEnd::Fell {
            time,
            reason: format!(
                "stumbled: a {step:.3} m {} step, under {:.0} % of the {:.3} m target",
                swing.name(),
                100.0 * fraction,
                targets.step_length_m
            ),
            touchdown: Some(point),
        };
    }
}

/// Positions of the heels (right, left) at a period's end state (m): the stride metrics' and
/// the stumble test's step lengths.
pub fn heels_at_end(plant: &Plant, period: &PeriodResult) -> ([f64; 2], [f64; 2]) {
    let q: crate::model::Vector = std::array::from_fn(|i| period.end_state[i]);
    let p = plant.contact_positions(&q);
    (p[0], p[2])
}

/// The nominal duration (s) of a period of `kind` in a cycle of `cycle_time_s`: double support
/// [`DOUBLE_SUPPORT_FRACTION`] of it, single support the rest of the half cycle.
pub fn nominal_duration(kind: PeriodKind, cycle_time_s: f64) -> f64 {
    match kind {
        PeriodKind::DoubleSupport => DOUBLE_SUPPORT_FRACTION * cycle_time_s,
        PeriodKind::SingleSupport => (0.5 - DOUBLE_SUPPORT_FRACTION) * cycle_time_s,
    }
}

/// The controller of a period of `kind` (DS leading foot / SS stance foot `lead`) starting at
/// `state`: its setup, joint split and base torques over the nominal duration.
pub fn period_controller<'a>(
    plant: &'a Plant,
    config: &'a MpcConfig,
    targets: &GaitTargets,
    state: &PlantState,
    kind: PeriodKind,
    lead: Side,
) -> PeriodController<'a> {
    let nominal = nominal_duration(kind, targets.cycle_time_s());
    let mass = plant.total_mass();
    let setup = period_setup(plant, config, targets, state, kind, lead, nominal, mass);
    let roles = JointRoles::of_period(kind, lead, config, &setup.torque_limits);
    let base = base_torques(kind, lead, &roles, state.t, nominal, mass);
    PeriodController::new(plant, setup, config, base, state.t + nominal, state)
}

/// The fixed data of one period starting at `state`.
#[allow(clippy::too_many_arguments)]
pub fn period_setup(
    plant: &Plant,
    config: &MpcConfig,
    targets: &GaitTargets,
    state: &PlantState,
    kind: PeriodKind,
    lead: Side,
    nominal: f64,
    mass: f64,
) -> PeriodSetup {
    let (points, _) = contact_points(plant.model(), &state.q, &state.qd);
    // The plant registers heel strike when the swing heel crosses y = 0; the sunk stance
    // heel's level would put the planned strike a few mm (7 ms) late.
    let ground_y = match kind {
        PeriodKind::DoubleSupport => points[crate::contact::heel_point(lead)][1].min(0.0),
        PeriodKind::SingleSupport => 0.0,
    };
    let mut joint_ranges: [[f64; 2]; crate::actuation::NJ] =
        std::array::from_fn(|j| plant.actuation.joint(j).normal_range_rad);
    if kind == PeriodKind::SingleSupport {
        // The swing leg's own bounds (soft rows, like the normal ranges). Knee and ankle
        // angles carry no clinical offset, so the default clinical options serve.
        let clinical = ClinicalOptions::default();
        let swing = crate::mpc::law::other(lead);
        let c = &config.constraints;
        if c.swing_knee_flexion_max_deg > 0.0 {
            // Knee flexion is negative in the model: the flexion bound is the lower one.
            let knee = crate::mpc::law::joint_index(JointKind::Knee, swing);
            let bound =
                clinical_deg_to_model(JointKind::Knee, c.swing_knee_flexion_max_deg, &clinical);
            joint_ranges[knee][0] = joint_ranges[knee][0].max(bound);
        }
        let ankle = crate::mpc::law::joint_index(JointKind::Ankle, swing);
        let [lo, hi] =
            clinical_range_to_model(JointKind::Ankle, c.swing_ankle_range_deg, &clinical);
        joint_ranges[ankle][0] = joint_ranges[ankle][0].max(lo);
        joint_ranges[ankle][1] = joint_ranges[ankle][1].min(hi);
        // The stance ankle's dorsiflexion bound (dorsiflexion is positive in the model too).
        let stance_ankle = crate::mpc::law::joint_index(JointKind::Ankle, lead);
        let dorsiflexion = clinical_deg_to_model(
            JointKind::Ankle,
            c.stance_ankle_dorsiflexion_max_deg,
            &clinical,
        );
        joint_ranges[stance_ankle][1] = joint_ranges[stance_ankle][1].min(dorsiflexion);
    }
    PeriodSetup {
        kind,
        lead,
        start_time: state.t,
        latest_end: state.t + config.mpc.max_duration_factor * nominal,
        step_length: targets.step_length_m,
        forward_velocity: targets.speed_mps,
        upward_velocity: targets.upward_velocity_mps,
        body_mass: mass,
        torque_limits: plant.actuation.torque_limits(),
        joint_ranges,
        ground_y,
        // Heel-off of the foot that rolls over: in normal gait at about 35 % GC, 60 % into
        // single support (Perry & Burnfield 2010, terminal stance); in double support the lag
        // heel is off already or leaves at once.
        heel_off_guess: match kind {
            PeriodKind::SingleSupport => state.t + 0.6 * nominal,
            PeriodKind::DoubleSupport => state.t + 0.25 * nominal,
        },
        nominal_duration: nominal,
        end_posture: match kind {
            PeriodKind::SingleSupport => targets.heel_strike_posture,
            PeriodKind::DoubleSupport => targets.toe_off_posture,
        },
        lead_toe_off_posture: targets.lead_toe_off_posture,
        first_stride_event: None,
    }
}

/// The internal model of a period pinned at `state` (for tests and studies).
pub fn internal_model(plant: &Plant, topology: Topology, state: &PlantState) -> InternalModel {
    InternalModel::new(
        plant.model().clone(),
        plant.actuation.clone(),
        topology,
        &state.q,
    )
}
