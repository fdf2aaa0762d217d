//! The MPC's gradients and constraint Jacobians (forward sensitivities through the RK4
//! prediction, the heel-off switch and the free end time) against central finite differences
//! of the whole NLP, at perturbed points of a double and a single support.

use gaitmpc::mpc::{MpcConfig, PeriodController};
use gaitmpc::plant::PlantState;
use gaitmpc::run::{self, Inputs};

fn prepared(config: MpcConfig) -> run::Prepared {
    let condition = gaitmpc::subject::builtin_condition("normal").expect("normal condition");
    prepared_in(config, condition)
}

fn prepared_in(config: MpcConfig, condition: gaitmpc::subject::Condition) -> run::Prepared {
    let subject = gaitmpc::subject::builtin_subject("subject2").expect("builtin subject");
    run::prepare(Inputs::new(subject, condition, config, 1)).expect("inputs resolve")
}

/// Worst relative error over every gradient and Jacobian entry, at three seeded points.
fn worst_error(prepared: &run::Prepared, period: usize, state: &PlantState) -> (f64, String) {
    worst_error_after(prepared, period, state, None)
}

/// [`worst_error`] for a first step after a period that left the joints at `previous`
/// torques (N·m): the torque-continuity target and the PD joints' handover.
fn worst_error_after(
    prepared: &run::Prepared,
    period: usize,
    state: &PlantState,
    previous: Option<[f64; 6]>,
) -> (f64, String) {
    let mut controller = prepared.period_controller(period, state);
    controller.set_previous_torque(previous);
    worst_error_of(&mut controller, state)
}

/// Worst relative error of `controller`'s first-step NLP from `state`, at three seeded points.
fn worst_error_of(controller: &mut PeriodController<'_>, state: &PlantState) -> (f64, String) {
    let mut worst = (0.0, String::new());
    for seed in 1..=3u64 {
        let errors = controller
            .derivative_check(state, 5.0, seed)
            .expect("the perturbed point evaluates");
        assert!(!errors.is_empty());
        if errors[0].0 > worst.0 {
            worst = errors[0].clone();
        }
    }
    worst
}

/// Worst relative error of the first double support (from left heel strike) at perturbations
/// of zero coefficients, with `adjust` applied to the default configuration.
fn double_support_error(adjust: impl FnOnce(&mut MpcConfig)) -> (f64, String) {
    double_support_error_after(None, adjust)
}

/// [`double_support_error`] for a first step after a period that left `previous` torques.
fn double_support_error_after(
    previous: Option<[f64; 6]>,
    adjust: impl FnOnce(&mut MpcConfig),
) -> (f64, String) {
    let mut config = MpcConfig::default_preset();
    config.mpc.initial_guess_normal_moments = false;
    adjust(&mut config);
    let prepared = prepared(config);
    worst_error_after(&prepared, 0, &prepared.initial, previous)
}

/// Double support at perturbations of zero coefficients.
#[test]
fn double_support_derivatives_match_finite_differences() {
    let (error, at) = double_support_error(|_| {});
    eprintln!("double support: worst relative error {error:.2e} ({at})");
    assert!(error < 1e-6, "{error:e}: {at}");
}

/// Double support with the orbital-velocity target on (its gradient combines the COM's
/// position, height and velocity Jacobians with the lead heel's). The lead heel is pinned in
/// double support, so its Jacobian's term is about zero here and this test cannot see it
/// (deleting it passes); the COM's terms it does see (a flipped sign of the height term
/// fails at 2.7e-4).
#[test]
fn double_support_derivatives_with_the_orbital_velocity() {
    let (error, at) = double_support_error(|c| c.costs.double_support.orbital_velocity = 1e3);
    eprintln!("double support, orbital velocity: worst relative error {error:.2e} ({at})");
    assert!(error < 1e-6, "{error:e}: {at}");
}

/// Double support with the lead knee on the stance-knee PD (`swing_leg_stance_knee_pd`): the
/// PD torque's state derivative enters the prediction's sensitivities.
#[test]
fn double_support_derivatives_with_the_lead_knee_on_pd() {
    let (error, at) = double_support_error(|c| {
        c.mpc.double_support_joints = gaitmpc::mpc::DoubleSupportJoints::SwingLegStanceKneePd;
    });
    eprintln!("double support, lead knee on PD: worst relative error {error:.2e} ({at})");
    assert!(error < 1e-6, "{error:e}: {at}");
}

/// Double support with the lead-knee target on.
#[test]
fn double_support_derivatives_with_the_lead_knee_target() {
    let (error, at) = double_support_error(|c| c.costs.double_support.lead_knee = 1e3);
    eprintln!("double support, lead knee: worst relative error {error:.2e} ({at})");
    assert!(error < 1e-6, "{error:e}: {at}");
}

/// Double support at perturbations of the default's first plan (normal-gait moments). Until the
/// projection after each RK4 step was differentiated exactly, the heel-off-time column of the
/// lead foot's friction row at the horizon's last node was off here by 8.3e-4 (an O(h⁴) error).
#[test]
fn double_support_derivatives_at_the_default_first_plan() {
    let prepared = prepared(MpcConfig::default_preset());
    let (error, at) = worst_error(&prepared, 0, &prepared.initial);
    eprintln!("double support (default first plan): worst relative error {error:.2e} ({at})");
    assert!(error < 1e-6, "{error:e}: {at}");
}

/// Equality rows of the first double support's NLP from left heel strike.
fn double_support_equalities(config: MpcConfig) -> usize {
    let prepared = prepared(config);
    let mut controller = prepared.period_controller(0, &prepared.initial);
    let errors = controller
        .derivative_check(&prepared.initial, 5.0, 1)
        .expect("the perturbed point evaluates");
    let mut rows: Vec<&str> = errors
        .iter()
        .filter_map(|(_, at)| at.strip_prefix("eq row ")?.split(' ').next())
        .collect();
    rows.sort_unstable();
    rows.dedup();
    rows.len()
}

/// Double support from left heel strike with the toe-down height soft
/// (`soft_toe_down_height`): the lead toe's height at the predicted foot-flat switch leaves the
/// equalities (one fewer) for the objective, squared, so the objective's gradient carries the
/// switch time's column.
#[test]
fn double_support_derivatives_with_the_soft_toe_down_height() {
    let mut config = MpcConfig::default_preset();
    config.constraints.soft_toe_down_height = true;
    assert_eq!(
        double_support_equalities(config.clone()) + 1,
        double_support_equalities(MpcConfig::default_preset()),
        "the toe-down height row moves to the objective"
    );
    let prepared = prepared(config);
    let (error, at) = worst_error(&prepared, 0, &prepared.initial);
    eprintln!("double support, soft foot flat: worst relative error {error:.2e} ({at})");
    assert!(error < 1e-6, "{error:e}: {at}");
}

/// Worst error of the single support from the first Table 4.1 toe-off pose, with the
/// heel-off switch predicted and `adjust` applied to the default configuration.
fn single_support_error(adjust: impl FnOnce(&mut MpcConfig)) -> (f64, String) {
    single_support_error_after(None, adjust)
}

/// [`single_support_error`] for a first step after a period that left `previous` torques.
fn single_support_error_after(
    previous: Option<[f64; 6]>,
    adjust: impl FnOnce(&mut MpcConfig),
) -> (f64, String) {
    let mut config = MpcConfig::default_preset();
    config.mpc.single_support_switches = true;
    adjust(&mut config);
    let prepared = prepared(config);
    let state =
        gaitmpc::study::first_table_4_1_toe_off(&prepared).expect("a reachable toe-off pose");
    worst_error_after(&prepared, 1, &state, previous)
}

/// Single support on a stance ankle without active torque (the left one here): the MPC
/// drives the stance knee in the ankle's place (`mpc.passive_stance_ankle`), whose torque
/// enters the prediction through the MPC block instead of the knee PD.
#[test]
fn single_support_derivatives_on_a_passive_stance_ankle() {
    let condition = gaitmpc::subject::load_condition(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/subjects/condition_passive_ankle_l.toml"
    ))
    .expect("test condition");
    let mut config = MpcConfig::default_preset();
    config.mpc.single_support_switches = true;
    let prepared = prepared_in(config, condition);
    let state =
        gaitmpc::study::first_table_4_1_toe_off(&prepared).expect("a reachable toe-off pose");
    let controller = prepared.period_controller(1, &state);
    let knee_l = gaitmpc::mpc::law::joint_index(
        gaitmpc::subject::JointKind::Knee,
        gaitmpc::subject::Side::Left,
    );
    assert_eq!(
        controller.mpc_joints()[0],
        knee_l,
        "the stance knee in the ankle's place"
    );
    let (error, at) = worst_error_after(&prepared, 1, &state, None);
    eprintln!("single support on a passive ankle: worst relative error {error:.2e} ({at})");
    assert!(error < 1e-6, "{error:e}: {at}");
}

/// With the stance foot flat and the heel-off switch predicted, the decision vector holds the
/// heel-off time and the end time; the state jump at the switch is differentiated exactly.
#[test]
fn single_support_derivatives_match_finite_differences() {
    let (error, at) = single_support_error(|_| {});
    eprintln!("single support: worst relative error {error:.2e} ({at})");
    assert!(error < 1e-6, "{error:e}: {at}");
}

/// The same single support with the stance heel's ground row soft (`soft_stance_heel`): after
/// the predicted heel-off the heel's rows enter the objective as squared hinges.
#[test]
fn single_support_derivatives_with_the_soft_stance_heel() {
    let (error, at) = single_support_error(|c| c.constraints.soft_stance_heel = true);
    eprintln!("single support, soft stance heel: worst relative error {error:.2e} ({at})");
    assert!(error < 1e-6, "{error:e}: {at}");
}

/// The same single support with the swing knee's rate at heel strike bounded by 0.01 rad/s
/// (`swing_knee_rate_at_heel_strike_radps`; active at any plan): the soft row's squared hinge
/// carries the terminal knee rate's sensitivity into the objective's gradient.
#[test]
fn single_support_derivatives_with_the_knee_rate_bound() {
    let (error, at) = single_support_error(|c| {
        c.constraints.swing_knee_rate_at_heel_strike_radps = 0.01;
    });
    eprintln!("single support, knee rate bound: worst relative error {error:.2e} ({at})");
    assert!(error < 1e-6, "{error:e}: {at}");
}

/// The same single support with the clearance catch-up on and the toe-off ramp off, so that
/// the first step already asks for the full clearance: the swing toe starts at the ground,
/// below its 1 cm, and its rows ramp in from the ground over the catch-up time, whose
/// share depends on the node times and so on the free end time. With the heel's clearance
/// raised to 0.3 m the swing heel starts below its clearance too, and its rows catch up as
/// well. (That the rows do change:
/// `mpc::tests::the_clearance_catch_up_ramps_in_the_rows_of_a_point_below_its_clearance`.)
#[test]
fn single_support_derivatives_with_the_clearance_catch_up() {
    for heel_clearance in [0.01, 0.3] {
        let (error, at) = single_support_error(|c| {
            c.constraints.clearance_ramp_s = 0.0;
            c.constraints.heel_clearance_m = heel_clearance;
            c.constraints.clearance_catch_up_s = 0.03;
        });
        eprintln!(
            "single support, clearance catch-up, heel clearance {heel_clearance} m: \
             worst relative error {error:.2e} ({at})"
        );
        assert!(error < 1e-6, "{error:e}: {at}");
    }
}

/// The same single support with the foot-placement cost on and its limit at −1 step length
/// (so that the hinge is active at any plan: the swing heel is never a step behind the COM):
/// its gradient combines the heel's and the COM's Jacobians. Weight 1e3: with 1e5 the active
/// hinge (residual ≈ 1 m) dominates the objective and the difference quotients' rounding
/// grows with it (1.6e-6, against 2.8e-7 here, the other single-support tests' level).
#[test]
fn single_support_derivatives_with_foot_placement() {
    let (error, at) = single_support_error(|c| {
        c.costs.single_support.foot_placement = 1e3;
        c.costs.single_support.foot_placement_max = -1.0;
    });
    eprintln!("single support, foot placement: worst relative error {error:.2e} ({at})");
    assert!(error < 1e-6, "{error:e}: {at}");
}

/// The same single support with the first stride's heel-strike state as a target
/// (`first_stride_state`; the reference is the start state moved by −0.05, 0 or +0.05 in
/// turn): its rows are the prediction's end state, its gradients the end state's
/// sensitivities.
#[test]
fn single_support_derivatives_with_the_first_stride_state() {
    let mut config = MpcConfig::default_preset();
    config.mpc.single_support_switches = true;
    config.costs.single_support.first_stride_state = 1e3;
    let prepared = prepared(config);
    let state =
        gaitmpc::study::first_table_4_1_toe_off(&prepared).expect("a reachable toe-off pose");
    // The start state moved by −0.05, 0 or +0.05 in turn.
    let start: Vec<f64> = state.q.iter().chain(state.qd.iter()).copied().collect();
    let mut reference = [0.0; 18];
    for (i, r) in reference.iter_mut().enumerate() {
        *r = start[i] + 0.05 * ((i % 3) as f64 - 1.0);
    }
    let mut controller = prepared.period_controller(1, &state);
    controller.set_first_stride_event(Some(reference));
    let (error, at) = worst_error_of(&mut controller, &state);
    eprintln!("single support, first-stride state: worst relative error {error:.2e} ({at})");
    assert!(error < 1e-6, "{error:e}: {at}");
}

/// The same single support with the late-stance force bound on (its rows sum the stance
/// foot's vertical forces over the prediction's last nodes).
#[test]
fn single_support_derivatives_with_the_late_stance_force() {
    let (error, at) = single_support_error(|c| c.constraints.late_stance_force_fraction = 0.6);
    eprintln!("single support, late-stance force: worst relative error {error:.2e} ({at})");
    assert!(error < 1e-6, "{error:e}: {at}");
}

/// Torques a previous period might have left (N·m; hip, knee, ankle right, then left), far
/// from the new period's own, so that the continuity residuals and the handover offsets are
/// large.
const PREVIOUS_TORQUE: [f64; 6] = [40.0, -60.0, 25.0, -35.0, 80.0, -50.0];

/// Double support after a previous period: the torque-continuity cost (its residuals are the
/// MPC joints' torques at the first node) and the HAT hip's decaying handover offset (a
/// function of time, so it enters the time variable's column, here the lag heel-off switch,
/// through ∂τ/∂t). A first step: τ(t₀) depends on each joint's first coefficient alone.
#[test]
fn double_support_derivatives_with_torque_continuity_and_handover() {
    let (error, at) = double_support_error_after(Some(PREVIOUS_TORQUE), |c| {
        c.costs.double_support.torque_continuity = 1e-2;
        c.pd.handover_time_constant_s = 0.04;
    });
    eprintln!("double support, torque continuity: worst relative error {error:.2e} ({at})");
    assert!(error < 1e-6, "{error:e}: {at}");
}

/// The same for the single support from the first Table 4.1 pose (the stance knee's and the
/// stance hip's PD handed over, their offsets decaying through the heel-off switch).
#[test]
fn single_support_derivatives_with_torque_continuity_and_handover() {
    let (error, at) = single_support_error_after(Some(PREVIOUS_TORQUE), |c| {
        c.costs.single_support.torque_continuity = 1e-2;
        c.pd.handover_time_constant_s = 0.04;
    });
    eprintln!("single support, torque continuity: worst relative error {error:.2e} ({at})");
    assert!(error < 1e-6, "{error:e}: {at}");
}

/// A continuing step's torque-continuity residual: the first double support's controller
/// (its B-spline from the period's start), the step's NLP 30 ms later (the same state, its
/// clock moved), where τ(t₀) combines several coefficients of each joint rather than the
/// first alone.
#[test]
fn double_support_derivatives_with_torque_continuity_inside_the_period() {
    let mut config = MpcConfig::default_preset();
    config.mpc.initial_guess_normal_moments = false;
    config.costs.double_support.torque_continuity = 1e-2;
    let prepared = prepared(config);
    let mut controller = prepared.period_controller(0, &prepared.initial);
    controller.set_previous_torque(Some(PREVIOUS_TORQUE));
    let mut later = prepared.initial.clone();
    later.t += 0.03;
    let (error, at) = worst_error_of(&mut controller, &later);
    eprintln!(
        "double support 30 ms in, torque continuity: worst relative error {error:.2e} ({at})"
    );
    assert!(error < 1e-6, "{error:e}: {at}");
}
