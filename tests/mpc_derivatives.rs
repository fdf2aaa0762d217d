//! The MPC's gradients and constraint Jacobians (forward sensitivities through the RK4
//! prediction, the heel-off switch and the free end time) against central finite differences
//! of the whole NLP, at perturbed points of a double and a single support.

use gaitmpc::cycle::{self, CYCLE, DOUBLE_SUPPORT_FRACTION};
use gaitmpc::mpc::base::base_torques;
use gaitmpc::mpc::{JointRoles, MpcConfig, PeriodController, PeriodKind};
use gaitmpc::plant::PlantState;
use gaitmpc::run::{self, Inputs};
use gaitmpc::subject::{AngleSource, normative};

fn prepared(config: MpcConfig) -> run::Prepared {
    let subject = gaitmpc::subject::builtin_subject("subject2").expect("builtin subject");
    let condition = gaitmpc::subject::builtin_condition("normal").expect("normal condition");
    run::prepare(Inputs::new(subject, condition, config, 1)).expect("inputs resolve")
}

/// Worst relative error over every gradient and Jacobian entry, at three seeded points.
fn worst_error(prepared: &run::Prepared, period: usize, state: &PlantState) -> (f64, String) {
    let (kind, lead) = CYCLE[period];
    let config = &prepared.inputs.config;
    let cycle_time = prepared.targets.cycle_time_s();
    let nominal = match kind {
        PeriodKind::DoubleSupport => DOUBLE_SUPPORT_FRACTION * cycle_time,
        PeriodKind::SingleSupport => (0.5 - DOUBLE_SUPPORT_FRACTION) * cycle_time,
    };
    let mass = run::total_mass(&prepared.plant);
    let setup = cycle::period_setup(
        &prepared.plant,
        config,
        &prepared.targets,
        state,
        kind,
        lead,
        nominal,
        mass,
    );
    let roles = match kind {
        PeriodKind::SingleSupport => JointRoles::single_support(lead, &config.pd),
        PeriodKind::DoubleSupport => {
            JointRoles::double_support(lead, &config.pd, config.mpc.double_support_joints)
        }
    };
    let base = base_torques(kind, lead, &roles, state.t, nominal, mass);
    let mut controller = PeriodController::new(
        &prepared.plant,
        setup,
        config,
        base,
        state.t + nominal,
        state,
    );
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

#[test]
fn double_support_derivatives_match_finite_differences() {
    let prepared = prepared(MpcConfig::default_preset());
    let (error, at) = worst_error(&prepared, 0, &prepared.initial);
    eprintln!("double support: worst relative error {error:.2e} ({at})");
    assert!(error < 1e-4, "{error:e}: {at}");
}

/// With the stance foot flat and the heel-off switch predicted, the decision vector holds the
/// heel-off time and the end time; the state jump at the switch is differentiated exactly.
#[test]
fn single_support_derivatives_match_finite_differences() {
    let mut config = MpcConfig::default_preset();
    config.mpc.single_support_switches = true;
    let prepared = prepared(config);
    let bands = normative::angle_bands(AngleSource::Winter);
    let (step, speed) = gaitmpc::study::TABLE_4_1_STEP_SPEED;
    let state = gaitmpc::study::TABLE_4_1
        .iter()
        .find_map(|&pelvis| {
            cycle::toe_off_state(
                &prepared.plant,
                bands,
                &prepared.clinical,
                step,
                pelvis,
                speed,
                prepared.targets.cycle_time_s(),
            )
        })
        .expect("a reachable toe-off pose");
    let (error, at) = worst_error(&prepared, 1, &state);
    eprintln!("single support: worst relative error {error:.2e} ({at})");
    assert!(error < 1e-3, "{error:e}: {at}");
}
