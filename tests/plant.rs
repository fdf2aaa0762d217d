//! The plant: quiet standing, a drop onto the ground, the free dynamics, convergence of the
//! integrator, and located contact events.

mod common;

use gaitmpc::actuation::{JointVector, NJ};
use gaitmpc::model::{NQ, Vector, dynamics, eom};
use gaitmpc::plant::{
    ContactEvent, FootEvent, NoTorque, Plant, PlantSettings, TorqueCommand, foot_events,
};

/// Joint-space PD to fixed angles (a holding controller).
struct Hold {
    target: JointVector,
    stiffness: f64,
    damping: f64,
}

impl TorqueCommand for Hold {
    fn command(&self, _t: f64, q: &Vector, qd: &Vector) -> (JointVector, JointVector) {
        let control = std::array::from_fn(|j| {
            -self.stiffness * (q[3 + j] - self.target[j]) - self.damping * qd[3 + j]
        });
        ([0.0; NJ], control)
    }
}

fn plant(settings: PlantSettings) -> Plant {
    let (model, actuation, contact) = common::subject2();
    Plant::new(model, actuation, contact, settings)
}

fn body_weight(plant: &Plant) -> f64 {
    plant.total_mass() * plant.model().params.gravity
}

#[test]
fn quiet_standing_carries_body_weight() {
    let plant = plant(PlantSettings::default());
    let q = common::standing_pose(plant.model());
    let mut state = plant.state_at(0.0, q, [0.0; NQ]);
    let hold = Hold {
        target: [0.0; NJ],
        stiffness: 3000.0,
        damping: 30.0,
    };
    let mut events = Vec::new();
    let mut vertical = Vec::new();
    while state.t < 2.0 {
        plant.step(&mut state, &hold, &mut events).unwrap();
        if state.t > 1.5 {
            let s = plant.sample(&state, &hold);
            vertical.push(s.contact_forces.iter().map(|f| f[1]).sum::<f64>());
        }
    }
    let weight = body_weight(&plant);
    let mean = vertical.iter().sum::<f64>() / vertical.len() as f64;
    let worst = vertical
        .iter()
        .map(|f| (f - weight).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "standing: weight {weight:.2} N, mean vertical force {mean:.2} N, worst deviation {worst:.3} N"
    );
    assert!(worst < 0.01 * weight, "vertical force off by {worst} N");
    assert!(state.q[2].abs() < 0.02, "HAT angle {}", state.q[2]);
    assert!(
        events.is_empty(),
        "no contact changes while standing: {events:?}"
    );
    assert!(state.contacts.iter().all(|c| c.active));
}

/// Total energy including the contact and controller springs (J).
fn stored_energy(plant: &Plant, state: &gaitmpc::plant::PlantState, hold: &Hold) -> f64 {
    let trig = eom::Trig::new(&state.q);
    let (mut p, mut v, mut j, mut jd) =
        ([[0.0; 2]; 4], [[0.0; 2]; 4], [[0.0; NQ]; 8], [[0.0; 2]; 4]);
    eom::contact_points(
        plant.model(),
        &trig,
        &state.q,
        &state.qd,
        &mut p,
        &mut v,
        &mut j,
        &mut jd,
    );
    let mut springs = 0.0;
    for (i, (position, contact)) in p.iter().zip(&state.contacts).enumerate() {
        if contact.active {
            let c = plant.contact().point(i);
            let d = (-position[1]).max(0.0);
            springs += 0.5 * c.k_y_n_per_m * d * d;
            springs += 0.5 * c.k_x_n_per_m * (position[0] - contact.anchor_x).powi(2);
        }
    }
    for jn in 0..NJ {
        springs += 0.5 * hold.stiffness * (state.q[3 + jn] - hold.target[jn]).powi(2);
        let a = plant.actuation.joint(jn);
        springs +=
            0.5 * a.passive_stiffness_nm_per_rad * (state.q[3 + jn] - a.rest_angle_rad).powi(2);
    }
    plant.energy(&state.q, &state.qd) + springs
}

#[test]
fn a_two_centimetre_drop_settles_without_energy_gain() {
    let plant = plant(PlantSettings::default());
    let mut q = common::standing_pose(plant.model());
    q[1] += 0.02;
    let mut state = plant.state_at(0.0, q, [0.0; NQ]);
    let hold = Hold {
        target: [0.0; NJ],
        stiffness: 3000.0,
        damping: 30.0,
    };
    let mut events = Vec::new();
    let initial = stored_energy(&plant, &state, &hold);
    let mut highest = initial;
    let mut deepest: f64 = 0.0;
    while state.t < 1.5 {
        plant.step(&mut state, &hold, &mut events).unwrap();
        highest = highest.max(stored_energy(&plant, &state, &hold));
        let s = plant.sample(&state, &hold);
        deepest = deepest.max(
            s.contact_positions
                .iter()
                .map(|p| -p[1])
                .fold(0.0, f64::max),
        );
    }
    // The penetration the stiffness implies: all the drop's energy m g (h + d) stored in the
    // four vertical springs, ½·4k·d² (damping only lowers it).
    let weight = body_weight(&plant);
    let k = plant.contact().point(0).k_y_n_per_m;
    let implied = (weight + (weight * weight + 8.0 * k * weight * 0.02).sqrt()) / (4.0 * k);
    eprintln!(
        "drop: energy {initial:.3} J, highest {highest:.3} J, deepest {:.2} mm (implied bound {:.2} mm)",
        deepest * 1e3,
        implied * 1e3
    );
    assert!(
        highest <= initial + 1e-6 * initial.abs(),
        "energy rose from {initial} to {highest}"
    );
    assert!(deepest <= implied, "penetration {deepest} beyond {implied}");
    assert_eq!(events.len(), 4, "four touchdowns: {events:?}");
    assert!(events.iter().all(|e| e.touchdown));
    // Settled: the bounce is gone and the ground carries the body.
    assert!(
        state.qd[1].abs() < 1e-3,
        "vertical velocity {}",
        state.qd[1]
    );
    let carried: f64 = plant
        .sample(&state, &hold)
        .contact_forces
        .iter()
        .map(|f| f[1])
        .sum();
    assert!(
        (carried - weight).abs() < 0.01 * weight,
        "ground carries {carried} N of {weight} N"
    );
}

#[test]
fn without_contact_and_actuation_the_plant_is_the_free_dynamics() {
    let mut plant = plant(PlantSettings {
        contact_enabled: false,
        ..Default::default()
    });
    for s in plant.actuation.switches.iter_mut() {
        *s = gaitmpc::actuation::ComponentSwitches {
            linear: false,
            limit: false,
            hard_stop: false,
            base: false,
            control: false,
        };
    }
    let mut rng = common::Rng::new(3);
    for _ in 0..200 {
        let q: Vector = rng.array(-0.5, 0.5);
        let qd: Vector = rng.array(-2.0, 2.0);
        let state = plant.state_at(0.0, q, qd);
        let (qdd, _, forces) = plant.acceleration(0.0, &q, &qd, &state.contacts, &NoTorque);
        let free = dynamics::forward_dynamics(plant.model(), &q, &qd, &[0.0; NQ]);
        assert_eq!(qdd, free);
        assert!(forces.iter().all(|f| f == &[0.0, 0.0]));
    }
}

/// Walking-like motion: from standing, a torque pattern lifts and swings the right leg and
/// puts it down again while the body leans, so contacts change.
struct Swing;

impl TorqueCommand for Swing {
    fn command(&self, t: f64, q: &Vector, qd: &Vector) -> (JointVector, JointVector) {
        let phase = (t / 0.5 * std::f64::consts::PI).sin();
        let target = [
            0.5 * phase,
            -0.8 * phase,
            0.2 * phase,
            -0.1 * phase,
            0.0,
            0.0,
        ];
        let control = std::array::from_fn(|j| -300.0 * (q[3 + j] - target[j]) - 20.0 * qd[3 + j]);
        ([0.0; NJ], control)
    }
}

fn simulate(step: f64, duration: f64) -> (gaitmpc::plant::PlantState, Vec<ContactEvent>) {
    let plant = plant(PlantSettings {
        step_s: step,
        ..Default::default()
    });
    let q = common::standing_pose(plant.model());
    let mut state = plant.state_at(0.0, q, [0.0; NQ]);
    let mut events = Vec::new();
    let steps = (duration / step).round() as usize;
    for _ in 0..steps {
        plant.step(&mut state, &Swing, &mut events).unwrap();
    }
    (state, events)
}

#[test]
fn halving_the_step_changes_the_state_little() {
    let (coarse, coarse_events) = simulate(1e-4, 0.5);
    let (fine, fine_events) = simulate(0.5e-4, 0.5);
    let difference = (0..NQ)
        .map(|i| {
            (coarse.q[i] - fine.q[i])
                .abs()
                .max((coarse.qd[i] - fine.qd[i]).abs() * 0.01)
        })
        .fold(0.0, f64::max);
    eprintln!(
        "convergence: max |Δq|, 0.01 s·|Δq̇| after 0.5 s = {difference:e}; events {} / {}",
        coarse_events.len(),
        fine_events.len()
    );
    // Stated tolerance: 1e-6 (m, rad; and 1e-4 m/s, rad/s for velocities).
    assert!(difference < 1e-6, "{difference}");
    assert!(!coarse_events.is_empty(), "the motion must change contacts");
    assert_eq!(coarse_events.len(), fine_events.len());
    for (a, b) in coarse_events.iter().zip(&fine_events) {
        assert_eq!((a.point, a.touchdown), (b.point, b.touchdown));
        assert!((a.t - b.t).abs() < 1e-6, "event times {} vs {}", a.t, b.t);
    }
    // Foot-level events: the right foot leaves and strikes again.
    let plant = plant(PlantSettings::default());
    let start = plant.state_at(0.0, common::standing_pose(plant.model()), [0.0; NQ]);
    let feet = foot_events(&start.contacts, &coarse_events);
    assert!(
        feet.iter()
            .any(|&(_, foot, e)| foot == 0 && e == FootEvent::ToeOff),
        "{feet:?}"
    );
}
