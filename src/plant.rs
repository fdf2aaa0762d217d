//! The plant: the 9-DOF forward-dynamic model with compliant ground contact and the five-part
//! joint actuation (thesis 3.1), integrated accurately with contact events located in time.
//!
//! `M(q)·q̈ + h(q, q̇) = Sᵀτ(q, q̇, t) + Σᵢ Jᵢ(q)ᵀ Fᵢ(q, q̇)` with τ the joint torques of
//! [`crate::actuation`] and Fᵢ the ground forces of [`crate::contact`] at the four contact points.
//!
//! # Integration
//!
//! Classical fourth-order Runge–Kutta with a fixed step (0.1 ms by default). The contact is
//! stiff (k = 2·10⁵ N/m on a foot of about 1 kg: ω ≈ 450 rad/s, ωh ≈ 0.045, well inside RK4's
//! stability region) but smooth between events, so an explicit high-order scheme with a small
//! step is accurate and cheap (one step costs four evaluations of about 0.3 µs). The places
//! where the right-hand side is not smooth are the contact switches: when a point reaches the
//! ground (height 0 going down) or leaves it (height 0 going up) within a step, the crossing is
//! located by bisection on the step length to [`PlantSettings::event_tolerance_s`], the step is
//! cut there, the contact mode switched, and integration resumes. So the scheme keeps its order
//! across touchdowns and lift-offs, and heel strike and toe-off times are exact to the
//! tolerance. Convergence is tested in `tests/plant.rs`.

use crate::actuation::{Actuation, JointVector, NJ, TorqueBreakdown, coordinate_of_joint};
use crate::contact::{GroundContact, NP, PointContact, foot_of_point};
use crate::model::{NQ, Vector, eom};
use serde::Serialize;

/// A plant time as recorded and written (s): rounded to the nanosecond, the default event
/// tolerance ([`PlantSettings::event_tolerance_s`]). The plant's clock is a sum of 0.1 ms
/// steps, so it carries their accumulated rounding (0.0010000000000000002 for 0.001 after ten
/// steps, 1.1539999999998896 for 1.154); the rounded value is the nearer to the exact sum of
/// the steps. The integration itself keeps the unrounded clock.
pub fn recorded_time(t: f64) -> f64 {
    (t * 1e9).round() / 1e9
}

/// The plant's state.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlantState {
    /// Time (s).
    pub t: f64,
    /// Generalised coordinates (m, rad).
    pub q: Vector,
    /// Generalised velocities (m/s, rad/s).
    pub qd: Vector,
    /// Contact mode and anchor of each contact point.
    pub contacts: [PointContact; NP],
}

/// The torque a controller commands at the joints, as a function of time and state: the base
/// polynomial part and the controller part, each per joint (N·m).
pub trait TorqueCommand {
    /// `(base, control)` at time `t` (s) and state (q, q̇).
    fn command(&self, t: f64, q: &Vector, qd: &Vector) -> (JointVector, JointVector);
}

/// No active torque.
pub struct NoTorque;

impl TorqueCommand for NoTorque {
    fn command(&self, _t: f64, _q: &Vector, _qd: &Vector) -> (JointVector, JointVector) {
        ([0.0; NJ], [0.0; NJ])
    }
}

/// Integration settings.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct PlantSettings {
    /// Integration step (s).
    pub step_s: f64,
    /// Tolerance of located contact events (s).
    pub event_tolerance_s: f64,
    /// Whether ground contact acts (off: the free dynamics).
    pub contact_enabled: bool,
}

impl Default for PlantSettings {
    fn default() -> Self {
        PlantSettings {
            step_s: 1e-4,
            event_tolerance_s: 1e-9,
            contact_enabled: true,
        }
    }
}

/// A contact point reaching or leaving the ground.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ContactEvent {
    /// Time (s).
    pub t: f64,
    /// Contact point index (heel_r, toe_r, heel_l, toe_l).
    pub point: usize,
    /// Touchdown (true) or lift-off (false).
    pub touchdown: bool,
}

/// A foot-level gait event derived from contact events.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum FootEvent {
    /// Heel strike: the first point of a foot touches down.
    HeelStrike,
    /// Toe-off: the last point of a foot leaves the ground.
    ToeOff,
}

/// Errors of the plant.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// The state became NaN or infinite.
    #[error("the plant state is not finite at t = {t:.4} s")]
    NotFinite {
        /// Time of the last finite state (s).
        t: f64,
    },
}

/// Everything worth recording at one instant.
#[derive(Clone, Debug, Serialize)]
pub struct PlantSample {
    /// Time (s).
    pub t: f64,
    /// q.
    pub q: Vector,
    /// q̇.
    pub qd: Vector,
    /// Joint torques by component.
    pub torques: TorqueBreakdown,
    /// Ground force on each contact point, (F_x, F_y) (N).
    pub contact_forces: [[f64; 2]; NP],
    /// Contact point positions (m).
    pub contact_positions: [[f64; 2]; NP],
    /// Whole-body centre of mass (m) and its velocity (m/s).
    pub com: [f64; 2],
    /// COM velocity (m/s).
    pub com_velocity: [f64; 2],
}

/// The plant model.
#[derive(Clone, Debug)]
pub struct Plant {
    model: eom::Model,
    /// Joint actuation (switches can be changed).
    pub actuation: Actuation,
    contact: GroundContact,
    /// Integration settings.
    pub settings: PlantSettings,
}

/// The contact points' kinematics at one configuration.
struct Points {
    position: [[f64; 2]; NP],
    velocity: [[f64; 2]; NP],
    jacobian: [[f64; NQ]; 2 * NP],
}

impl Plant {
    /// Total mass of the model (kg): the sum of the segment masses.
    pub fn total_mass(&self) -> f64 {
        crate::model::total_mass(&self.model().params)
    }

    /// A plant for `model` with the given actuation and contact.
    pub fn new(
        model: eom::Model,
        actuation: Actuation,
        contact: GroundContact,
        settings: PlantSettings,
    ) -> Self {
        Plant {
            model,
            actuation,
            contact,
            settings,
        }
    }

    /// The equations-of-motion model.
    pub fn model(&self) -> &eom::Model {
        &self.model
    }

    /// The contact model.
    pub fn contact(&self) -> &GroundContact {
        &self.contact
    }

    fn points(&self, trig: &eom::Trig, q: &Vector, qd: &Vector) -> Points {
        let mut p = Points {
            position: [[0.0; 2]; NP],
            velocity: [[0.0; 2]; NP],
            jacobian: [[0.0; NQ]; 2 * NP],
        };
        let mut jdot = [[0.0; 2]; NP];
        eom::contact_points(
            &self.model,
            trig,
            q,
            qd,
            &mut p.position,
            &mut p.velocity,
            &mut p.jacobian,
            &mut jdot,
        );
        p
    }

    /// The accelerations q̈ and the torques and ground forces behind them.
    pub fn acceleration(
        &self,
        t: f64,
        q: &Vector,
        qd: &Vector,
        contacts: &[PointContact; NP],
        command: &dyn TorqueCommand,
    ) -> (Vector, TorqueBreakdown, [[f64; 2]; NP]) {
        let trig = eom::Trig::new(q);
        let mut mass = [[0.0; NQ]; NQ];
        let mut bias = [0.0; NQ];
        eom::mass_matrix_and_bias(&self.model, &trig, qd, &mut mass, &mut bias);
        let (base, control) = command.command(t, q, qd);
        let torques = self.actuation.breakdown(q, qd, &base, &control);
        let mut generalised: Vector = std::array::from_fn(|i| -bias[i]);
        for j in 0..NJ {
            generalised[coordinate_of_joint(j)] += torques.total[j];
        }
        let mut forces = [[0.0; 2]; NP];
        if self.settings.contact_enabled && contacts.iter().any(|c| c.active) {
            let points = self.points(&trig, q, qd);
            for i in 0..NP {
                forces[i] =
                    self.contact
                        .force(i, &contacts[i], points.position[i], points.velocity[i]);
                for axis in 0..2 {
                    let f = forces[i][axis];
                    if f != 0.0 {
                        let row = &points.jacobian[2 * i + axis];
                        for k in 0..NQ {
                            generalised[k] += row[k] * f;
                        }
                    }
                }
            }
        }
        let factor = eom::ltdl_factor(&mass);
        eom::ltdl_solve(&factor, &mut generalised);
        (generalised, torques, forces)
    }

    /// One Runge–Kutta step of length `h` from `state` (no event handling).
    fn rk4(&self, state: &PlantState, h: f64, command: &dyn TorqueCommand) -> (Vector, Vector) {
        let (q, qd, t) = (&state.q, &state.qd, state.t);
        let add =
            |x: &Vector, k: &Vector, s: f64| -> Vector { std::array::from_fn(|i| x[i] + s * k[i]) };
        let acc = |tt: f64, qq: &Vector, vv: &Vector| {
            self.acceleration(tt, qq, vv, &state.contacts, command).0
        };
        let k1v = *qd;
        let k1a = acc(t, q, qd);
        let k2v = add(qd, &k1a, h / 2.0);
        let k2a = acc(t + h / 2.0, &add(q, &k1v, h / 2.0), &k2v);
        let k3v = add(qd, &k2a, h / 2.0);
        let k3a = acc(t + h / 2.0, &add(q, &k2v, h / 2.0), &k3v);
        let k4v = add(qd, &k3a, h);
        let k4a = acc(t + h, &add(q, &k3v, h), &k4v);
        let q1 = std::array::from_fn(|i| {
            q[i] + h / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i])
        });
        let qd1 = std::array::from_fn(|i| {
            qd[i] + h / 6.0 * (k1a[i] + 2.0 * k2a[i] + 2.0 * k3a[i] + k4a[i])
        });
        (q1, qd1)
    }

    fn heights(&self, q: &Vector) -> [f64; NP] {
        let trig = eom::Trig::new(q);
        let p = self.points(&trig, q, &[0.0; NQ]);
        p.position.map(|x| x[1])
    }

    /// Whether point `i` crosses the ground against its mode between heights `y0` and `y1`.
    fn crossing(&self, active: bool, y0: f64, y1: f64) -> bool {
        if !self.settings.contact_enabled {
            return false;
        }
        if active {
            y1 > 0.0 && y0 <= 0.0
        } else {
            y1 < 0.0 && y0 >= 0.0
        }
    }

    /// Advances `state` by one integration step, locating and applying contact events;
    /// appends them to `events`.
    pub fn step(
        &self,
        state: &mut PlantState,
        command: &dyn TorqueCommand,
        events: &mut Vec<ContactEvent>,
    ) -> Result<(), PlantError> {
        let mut remaining = self.settings.step_s;
        // At most a few events in one step; each pass consumes one.
        for _ in 0..2 * NP + 2 {
            if remaining <= 0.0 {
                break;
            }
            let y0 = self.heights(&state.q);
            let (q1, qd1) = self.rk4(state, remaining, command);
            if !q1.iter().chain(qd1.iter()).all(|v| v.is_finite()) {
                return Err(PlantError::NotFinite { t: state.t });
            }
            let y1 = self.heights(&q1);
            let crossing: Vec<usize> = (0..NP)
                .filter(|&i| self.crossing(state.contacts[i].active, y0[i], y1[i]))
                .collect();
            if crossing.is_empty() {
                state.q = q1;
                state.qd = qd1;
                state.t += remaining;
                self.slide_anchors(state);
                return Ok(());
            }
            // The earliest crossing, by bisection on the step length.
            let mut earliest = remaining;
            let mut first = crossing[0];
            for &i in &crossing {
                let (mut lo, mut hi) = (0.0, remaining);
                while hi - lo > self.settings.event_tolerance_s {
                    let mid = 0.5 * (lo + hi);
                    let (qm, _) = self.rk4(state, mid, command);
                    let ym = self.heights(&qm)[i];
                    if self.crossing(state.contacts[i].active, y0[i], ym) {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                if hi < earliest {
                    earliest = hi;
                    first = i;
                }
            }
            let (qe, qde) = self.rk4(state, earliest, command);
            state.q = qe;
            state.qd = qde;
            state.t += earliest;
            remaining -= earliest;
            let ye = self.heights(&state.q);
            for i in 0..NP {
                let switches = i == first || self.crossing(state.contacts[i].active, y0[i], ye[i]);
                if switches {
                    let c = &mut state.contacts[i];
                    c.active = !c.active;
                    if c.active {
                        let trig = eom::Trig::new(&state.q);
                        c.anchor_x = self.points(&trig, &state.q, &state.qd).position[i][0];
                    }
                    events.push(ContactEvent {
                        t: state.t,
                        point: i,
                        touchdown: c.active,
                    });
                }
            }
            self.slide_anchors(state);
        }
        Ok(())
    }

    fn slide_anchors(&self, state: &mut PlantState) {
        if !state.contacts.iter().any(|c| c.active) {
            return;
        }
        let trig = eom::Trig::new(&state.q);
        let p = self.points(&trig, &state.q, &state.qd);
        for i in 0..NP {
            self.contact
                .slide_anchor(i, &mut state.contacts[i], p.position[i], p.velocity[i]);
        }
    }

    /// Positions of the contact points (heel_r, toe_r, heel_l, toe_l) at q (m).
    pub fn contact_positions(&self, q: &Vector) -> [[f64; 2]; NP] {
        let trig = eom::Trig::new(q);
        self.points(&trig, q, &[0.0; NQ]).position
    }

    /// Velocity of the whole-body centre of mass at (q, q̇) (m/s).
    pub fn com_velocity(&self, q: &Vector, qd: &Vector) -> [f64; 2] {
        self.com(&eom::Trig::new(q), q, qd).1
    }

    /// Position (m) and velocity (m/s) of the whole-body centre of mass.
    fn com(&self, trig: &eom::Trig, q: &Vector, qd: &Vector) -> ([f64; 2], [f64; 2]) {
        let (mut com, mut com_velocity, mut jacobian, mut jdot, mut dvelocity) =
            ([0.0; 2], [0.0; 2], [[0.0; NQ]; 2], [0.0; 2], [[0.0; NQ]; 2]);
        eom::center_of_mass(
            &self.model,
            trig,
            q,
            qd,
            &mut com,
            &mut com_velocity,
            &mut jacobian,
            &mut jdot,
            &mut dvelocity,
        );
        (com, com_velocity)
    }

    /// Everything worth recording at `state`; the time is [`recorded_time`]'s.
    pub fn sample(&self, state: &PlantState, command: &dyn TorqueCommand) -> PlantSample {
        let (_, torques, contact_forces) =
            self.acceleration(state.t, &state.q, &state.qd, &state.contacts, command);
        let trig = eom::Trig::new(&state.q);
        let points = self.points(&trig, &state.q, &state.qd);
        let (com, com_velocity) = self.com(&trig, &state.q, &state.qd);
        PlantSample {
            t: recorded_time(state.t),
            q: state.q,
            qd: state.qd,
            torques,
            contact_forces,
            contact_positions: points.position,
            com,
            com_velocity,
        }
    }

    /// Total mechanical energy T + V (J).
    pub fn energy(&self, q: &Vector, qd: &Vector) -> f64 {
        let trig = eom::Trig::new(q);
        let (mut kinetic, mut potential) = (0.0, 0.0);
        eom::energy(&self.model, &trig, q, qd, &mut kinetic, &mut potential);
        kinetic + potential
    }

    /// A state at rest at configuration `q` with contact modes set from the point heights
    /// (points at or below the ground are in contact, anchored where they are).
    pub fn state_at(&self, t: f64, q: Vector, qd: Vector) -> PlantState {
        let trig = eom::Trig::new(&q);
        let p = self.points(&trig, &q, &qd);
        let contacts = std::array::from_fn(|i| PointContact {
            active: self.settings.contact_enabled && p.position[i][1] <= 1e-12,
            anchor_x: p.position[i][0],
        });
        PlantState { t, q, qd, contacts }
    }
}

/// Foot-level events from a sequence of contact events, given which points were in contact
/// before the first: a heel strike when a foot's first point touches down, a toe-off when its
/// last point leaves. Returns (time, foot 0 = right / 1 = left, event).
pub fn foot_events(
    initial: &[PointContact; NP],
    events: &[ContactEvent],
) -> Vec<(f64, usize, FootEvent)> {
    let mut active = initial.map(|c| c.active);
    let mut out = Vec::new();
    for e in events {
        let foot = foot_of_point(e.point);
        let before = active[2 * foot] || active[2 * foot + 1];
        active[e.point] = e.touchdown;
        let after = active[2 * foot] || active[2 * foot + 1];
        if !before && after {
            out.push((e.t, foot, FootEvent::HeelStrike));
        } else if before && !after {
            out.push((e.t, foot, FootEvent::ToeOff));
        }
    }
    out
}
