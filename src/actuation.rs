//! Joint actuation: the five torque components of the thesis (3.1) at each of the six joints.
//!
//! For joint angle θ (model convention) and rate θ̇, the torque on the distal segment is
//!
//! τ = τ_linear + τ_limit + τ_hard_stop + τ_lock + clamp(τ_base + τ_control, ±τ_max)
//!
//! * `τ_linear = −k(θ − θ_rest) − b θ̇`: the linear passive spring-damper;
//! * `τ_limit`: the exponential joint-limit spring-damper beyond the normal range;
//! * `τ_hard_stop`: the stiff stop beyond the absolute limits;
//! * `τ_lock`: a device holding the joint (a rigid orthosis), when the condition has one;
//! * `τ_base`: the base torque polynomial in time, and `τ_control`: the controller's term
//!   (the Laguerre or B-spline term of the MPC joints, PD on the others).
//!
//! The formulas and parameters are those of [`crate::subject::JointActuation`]. Each component
//! can be switched off per joint ([`ComponentSwitches`]), as the thesis's actuation study
//! (4.1.2) needs; every component's torque is reported per joint ([`TorqueBreakdown`]).

use crate::subject::{ActuationDefaults, JointActuation};
use serde::Serialize;

/// The exponential limit shape e(δ) = exp(αδ) − 1 and de/dδ; with a stiffness cap k_max, e
/// continues linearly beyond δ_c where k·α·exp(αδ_c) = k_max.
fn limit_shape(alpha: f64, k: f64, delta: f64, cap: Option<f64>) -> (f64, f64) {
    if let Some(k_max) = cap
        && k > 0.0
        && alpha > 0.0
    {
        let slope_max = k_max / k;
        if alpha * libm::exp(alpha * delta) > slope_max {
            let delta_c = libm::log(slope_max / alpha).max(0.0) / alpha;
            let e_c = libm::exp(alpha * delta_c) - 1.0;
            let slope = alpha * libm::exp(alpha * delta_c);
            return (e_c + slope * (delta - delta_c), slope);
        }
    }
    let e1 = libm::exp(alpha * delta);
    (e1 - 1.0, alpha * e1)
}

/// Number of actuated joints.
pub const NJ: usize = 6;

/// One value per joint: hip_r, knee_r, ankle_r, hip_l, knee_l, ankle_l.
pub type JointVector = [f64; NJ];

/// Index of joint `j`'s angle in q.
pub const fn coordinate_of_joint(j: usize) -> usize {
    3 + j
}

/// Joint names in order.
pub const JOINT_NAMES: [&str; NJ] = ["hip_r", "knee_r", "ankle_r", "hip_l", "knee_l", "ankle_l"];

/// Which torque components act at one joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct ComponentSwitches {
    /// Linear passive spring-damper.
    pub linear: bool,
    /// Exponential joint-limit spring-damper.
    pub limit: bool,
    /// Hard stop.
    pub hard_stop: bool,
    /// Base torque polynomial.
    pub base: bool,
    /// Controller term (basis or PD).
    pub control: bool,
}

impl Default for ComponentSwitches {
    fn default() -> Self {
        ComponentSwitches {
            linear: true,
            limit: true,
            hard_stop: true,
            base: true,
            control: true,
        }
    }
}

/// Each component's torque at every joint (N·m).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct TorqueBreakdown {
    /// Linear passive spring-damper.
    pub linear: JointVector,
    /// Exponential limit spring-damper.
    pub limit: JointVector,
    /// Hard stop.
    pub hard_stop: JointVector,
    /// Device lock (orthosis).
    pub lock: JointVector,
    /// Base polynomial (after the torque limit, scaled with the controller term).
    pub base: JointVector,
    /// Controller term (after the torque limit).
    pub control: JointVector,
    /// Sum of all components.
    pub total: JointVector,
}

/// The actuation of the six joints.
#[derive(Clone, Debug)]
pub struct Actuation {
    joints: Vec<JointActuation>,
    /// Component switches per joint.
    pub switches: [ComponentSwitches; NJ],
    /// For prediction only: the largest stiffness (N·m/rad) an exponential limit spring reaches;
    /// beyond it the spring continues linearly (see [`Actuation::for_prediction`]).
    limit_stiffness_cap: Option<f64>,
    /// Largest damping c·e of an exponential limit (N·m·s/rad), if capped.
    limit_damping_cap: Option<f64>,
}

impl Actuation {
    /// The actuation resolved for a subject and condition, every component on.
    pub fn new(defaults: &ActuationDefaults) -> Self {
        assert_eq!(defaults.joints.len(), NJ, "six joints");
        Actuation {
            joints: defaults.joints.clone(),
            switches: [ComponentSwitches::default(); NJ],
            limit_stiffness_cap: None,
            limit_damping_cap: None,
        }
    }

    /// A copy for prediction with an explicit Runge–Kutta step `step` (s) on bodies of
    /// rotational inertia at least `inertia` (kg·m²): the hard stops and the exponential limit
    /// springs are each no stiffer than k_max = I/h² and damp no more than c_max = I/(2h)
    /// (together 2I/h² and I/h, inside explicit RK4's stability region: ω·h ≤ 1.41); an
    /// exponential spring continues linearly beyond the angle where its stiffness reaches
    /// k_max, and its damping c·(exp(αδ) − 1) stops growing at c_max. The internal models predict with it; the plant keeps the real elements (its step
    /// is 50 times smaller). The MPC keeps planned joint angles inside their normal ranges, so
    /// the difference only shows on states the plant has already pushed far past them, or on
    /// trial plans of the optimiser, which would otherwise make the prediction blow up.
    pub fn for_prediction(&self, step: f64, inertia: f64) -> Actuation {
        let mut a = self.clone();
        // The hard stop and the limit spring may act together: each gets half the budget.
        let k_max = inertia / (step * step);
        let c_max = 0.5 * inertia / step;
        for j in a.joints.iter_mut() {
            j.hard_stop_stiffness_nm_per_rad = j.hard_stop_stiffness_nm_per_rad.min(k_max);
            j.hard_stop_damping_nms_per_rad = j.hard_stop_damping_nms_per_rad.min(c_max);
            // A locked joint (an orthosis) is as stiff as the step allows: twice the element
            // budget, as it acts alone (the joint stays near its lock angle).
            if let Some(lock) = j.lock.as_mut() {
                lock.stiffness_nm_per_rad = lock.stiffness_nm_per_rad.min(2.0 * k_max);
                lock.damping_nms_per_rad = lock.damping_nms_per_rad.min(2.0 * c_max);
            }
        }
        a.limit_stiffness_cap = Some(k_max);
        a.limit_damping_cap = Some(c_max);
        a
    }

    /// The parameters of joint `j`.
    pub fn joint(&self, j: usize) -> &JointActuation {
        &self.joints[j]
    }

    /// Torque limits τ_max (N·m).
    pub fn torque_limits(&self) -> JointVector {
        std::array::from_fn(|j| self.joints[j].torque_limit_nm)
    }

    /// The passive torque (linear + limit + hard stop + lock) at every joint and its
    /// derivatives with respect to the joint's own angle and rate (the only dependence).
    pub fn passive(
        &self,
        q: &[f64],
        qd: &[f64],
        tau: &mut JointVector,
        dtau_dtheta: &mut JointVector,
        dtau_dtheta_dot: &mut JointVector,
    ) {
        for j in 0..NJ {
            let i = coordinate_of_joint(j);
            let (theta, rate) = (q[i], qd[i]);
            let a = &self.joints[j];
            let s = self.switches[j];
            let (mut t, mut d_theta, mut d_rate) = (0.0, 0.0, 0.0);
            if s.linear {
                t += a.linear_torque(theta, rate);
                d_theta -= a.passive_stiffness_nm_per_rad;
                d_rate -= a.passive_damping_nms_per_rad;
            }
            if s.limit {
                let [lo, hi] = a.normal_range_rad;
                let (delta, spring, sign) = if theta < lo {
                    (lo - theta, a.limit_lower, 1.0)
                } else if theta > hi {
                    (theta - hi, a.limit_upper, -1.0)
                } else {
                    (0.0, a.limit_lower, 0.0)
                };
                if sign != 0.0 {
                    // e = exp(αδ) − 1 and de/dδ, continued linearly past the stiffness cap.
                    let (e, de) = limit_shape(
                        spring.alpha_per_rad,
                        spring.k_nm,
                        delta,
                        self.limit_stiffness_cap,
                    );
                    // τ = sign·k e − c e θ̇, with dδ/dθ = −sign; the damping c·e is held at
                    // its cap (if any) once it reaches it.
                    let (damping, d_damping) = match self.limit_damping_cap {
                        Some(c_cap) if spring.c_nms_per_rad * e > c_cap => (c_cap, 0.0),
                        _ => (spring.c_nms_per_rad * e, spring.c_nms_per_rad * de),
                    };
                    t += sign * spring.k_nm * e - damping * rate;
                    d_theta += (sign * spring.k_nm * de - d_damping * rate) * (-sign);
                    d_rate -= damping;
                }
            }
            if s.hard_stop {
                let (torque, dt_dtheta, dt_drate) = a.hard_stop_with_derivatives(theta, rate);
                t += torque;
                d_theta += dt_dtheta;
                d_rate += dt_drate;
            }
            if let Some(lock) = a.lock {
                t += a.lock_torque(theta, rate);
                d_theta -= lock.stiffness_nm_per_rad;
                d_rate -= lock.damping_nms_per_rad;
            }
            tau[j] = t;
            dtau_dtheta[j] = d_theta;
            dtau_dtheta_dot[j] = d_rate;
        }
    }

    /// Every component at the state (q, q̇) for base and controller torques `base`, `control`;
    /// the active part (base + control) is limited to ±τ_max.
    pub fn breakdown(
        &self,
        q: &[f64],
        qd: &[f64],
        base: &JointVector,
        control: &JointVector,
    ) -> TorqueBreakdown {
        let mut out = TorqueBreakdown::default();
        for j in 0..NJ {
            let i = coordinate_of_joint(j);
            let (theta, rate) = (q[i], qd[i]);
            let a = &self.joints[j];
            let s = self.switches[j];
            out.linear[j] = if s.linear {
                a.linear_torque(theta, rate)
            } else {
                0.0
            };
            out.limit[j] = if s.limit {
                a.limit_torque(theta, rate)
            } else {
                0.0
            };
            out.hard_stop[j] = if s.hard_stop {
                a.hard_stop_torque(theta, rate)
            } else {
                0.0
            };
            out.lock[j] = a.lock_torque(theta, rate);
            let b = if s.base { base[j] } else { 0.0 };
            let c = if s.control { control[j] } else { 0.0 };
            let active = b + c;
            let limited = a.clamp_active(active);
            let scale = if active != 0.0 { limited / active } else { 1.0 };
            out.base[j] = b * scale;
            out.control[j] = c * scale;
            out.total[j] = out.linear[j] + out.limit[j] + out.hard_stop[j] + out.lock[j] + limited;
        }
        out
    }
}
