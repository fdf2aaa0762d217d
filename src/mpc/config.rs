//! MPC configuration: two presets (`default`, `faithful`) and TOML overrides.
//!
//! A configuration file names a preset and overrides any field:
//!
//! ```toml
//! configuration = "default"      # or "faithful": the thesis's setting
//! [mpc]
//! basis = "bspline"
//! [costs.single_support]
//! effort = 2e-4
//! ```
//!
//! Unknown fields are rejected; every number is checked for range, and errors name the file,
//! the field, the value and the allowed range.

use crate::solver::QpMethod;
use crate::subject::tomlpath::name_the_fields_range;
use crate::subject::{InputError, InputErrorKind, SourceContext, check_range};
use serde::{Deserialize, Serialize};

/// Which torque parameterisation the MPC joints use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BasisKind {
    /// Cubic B-splines fixed in absolute time over the period (the default: spans the horizon,
    /// exact warm starts, torque limits on the coefficients).
    Bspline,
    /// The thesis's discrete Laguerre network, re-anchored at every MPC step (Appendix A).
    Laguerre,
}

/// Which joints the MPC drives in double support.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DoubleSupportJoints {
    /// Thesis Table 3.1: both knees and ankles; PD on both hips.
    Thesis,
    /// The lag (next swing) leg's hip, knee and ankle and the lead knee and ankle; PD on the
    /// lead hip.
    SwingLeg,
    /// As `swing_leg`, but the lead knee on the stance-knee PD of single support (`[pd]
    /// knee_*`) instead of the MPC: the leg that takes the weight is held as it will be in
    /// single support, and its fold is not a cheap way (effort only) to the toe-off targets.
    /// Measured with `gait study strides`: 24, 6, 5, 21 strides of 30 per input against the
    /// `swing_leg` default's 19, 19, 21, 16 (docs/mpc.md).
    SwingLegStanceKneePd,
}

/// Which joint the MPC drives in single support in place of a stance ankle that has no
/// active torque (a condition's `torque_limit_nm = 0`: a prosthetic foot, a paralysed ankle).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PassiveStanceAnkle {
    /// The stance knee, taken off its PD: the MPC keeps a stance joint to steer the body
    /// over the foot with. Measured on the transtibial prosthesis (docs/mpc.md): 30 of 60
    /// strides over four inputs against 25, and every first step within 2 % of its target.
    StanceKnee,
    /// None: the ankle keeps its block, whose coefficients the zero torque limit fixes at 0
    /// (the thesis's split as it stands).
    Ankle,
}

/// How double support ends (thesis 4.2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ToeOffRule {
    /// Toe-off when the lag toe's vertical force reaches zero.
    LagToeUnloaded,
    /// ... and the lead toe is down (the lead foot flat).
    LagToeUnloadedLeadToeDown,
}

/// Whose velocity the velocity targets (double support at toe-off, single support at heel
/// strike) measure.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VelocityReference {
    /// The pelvis (the thesis's and Sun's target).
    #[default]
    Pelvis,
    /// The whole-body centre of mass: the pelvis alone can meet its target by whipping the
    /// legs while the body slows down.
    CenterOfMass,
}

/// The MPC loop and its numerical method.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MpcSettings {
    /// Step of the internal model (s); the thesis's is 5 ms.
    pub internal_step_s: f64,
    /// Control window: how long each plan is applied before re-planning (s).
    pub control_window_s: f64,
    /// Torque basis of the MPC joints.
    pub basis: BasisKind,
    /// Functions per MPC joint: B-spline control points per period, or Laguerre order M.
    pub basis_functions: usize,
    /// Laguerre scaling a (0 ≤ a < 1).
    pub laguerre_scaling: f64,
    /// Whether single support's end time (heel strike) is a decision variable (else fixed at
    /// the nominal duration, extended while the event has not come).
    pub free_end_time_single_support: bool,
    /// Whether double support's end time (toe-off) is a decision variable.
    pub free_end_time_double_support: bool,
    /// Which joints the MPC drives in double support.
    pub double_support_joints: DoubleSupportJoints,
    /// Which joint the MPC drives in single support in place of a stance ankle without
    /// active torque.
    #[serde(default = "passive_stance_ankle")]
    pub passive_stance_ankle: PassiveStanceAnkle,
    /// Whether base torque polynomials (fitted to normal-gait moments) are added.
    pub base_torques: bool,
    /// Longest period allowed, as a multiple of its nominal duration (the horizon's reach).
    pub max_duration_factor: f64,
    /// Shortest remaining horizon (s): the planned event is never closer than this.
    pub min_horizon_s: f64,
    /// SQP iteration cap at the first MPC step of a period.
    pub first_step_iterations: usize,
    /// SQP iteration cap at later steps.
    pub step_iterations: usize,
    /// A solve stops (status `Stalled`) once its plan has stayed above the usable violation
    /// (1e-3; only plans within it are applied) for this many iterations while the violation
    /// fell by less than 5 % (`solver::SqpSettings::stall_iterations`): such a solve would
    /// end unapplied at its iteration cap. 0 = off, the default.
    #[serde(default)]
    pub stall_iterations: usize,
    /// Wall-time cap of one MPC step's solve (s); the first step of a period gets four times
    /// as much. A safety net only: a cap that binds makes the result depend on the machine's
    /// speed, so the iteration caps decide, and the default is the largest value allowed,
    /// 600 s (2400 s for a first step). The slowest step measured takes 0.26 s with the
    /// default preset and 4.2 s with the faithful one (on the 2-core development VM), so the cap
    /// binds only on a machine some 500 times slower. At 30 s (before 0.3.2) the faithful
    /// preset's first single-support solve hit it under an emulation 50–60× slower, and an
    /// unoptimised build, 10–50× slower, could have too (docs/mpc.md).
    pub step_wall_time_s: f64,
    /// Whether single support plans its contact change (stance heel-off, or foot flat of a
    /// stance foot on its heel) inside the horizon, at a time that is a decision variable.
    #[serde(default = "yes")]
    pub single_support_switches: bool,
    /// Whether double support plans its contact change (lead foot flat, lag heel-off).
    #[serde(default = "yes")]
    pub double_support_switches: bool,
    /// Whether an unconverged plan that at least halves the running plan's constraint
    /// violation replaces it (else only feasible plans, violation ≤ 1e-3, are applied).
    #[serde(default)]
    pub apply_improving_plans: bool,
    /// A double-support recovery candidate for a lead foot that has left the ground after its
    /// heel strike (a heel that bounced off; the plant then has neither its heel nor its toe
    /// in contact), whose planned foot-flat height the other candidates may not reach: the
    /// running plan re-solved with the lead foot staying on its heel to the toe-off (the
    /// `lag_toe_unloaded` rule: no lead foot-flat switch and no lead-toe-down row at the
    /// toe-off; a flat lag foot still plans its heel-off). Tried after the other candidates,
    /// within `recovery_solves`; like them only with the B-spline basis and
    /// `recovery_iterations` > 0, and not when `toe_off_rule` is `lag_toe_unloaded` already.
    /// Off by default (docs/mpc.md, stop 34).
    #[serde(default)]
    pub airborne_lead_recovery: bool,
    /// SQP iteration cap of a recovery solve: when a step's solve gives no plan that may be
    /// applied, it is solved again from other starting points (the plan the plant is
    /// running, when the step started from an unapplied result; the first plan of the
    /// previous period of the same kind, which the symmetry of gait makes a good guess; with
    /// `airborne_lead_recovery`, the running plan with an airborne lead foot kept on its
    /// heel), each with this cap. 0: no recovery (the thesis's loop).
    #[serde(default = "recovery_iterations")]
    pub recovery_iterations: usize,
    /// At most this many recovery solves per period (they cost wall time only when the loop
    /// is in trouble).
    #[serde(default = "recovery_solves")]
    pub recovery_solves: usize,
    /// Solve a period's second step like its first (the default trust region, the recovery
    /// iteration cap, the first step's wall-time cap) instead of from the previous step's
    /// trust region with `step_iterations`: it meets the largest model–plant mismatch, the
    /// plant's compliant impact against the prediction's plastic one just after a heel strike
    /// (measured: warm starts infeasible by 2 body weights that 8 iterations from the carried
    /// trust radius 1e-3 could not repair; docs/mpc.md).
    #[serde(default)]
    pub fresh_second_step: bool,
    /// Solve a period's first step also from the previous same-kind period's first plan (the
    /// recovery starting point, with the recovery iteration cap) even when the primary
    /// solve's plan may be applied, and apply the feasible one with the lower objective
    /// (status "… (lower objective from previous period)" when the seed's wins): first solves
    /// from the normal-moment guess can end in local optima with costs 10–100× the best
    /// (measured, docs/mpc.md). Acts only with the B-spline basis, `recovery_iterations` > 0
    /// and a previous period of the same kind; the extra solve is not charged to
    /// `recovery_solves`.
    #[serde(default)]
    pub first_step_seed_start: bool,
    /// A walk of whole strides ends as a fall (a stumble) at a heel strike whose step is
    /// shorter than this fraction of the step-length target: the controller has lost the gait
    /// (shuffling steps of 0.1–0.2 m, the body slowing to a stop or moving backwards, were
    /// counted as completed strides before; docs/mpc.md). 0: no such test.
    #[serde(default = "stumble_step_fraction")]
    pub stumble_step_fraction: f64,
    /// A period ends as a fall when the hip (the pelvis point) comes below this fraction of
    /// the leg length (thigh + shank, the mean of the two legs) above the ground. Chosen: in
    /// walking the hip stays within a few centimetres of its height in standing (a
    /// vertical excursion of about 5 cm; Perry & Burnfield, Gait Analysis, 2nd ed., 2010), and
    /// even a deep crouch (knees at 60°) keeps it above about 0.75 of the leg length, so 0.55
    /// is a collapse, not a walk.
    #[serde(default = "fall_hip_height_fraction")]
    pub fall_hip_height_fraction: f64,
    /// A period ends as a fall when the trunk (HAT) tilts from upright by more than this angle
    /// (rad; 1.0 rad = 57°). Chosen: the trunk moves a few degrees in walking (Perry &
    /// Burnfield 2010), so this is a fall, not a lean.
    #[serde(default = "fall_trunk_tilt_rad")]
    pub fall_trunk_tilt_rad: f64,
    /// Proportional gain (N·m/rad) with which the plant's MPC joints track the applied plan's
    /// predicted joint angles between re-plans (`law::PlannedPath`); 0 with a zero
    /// `tracking_kd_nms_per_rad`: pure feed-forward, the thesis's loop.
    #[serde(default)]
    pub tracking_kp_nm_per_rad: f64,
    /// Derivative gain (N·m·s/rad) of that tracking.
    #[serde(default)]
    pub tracking_kd_nms_per_rad: f64,
    /// Initial guess of every basis coefficient at a period's first step (N·m); 0 by default.
    /// The thesis's Fig. 4.7 scales its Laguerre initial guess by 1 and 100
    /// (`gait study actuation`).
    #[serde(default)]
    pub initial_coefficient_nm: f64,
    /// B-spline basis only: start each period's plan from the normal-gait joint moments
    /// (`subjects/normative/`, scaled by body mass; the same fits as the base torques) sampled
    /// at the control points, clamped to the torque limits, instead of the constant
    /// `initial_coefficient_nm`. An initial guess only: the torque stays the plan's.
    #[serde(default)]
    pub initial_guess_normal_moments: bool,
    /// Give each QP subproblem only the inequality rows that can be active inside the step
    /// box (`QpSettings::screen_inactive_rows`): the same QP optimum, about half the wall
    /// time, but a different point of a flat optimal set, so the closed loop changes
    /// (measured in docs/mpc.md: off by default).
    #[serde(default)]
    pub screen_qp_rows: bool,
    /// Which interior point solves the SQP's QP subproblems: `"dense_interior_point"`
    /// (the default since 0.2.0; `solver::ipm`: the elastic slacks eliminated row by row, one
    /// n×n Cholesky per iteration; the same QP and tolerances, cycles 3.6–6.9× faster) or
    /// `"clarabel"` (the faithful preset's, and the default before 0.2.0; measured in
    /// docs/mpc.md).
    #[serde(default)]
    pub qp_method: QpMethod,
    /// When the trust region admits a step that removes the linearised infeasibility
    /// entirely, the SQP's penalty step must remove it too (N&W Algorithm 18.5 as written;
    /// `SqpSettings::exact_feasibility_steering`). Off by default: the step need only reach
    /// the fraction ε₁ of the best decrease, the rule N&W give for the case where full
    /// feasibility is out of reach. With accurate QPs the exact rule drove the penalty from
    /// 10 to 1e5 in one iteration of Subject 1 normal's first solve, which then crawled to a
    /// plan of objective 1134 against 0.43 (docs/mpc.md). The faithful preset keeps it on.
    #[serde(default)]
    pub exact_feasibility_steering: bool,
    /// Trust radius (the SQP's scaled max-norm) below which a solve stops as making no
    /// progress. Default 1e-6: solves whose region has collapsed stop instead of crawling
    /// (Subject 2's one cycle 14.9 → 9.7 s; its second single support's first solve spent
    /// 279 of 300 iterations at radii below 1e-6 moving the plan by 1.2e-6 in all). Five
    /// strides over four inputs (the nominal one and three at an upward-velocity target of
    /// about 0) 19, 15, 15, 15 of 30 against 18, 14, 15, 13 with the solver's own 1e-10 (the
    /// faithful preset's); IC study 15 of 20 instead of 16 (docs/mpc.md).
    #[serde(default = "default_trust_radius_min")]
    pub trust_radius_min: f64,
}

fn default_trust_radius_min() -> f64 {
    1e-6
}

fn solver_trust_radius_min() -> f64 {
    crate::solver::SqpSettings::default().trust_radius_min
}

fn any_ankle_angle() -> [f64; 2] {
    [-90.0, 90.0]
}

fn any_dorsiflexion() -> f64 {
    90.0
}

fn recovery_iterations() -> usize {
    40
}

fn recovery_solves() -> usize {
    6
}

fn clearance_catch_up() -> f64 {
    0.03
}

fn late_stance_window() -> f64 {
    0.05
}

fn toe_height_at_heel_strike() -> f64 {
    0.03
}

fn yes() -> bool {
    true
}

/// The default [`PassiveStanceAnkle`].
fn passive_stance_ankle() -> PassiveStanceAnkle {
    PassiveStanceAnkle::StanceKnee
}

fn stumble_step_fraction() -> f64 {
    0.5
}

fn fall_hip_height_fraction() -> f64 {
    0.55
}

fn fall_trunk_tilt_rad() -> f64 {
    1.0
}

/// PD control of the joints the MPC does not drive (thesis Table 3.1): the HAT through the
/// hip(s), and in single support the stance knee (unless the stance ankle has no active
/// torque and `mpc.passive_stance_ankle` hands the MPC that knee).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PdSettings {
    /// HAT uprightness through the hip(s): τ = K·θ_hat + D·θ̇_hat (N·m/rad).
    pub hat_kp_nm_per_rad: f64,
    /// (N·m·s/rad).
    pub hat_kd_nms_per_rad: f64,
    /// HAT target angle (deg, positive leaning back).
    pub hat_target_deg: f64,
    /// Stance knee in single support: τ = −K·(knee − target) − D·knee rate (N·m/rad); not
    /// on a passive stance ankle with `mpc.passive_stance_ankle = "stance_knee"`.
    pub knee_kp_nm_per_rad: f64,
    /// (N·m·s/rad).
    pub knee_kd_nms_per_rad: f64,
    /// Stance knee target, clinical flexion (deg).
    pub knee_flexion_target_deg: f64,
    /// Time constant of the bumpless handover of a PD joint at a period's start (s;
    /// [`crate::mpc::law::Handover`]): the difference between the torque the joint had under
    /// the previous period's law and its PD torque decays with it, instead of jumping (the
    /// new stance knee's PD jumps by 100–190 N·m at toe-off otherwise). About a muscle's
    /// deactivation time constant (40 ms; Zajac 1989). Not in the thesis; 0 = off.
    #[serde(default)]
    pub handover_time_constant_s: f64,
}

/// Weights of the single-support cost terms.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SingleSupportCosts {
    /// Sun target: (step length − target)² at heel strike (1/m²).
    pub step_length: f64,
    /// (pelvis forward velocity at heel strike − walking speed)² (s²/m²): keeps the pelvis
    /// from running ahead of the feet over single support, which a step-length target alone
    /// allows (not in the thesis; 0 in the faithful preset).
    #[serde(default)]
    pub forward_velocity: f64,
    /// Whose velocity `forward_velocity` measures.
    #[serde(default)]
    pub velocity_reference: VelocityReference,
    /// (duration − nominal)² (1/s²), the nominal being 40 % of the cycle 2L/v that the step
    /// length and speed targets imply (not in the thesis; 0 in the faithful preset).
    #[serde(default)]
    pub duration: f64,
    /// Dynamic effort Σ τ² Δt over the active joint torques (1/(N²·m²·s)), thesis eq. 3.3.
    pub effort: f64,
    /// Work on the COM: Σ (ΔE_COM)² per step, thesis eq. 3.1–3.2 (1/J²).
    pub com_work: f64,
    /// Fatigue Σ |τ/τ_max|³ Δt (Ackermann & van den Bogert 2010) (1/s).
    pub fatigue: f64,
    /// Σ (angle − normal-gait angle)² of the swing leg's hip, knee and ankle at heel strike
    /// (1/rad²): the leg lands as in normal gait, so the next period starts from a state it
    /// can walk on (not in the thesis; 0 in the faithful preset).
    #[serde(default)]
    pub end_posture: f64,
    /// Foot placement: max(0, swing heel x − COM x at heel strike − `foot_placement_max` ·
    /// step length target)² (1/m²): the foot must not land too far ahead of the body, whatever
    /// the step from the stance heel. Foot placement relative to the centre of mass is how
    /// walking stabilises itself (Hof, Gazendam & Sinke 2005, J. Biomech. 38:1–8); a
    /// step-length target alone lets the feet drift ahead of the body stride by stride until
    /// the body cannot vault the stance leg. One-sided, so that the first strides from the
    /// initial state (0.2–0.4 step lengths) and the steady ones are not pulled. Default 0
    /// (off). Measured with `gait study strides` (four inputs, 30 strides each): 1e6 beyond
    /// 0.40 L completed 24, 18, 20, 19 strides against the default's 19, 19, 21, 16 but
    /// only 19 of the 24 first cycles within every bound; beyond 0.45 L 16, 14, 7, 19 (docs/mpc.md).
    #[serde(default)]
    pub foot_placement: f64,
    /// The largest swing-heel lead over the COM at heel strike before `foot_placement`
    /// applies, as a fraction of the step length target. Measured in the default's
    /// five-stride runs: the steady strides land at 0.42–0.51, the failing ones at 0.68–1.16
    /// (docs/mpc.md); default 0.6.
    #[serde(default = "foot_placement_max")]
    pub foot_placement_max: f64,
    /// Torque continuity: Σ over the MPC joints of (τ_j(t₀) − τ_applied,j)² (1/(N·m)²), the
    /// new plan's torque at the step's start against the active torque the plant applies
    /// there under the running law (at a period's first step, the previous period's law).
    /// Without it each period's first plan starts from its own torques: jumps of 50–270 N·m
    /// at every toe-off and heel strike in the default's runs, where muscles need tens of
    /// milliseconds to change force (activation and deactivation time constants of about 10
    /// and 40 ms; Zajac 1989, Crit. Rev. Biomed. Eng. 17:359–411). Not in the thesis; 0 = off.
    #[serde(default)]
    pub torque_continuity: f64,
    /// The first stride as the orbit to return to: from the second stride on, Σ (qᵢ(T) −
    /// qᵢ*)² over the heel-strike state's pelvis height, trunk angle and six joint angles
    /// (1/m², 1/rad²) plus `first_stride_velocity_scale` times Σ (q̇ᵢ(T) − q̇ᵢ*)² over its nine
    /// velocities, where * is the plant's state at the same heel strike of the first stride
    /// (at the end of the 0.1 ms plant step in which it was found, so the velocities are
    /// those a fraction of a millisecond into the compliant impact; the horizontal position
    /// is free). An event-to-event return map to a cycle the model
    /// has walked, as periodic-orbit control of walking robots uses (Westervelt, Grizzle &
    /// Koditschek 2003, IEEE Trans. Autom. Control 48:42–56); the later strides otherwise
    /// sink and slow (docs/mpc.md, section "Five strides"). The first stride, and so every single cycle, is
    /// unchanged. Not in the thesis (0 in the faithful preset). Default 1e3, measured with
    /// `gait study strides` over twelve inputs (version 0.1.0): 249 of 360 strides, 122 within
    /// every bound, against 190 and 103 with 0 (docs/mpc.md).
    #[serde(default)]
    pub first_stride_state: f64,
    /// The velocities' weight in `first_stride_state` relative to the positions' (s²): 0.01
    /// weighs a 1 rad/s velocity error as a 0.1 rad angle error.
    #[serde(default = "first_stride_velocity_scale")]
    pub first_stride_velocity_scale: f64,
}

fn foot_placement_max() -> f64 {
    0.6
}

fn first_stride_velocity_scale() -> f64 {
    0.01
}

/// Weights of the double-support cost terms.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DoubleSupportCosts {
    /// Sun target: (pelvis forward velocity at toe-off − target)² (s²/m²).
    pub forward_velocity: f64,
    /// Thesis target: (pelvis upward velocity at toe-off − target)² (s²/m²).
    pub upward_velocity: f64,
    /// Whose velocity the two velocity targets measure.
    #[serde(default)]
    pub velocity_reference: VelocityReference,
    /// Dynamic effort, as in single support.
    pub effort: f64,
    /// Work on the COM, as in single support.
    pub com_work: f64,
    /// Fatigue, as in single support.
    pub fatigue: f64,
    /// Σ (angle − normal-gait angle)² of the lag leg's hip, knee and ankle at toe-off (1/rad²).
    #[serde(default)]
    pub end_posture: f64,
    /// (v_orbit − walking speed)² at toe-off (s²/m²), with
    /// v_orbit = (ẋ_c² − (g/z_c)·(x_c − x_heel)² − v²)/(2v) + v ≈ √(2 E_orbit): the speed at
    /// which a linear inverted pendulum on the lead heel, started from the COM's state at
    /// toe-off (position x_c, height z_c above the ground, velocity ẋ_c), would pass over the
    /// heel (its orbital energy E_orbit = ½ẋ² − g/(2z)·d², Kajita et al. 2001, IEEE/RSJ IROS
    /// "The 3D linear inverted pendulum mode"). Unlike `forward_velocity` it asks for more
    /// speed the further the COM is behind the new stance heel at toe-off, which the single
    /// support must then vault. Not in the thesis; 0 (off) by default: 1e2 completed 9, 18,
    /// 14, 14 of the strides study's 30 strides per input against the default's 19, 19,
    /// 21, 16 (docs/mpc.md).
    #[serde(default)]
    pub orbital_velocity: f64,
    /// (lead knee − normal gait's)² at toe-off (1/rad²), the target the normative knee at
    /// the double-support fraction of the leading leg's cycle (Winter: about 20° of flexion
    /// at 10 % GC; 19.8° for Subject 2): limits the weight-acceptance flexion of the new stance knee, which
    /// otherwise lowers the COM in double support (cheaply, for the velocity targets) and
    /// leaves the single support to lift it again. Not in the thesis; 0 (off) by default: 1e2
    /// completed 19, 13, 18, 18 of the strides study's 30 strides per input against the
    /// default's 19, 19, 21, 16 (docs/mpc.md). Under the `swing_leg_stance_knee_pd` split the
    /// lead knee is on PD, and this target acts only through the other joints.
    #[serde(default)]
    pub lead_knee: f64,
    /// Torque continuity, as in single support (1/(N·m)²).
    #[serde(default)]
    pub torque_continuity: f64,
}

/// Cost weights per period.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Costs {
    /// Single support.
    pub single_support: SingleSupportCosts,
    /// Double support.
    pub double_support: DoubleSupportCosts,
}

impl Costs {
    /// The torque-continuity weight of a period of `kind` (1/(N·m)²; 0: off).
    pub fn torque_continuity(&self, kind: crate::mpc::PeriodKind) -> f64 {
        match kind {
            crate::mpc::PeriodKind::SingleSupport => self.single_support.torque_continuity,
            crate::mpc::PeriodKind::DoubleSupport => self.double_support.torque_continuity,
        }
    }
}

/// Constraints of the MPC problems.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstraintSettings {
    /// Swing toe clearance kept in mid-swing (m).
    pub toe_clearance_m: f64,
    /// Height of the swing toe above the ground at heel strike (m): the foot lands on its heel
    /// (normal gait: the sole about 20° to the ground at initial contact, the toe 5–10 cm up;
    /// Perry & Burnfield 2010).
    #[serde(default = "toe_height_at_heel_strike")]
    pub toe_height_at_heel_strike_m: f64,
    /// Swing heel clearance kept in mid-swing (m).
    pub heel_clearance_m: f64,
    /// Time over which the clearances ramp in after toe-off and out before heel strike (s).
    pub clearance_ramp_s: f64,
    /// Time over which a swing point that starts a step below its clearance gets it back
    /// (s); 0 = off. When the plant's swing heel or toe is lower at the step's start than the
    /// clearance asks there, the clearance rows ramp in from the ground at the step's start
    /// to their full value this much later, as after a toe-off, instead of asking for the
    /// full clearance at the first node, a few milliseconds ahead, where no torque can lift
    /// the foot in time: that solve fails, and the plant runs on a stale plan that lets the
    /// foot sink further (IC trial 16 dragged its swing toe for 19 ms that way; docs/mpc.md,
    /// stop 35). The rows still ask for the point to stay above the ground at every node;
    /// the ramp starts afresh at each step. Default 0.03, chosen by measurement against 0
    /// (off; 0.4.4), 0.02 and 0.05: all four keep the six single cycles within every bound,
    /// and 0.03 is the only one with 15 of the IC study's 20 trials at the target (0: 13;
    /// 0.02 and 0.05: 14), walking as many strides over sixteen inputs as off or more. The
    /// faithful preset has none (0).
    #[serde(default = "clearance_catch_up")]
    pub clearance_catch_up_s: f64,
    /// Smallest vertical force at each pinned contact point before the period's end (N).
    pub min_normal_force_n: f64,
    /// Single support: the stance foot's total vertical force at least this fraction of body
    /// weight over the last `late_stance_window_s` before the planned heel strike (0 = off).
    /// In normal gait the stance leg carries about one body weight through the opposite heel
    /// strike (the vertical ground reaction's second peak, about 1.1 body weights near 50 %
    /// of the cycle; Perry & Burnfield 2010, ch. 2; Winter 2009, ch. 5); without a bound the
    /// plans let it unload to 3–60 % of body weight before the first heel strike, the body
    /// nearly in free fall onto the new leg (docs/mpc.md).
    #[serde(default)]
    pub late_stance_force_fraction: f64,
    /// The window of `late_stance_force_fraction` (s): the prediction's last
    /// round(window / `mpc.internal_step_s`) nodes.
    #[serde(default = "late_stance_window")]
    pub late_stance_window_s: f64,
    /// Friction coefficient the planned ground forces respect.
    pub friction_coefficient: f64,
    /// Path constraints at every n-th internal-model node.
    pub path_node_stride: usize,
    /// Joint-angle and torque limits at every n-th node (and the last).
    pub limit_node_stride: usize,
    /// How far below the pinned points' level the other foot points may be planned (m): the
    /// plant's compliant contact sinks about this much under load.
    pub ground_tolerance_m: f64,
    /// Whether the step length target is also an equality at heel strike (thesis 4.1.2).
    pub step_length_equality: bool,
    /// Single support: the swing heel at least this fraction of the step-length target ahead
    /// of the stance heel at heel strike (an inequality; 0 = off). Rules out the plans that put
    /// the foot down early, a local optimum of the first solve of a period.
    #[serde(default)]
    pub min_step_fraction: f64,
    /// Single support: the heel of a stance foot on its toe is kept above the ground by a soft
    /// row (penalised, 1 cm costing as much as a joint 1 rad out of range; docs/mpc.md)
    /// instead of a hard one. The compliant plant may put that heel down again, the
    /// prediction cannot (it has no toe-to-flat switch), so with a rigid ankle orthosis the
    /// hard row can make a plan locally infeasible. Default false (measured: the AFO runs
    /// walk more of five strides with it, the normal ones fewer).
    #[serde(default)]
    pub soft_stance_heel: bool,
    /// The toe of a foot on its heel (after a heel strike) reaches the ground at the
    /// predicted foot-flat switch by a soft row (1 cm above the ground costing as much as a
    /// joint 1 rad out of range) instead of a hard one. A toe that cannot come down in time
    /// left whole periods without a usable plan (Subject 4 AFO's third double support: 0 of 7
    /// steps applied, the toe 4 cm up at the switch; docs/mpc.md). Default false.
    #[serde(default)]
    pub soft_toe_down_height: bool,
    /// Single support: the largest knee flexion of the swing leg (clinical degrees), a soft
    /// row like the normal ranges; 0 = the joint's normal range only. Normal gait peaks at
    /// about 60–65° in initial/mid swing (Perry & Burnfield 2010, ch. 4; Winter 1991); without
    /// a swing bound the plans flex the swing knee to 120–140°, the normal range's end
    /// (docs/mpc.md).
    #[serde(default)]
    pub swing_knee_flexion_max_deg: f64,
    /// Single support: the swing ankle's range [plantarflexion, dorsiflexion] (clinical
    /// degrees, dorsiflexion positive), soft, within the joint's normal range; the default
    /// [−90, 90] leaves the normal range alone. Normal gait: about −20° at toe-off, back to
    /// neutral by mid swing (Perry & Burnfield 2010).
    #[serde(default = "any_ankle_angle")]
    pub swing_ankle_range_deg: [f64; 2],
    /// Single support: the stance ankle's largest dorsiflexion (clinical degrees), a soft row
    /// like the normal ranges; 90 leaves the normal range (29.8°) alone. In normal gait the
    /// stance ankle dorsiflexes to about 10° in terminal stance, where the heel rises (Perry &
    /// Burnfield 2010, ch. 4; Winter 2009): without a bound a plan may keep the stance heel
    /// down to the heel strike, the ankle on its passive limit at 30° and the body dropping
    /// over the flat foot (docs/mpc.md). Like the normal ranges, it acts only with
    /// `joint_limits`.
    #[serde(default = "any_dorsiflexion")]
    pub stance_ankle_dorsiflexion_max_deg: f64,
    /// Largest speed of the swing heel (each of forward and downward) at heel strike (m/s).
    /// Default 1.0, chosen by measurement: with 5.0 (no bound in effect) hard landings made the
    /// compliant heel bounce and the trailing foot lift at once; the six 5-stride runs
    /// (Subjects 1, 2, 4, normal and AFO) completed 14 strides with 5.0 and none of them all
    /// five, 14 with 1.0 and Subject 4 normal all five, 11 with 0.5 (docs/mpc.md). The
    /// faithful preset has no such bound (5.0).
    pub heel_strike_speed_mps: f64,
    /// Largest angular speed of the swing knee at heel strike (rad/s, either direction), a
    /// soft row; 0 = off. In normal gait the knee reaches initial contact nearly extended
    /// with its extension braked by the hamstrings in terminal swing, and starts to flex
    /// (loading response) only after contact (Perry & Burnfield 2010, ch. 4; Winter 2009,
    /// ch. 4): its rate at contact is a few rad/s at most. Without a bound a plan may snap
    /// the knee into hyperextension at 13 rad/s as the heel lands (Subject 2 AFO's first
    /// left heel strike: the heel bounced off after 2 ms and the double support that
    /// followed stood on the right toe alone). Off by default: with 10 rad/s the twelve
    /// inputs' five-stride runs walked 241 strides against 258 (docs/mpc.md, section "Five strides").
    #[serde(default)]
    pub swing_knee_rate_at_heel_strike_radps: f64,
    /// How far below the ground a single support's plan puts the swing heel at its end (m).
    /// The plant registers heel strike when the heel crosses the ground; a plan that ends
    /// with the heel exactly there leaves the strike to millimetres of model error (the
    /// internal model's rigid stance foot against the plant's compliant one), and a heel
    /// that stays a millimetre up runs the plan past its end (held steps, a re-plan, a short
    /// or late step). Aiming a few millimetres low makes the strike fall just before the
    /// planned end, as a swing trajectory aimed below the contact surface does on legged
    /// robots. Default 0.004, chosen by measurement with the stop-26 default: 0, 2, 4 and
    /// 6 mm in docs/mpc.md; the faithful preset's 0.
    #[serde(default)]
    pub heel_strike_depth_m: f64,
    /// How double support ends.
    pub toe_off_rule: ToeOffRule,
    /// Whether joint angles are kept inside their normal ranges at the path nodes.
    pub joint_limits: bool,
    /// Whether the MPC joints' torques are kept inside their limits at the path nodes.
    pub torque_limits: bool,
}

/// Targets. Step length and speed both absent: the subject's measured gait gives them; one
/// of them given: the other follows by the walk ratio (`run::prepare`).
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Targets {
    /// Step length (m).
    pub step_length_m: Option<f64>,
    /// Walking speed, the pelvis forward velocity target at toe-off (m/s).
    pub speed_mps: Option<f64>,
    /// Upward velocity target at toe-off (m/s; of the COM or the pelvis, as
    /// `costs.double_support.velocity_reference` says). Absent, the default: from normal gait
    /// (`cycle::upward_velocity_at_toe_off`: −0.0086 m/s for Subject 2); a value replaces
    /// that one (it is not an offset; 0 asks for exactly 0).
    pub upward_velocity_mps: Option<f64>,
}

/// The first line of a run folder's `config.toml` (the configuration the run resolved to;
/// `run::config_toml` writes it).
pub const RESOLVED_HEADER: &str = "# Resolved MPC configuration of this run";

/// The run a resolved configuration was written for, as its first line names it:
/// `RESOLVED_HEADER (subject S, condition C, N stride(s)), written by gait X.`
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ResolvedRun {
    /// The subject's id.
    pub subject: String,
    /// The condition's name.
    pub condition: String,
    /// Strides requested.
    pub strides: usize,
}

impl ResolvedRun {
    /// The first line of a run's `config.toml` (without the line break), written by gait
    /// `version`.
    pub fn header_line(&self, version: &str) -> String {
        format!(
            "{RESOLVED_HEADER} (subject {}, condition {}, {} stride(s)), written by gait {version}.",
            self.subject, self.condition, self.strides
        )
    }

    /// The run named by the first line of `text`, when it is a resolved configuration's
    /// (`header_line`'s form; the version part may be absent, as before 0.3.0).
    pub fn from_text(text: &str) -> Option<ResolvedRun> {
        ResolvedHeader::read(text)?.run
    }
}

/// A resolved configuration's first line, read once: the run it names and the version that
/// wrote it (either may be absent from an older or edited line).
struct ResolvedHeader<'a> {
    run: Option<ResolvedRun>,
    written_by: Option<&'a str>,
}

impl<'a> ResolvedHeader<'a> {
    /// The header of `text`, when its first line begins with [`RESOLVED_HEADER`].
    fn read(text: &'a str) -> Option<Self> {
        let rest = text.lines().next()?.strip_prefix(RESOLVED_HEADER)?;
        let run = (|| {
            let inner = rest.strip_prefix(" (subject ")?;
            let (subject, inner) = inner.split_once(", condition ")?;
            let (condition, inner) = inner.split_once(", ")?;
            let (strides, _) = inner.split_once(" stride(s))")?;
            Some(ResolvedRun {
                subject: subject.to_string(),
                condition: condition.to_string(),
                strides: strides.parse().ok()?,
            })
        })();
        let written_by = rest
            .split_once("written by gait ")
            .map(|(_, version)| version.trim_end().trim_end_matches('.'));
        Some(ResolvedHeader { run, written_by })
    }
}

/// Every leaf of `resolved` that `written` lacks, as (`prefix` + dotted path, value).
fn collect_missing(
    resolved: &toml::Table,
    written: &toml::Table,
    prefix: &str,
    missing: &mut Vec<(String, String)>,
) {
    for (key, value) in resolved {
        let path = format!("{prefix}{key}");
        match (value, written.get(key)) {
            (toml::Value::Table(section), Some(toml::Value::Table(present))) => {
                collect_missing(section, present, &format!("{path}."), missing);
            }
            (toml::Value::Table(section), None) => {
                collect_missing(section, &toml::Table::new(), &format!("{path}."), missing);
            }
            (_, None) => missing.push((path, value.to_string())),
            _ => {}
        }
    }
}

/// The complete MPC configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MpcConfig {
    /// The preset the file started from: `default` or `faithful`.
    pub configuration: String,
    /// Loop and method.
    pub mpc: MpcSettings,
    /// PD joints.
    pub pd: PdSettings,
    /// Cost weights.
    pub costs: Costs,
    /// Constraints.
    pub constraints: ConstraintSettings,
    /// Targets.
    #[serde(default)]
    pub targets: Targets,
}

impl MpcConfig {
    /// The default configuration: what works best, with the evidence in `docs/mpc.md`.
    ///
    /// PD gains from the single-support feasibility probe that preceded this project (`docs/mpc.md`): τ = 800·θ_hat + 80·θ̇_hat on the
    /// stance hip, τ = −600·(knee − 5°) − 40·knee rate on the stance knee.
    pub fn default_preset() -> Self {
        MpcConfig {
            configuration: "default".into(),
            mpc: MpcSettings {
                internal_step_s: 0.005,
                control_window_s: 0.01,
                basis: BasisKind::Bspline,
                basis_functions: 8,
                laguerre_scaling: 0.8,
                free_end_time_single_support: true,
                free_end_time_double_support: false,
                double_support_joints: DoubleSupportJoints::SwingLeg,
                passive_stance_ankle: passive_stance_ankle(),
                base_torques: false,
                max_duration_factor: 1.6,
                min_horizon_s: 0.04,
                first_step_iterations: 300,
                step_iterations: 8,
                stall_iterations: 0,
                step_wall_time_s: 600.0,
                apply_improving_plans: false,
                airborne_lead_recovery: false,
                recovery_iterations: 40,
                recovery_solves: 6,
                fresh_second_step: true,
                first_step_seed_start: false,
                stumble_step_fraction: stumble_step_fraction(),
                fall_hip_height_fraction: fall_hip_height_fraction(),
                fall_trunk_tilt_rad: fall_trunk_tilt_rad(),
                tracking_kp_nm_per_rad: 0.0,
                tracking_kd_nms_per_rad: 0.0,
                initial_coefficient_nm: 0.0,
                initial_guess_normal_moments: true,
                screen_qp_rows: false,
                qp_method: QpMethod::DenseInteriorPoint,
                exact_feasibility_steering: false,
                trust_radius_min: default_trust_radius_min(),
                single_support_switches: false,
                double_support_switches: true,
            },
            pd: PdSettings {
                hat_kp_nm_per_rad: 800.0,
                hat_kd_nms_per_rad: 80.0,
                hat_target_deg: 0.0,
                knee_kp_nm_per_rad: 600.0,
                knee_kd_nms_per_rad: 40.0,
                knee_flexion_target_deg: 5.0,
                handover_time_constant_s: 0.0,
            },
            costs: Costs {
                single_support: SingleSupportCosts {
                    // 1e5, not 1e4, by measurement (docs/mpc.md): IC study 11 of 17 at the
                    // target instead of 6, single-cycle suite 58 of 58 either way (steps within
                    // 0.5 % instead of 4 %), five strides 19 instead of 22 of 30; 1e6: IC 12,
                    // suite 53.
                    step_length: 1.0e5,
                    forward_velocity: 1.0e3,
                    velocity_reference: VelocityReference::CenterOfMass,
                    duration: 1.0e4,
                    effort: 1.0e-3,
                    com_work: 0.0,
                    fatigue: 0.0,
                    end_posture: 1.0e3,
                    foot_placement: 0.0,
                    foot_placement_max: foot_placement_max(),
                    torque_continuity: 0.0,
                    // 1e3 by measurement (version 0.1.0, docs/mpc.md): five strides over twelve
                    // inputs 249 of 360 (122 within every bound) against 190 (103) without;
                    // the single cycles are the same.
                    first_stride_state: 1.0e3,
                    first_stride_velocity_scale: first_stride_velocity_scale(),
                },
                double_support: DoubleSupportCosts {
                    forward_velocity: 1.0e3,
                    upward_velocity: 1.0e3,
                    velocity_reference: VelocityReference::CenterOfMass,
                    effort: 1.0e-3,
                    com_work: 0.0,
                    fatigue: 0.0,
                    end_posture: 0.0,
                    orbital_velocity: 0.0,
                    lead_knee: 0.0,
                    torque_continuity: 0.0,
                },
            },
            constraints: ConstraintSettings {
                toe_clearance_m: 0.01,
                toe_height_at_heel_strike_m: 0.03,
                heel_clearance_m: 0.01,
                clearance_ramp_s: 0.06,
                clearance_catch_up_s: clearance_catch_up(),
                min_normal_force_n: 10.0,
                late_stance_force_fraction: 0.0,
                late_stance_window_s: late_stance_window(),
                friction_coefficient: 0.8,
                path_node_stride: 3,
                limit_node_stride: 10,
                ground_tolerance_m: 0.003,
                step_length_equality: false,
                min_step_fraction: 0.0,
                soft_stance_heel: false,
                soft_toe_down_height: false,
                swing_knee_flexion_max_deg: 0.0,
                swing_ankle_range_deg: any_ankle_angle(),
                stance_ankle_dorsiflexion_max_deg: any_dorsiflexion(),
                heel_strike_speed_mps: 1.0,
                swing_knee_rate_at_heel_strike_radps: 0.0,
                heel_strike_depth_m: 0.004,
                toe_off_rule: ToeOffRule::LagToeUnloadedLeadToeDown,
                joint_limits: true,
                torque_limits: true,
            },
            targets: Targets::default(),
        }
    }

    /// The thesis's configuration (3.2–3.3, Appendix A): Laguerre M = 6, a = 0.8 at 5 ms,
    /// re-anchored at every step; base polynomials; endpoint targets only (Sun); its MPC/PD
    /// joint split; toe-off when the lag toe is unloaded.
    pub fn faithful_preset() -> Self {
        let mut c = Self::default_preset();
        c.configuration = "faithful".into();
        c.mpc.basis = BasisKind::Laguerre;
        c.mpc.basis_functions = 6;
        c.mpc.laguerre_scaling = 0.8;
        c.mpc.base_torques = true;
        c.mpc.double_support_joints = DoubleSupportJoints::Thesis;
        c.mpc.passive_stance_ankle = PassiveStanceAnkle::Ankle;
        c.mpc.recovery_iterations = 0;
        c.mpc.recovery_solves = 0;
        c.mpc.fresh_second_step = false;
        c.mpc.initial_guess_normal_moments = false;
        c.mpc.trust_radius_min = solver_trust_radius_min();
        // Its only single-support cost, next to the step-length equality; kept at the weight
        // its studies were measured with (the default's is 1e5).
        c.costs.single_support.step_length = 1.0e4;
        c.costs.single_support.effort = 0.0;
        c.costs.single_support.forward_velocity = 0.0;
        c.costs.single_support.end_posture = 0.0;
        c.costs.single_support.duration = 0.0;
        c.costs.single_support.first_stride_state = 0.0;
        c.costs.double_support.end_posture = 0.0;
        c.costs.double_support.effort = 0.0;
        c.costs.double_support.upward_velocity = 1.0e3;
        c.costs.single_support.velocity_reference = VelocityReference::Pelvis;
        c.costs.double_support.velocity_reference = VelocityReference::Pelvis;
        c.constraints.toe_off_rule = ToeOffRule::LagToeUnloaded;
        c.constraints.step_length_equality = true;
        c.constraints.heel_strike_speed_mps = 5.0;
        c.constraints.heel_strike_depth_m = 0.0;
        c.constraints.clearance_catch_up_s = 0.0;
        // Clarabel and N&W's steering rule as written, as its studies were measured with.
        c.mpc.qp_method = QpMethod::Clarabel;
        c.mpc.exact_feasibility_steering = true;
        c
    }

    /// The preset named `name`.
    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "default" => Some(Self::default_preset()),
            "faithful" => Some(Self::faithful_preset()),
            _ => None,
        }
    }

    /// Parses configuration text: the preset it names (default `default`) with the file's
    /// fields over it; `file` names it in errors.
    pub fn parse(file: &str, text: &str) -> Result<Self, InputError> {
        Self::parse_once(file, text, true)
    }

    /// [`parse`](Self::parse); with `retry`, an integer too long for TOML makes the text be
    /// read again (up to five times, without retrying in turn) to name its field's own range,
    /// in the file's preset and with the file's other values (`name_the_fields_range`, as for
    /// subject and condition files).
    fn parse_once(file: &str, text: &str, retry: bool) -> Result<Self, InputError> {
        let ctx = SourceContext::new(file, text);
        // No key at all (empty, whitespace, comments only) is refused, as for subject and
        // condition files: more often a failed write than a choice (no `--config` gives the
        // default preset).
        if crate::subject::tomlpath::is_effectively_empty(text) {
            return Err(InputError::new(file, InputErrorKind::Empty));
        }
        let user: toml::Table = toml::from_str(text).map_err(|e| {
            name_the_fields_range(text, ctx.toml_error(&e), retry, |retried| {
                Self::parse_once(file, retried, false)
            })
        })?;
        let preset_name = match user.get("configuration") {
            None => "default".to_string(),
            Some(toml::Value::String(s)) => s.clone(),
            Some(other) => {
                return Err(ctx
                    .error(InputErrorKind::WrongType, "configuration")
                    .value(other)
                    .allowed("\"default\" or \"faithful\""));
            }
        };
        let Some(preset) = Self::preset(&preset_name) else {
            return Err(ctx
                .error(InputErrorKind::UnknownName, "configuration")
                .value(format!("\"{preset_name}\""))
                .allowed("\"default\" or \"faithful\""));
        };
        let mut merged = toml::Table::try_from(&preset).expect("a preset serialises");
        // The optional targets are absent from the serialised preset: give the schema walk
        // their types.
        if let Some(toml::Value::Table(targets)) = merged.get_mut("targets") {
            for key in ["step_length_m", "speed_mps", "upward_velocity_mps"] {
                targets.entry(key).or_insert(toml::Value::Float(0.0));
            }
        }
        check_schema(&ctx, &user, &merged)?;
        if let Some(toml::Value::Table(targets)) = merged.get_mut("targets") {
            targets.remove("step_length_m");
            targets.remove("speed_mps");
            targets.remove("upward_velocity_mps");
        }
        let deserialize = |table: &toml::Table| -> Result<MpcConfig, toml::de::Error> {
            toml::from_str(&toml::to_string(table).expect("a table serialises"))
        };
        let mut with_user = merged.clone();
        merge(&mut with_user, user.clone());
        let config = match deserialize(&with_user) {
            Ok(config) => config,
            Err(e) => {
                // Keys and types are right, so a value is: find which one, alone on the preset.
                let mut culprit = None;
                for (path, value) in leaves(&user, "") {
                    let mut single = merged.clone();
                    merge(&mut single, nest(&path, value.clone()));
                    if let Err(single_error) = deserialize(&single) {
                        culprit = Some((path, value, single_error));
                        break;
                    }
                }
                return Err(match culprit {
                    Some((path, value, error)) => ctx
                        .error(InputErrorKind::UnknownName, &path)
                        .value(value)
                        .detail(error.message().replace('\n', " ")),
                    None => InputError::new(file, InputErrorKind::Inconsistent)
                        .detail(e.message().replace('\n', " ")),
                });
            }
        };
        config.validate(&ctx)?;
        Ok(config)
    }

    /// Reads a configuration file.
    pub fn load(path: &str) -> Result<Self, InputError> {
        let text = crate::subject::read_text(path)?;
        Self::parse(path, &text)
    }

    /// Reads a configuration file, with a warning when it is a run's resolved configuration
    /// (see [`fields_left_to_defaults`](Self::fields_left_to_defaults)) that leaves fields
    /// to this version's defaults, and the run it names when it is one ([`ResolvedRun`]).
    pub fn load_with_warnings(
        path: &str,
    ) -> Result<(Self, Vec<String>, Option<ResolvedRun>), InputError> {
        let text = crate::subject::read_text(path)?;
        let config = Self::parse(path, &text)?;
        let header = ResolvedHeader::read(&text);
        let resolved_run = header.as_ref().and_then(|h| h.run.clone());
        let missing = config.fields_left_to_defaults(&text);
        if missing.is_empty() {
            return Ok((config, Vec::new(), resolved_run));
        }
        let fields: Vec<&str> = missing.iter().map(|(field, _)| field.as_str()).collect();
        let defaults: Vec<String> = missing
            .iter()
            .map(|(field, value)| format!("{field} = {value}"))
            .collect();
        let this_version = env!("CARGO_PKG_VERSION");
        let origin = match header.and_then(|h| h.written_by) {
            Some(version) if version == this_version => {
                format!("written by this version of gait ({version}) and edited since")
            }
            Some(version) => format!("written by gait {version}"),
            None => "written by gait 0.2.0 or earlier".to_string(),
        };
        let warning = format!(
            "{path} is a run's resolved configuration, {origin}: it does not set {}, so gait \
             {this_version}'s defaults apply ({}) and the run it came from may not be \
             repeated exactly; set them in the file to choose",
            fields.join(", "),
            defaults.join(", ")
        );
        Ok((config, vec![warning], resolved_run))
    }

    /// The fields that a run folder's `config.toml` (text beginning with
    /// [`RESOLVED_HEADER`]) does not set although this version writes them into every run's
    /// resolved configuration, as (dotted field, the value it took), at any depth of tables:
    /// a file written by an earlier version lacks the fields added since. Empty for any
    /// other text (a configuration a user writes sets only what it changes).
    pub fn fields_left_to_defaults(&self, text: &str) -> Vec<(String, String)> {
        if !text.starts_with(RESOLVED_HEADER) {
            return Vec::new();
        }
        let (Ok(written), Ok(resolved)) = (
            toml::from_str::<toml::Table>(text),
            toml::Table::try_from(self),
        ) else {
            return Vec::new();
        };
        let mut missing = Vec::new();
        collect_missing(&resolved, &written, "", &mut missing);
        missing
    }

    /// The decimal fields as (field, value, lowest, highest, unit), in the order
    /// [`MpcConfig::validate`] checks them. Two lower bounds depend on the configuration's own
    /// `mpc.internal_step_s`.
    #[rustfmt::skip]
    fn decimal_ranges(&self) -> [(&'static str, f64, f64, f64, &'static str); 59] {
        let (m, p, c) = (&self.mpc, &self.pd, &self.constraints);
        let (s, d) = (&self.costs.single_support, &self.costs.double_support);
        [
            ("mpc.internal_step_s", m.internal_step_s, 1e-4, 0.05, "s"),
            ("mpc.control_window_s", m.control_window_s, m.internal_step_s, 0.2, "s"),
            ("mpc.laguerre_scaling", m.laguerre_scaling, 0.0, 0.999, ""),
            ("mpc.max_duration_factor", m.max_duration_factor, 1.0, 5.0, ""),
            ("mpc.min_horizon_s", m.min_horizon_s, m.internal_step_s, 0.5, "s"),
            ("mpc.initial_coefficient_nm", m.initial_coefficient_nm, -1e4, 1e4, "N·m"),
            ("mpc.step_wall_time_s", m.step_wall_time_s, 1e-3, 600.0, "s"),
            // Below the 1e-3 floor of a continuing step's initial radius (mpc/mod.rs), which
            // the SQP settings require to be at least the minimum.
            ("mpc.trust_radius_min", m.trust_radius_min, 1e-14, 1e-4, ""),
            ("mpc.stumble_step_fraction", m.stumble_step_fraction, 0.0, 0.95, ""),
            ("mpc.fall_hip_height_fraction", m.fall_hip_height_fraction, 0.1, 0.95, ""),
            ("mpc.fall_trunk_tilt_rad", m.fall_trunk_tilt_rad, 0.1, 1.5, "rad"),
            ("mpc.tracking_kp_nm_per_rad", m.tracking_kp_nm_per_rad, 0.0, 1e4, "N*m/rad"),
            ("mpc.tracking_kd_nms_per_rad", m.tracking_kd_nms_per_rad, 0.0, 1e3, "N*m*s/rad"),
            ("pd.hat_kp_nm_per_rad", p.hat_kp_nm_per_rad, 0.0, 1e5, "N*m/rad"),
            ("pd.hat_kd_nms_per_rad", p.hat_kd_nms_per_rad, 0.0, 1e4, "N*m*s/rad"),
            ("pd.hat_target_deg", p.hat_target_deg, -45.0, 45.0, "deg"),
            ("pd.knee_kp_nm_per_rad", p.knee_kp_nm_per_rad, 0.0, 1e5, "N*m/rad"),
            ("pd.knee_kd_nms_per_rad", p.knee_kd_nms_per_rad, 0.0, 1e4, "N*m*s/rad"),
            ("pd.knee_flexion_target_deg", p.knee_flexion_target_deg, -10.0, 90.0, "deg"),
            ("pd.handover_time_constant_s", p.handover_time_constant_s, 0.0, 1.0, "s"),
            ("costs.single_support.step_length", s.step_length, 0.0, 1e9, ""),
            ("costs.single_support.forward_velocity", s.forward_velocity, 0.0, 1e9, ""),
            ("costs.single_support.duration", s.duration, 0.0, 1e9, ""),
            ("costs.single_support.effort", s.effort, 0.0, 1e9, ""),
            ("costs.single_support.com_work", s.com_work, 0.0, 1e9, ""),
            ("costs.single_support.fatigue", s.fatigue, 0.0, 1e9, ""),
            ("costs.single_support.end_posture", s.end_posture, 0.0, 1e9, ""),
            ("costs.single_support.foot_placement", s.foot_placement, 0.0, 1e9, ""),
            ("costs.single_support.foot_placement_max", s.foot_placement_max, -1.0, 2.0, ""),
            ("costs.single_support.torque_continuity", s.torque_continuity, 0.0, 1e9, ""),
            ("costs.single_support.first_stride_state", s.first_stride_state, 0.0, 1e9, ""),
            ("costs.single_support.first_stride_velocity_scale", s.first_stride_velocity_scale, 0.0, 1.0, "s^2"),
            ("costs.double_support.forward_velocity", d.forward_velocity, 0.0, 1e9, ""),
            ("costs.double_support.orbital_velocity", d.orbital_velocity, 0.0, 1e9, ""),
            ("costs.double_support.lead_knee", d.lead_knee, 0.0, 1e9, ""),
            ("costs.double_support.upward_velocity", d.upward_velocity, 0.0, 1e9, ""),
            ("costs.double_support.effort", d.effort, 0.0, 1e9, ""),
            ("costs.double_support.com_work", d.com_work, 0.0, 1e9, ""),
            ("costs.double_support.fatigue", d.fatigue, 0.0, 1e9, ""),
            ("costs.double_support.end_posture", d.end_posture, 0.0, 1e9, ""),
            ("costs.double_support.torque_continuity", d.torque_continuity, 0.0, 1e9, ""),
            ("constraints.toe_height_at_heel_strike_m", c.toe_height_at_heel_strike_m, 0.0, 0.2, "m"),
            ("constraints.toe_clearance_m", c.toe_clearance_m, 0.0, 0.2, "m"),
            ("constraints.heel_clearance_m", c.heel_clearance_m, 0.0, 0.2, "m"),
            ("constraints.clearance_ramp_s", c.clearance_ramp_s, 0.0, 0.3, "s"),
            ("constraints.clearance_catch_up_s", c.clearance_catch_up_s, 0.0, 0.3, "s"),
            ("constraints.min_normal_force_n", c.min_normal_force_n, 0.0, 500.0, "N"),
            ("constraints.late_stance_force_fraction", c.late_stance_force_fraction, 0.0, 1.0, ""),
            ("constraints.late_stance_window_s", c.late_stance_window_s, 0.0, 0.3, "s"),
            ("constraints.friction_coefficient", c.friction_coefficient, 0.05, 3.0, ""),
            ("constraints.heel_strike_speed_mps", c.heel_strike_speed_mps, 0.0, 5.0, "m/s"),
            ("constraints.swing_knee_rate_at_heel_strike_radps", c.swing_knee_rate_at_heel_strike_radps, 0.0, 50.0, "rad/s"),
            ("constraints.ground_tolerance_m", c.ground_tolerance_m, 0.0, 0.02, "m"),
            ("constraints.heel_strike_depth_m", c.heel_strike_depth_m, 0.0, 0.02, "m"),
            ("constraints.min_step_fraction", c.min_step_fraction, 0.0, 1.0, ""),
            ("constraints.swing_knee_flexion_max_deg", c.swing_knee_flexion_max_deg, 0.0, 140.0, "deg"),
            ("constraints.swing_ankle_range_deg[0]", c.swing_ankle_range_deg[0], -90.0, 90.0, "deg"),
            ("constraints.swing_ankle_range_deg[1]", c.swing_ankle_range_deg[1], -90.0, 90.0, "deg"),
            ("constraints.stance_ankle_dorsiflexion_max_deg", c.stance_ankle_dorsiflexion_max_deg, -40.0, 90.0, "deg"),
        ]
    }

    fn validate(&self, ctx: &SourceContext) -> Result<(), InputError> {
        let (m, c) = (&self.mpc, &self.constraints);
        let (s, d) = (&self.costs.single_support, &self.costs.double_support);
        // The whole numbers first, each by its name's range in WHOLE_NUMBER_RANGES.
        let whole_numbers = [
            ("mpc.basis_functions", m.basis_functions),
            ("mpc.first_step_iterations", m.first_step_iterations),
            ("mpc.step_iterations", m.step_iterations),
            ("mpc.stall_iterations", m.stall_iterations),
            ("mpc.recovery_iterations", m.recovery_iterations),
            ("mpc.recovery_solves", m.recovery_solves),
            ("constraints.path_node_stride", c.path_node_stride),
            ("constraints.limit_node_stride", c.limit_node_stride),
        ];
        for (field, value) in whole_numbers {
            let (lowest, highest) = whole_number_range(field).expect("a listed whole number");
            if !(lowest..=highest).contains(&value) {
                return Err(ctx
                    .error(InputErrorKind::OutOfRange, field)
                    .value(value)
                    .allowed(whole_number_allowed(field)));
            }
        }
        for (field, value, lowest, highest, unit) in self.decimal_ranges() {
            check_range(ctx, field, value, lowest, highest, unit)?;
        }
        let [plantar, dorsi] = c.swing_ankle_range_deg;
        if plantar >= dorsi {
            return Err(ctx
                .error(
                    InputErrorKind::Inconsistent,
                    "constraints.swing_ankle_range_deg",
                )
                .value(format!("[{plantar}, {dorsi}]"))
                .allowed("[lower, upper] with lower < upper"));
        }
        if s.step_length + s.effort + s.com_work + s.fatigue == 0.0
            && !self.constraints.step_length_equality
        {
            return Err(ctx
                .error(InputErrorKind::Inconsistent, "costs.single_support")
                .value("every weight 0")
                .allowed(
                    "at least one positive weight, or constraints.step_length_equality = true",
                ));
        }
        if d.forward_velocity + d.upward_velocity + d.effort + d.com_work + d.fatigue == 0.0 {
            return Err(ctx
                .error(InputErrorKind::Inconsistent, "costs.double_support")
                .value("every weight 0")
                .allowed("at least one positive weight"));
        }
        let t = &self.targets;
        if let Some(v) = t.step_length_m {
            let (lo, hi) = TARGET_STEP_RANGE_M;
            check_range(ctx, "targets.step_length_m", v, lo, hi, "m")?;
        }
        if let Some(v) = t.speed_mps {
            let (lo, hi) = TARGET_SPEED_RANGE_MPS;
            check_range(ctx, "targets.speed_mps", v, lo, hi, "m/s")?;
        }
        if let Some(v) = t.upward_velocity_mps {
            check_range(ctx, "targets.upward_velocity_mps", v, -1.0, 1.0, "m/s")?;
        }
        // A step length given alone: the speed follows by the walk ratio and must be in its
        // own range, or the resolved config.toml (which states both) would be refused when
        // run again. (A speed alone always gives a step in range: test
        // `every_target_speed_gives_a_walk_ratio_step_in_range`.)
        if let (Some(step), None) = (t.step_length_m, t.speed_mps) {
            let speed = speed_from_step_length(step);
            let (lo, hi) = TARGET_SPEED_RANGE_MPS;
            if !(lo..=hi).contains(&speed) {
                return Err(ctx
                    .error(InputErrorKind::Inconsistent, "targets.step_length_m")
                    .value(format!("{step} m"))
                    .detail(format!(
                        "alone it gives the walk-ratio speed {speed:.3} m/s, outside {lo}–{hi} m/s: give targets.speed_mps too"
                    )));
            }
        }
        // Both given: the cadence they imply, 60·v/L steps/min, must be a walking one (chosen
        // wide: slow walking is about 60–80 steps/min and fast about 130–140, running from
        // about 160–180; each alone being within its range does not make the pair a walk).
        if let (Some(step), Some(speed)) = (t.step_length_m, t.speed_mps) {
            let cadence = 60.0 * speed / step;
            if !(CADENCE_RANGE_STEPS_PER_MIN.0..=CADENCE_RANGE_STEPS_PER_MIN.1).contains(&cadence) {
                return Err(ctx
                    .error(InputErrorKind::Inconsistent, "targets.speed_mps")
                    .value(format!("{speed} m/s with targets.step_length_m = {step} m"))
                    .detail(format!(
                        "together a cadence of {cadence:.0} steps/min (a cycle of {:.2} s); allowed {}–{} steps/min",
                        2.0 * step / speed,
                        CADENCE_RANGE_STEPS_PER_MIN.0,
                        CADENCE_RANGE_STEPS_PER_MIN.1
                    )));
            }
        }
        Ok(())
    }
}

/// The walk ratio: step length over cadence, about constant over walking speeds in healthy
/// adults, 0.0064 m/(steps/min) (Sekiya & Nagasaki 1998, Gait & Posture 7:225–227, normal young
/// adults; Rota et al. 2011, Int J Rehabil Res 34:265–269).
pub const WALK_RATIO_M_PER_STEPS_PER_MIN: f64 = 0.0064;

/// Step length (m) at speed v (m/s) by the walk ratio WR: v = L·f/60 and L = WR·f give
/// L = √(60·WR·v).
pub fn step_length_from_speed(speed_mps: f64) -> f64 {
    (60.0 * WALK_RATIO_M_PER_STEPS_PER_MIN * speed_mps).sqrt()
}

/// Speed (m/s) at step length L (m) by the walk ratio: v = L²/(60·WR).
pub fn speed_from_step_length(step_length_m: f64) -> f64 {
    step_length_m * step_length_m / (60.0 * WALK_RATIO_M_PER_STEPS_PER_MIN)
}

/// The step lengths (m) a `[targets]` step length may have, given or by the walk ratio.
pub const TARGET_STEP_RANGE_M: (f64, f64) = (0.2, 1.5);

/// The speeds (m/s) a `[targets]` speed may have, given or by the walk ratio (down to slow
/// pathological walking: 0.2 m/s and below is common after stroke; the subject files' own
/// range starts at 0.1).
pub const TARGET_SPEED_RANGE_MPS: (f64, f64) = (0.2, 3.0);

/// The cadences (steps/min) a `[targets]` step length and speed given together may imply.
pub const CADENCE_RANGE_STEPS_PER_MIN: (f64, f64) = (40.0, 180.0);

/// Why a resolved target pair (step length m, speed m/s) could not be the `[targets]` of a
/// configuration, as (`step_length_m` or `speed_mps`, what is wrong): a value outside
/// [`TARGET_STEP_RANGE_M`] or [`TARGET_SPEED_RANGE_MPS`], or a cadence 60·v/L outside
/// [`CADENCE_RANGE_STEPS_PER_MIN`]. `None` for a pair a run's `config.toml` can state; every
/// pair a run walks to must be one, or the command that repeats the run would be refused.
pub fn target_pair_problem(step_length_m: f64, speed_mps: f64) -> Option<(&'static str, String)> {
    let (step_lo, step_hi) = TARGET_STEP_RANGE_M;
    let (speed_lo, speed_hi) = TARGET_SPEED_RANGE_MPS;
    let (cadence_lo, cadence_hi) = CADENCE_RANGE_STEPS_PER_MIN;
    let cadence = 60.0 * speed_mps / step_length_m;
    if !(step_lo..=step_hi).contains(&step_length_m) {
        Some((
            "step_length_m",
            format!("a target step length of {step_length_m:.3} m; allowed {step_lo}–{step_hi} m"),
        ))
    } else if !(speed_lo..=speed_hi).contains(&speed_mps) {
        Some((
            "speed_mps",
            format!("a target speed of {speed_mps:.3} m/s; allowed {speed_lo}–{speed_hi} m/s"),
        ))
    } else if !(cadence_lo..=cadence_hi).contains(&cadence) {
        Some((
            "speed_mps",
            format!(
                "{speed_mps:.3} m/s with a {step_length_m:.3} m step: a cadence of {cadence:.0} steps/min; allowed {cadence_lo}–{cadence_hi} steps/min"
            ),
        ))
    } else {
        None
    }
}

/// Merges `top` into `base` recursively (tables merge, other values replace).
fn merge(base: &mut toml::Table, top: toml::Table) {
    for (key, value) in top {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(t)) => merge(b, t),
            (_, v) => {
                base.insert(key, v);
            }
        }
    }
}

/// Every key of `user` must exist in `schema` (the preset's table) with a compatible type
/// (an integer may stand for a float). Of several bad keys the one written first in the file is
/// reported (the tables themselves are sorted by name); errors name the dotted field and its
/// line.
fn check_schema(
    ctx: &SourceContext,
    user: &toml::Table,
    schema: &toml::Table,
) -> Result<(), InputError> {
    let mut problems = Vec::new();
    schema_problems(ctx, user, schema, "", &mut problems);
    match problems
        .into_iter()
        .min_by_key(|e| e.line.unwrap_or(usize::MAX))
    {
        Some(first) => Err(with_string_choices(first, schema)),
        None => Ok(()),
    }
}

/// A name field given another type (`qp_method = 3`): the names it takes, read from the
/// error the preset gives for a name none of them can be, instead of "a string".
fn with_string_choices(error: InputError, schema: &toml::Table) -> InputError {
    let (InputErrorKind::WrongType, Some(field), Some("a string")) =
        (error.kind, error.field.as_deref(), error.allowed.as_deref())
    else {
        return error;
    };
    let mut probe = schema.clone();
    merge(&mut probe, nest(field, toml::Value::String("?".into())));
    let text = toml::to_string(&probe).expect("a table serialises");
    let choices = toml::from_str::<MpcConfig>(&text)
        .err()
        .and_then(|e| crate::subject::tomlpath::variant_names(e.message()));
    match choices {
        Some(names) => error.allowed(names),
        None => error,
    }
}

/// Every key of `user` that `schema` does not know, or whose type it does not accept.
fn schema_problems(
    ctx: &SourceContext,
    user: &toml::Table,
    schema: &toml::Table,
    prefix: &str,
    problems: &mut Vec<InputError>,
) {
    for (key, value) in user {
        let path = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        let Some(expected) = schema.get(key) else {
            let known: Vec<&str> = schema.keys().map(String::as_str).collect();
            problems.push(
                ctx.error(InputErrorKind::UnknownField, &path)
                    .allowed(format!("one of {}", known.join(", "))),
            );
            continue;
        };
        use toml::Value as V;
        let compatible = match (expected, value) {
            (V::Table(inner), V::Table(user_inner)) => {
                schema_problems(ctx, user_inner, inner, &path, problems);
                true
            }
            (V::Float(_), V::Float(_) | V::Integer(_)) => true,
            (V::Integer(_), V::Integer(n)) => {
                if *n < 0 {
                    problems.push(
                        ctx.error(InputErrorKind::OutOfRange, &path)
                            .value(n)
                            .allowed(whole_number_allowed(&path)),
                    );
                }
                true
            }
            (V::String(_), V::String(_)) | (V::Boolean(_), V::Boolean(_)) => true,
            (V::Array(preset), V::Array(user)) => {
                user.len() == preset.len()
                    && preset.iter().all(|v| matches!(v, V::Float(_)))
                    && user
                        .iter()
                        .all(|v| matches!(v, V::Float(_) | V::Integer(_)))
            }
            _ => false,
        };
        if !compatible {
            let wanted = match expected {
                V::Table(_) => "a table".to_string(),
                V::Float(_) => "a number".to_string(),
                V::Integer(_) => format!("a whole number, {}", whole_number_allowed(&path)),
                V::String(_) => "a string".to_string(),
                V::Boolean(_) => "true or false".to_string(),
                V::Array(preset) if preset.len() == 2 => "an array of two numbers".to_string(),
                _ => "a value of the preset's type".to_string(),
            };
            problems.push(
                ctx.error(InputErrorKind::WrongType, &path)
                    .value(value)
                    .allowed(wanted),
            );
        }
    }
}

/// The configuration's whole-number fields and their allowed ranges, checked by
/// [`MpcConfig::validate`] (which panics on a field missing here: every config test would
/// fail) and named when a value is negative or too large for TOML.
const WHOLE_NUMBER_RANGES: [(&str, usize, usize); 8] = [
    ("mpc.basis_functions", 4, 40),
    ("mpc.first_step_iterations", 1, 1000),
    ("mpc.step_iterations", 1, 1000),
    ("mpc.stall_iterations", 0, 1000),
    ("mpc.recovery_iterations", 0, 1000),
    ("mpc.recovery_solves", 0, 100),
    ("constraints.path_node_stride", 1, 50),
    ("constraints.limit_node_stride", 1, 100),
];

/// The allowed range of a whole-number field of [`WHOLE_NUMBER_RANGES`].
fn whole_number_range(path: &str) -> Option<(usize, usize)> {
    WHOLE_NUMBER_RANGES
        .iter()
        .find(|(field, _, _)| *field == path)
        .map(|&(_, lo, hi)| (lo, hi))
}

/// `lo..=hi` for a whole-number field of [`WHOLE_NUMBER_RANGES`] (else "non-negative").
fn whole_number_allowed(path: &str) -> String {
    match whole_number_range(path) {
        Some((lo, hi)) => format!("{lo}..={hi}"),
        None => "non-negative".to_string(),
    }
}

/// The leaves of a table as (dotted path, value).
fn leaves(table: &toml::Table, prefix: &str) -> Vec<(String, toml::Value)> {
    let mut out = Vec::new();
    for (key, value) in table {
        let path = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        match value {
            toml::Value::Table(inner) => out.extend(leaves(inner, &path)),
            other => out.push((path, other.clone())),
        }
    }
    out
}

/// A table holding `value` at the dotted `path`.
fn nest(path: &str, value: toml::Value) -> toml::Table {
    let mut parts: Vec<&str> = path.split('.').collect();
    let last = parts.pop().expect("a non-empty path");
    let mut table = toml::Table::new();
    table.insert(last.to_string(), value);
    for part in parts.into_iter().rev() {
        let mut outer = toml::Table::new();
        outer.insert(part.to_string(), toml::Value::Table(table));
        table = outer;
    }
    table
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The version in a resolved configuration's first line ("… written by gait X."), if any.
    fn written_by(text: &str) -> Option<&str> {
        ResolvedHeader::read(text)?.written_by
    }

    /// The configuration files shipped in docs/configs/ parse and are the default with only
    /// the fields they name changed.
    #[test]
    fn the_shipped_near_normal_swing_configuration_is_stop_25s_default_with_swing_ranges() {
        let config = MpcConfig::parse(
            "docs/configs/near_normal_swing.toml",
            include_str!("../../docs/configs/near_normal_swing.toml"),
        )
        .expect("the shipped configuration parses");
        let mut expected = MpcConfig::default_preset();
        expected.mpc.qp_method = QpMethod::Clarabel;
        expected.mpc.exact_feasibility_steering = true;
        expected.constraints.heel_strike_depth_m = 0.0;
        expected.constraints.swing_knee_flexion_max_deg = 70.0;
        expected.constraints.swing_ankle_range_deg = [-25.0, 10.0];
        assert_eq!(config, expected);
    }

    /// A speed given alone in `[targets]` always has its walk-ratio step within the step
    /// range (the step follows √(60·WR·v), increasing in v), so validation checks only the
    /// step-alone case.
    #[test]
    fn every_target_speed_gives_a_walk_ratio_step_in_range() {
        let (lo, hi) = TARGET_SPEED_RANGE_MPS;
        let steps = (step_length_from_speed(lo), step_length_from_speed(hi));
        assert!(
            steps.0 >= TARGET_STEP_RANGE_M.0 && steps.1 <= TARGET_STEP_RANGE_M.1,
            "{steps:?}"
        );
    }

    #[test]
    fn presets_round_trip_and_validate() {
        for name in ["default", "faithful"] {
            let text = format!("configuration = \"{name}\"\n");
            let c = MpcConfig::parse("test.toml", &text).unwrap();
            assert_eq!(c, MpcConfig::preset(name).unwrap());
        }
    }

    /// The optional upward-velocity target: absent is `None` (resolved from normal gait),
    /// 0 (integer or float) is `Some(0)`, and the resolved value round-trips through the
    /// run folder's config.toml.
    #[test]
    fn the_upward_velocity_target_is_optional() {
        let parse = |targets: &str| {
            MpcConfig::parse("t.toml", &format!("configuration = \"default\"\n{targets}"))
        };
        assert_eq!(parse("").unwrap().targets.upward_velocity_mps, None);
        for zero in ["0", "0.0"] {
            let text = format!("[targets]\nupward_velocity_mps = {zero}\n");
            assert_eq!(parse(&text).unwrap().targets.upward_velocity_mps, Some(0.0));
        }
        let error = parse("[targets]\nupward_velocity_mps = 2.0\n").unwrap_err();
        assert!(
            error.to_string().contains("targets.upward_velocity_mps"),
            "{error}"
        );
        let mut resolved = MpcConfig::default_preset();
        resolved.targets.upward_velocity_mps = Some(-0.0086);
        let text = toml::to_string(&resolved).unwrap();
        assert_eq!(MpcConfig::parse("config.toml", &text).unwrap(), resolved);
    }

    /// A run folder's `config.toml` written by an earlier version lacks the fields added
    /// since, at any depth of tables: they are named with the values they take, and the
    /// warning says which version wrote the file; a current one and a user's file (no
    /// header) name none.
    #[test]
    fn a_resolved_configuration_names_the_fields_it_leaves_to_defaults() {
        let config = MpcConfig::default_preset();
        let body = toml::to_string(&config).unwrap();
        let header = format!("{RESOLVED_HEADER} (subject s, condition c, 1 stride(s))");
        let current = format!("{header}, written by gait 9.9.9.\n{body}");
        let parsed = MpcConfig::parse("config.toml", &current).unwrap();
        assert!(parsed.fields_left_to_defaults(&current).is_empty());
        // The first field of [costs.single_support], two tables deep, and two added in 0.2.0.
        let nested = body
            .split("[costs.single_support]\n")
            .nth(1)
            .and_then(|rest| rest.lines().next())
            .and_then(|line| line.split_once(" = "))
            .map(|(key, value)| (key.to_string(), value.to_string()))
            .unwrap();
        let earlier: String = format!("{header}.\n{body}")
            .lines()
            .filter(|line| {
                !line.starts_with("exact_feasibility_steering")
                    && !line.starts_with("heel_strike_depth_m")
                    && *line != format!("{} = {}", nested.0, nested.1)
            })
            .map(|line| format!("{line}\n"))
            .collect();
        let parsed = MpcConfig::parse("config.toml", &earlier).unwrap();
        let missing = parsed.fields_left_to_defaults(&earlier);
        let names: Vec<&str> = missing.iter().map(|(field, _)| field.as_str()).collect();
        let nested_field = format!("costs.single_support.{}", nested.0);
        assert_eq!(
            names,
            [
                "constraints.heel_strike_depth_m",
                &nested_field,
                "mpc.exact_feasibility_steering"
            ]
        );
        assert_eq!(missing[0].1, "0.004");
        assert_eq!(missing[2].1, "false");
        assert_eq!(written_by(&current), Some("9.9.9"));
        assert_eq!(written_by(&earlier), None);
        let user = "configuration = \"default\"\n[mpc]\nstep_iterations = 5\n";
        let parsed = MpcConfig::parse("mine.toml", user).unwrap();
        assert!(parsed.fields_left_to_defaults(user).is_empty());
    }

    /// A run's `config.toml` names its run in its first line, and that line reads back; the
    /// form before 0.3.0 (no version) too, and other text names no run.
    #[test]
    fn a_resolved_configuration_names_its_run() {
        let run = ResolvedRun {
            subject: "subject1".to_string(),
            condition: "afo_right".to_string(),
            strides: 5,
        };
        let line = run.header_line("9.9.9");
        assert!(line.starts_with(RESOLVED_HEADER) && line.ends_with("written by gait 9.9.9."));
        assert_eq!(written_by(&line), Some("9.9.9"));
        assert_eq!(
            ResolvedRun::from_text(&format!("{line}\nconfiguration = 1")),
            Some(run)
        );
        let before = format!("{RESOLVED_HEADER} (subject s, condition c, 1 stride(s)).\n");
        assert_eq!(ResolvedRun::from_text(&before).map(|r| r.strides), Some(1));
        assert_eq!(
            ResolvedRun::from_text("configuration = \"default\"\n"),
            None
        );
    }

    /// An integer too long for TOML names its field's range as the file's own values make it:
    /// the control window's lower bound is the file's internal step (10 ms here, not the
    /// default's 5 ms); a negative too-long integer in a whole-number field names that field's
    /// range too (here under the faithful preset).
    #[test]
    fn a_too_long_integer_names_the_range_of_the_files_own_values() {
        let text = "[mpc]\ninternal_step_s = 0.01\ncontrol_window_s = 100000000000000000000\n";
        let e = MpcConfig::parse("x.toml", text).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("mpc.control_window_s"));
        assert_eq!(e.line, Some(3));
        assert_eq!(e.value.as_deref(), Some("100000000000000000000"));
        let message = e.to_string();
        assert!(message.contains("0.01..=0.2 s"), "{message}");
        let text =
            "configuration = \"faithful\"\n[mpc]\nstep_iterations = -100000000000000000000\n";
        let message = MpcConfig::parse("x.toml", text).unwrap_err().to_string();
        assert!(
            message.contains("mpc.step_iterations") && message.contains("1..=1000"),
            "{message}"
        );
    }

    #[test]
    fn overrides_apply_and_errors_name_the_field() {
        let c = MpcConfig::parse("x.toml", "[mpc]\nbasis_functions = 10\n").unwrap();
        assert_eq!(c.mpc.basis_functions, 10);
        let e = MpcConfig::parse("x.toml", "[mpc]\ninternal_step_s = -1.0\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("mpc.internal_step_s") && e.contains("-1") && e.contains("x.toml"),
            "{e}"
        );
        let e = MpcConfig::parse("x.toml", "[mpc]\nbogus = 1\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("bogus"), "{e}");
        let zero = "[costs.double_support]\nforward_velocity = 0.0\nupward_velocity = 0.0\neffort = 0.0\ncom_work = 0.0\nfatigue = 0.0\n";
        let e = MpcConfig::parse("x.toml", zero).unwrap_err().to_string();
        assert!(e.contains("costs.double_support"), "{e}");
    }
}
