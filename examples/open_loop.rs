//! The thesis's open-loop check (Section 3.1): one single-support period of the plant driven by
//! base torques alone, with no MPC term.
//!
//! `cargo run --release --example open_loop [OUT_DIR]` (default `runs/open-loop`). Subject 2,
//! normal gait. The single support starts where the default double support ends (right
//! toe-off, reached in closed loop); from there the four MPC joints (the period's joint split,
//! `JointRoles::single_support`) get the base torque
//! polynomials fitted to the normal-gait joint moments (Schwartz et al. 2008, scaled by body
//! mass; `src/mpc/base.rs`), the PD joints (stance hip and knee) their PD law, and the coefficients of the
//! control basis are zero. The plant runs until the swing heel strikes, a fall (hip below 55 % of its start height or trunk beyond 57°), or 1.5 × the
//! nominal single-support duration. Written: `trajectory.csv` (t, q, q̇, joint torques, ground
//! forces), `stick.png`/`stick.svg` (a figure every 40 ms) and a one-line verdict on stdout.

use std::fmt::Write as _;
use std::sync::Arc;

use gaitmpc::basis::{BSplineBasis, BSplineKnots};
use gaitmpc::cycle::{self, CYCLE, CycleSettings};
use gaitmpc::mpc::base::base_torques;
use gaitmpc::mpc::law::{ControlLaw, JointRoles, LawCommand, Plan};
use gaitmpc::mpc::{MpcConfig, PeriodKind};
use gaitmpc::run::{Inputs, prepare};

fn main() {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "runs/open-loop".into());
    let out = std::path::PathBuf::from(out);
    std::fs::create_dir_all(&out).expect("output folder");
    let subject = gaitmpc::subject::builtin_subject("subject2").expect("subject2");
    let condition = gaitmpc::subject::builtin_condition("normal").expect("normal");
    let config = MpcConfig::default_preset();
    let prepared = prepare(Inputs::new(subject, condition, config, 1)).expect("inputs resolve");
    let plant = &prepared.plant;

    // DS1 in closed loop, to the right toe-off.
    let ds = gaitmpc::run::simulate(&prepared, &CycleSettings::period(0, 0.01), &mut |_, _| {});
    assert!(ds.completed, "the double support did not reach toe-off");
    let mut state = ds.last.clone();

    // SS1, open loop: base torques on the MPC joints, PD on the stance hip and knee, no control term.
    let (kind, stance) = CYCLE[1];
    assert_eq!(kind, PeriodKind::SingleSupport);
    let nominal = cycle::nominal_duration(kind, prepared.targets.cycle_time_s());
    let mass = plant.total_mass();
    let roles = JointRoles::single_support(stance, &prepared.inputs.config.pd);
    let base = base_torques(kind, stance, &roles, state.t, nominal, mass);
    let basis =
        BSplineBasis::new(state.t, state.t + nominal, 8, BSplineKnots::Uniform).expect("a basis");
    let functions = gaitmpc::basis::TorqueBasis::len(&basis);
    let law = ControlLaw {
        plan: Plan {
            basis: Arc::new(basis),
            coefficients: vec![0.0; roles.mpc.len() * functions],
            end_time: state.t + nominal,
            path: None,
        },
        roles,
        base: Arc::new(base),
    };
    let command = LawCommand { law: &law };

    let start = state.t;
    let swing_heel = match stance {
        gaitmpc::subject::Side::Left => 0,
        gaitmpc::subject::Side::Right => 2,
    };
    let mut samples = vec![plant.sample(&state, &command)];
    let mut events = Vec::new();
    let mut verdict = String::from("no heel strike within 1.5 x the nominal duration");
    let record_every = 20; // plant steps of 0.1 ms: a sample every 2 ms
    let mut step = 0usize;
    let mut first_scuff = None;
    while state.t < start + 1.5 * nominal {
        if let Err(e) = plant.step(&mut state, &command, &mut events) {
            verdict = format!("stopped: {e}");
            break;
        }
        step += 1;
        if step.is_multiple_of(record_every) {
            samples.push(plant.sample(&state, &command));
        }
        if first_scuff.is_none() {
            first_scuff = events
                .iter()
                .find(|e| e.touchdown && e.point == swing_heel + 1)
                .map(|e| e.t - start);
        }
        if let Some(e) = events.iter().find(|e| e.touchdown && e.point == swing_heel) {
            let points = plant.contact_positions(&state.q);
            let stance_heel = if swing_heel == 0 { 2 } else { 0 };
            verdict = format!(
                "swing heel strikes {:.3} s into single support (nominal {:.3} s), step {:.3} m (target {:.3} m)",
                e.t - start,
                nominal,
                points[swing_heel][0] - points[stance_heel][0],
                prepared.targets.step_length_m
            );
            break;
        }
        if state.q[1] < 0.55 * prepared.initial.q[1] || state.q[2].abs() > 1.0 {
            verdict = format!(
                "fell {:.3} s into single support: pelvis height {:.3} m, trunk {:.1}°",
                state.t - start,
                state.q[1],
                state.q[2].to_degrees()
            );
            break;
        }
    }
    samples.push(plant.sample(&state, &command));
    println!(
        "after {:.3} s: pelvis advanced {:.3} m, height {:.3} m (start {:.3} m), trunk {:.1}°",
        state.t - start,
        state.q[0] - samples[0].q[0],
        state.q[1],
        samples[0].q[1],
        state.q[2].to_degrees()
    );

    let mut csv = String::from("t_s");
    for i in 0..9 {
        write!(csv, ",q{i}").unwrap();
    }
    for i in 0..9 {
        write!(csv, ",qd{i}").unwrap();
    }
    for j in 0..6 {
        write!(csv, ",tau{j}_nm").unwrap();
    }
    for p in ["heel_r", "toe_r", "heel_l", "toe_l"] {
        write!(csv, ",{p}_fx_n,{p}_fy_n").unwrap();
    }
    csv.push('\n');
    for s in &samples {
        write!(csv, "{:.6}", s.t).unwrap();
        for v in s.q.iter().chain(s.qd.iter()) {
            write!(csv, ",{v:.9}").unwrap();
        }
        for v in s.torques.total {
            write!(csv, ",{v:.6}").unwrap();
        }
        for f in &s.contact_forces {
            write!(csv, ",{:.6},{:.6}", f[0], f[1]).unwrap();
        }
        csv.push('\n');
    }
    std::fs::write(out.join("trajectory.csv"), csv).expect("trajectory.csv");
    gaitmpc::plots::stick_figures(
        &out.join("stick"),
        plant.model(),
        &samples,
        0.04,
        "Open loop: base torques only, one single support (Subject 2)",
    )
    .expect("stick figure");
    println!("{verdict}");
    if let Some(t) = first_scuff {
        println!("the swing toe first touched the ground {t:.3} s into single support");
    }
    println!("written: {}", out.display());
}
