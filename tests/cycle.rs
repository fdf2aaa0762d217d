//! End-to-end: the default configuration walks Subject 2 through a full gait cycle in closed
//! loop on the compliant plant, and the pieces the cycle is built from behave.

use gaitmpc::cycle::{self, DOUBLE_SUPPORT_FRACTION};
use gaitmpc::evaluation::EventKind;
use gaitmpc::mpc::law::joint_index;
use gaitmpc::mpc::{MpcConfig, PeriodEnd, PeriodKind, VelocityReference};
use gaitmpc::run::{self, Inputs, RunStatus};
use gaitmpc::subject::{AngleSource, JointKind, Side, normative};

fn prepared(subject: &str, config: MpcConfig) -> run::Prepared {
    prepared_in(subject, "normal", config)
}

fn prepared_in(subject: &str, condition: &str, config: MpcConfig) -> run::Prepared {
    let subject = gaitmpc::subject::builtin_subject(subject).expect("builtin subject");
    let condition = gaitmpc::subject::builtin_condition(condition).expect("builtin condition");
    let mut inputs = Inputs::new(subject, condition, config, 1);
    inputs.record_interval_s = 0.002;
    run::prepare(inputs).expect("inputs resolve")
}

/// The run's first period (DS1) alone from `prepared`'s initial state, recorded every
/// `record_interval_s`.
fn first_period(prepared: &run::Prepared, record_interval_s: f64) -> cycle::CycleResult {
    cycle::simulate(
        &prepared.plant,
        &prepared.inputs.config,
        &prepared.targets,
        prepared.initial.clone(),
        &cycle::CycleSettings::period(0, record_interval_s),
        &mut |_, _| {},
    )
}

/// One cycle ended well: status ok, the events right TO, right HS, left TO, left HS.
fn assert_walked_a_cycle(outcome: &run::Outcome) {
    assert_eq!(outcome.status, RunStatus::Ok, "{:?}", outcome.failure);
    let order: Vec<(EventKind, Side)> = outcome.events.iter().map(|e| (e.kind, e.side)).collect();
    assert_eq!(
        order,
        vec![
            (EventKind::ToeOff, Side::Right),
            (EventKind::HeelStrike, Side::Right),
            (EventKind::ToeOff, Side::Left),
            (EventKind::HeelStrike, Side::Left)
        ]
    );
}

/// Subject 2, default configuration, one cycle: DS1 ends at right toe-off with the COM's forward
/// velocity (what the default targets) within 5 % of the target; SS1 ends at right heel strike
/// with the step length within 2 % and no earlier contact of the swing foot (issue 5) and both
/// steps within 5 %; the four events come in
/// order; the state is continuous between periods; stance and double support in the normal
/// ranges.
#[test]
fn subject2_walks_a_full_cycle() {
    let prepared = prepared("subject2", MpcConfig::default_preset());
    let outcome = run::execute(&prepared, &mut |_, _| {});
    assert_walked_a_cycle(&outcome);
    assert!(
        outcome.result.max_state_jump <= 1e-9,
        "state jump {}",
        outcome.result.max_state_jump
    );
    let ds1 = &outcome.result.periods[0];
    assert_eq!(ds1.kind, PeriodKind::DoubleSupport);
    let end = &ds1.end_state;
    let q: [f64; 9] = std::array::from_fn(|i| end[i]);
    let qd: [f64; 9] = std::array::from_fn(|i| end[9 + i]);
    let com_vx = prepared.plant.com_velocity(&q, &qd)[0];
    let target = prepared.targets.speed_mps;
    assert!(
        (com_vx - target).abs() <= 0.05 * target,
        "COM velocity at TO {com_vx} vs {target}"
    );
    // SS1 (left stance): the right (swing) foot's first touchdown is the heel strike that ends
    // the period, no earlier contact (issue 5).
    let ss1 = &outcome.result.periods[1];
    assert_eq!(
        (ss1.kind, ss1.lead),
        (PeriodKind::SingleSupport, Side::Left)
    );
    let PeriodEnd::Event {
        time: heel_strike, ..
    } = ss1.end
    else {
        panic!("SS1 ended by {:?}", ss1.end)
    };
    let swing_touchdowns: Vec<f64> = ss1
        .contact_events
        .iter()
        .filter(|e| e.touchdown && e.point < 2)
        .map(|e| e.t)
        .collect();
    // The period's end time is its event's plant-step time, the same number.
    assert_eq!(
        swing_touchdowns.first(),
        Some(&heel_strike),
        "swing touchdowns {swing_touchdowns:?}, heel strike {heel_strike}"
    );
    // The run's own verdict against the acceptance bounds agrees with the checks below, and
    // summary.json carries it.
    assert!(
        outcome.acceptance[0].within_bounds,
        "{:?}",
        outcome.acceptance[0].outside_bounds
    );
    let folder = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("cycle-subject2-summary");
    gaitmpc::run::write_run_folder(&folder, &prepared, &outcome, true).expect("a run folder");
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(folder.join("summary.json")).expect("summary.json"),
    )
    .expect("summary.json parses");
    assert_eq!(summary["strides_within_bounds"], 1);
    assert_eq!(summary["strides"][0]["within_bounds"], true);
    assert_eq!(
        summary["strides"][0]["outside_bounds"],
        serde_json::json!([])
    );
    assert_eq!(
        summary["strides"][0]["cycle_time_s"], summary["metrics"]["cycle_time_s"],
        "the stride's metrics flattened beside its verdict"
    );
    let m = &outcome.strides[0];
    let step = prepared.targets.step_length_m;
    // Measured 0.706 m (left) and 0.705 m (right, SS1) against 0.710 m (stop 26's default;
    // 0.711 and 0.711 before).
    assert!(
        (m.step_length_right_m - step).abs() <= 0.02 * step,
        "SS1 step {} vs {step}",
        m.step_length_right_m
    );
    for (side, value) in [
        ("right", m.step_length_right_m),
        ("left", m.step_length_left_m),
    ] {
        assert!(
            (value - step).abs() <= 0.05 * step,
            "{side} step {value} vs {step}"
        );
    }
    for (side, value) in [("right", m.stance_pct_right), ("left", m.stance_pct_left)] {
        assert!((55.0..=65.0).contains(&value), "{side} stance {value} %");
    }
    assert!(
        (15.0..=30.0).contains(&m.double_support_pct),
        "double support {}",
        m.double_support_pct
    );
    let cycle = prepared.targets.cycle_time_s();
    assert!(
        (m.cycle_time_s - cycle).abs() <= 0.10 * cycle,
        "cycle {} vs {cycle}",
        m.cycle_time_s
    );
    // The run folder's angle curves exist and span the cycle.
    let cycles = outcome.cycles.as_ref().expect("joint-angle cycles");
    assert_eq!(cycles.percent_gc.len(), 101);
    // The trajectory reaches the run's last state, the end of the plant step that found the
    // final heel strike (not the last 1 ms sample before it), and its clock is written to the
    // nanosecond: 0.002, not 0.0020000000000000005 (this test records every 2 ms).
    let last_event = outcome.result.periods.last().expect("periods").end.time();
    let samples = &outcome.result.samples;
    let final_sample = samples.last().expect("samples");
    assert_eq!(final_sample.q, outcome.result.last.q);
    assert!(
        final_sample.t >= last_event && final_sample.t - last_event <= 1e-4 + 1e-9,
        "final sample at {} s, final event at {last_event} s",
        final_sample.t
    );
    let trajectory = std::fs::read_to_string(folder.join("trajectory.csv")).expect("trajectory");
    let times: Vec<&str> = trajectory
        .lines()
        .skip(1)
        .map(|line| line.split(',').next().expect("a time"))
        .collect();
    assert_eq!(times.len(), samples.len());
    assert_eq!(&times[..3], ["0", "0.002", "0.004"]);
    for time in &times {
        let digits = time.split('.').nth(1).map_or(0, str::len);
        assert!(digits <= 9, "time {time} has more than nanosecond digits");
    }
    assert!(
        samples.windows(2).all(|pair| pair[1].t > pair[0].t),
        "sample times strictly increase"
    );
}

/// When the recorder keeps every plant step, the final state is recorded already and is not
/// appended a second time: the last two samples are one plant step apart.
#[test]
fn the_final_state_is_recorded_once() {
    let prepared = prepared("subject2", MpcConfig::default_preset());
    let step = prepared.plant.settings.step_s;
    let result = first_period(&prepared, step);
    assert!(
        matches!(result.periods[0].end, PeriodEnd::Event { .. }),
        "DS1 ended by {:?}",
        result.periods[0].end
    );
    let samples = &result.samples;
    let (last, before) = (&samples[samples.len() - 1], &samples[samples.len() - 2]);
    assert_eq!(last.q, result.last.q);
    assert!(
        (last.t - before.t - step).abs() < 1e-9,
        "last two samples at {} and {} s",
        before.t,
        last.t
    );
}

/// With the thesis's (and Sun's) pelvis velocity as the double-support target, Subject 2's first
/// double support ends at toe-off with the pelvis velocity within 5 % of the target (issue 5's
/// acceptance; the default measures the COM instead, see docs/mpc.md).
#[test]
fn double_support_reaches_its_pelvis_velocity_target() {
    let mut config = MpcConfig::default_preset();
    config.costs.double_support.velocity_reference = VelocityReference::Pelvis;
    let prepared = prepared("subject2", config);
    let settings = cycle::CycleSettings::period(0, 0.01);
    let result = run::simulate(&prepared, &settings, &mut |_, _| {});
    let ds1 = &result.periods[0];
    assert!(matches!(ds1.end, PeriodEnd::Event { .. }), "{:?}", ds1.end);
    let vx = ds1.end_state[9];
    let target = prepared.targets.speed_mps;
    assert!(
        (vx - target).abs() <= 0.05 * target,
        "pelvis velocity at TO {vx} vs {target}"
    );
}

/// `mpc.fresh_second_step`: a period's second step is solved like its first (here with the
/// recovery iteration cap, 40), not from the carried-over trust region with the continuing
/// steps' 8 iterations. Subject 2's DS1, measured: its second step takes 17 iterations when
/// fresh; with the option off it is capped at 8.
#[test]
fn the_second_step_is_solved_like_a_first() {
    let settings = cycle::CycleSettings::period(0, 0.01);
    let second_step = |fresh: bool| {
        let mut config = MpcConfig::default_preset();
        config.mpc.fresh_second_step = fresh;
        let prepared = prepared("subject2", config);
        let result = run::simulate(&prepared, &settings, &mut |_, _| {});
        let steps = &result.periods[0].steps;
        assert!(steps.len() > 1, "{} steps", steps.len());
        let second = &steps[1];
        // The iteration count sums over the candidates: no recovery solve may have run.
        assert!(!second.status.contains("recovery"), "{}", second.status);
        second.sqp_iterations
    };
    let defaults = MpcConfig::default_preset().mpc;
    let continuing = defaults.step_iterations;
    let fresh_iterations = second_step(true);
    let carried_iterations = second_step(false);
    assert!(
        fresh_iterations > continuing && fresh_iterations <= defaults.recovery_iterations,
        "fresh second step: {fresh_iterations} iterations"
    );
    assert!(
        carried_iterations <= continuing,
        "carried-over second step: {carried_iterations} iterations"
    );
}

/// The thesis's configuration is runnable: its first double support reaches toe-off.
#[test]
fn faithful_configuration_reaches_toe_off() {
    let mut prepared = prepared("subject2", MpcConfig::faithful_preset());
    prepared.inputs.strides = 1;
    let settings = cycle::CycleSettings::period(0, 0.01);
    let result = run::simulate(&prepared, &settings, &mut |_, _| {});
    assert!(
        matches!(result.periods[0].end, PeriodEnd::Event { .. }),
        "{:?}",
        result.periods[0].end
    );
}

/// The toe-off states of the initial-condition study satisfy their contact conditions.
#[test]
fn toe_off_states_put_the_feet_where_asked() {
    let p = prepared("subject4", MpcConfig::default_preset());
    let bands = normative::angle_bands(AngleSource::Winter);
    let (step, speed) = gaitmpc::study::TABLE_4_1_STEP_SPEED;
    let mut built = 0;
    let mut lifted = Vec::new();
    for (trial, pelvis) in (1..).zip(gaitmpc::study::TABLE_4_1) {
        let Some(state) = cycle::toe_off_state(
            &p.plant,
            bands,
            &p.clinical,
            step,
            pelvis,
            speed,
            p.targets.cycle_time_s(),
        ) else {
            continue;
        };
        built += 1;
        let points = p.plant.contact_positions(&state.q);
        assert!(
            points[2][0].abs() < 1e-9 && points[2][1].abs() < 1e-9,
            "left heel {:?}",
            points[2]
        );
        // The stance foot is flat, or, beyond a flat foot's reach, pivots on its heel with the
        // stance leg straight (the least lift that reaches).
        let toe_lift = points[3][1];
        if toe_lift.abs() > 1e-12 {
            lifted.push(trial);
            assert!(
                (0.0..=cycle::STANCE_TOE_LIFT_MAX_M).contains(&toe_lift),
                "trial {trial}: left toe {:?}",
                points[3]
            );
            // Model knee angles are flexion-negative: straight to 3° flexed, not hyperextended.
            let stance_knee = state.q[7].to_degrees();
            assert!(
                (-3.0..=0.0).contains(&stance_knee),
                "trial {trial}: stance knee {stance_knee}° at toe lift {toe_lift} m"
            );
        }
        assert!(points[1][1].abs() < 1e-9, "right toe {:?}", points[1]);
        assert!((state.q[0] - pelvis[0]).abs() < 1e-12 && (state.q[1] - pelvis[1]).abs() < 1e-12);
        assert!((state.qd[0] - speed).abs() < 1e-9);
    }
    // Trials 9, 13 and 16 are 3–9 mm beyond the flat foot's reach (lifts 6.8, 21.9, 9.3 mm).
    assert_eq!(built, 20, "poses built");
    assert_eq!(lifted, [9, 13, 16], "trials with the stance toe lifted");
}

/// A heel strike whose step is under `mpc.stumble_step_fraction` of the target ends the walk
/// as a fall. The initial state (left heel strike; the right foot on its toe, its heel
/// raised) stands for the end of a right single support.
#[test]
fn a_short_step_is_a_stumble() {
    let p = prepared("subject2", MpcConfig::default_preset());
    let end_state: [f64; 18] = std::array::from_fn(|i| {
        if i < 9 {
            p.initial.q[i]
        } else {
            p.initial.qd[i - 9]
        }
    });
    let period = |kind| gaitmpc::mpc::PeriodResult {
        kind,
        lead: Side::Right,
        start_s: 0.0,
        end: PeriodEnd::Event {
            time: 0.0,
            point: 2,
        },
        steps: Vec::new(),
        contact_events: Vec::new(),
        start_state: [0.0; 18],
        end_state,
        first_plan: None,
        mpc_joints: Vec::new(),
    };
    let outcome_of = |kind, config: &MpcConfig, targets: &cycle::GaitTargets| {
        let mut result = period(kind);
        cycle::stumble_test(&p.plant, config, targets, &mut result);
        result.end
    };
    let outcome = |config: &MpcConfig, targets: &cycle::GaitTargets| {
        outcome_of(PeriodKind::SingleSupport, config, targets)
    };
    let config = &p.inputs.config;
    let heels = p.plant.contact_positions(&p.initial.q);
    let step = heels[2][0] - heels[0][0];
    assert!(step > 0.5 * p.targets.step_length_m, "{step}");
    // The step is above half the target: no stumble at the default fraction.
    assert!(matches!(
        outcome(config, &p.targets),
        PeriodEnd::Event { .. }
    ));
    // Against a 1.5 m target it is under half: a fall, named as a stumble with the step.
    let mut long = p.targets;
    long.step_length_m = 1.5;
    match outcome(config, &long) {
        PeriodEnd::Fell {
            time,
            reason,
            touchdown,
        } => {
            assert_eq!(time, 0.0);
            assert_eq!(
                touchdown,
                Some(2),
                "a stumble keeps its heel strike (left heel)"
            );
            assert!(
                reason.starts_with(&format!("stumbled: a {step:.3} m")),
                "{reason}"
            );
            assert!(
                reason.contains("left step, under 50 % of the 1.500 m target"),
                "{reason}"
            );
        }
        other => panic!("expected a stumble, got {other:?}"),
    }
    // The stumble's touchdown stays a gait event (the left heel strike).
    let mut stumbled = period(PeriodKind::SingleSupport);
    cycle::stumble_test(&p.plant, config, &long, &mut stumbled);
    let events = gaitmpc::evaluation::events(std::slice::from_ref(&stumbled));
    assert_eq!(events.len(), 1);
    assert_eq!(
        (events[0].kind, events[0].side, events[0].point),
        (
            gaitmpc::evaluation::EventKind::HeelStrike,
            Side::Left,
            "heel"
        )
    );
    // 0 switches the test off.
    let mut off = config.clone();
    off.mpc.stumble_step_fraction = 0.0;
    assert!(matches!(outcome(&off, &long), PeriodEnd::Event { .. }));
    // Double supports are not tested.
    assert!(matches!(
        outcome_of(PeriodKind::DoubleSupport, config, &long),
        PeriodEnd::Event { .. }
    ));
}

/// The walk ratio gives the step length from the speed and back.
#[test]
fn walk_ratio_relation_round_trips() {
    for speed in [0.8, 1.0, 1.25, 1.6] {
        let step = run::step_length_from_speed(speed);
        assert!((run::speed_from_step_length(step) - speed).abs() < 1e-12);
        assert!((0.5..0.85).contains(&step), "step {step} at {speed} m/s");
    }
    // DS takes 10 % of the cycle, so SS takes 40 %.
    assert!((DOUBLE_SUPPORT_FRACTION - 0.10).abs() < 1e-12);
}

/// `[targets]`: a speed alone there gives the step length by the walk ratio (not the
/// measured step, which belongs to the measured speed), a step length alone the speed; both
/// absent, the measured gait gives both.
#[test]
fn a_configured_speed_alone_gives_the_step_by_the_walk_ratio() {
    let measured = prepared("subject2", MpcConfig::default_preset());
    assert!((measured.targets.step_length_m - 0.71).abs() < 1e-12);
    let mut config = MpcConfig::default_preset();
    config.targets.speed_mps = Some(1.1);
    let from_speed = prepared("subject2", config);
    assert!((from_speed.targets.speed_mps - 1.1).abs() < 1e-12);
    assert!(
        (from_speed.targets.step_length_m - run::step_length_from_speed(1.1)).abs() < 1e-12,
        "{}",
        from_speed.targets.step_length_m
    );
    let mut config = MpcConfig::default_preset();
    config.targets.step_length_m = Some(0.65);
    let from_step = prepared("subject2", config);
    assert!((from_step.targets.speed_mps - run::speed_from_step_length(0.65)).abs() < 1e-12);
    // summary.json's targets.origin and targets.source.
    use run::{TargetOrigin, TargetSource};
    let said = |p: &run::Prepared| (p.target_origin, p.step_source);
    assert_eq!(
        said(&measured),
        (TargetOrigin::MeasuredGait, TargetSource::Given)
    );
    assert_eq!(
        said(&from_speed),
        (TargetOrigin::Configuration, TargetSource::StepFromSpeed)
    );
    assert_eq!(
        said(&from_step),
        (TargetOrigin::Configuration, TargetSource::SpeedFromStep)
    );
    // A run replayed from its config.toml: both targets configured.
    let replayed = prepared("subject2", measured.inputs.config.clone());
    assert_eq!(
        said(&replayed),
        (TargetOrigin::Configuration, TargetSource::Given)
    );
}

/// `[targets] upward_velocity_mps`: absent, it comes from normal gait (−0.0086 m/s for
/// Subject 2); given, it replaces that one, and 0 means exactly 0. The resolved configuration
/// (what the run folder's config.toml holds) carries the value used.
#[test]
fn the_upward_velocity_target_is_resolved_unless_given() {
    let resolved = prepared("subject2", MpcConfig::default_preset());
    let from_normal_gait = resolved.targets.upward_velocity_mps;
    assert!(
        (from_normal_gait + 0.0086).abs() < 5e-4,
        "{from_normal_gait}"
    );
    assert_eq!(
        resolved.inputs.config.targets.upward_velocity_mps,
        Some(from_normal_gait)
    );
    for given in [0.0, 0.02] {
        let mut config = MpcConfig::default_preset();
        config.targets.upward_velocity_mps = Some(given);
        assert_eq!(
            prepared("subject2", config).targets.upward_velocity_mps,
            given
        );
    }
}

/// The leading leg's toe-off posture comes from the normative curves at the double-support
/// fraction of its cycle: the loading-response knee (Winter: about 15-20° of flexion, model
/// convention negative), the hip flexed and the ankle near neutral.
#[test]
fn the_lead_toe_off_posture_is_the_loading_response() {
    let targets = prepared("subject2", MpcConfig::default_preset()).targets;
    let [hip, knee, ankle] = targets.lead_toe_off_posture.map(f64::to_degrees);
    eprintln!("lead leg at toe-off: hip {hip:.1}, knee {knee:.1}, ankle {ankle:.1} deg (model)");
    assert!((-25.0..-8.0).contains(&knee), "knee {knee}");
    assert!(hip > 10.0, "hip {hip}");
    assert!(ankle.abs() < 10.0, "ankle {ankle}");
}

/// The swing-leg bounds tighten the swing knee's and ankle's ranges in single support only,
/// inside the normal ranges, in the model's convention (knee flexion negative); the stance
/// ankle's dorsiflexion bound tightens the stance ankle's upper end only.
#[test]
fn single_support_bounds_tighten_the_swing_and_stance_ranges() {
    let mut config = MpcConfig::default_preset();
    config.constraints.swing_knee_flexion_max_deg = 70.0;
    config.constraints.swing_ankle_range_deg = [-25.0, 10.0];
    config.constraints.stance_ankle_dorsiflexion_max_deg = 15.0;
    let prepared = prepared("subject2", config.clone());
    let default: [[f64; 2]; 6] =
        std::array::from_fn(|j| prepared.plant.actuation.joint(j).normal_range_rad);
    let setup = |kind| {
        cycle::period_setup(
            &prepared.plant,
            &config,
            &prepared.targets,
            &prepared.initial,
            kind,
            Side::Left,
            0.4,
            prepared.plant.total_mass(),
        )
    };
    let single = setup(PeriodKind::SingleSupport);
    let double = setup(PeriodKind::DoubleSupport);
    // The right leg swings in SS1.
    let knee_r = joint_index(JointKind::Knee, Side::Right);
    let ankle_r = joint_index(JointKind::Ankle, Side::Right);
    let knee_l = joint_index(JointKind::Knee, Side::Left);
    assert!((single.joint_ranges[knee_r][0] - (-70f64).to_radians()).abs() < 1e-12);
    assert_eq!(single.joint_ranges[knee_r][1], default[knee_r][1]);
    assert!((single.joint_ranges[ankle_r][0] - (-25f64).to_radians()).abs() < 1e-12);
    assert!((single.joint_ranges[ankle_r][1] - 10f64.to_radians()).abs() < 1e-12);
    assert_eq!(
        single.joint_ranges[knee_l], default[knee_l],
        "the stance knee keeps its range"
    );
    let ankle_l = joint_index(JointKind::Ankle, Side::Left);
    assert_eq!(single.joint_ranges[ankle_l][0], default[ankle_l][0]);
    assert!((single.joint_ranges[ankle_l][1] - 15f64.to_radians()).abs() < 1e-12);
    assert_eq!(
        double.joint_ranges, default,
        "double support keeps the normal ranges"
    );
}

/// The largest change of any joint's active torque (base + control after the plant's
/// limits, N·m) across each of the first toe-off (the end of DS1) and the first heel strike
/// (the end of SS1) in Subject 2's DS1, SS1 and DS2 under `config` with the dense interior
/// point: between the last sample before the event and the first more than 1.5 ms after it
/// (the sample at the end of the plant step that found the event still has the old law).
fn torque_jumps_at_first_events(mut config: MpcConfig) -> [f64; 2] {
    config.mpc.qp_method = gaitmpc::solver::QpMethod::DenseInteriorPoint;
    let prepared = prepared("subject2", config);
    let settings = cycle::CycleSettings {
        periods: Some(3),
        ..cycle::CycleSettings::strides(1, 0.001)
    };
    let result = run::simulate(&prepared, &settings, &mut |_, _| {});
    assert_eq!(result.periods.len(), 3, "DS1, SS1 and DS2 ran");
    let active = |s: &gaitmpc::plant::PlantSample| -> [f64; 6] {
        std::array::from_fn(|j| s.torques.base[j] + s.torques.control[j])
    };
    std::array::from_fn(|k| {
        let PeriodEnd::Event { time, .. } = result.periods[k].end else {
            panic!(
                "period {k} ended without its event: {:?}",
                result.periods[k].end
            );
        };
        let before = result
            .samples
            .iter()
            .rev()
            .find(|s| s.t < time)
            .expect("a sample");
        let after = result
            .samples
            .iter()
            .find(|s| s.t > time + 0.0015)
            .expect("a sample");
        let (a, b) = (active(before), active(after));
        (0..6).map(|j| (b[j] - a[j]).abs()).fold(0.0, f64::max)
    })
}

/// Torque continuity (`costs.*.torque_continuity` 1e-2) with the PD handover
/// (`pd.handover_time_constant_s` 0.04 s) against neither, across the first toe-off and the
/// first heel strike (about 3 ms between the two samples). Measured: 20 and 14 N·m with them
/// (the soft cost's residual at t₀: the first single-support plan's stance ankle starts 19
/// N·m from the applied torque), 115 and 99 N·m without (the new plans' own torques and the
/// new stance knee's PD). The heel strike catches a first step that ignores the previous
/// period's torque (about 110 N·m there), which the toe-off alone would not.
#[test]
fn torques_run_on_across_the_first_events_with_continuity() {
    let [toe_off_without, heel_strike_without] =
        torque_jumps_at_first_events(MpcConfig::default_preset());
    let mut config = MpcConfig::default_preset();
    config.costs.single_support.torque_continuity = 1e-2;
    config.costs.double_support.torque_continuity = 1e-2;
    config.pd.handover_time_constant_s = 0.04;
    let [toe_off, heel_strike] = torque_jumps_at_first_events(config);
    eprintln!(
        "largest torque change (N·m): toe-off {toe_off_without:.1} without, {toe_off:.1} with; \
         heel strike {heel_strike_without:.1} without, {heel_strike:.1} with"
    );
    assert!(toe_off_without > 80.0, "{toe_off_without}");
    assert!(heel_strike_without > 60.0, "{heel_strike_without}");
    assert!(toe_off < 30.0, "{toe_off}");
    assert!(heel_strike < 30.0, "{heel_strike}");
}

/// The built-in transtibial prosthesis (right): Subject 2 walks a full cycle, events in order,
/// with no active torque at the prosthetic ankle at any sample (its torque is the prosthetic
/// foot's spring-damper alone; in single support on it the MPC drives the stance knee), while
/// the intact ankle pushes off actively. Without a measured
/// prosthetic gait the targets are Subject 2's normal speed × 0.9 (the condition's
/// `target_speed_scale`) and the step length by the walk ratio; a configuration's targets
/// replace them.
#[test]
fn a_transtibial_prosthesis_walks_on_a_passive_ankle() {
    use run::{TargetOrigin, TargetSource};
    let prepared = prepared_in("subject2", "transtibial_right", MpcConfig::default_preset());
    assert_eq!(
        (prepared.target_origin, prepared.step_source),
        (TargetOrigin::ScaledNormalGait, TargetSource::SpeedScaled)
    );
    assert_eq!(prepared.measured_gait, "normal");
    // Subject 2's normal 0.71 m at 1.25 m/s, slowed at its own walk ratio.
    assert!((prepared.targets.speed_mps - 0.9 * 1.25).abs() < 1e-12);
    assert!((prepared.targets.step_length_m - 0.71 * 0.9_f64.sqrt()).abs() < 1e-12);
    let outcome = run::execute(&prepared, &mut |_, _| {});
    assert_walked_a_cycle(&outcome);
    // SS1 stands on the intact left ankle, SS2 on the prosthesis: its stance knee instead.
    let periods = &outcome.result.periods;
    assert_eq!(
        periods[1].mpc_joints[0],
        joint_index(JointKind::Ankle, Side::Left)
    );
    assert_eq!(
        periods[3].mpc_joints[0],
        joint_index(JointKind::Knee, Side::Right)
    );
    assert_eq!(
        periods[3].mpc_joints[1..],
        periods[1].mpc_joints[1..]
            .iter()
            .map(|j| (j + 3) % 6)
            .collect::<Vec<_>>()[..]
    );
    let largest = |f: &dyn Fn(&gaitmpc::plant::PlantSample) -> f64| {
        outcome
            .result
            .samples
            .iter()
            .map(|s| f(s).abs())
            .fold(0.0, f64::max)
    };
    let ankle_r = joint_index(JointKind::Ankle, Side::Right);
    let ankle_l = joint_index(JointKind::Ankle, Side::Left);
    let active =
        |j: usize| move |s: &gaitmpc::plant::PlantSample| s.torques.base[j] + s.torques.control[j];
    assert_eq!(
        largest(&active(ankle_r)),
        0.0,
        "prosthetic ankle: no active torque"
    );
    let spring = largest(&|s| s.torques.total[ankle_r]);
    assert!(
        spring > 50.0,
        "the prosthetic foot carries the stance moment: {spring} N·m"
    );
    let intact = largest(&active(ankle_l));
    assert!(intact > 50.0, "the intact ankle is actuated: {intact} N·m");

    let mut config = MpcConfig::default_preset();
    config.targets.speed_mps = Some(1.0);
    let configured = prepared_in("subject2", "transtibial_right", config);
    assert_eq!(configured.target_origin, TargetOrigin::Configuration);
    assert!((configured.targets.speed_mps - 1.0).abs() < 1e-12);
}

/// Subject 2's file with only a speed and a stride in its normal record: a test that changes
/// them would otherwise have to change its timings too, or the subject reader refuses the
/// record as inconsistent.
fn subject2_without_normal_timings() -> String {
    let mut in_normal = false;
    gaitmpc::subject::builtin_subject_text("subject2")
        .unwrap()
        .lines()
        .filter(|line| {
            if line.starts_with('[') {
                in_normal = *line == "[gait.normal]";
            }
            let timing = [
                "cycle_time",
                "strides_per_min",
                "speed_statures",
                "stance",
                "swing",
            ];
            !(in_normal && timing.iter().any(|t| line.starts_with(t)))
        })
        .map(|line| format!("{line}\n"))
        .collect()
}

/// `target_speed_scale` applies only to targets from the subject's normal record: a subject
/// with a measured record of the condition walks to that record unscaled; a normal record
/// with only a speed completes its step by the population walk ratio before scaling; scaled
/// targets outside the configuration's target ranges are refused, naming the field.
#[test]
fn the_speed_scale_applies_to_the_normal_record_only() {
    use run::{TargetOrigin, TargetSource};
    let subject_text = gaitmpc::subject::builtin_subject_text("subject2").unwrap();
    let condition = || gaitmpc::subject::builtin_condition("transtibial_right").unwrap();
    let prepare = |text: &str| {
        let subject = gaitmpc::subject::parse_subject("s.toml", text).expect("subject parses");
        let mut inputs = Inputs::new(subject, condition(), MpcConfig::default_preset(), 1);
        inputs.record_interval_s = 0.002;
        run::prepare(inputs)
    };
    let own = format!(
        "{subject_text}\n[gait.transtibial_right]\nsource = \"test\"\nspeed_mps = 1.05\n\
         stride_length_m = {{ mean = 1.30, sd = 0.04, n = 5 }}\n"
    );
    let p = prepare(&own).unwrap();
    assert_eq!(p.measured_gait, "transtibial_right");
    assert_eq!(
        (p.target_origin, p.step_source),
        (TargetOrigin::MeasuredGait, TargetSource::Given)
    );
    assert_eq!((p.targets.speed_mps, p.targets.step_length_m), (1.05, 0.65));

    let speed_only =
        subject_text.replace("stride_length_m = { mean = 1.42, sd = 0.03, n = 6 }", "");
    assert_ne!(speed_only, subject_text);
    let p = prepare(&speed_only).unwrap();
    assert_eq!(p.target_origin, TargetOrigin::ScaledNormalGait);
    let step = run::step_length_from_speed(1.25) * 0.9_f64.sqrt();
    assert!((p.targets.step_length_m - step).abs() < 1e-12);

    let slow =
        subject2_without_normal_timings().replacen("speed_mps = 1.25", "speed_mps = 0.21", 1);
    let error = prepare(&slow).unwrap_err();
    assert_eq!(error.field.as_deref(), Some("target_speed_scale"));
    assert!(error.to_string().contains("0.189 m/s"), "{error}");
}

/// Targets from a subject's measured gait must be a pair a configuration's `[targets]`
/// accepts, since the run's `config.toml` states them and repeats the run: a record whose
/// speed and stride give a running cadence is refused naming its speed, one whose stride
/// alone gives a walk-ratio speed beyond the range naming its stride; a slow walker's record
/// (0.25 m/s, within the target range) is accepted.
#[test]
fn measured_targets_are_checked_like_configured_ones() {
    let subject_text = subject2_without_normal_timings();
    let prepare = |text: &str| {
        let subject = gaitmpc::subject::parse_subject("s.toml", text).expect("subject parses");
        let condition = gaitmpc::subject::builtin_condition("normal").unwrap();
        run::prepare(Inputs::new(
            subject,
            condition,
            MpcConfig::default_preset(),
            1,
        ))
    };
    let running = subject_text.replacen("speed_mps = 1.25", "speed_mps = 2.9", 1);
    let error = prepare(&running).unwrap_err();
    assert_eq!(error.field.as_deref(), Some("gait.normal.speed_mps"));
    assert!(error.to_string().contains("cadence of 245"), "{error}");

    let long_stride_only = subject_text.replacen("speed_mps = 1.25", "", 1).replace(
        "stride_length_m = { mean = 1.42, sd = 0.03, n = 6 }",
        "stride_length_m = 2.9",
    );
    let error = prepare(&long_stride_only).unwrap_err();
    assert_eq!(error.field.as_deref(), Some("gait.normal.stride_length_m"));

    let slow = subject_text
        .replacen("speed_mps = 1.25", "speed_mps = 0.25", 1)
        .replace(
            "stride_length_m = { mean = 1.42, sd = 0.03, n = 6 }",
            "stride_length_m = 0.5",
        );
    let p = prepare(&slow).expect("a slow walker's record gives targets");
    assert_eq!((p.targets.speed_mps, p.targets.step_length_m), (0.25, 0.25));
}

/// `mpc.airborne_lead_recovery`: in Subject 2 AFO's first double support the lead (left) heel
/// leaves the ground again after the heel strike and the step at 20 ms has no usable plan
/// from the other candidates; the lead-on-heel candidate gives one, which is applied, and it
/// is tried only at steps whose plant has the lead foot off the ground. In Subject 2 normal's
/// first double support the lead foot stays down, and the option changes nothing.
#[test]
fn an_airborne_lead_foot_gets_a_recovery_on_its_heel() {
    let first_double_support = |condition: &str, airborne_lead_recovery: bool| {
        let mut config = MpcConfig::default_preset();
        config.mpc.airborne_lead_recovery = airborne_lead_recovery;
        let prepared = prepared_in("subject2", condition, config);
        first_period(&prepared, 0.002).periods.remove(0)
    };
    let with = first_double_support("afo-right", true);
    let tried: Vec<_> = with
        .steps
        .iter()
        .filter(|s| s.status.contains("lead foot on its heel"))
        .collect();
    assert!(
        tried.iter().any(|s| s.applied),
        "lead-on-heel recoveries at {:?}",
        tried.iter().map(|s| s.t).collect::<Vec<_>>()
    );
    // The lead (left) heel and toe carry no force: neither is on the ground.
    for s in &tried {
        assert_eq!(
            (s.plant_forces[2][1], s.plant_forces[3][1]),
            (0.0, 0.0),
            "at {} s",
            s.t
        );
    }
    assert!(
        matches!(with.end, PeriodEnd::Event { .. }),
        "{:?}",
        with.end
    );
    let steps = |period: &gaitmpc::mpc::PeriodResult| {
        period
            .steps
            .iter()
            .map(|s| (s.t, s.status.clone(), s.applied, s.objective))
            .collect::<Vec<_>>()
    };
    let (on, off) = (
        first_double_support("normal", true),
        first_double_support("normal", false),
    );
    assert_eq!(steps(&on), steps(&off));
    assert_eq!(on.end_state, off.end_state);
}

/// Table 4.1's trial 16 (`gait study ic`): by 0.14 s the plant's swing heel has sunk below
/// its 1 cm clearance, which no torque can restore by the prediction's first node 5 ms
/// ahead. Without the catch-up every solve from 0.14 to 0.19 s fails on that row, the plant
/// runs 60 ms on the plan made at 0.13 s and the swing toe drags on the ground (0.168 s).
/// With `constraints.clearance_catch_up_s` the rows ramp in from the ground over 30 ms, the
/// solves are applied, and the step lands at its target without a scuff.
#[test]
fn a_swing_foot_below_its_clearance_catches_up_without_a_scuff() {
    use gaitmpc::study::{self, StudyKind};
    let trial16 = |catch_up_s: f64| {
        let mut config = MpcConfig::default_preset();
        config.constraints.clearance_catch_up_s = catch_up_s;
        let cases = study::cases(StudyKind::Ic, &config).expect("the study's inputs resolve");
        let case = cases
            .iter()
            .find(|c| c.name == "default_trial16")
            .expect("trial 16");
        let outcome = study::run_case(case);
        outcome.single_support.expect("a single-support outcome")
    };
    let without = trial16(0.0);
    assert!(without.early_contact, "{without:?}");
    let early = without.early_contact_after_s.expect("a touchdown time");
    assert!((0.15..0.2).contains(&early), "{without:?}");
    let with = trial16(0.03);
    assert!(with.success, "{with:?}");
    assert!(!with.early_contact, "{with:?}");
}
