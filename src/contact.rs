//! Compliant ground contact of the plant (thesis 3.1): at the heel and toe of each foot, a
//! vertical and a horizontal spring-damper pair acting only in contact.
//!
//! For a point at (x, y) with velocity (ẋ, ẏ) and penetration d = −y > 0:
//!
//! * vertical: `F_y = max(0, k_y d − c_y·min(1, d/d_s)·ẏ)`: it pushes, never pulls; the damper
//!   engages progressively over the first `d_s` = [`DAMPING_DEPTH_M`] of penetration, so the
//!   force is continuous at touchdown (a linear spring-damper would jump to −c_y ẏ at the
//!   instant of contact, which makes a lightly loaded toe chatter on and off the ground; the
//!   ramp is the linear form of Hunt & Crossley's penetration-scaled damping, J Appl Mech 1975);
//! * horizontal: a spring to the touchdown anchor x₀ with damping,
//!   `F_x = −k_x (x − x₀) − c_x ẋ`, limited to `|F_x| ≤ μ F_y`. When the limit binds, the
//!   anchor slides so that the spring force equals the limit (an elasto-plastic friction
//!   model, sticking below the limit and sliding at it).
//!
//! A point is in contact from the instant it reaches the ground (y = 0 going down; the anchor
//! is set there) until it leaves it (y = 0 going up). Parameters and their sources are in
//! `subjects/defaults.toml`.

use crate::subject::{ContactParameters, ContactPointParameters, Side};
use serde::Serialize;

/// Number of contact points (heel_r, toe_r, heel_l, toe_l, as in the generated layout).
pub const NP: usize = 4;

/// Names of the contact points, in order.
pub const POINT_NAMES: [&str; NP] = ["heel_r", "toe_r", "heel_l", "toe_l"];

/// Which foot a contact point belongs to: 0 right, 1 left.
pub const fn foot_of_point(point: usize) -> usize {
    point / 2
}

/// A foot's index (0 right, 1 left), as [`foot_of_point`] numbers them.
pub const fn foot_of_side(side: Side) -> usize {
    match side {
        Side::Right => 0,
        Side::Left => 1,
    }
}

/// The contact-point index of a foot's heel.
pub const fn heel_point(side: Side) -> usize {
    2 * foot_of_side(side)
}

/// The contact-point index of a foot's toe.
pub const fn toe_point(side: Side) -> usize {
    heel_point(side) + 1
}

/// Penetration over which the vertical damper engages (m). Chosen at the static sink of a
/// standing subject (about 1 mm with k_y = 2·10⁵ N/m on four points).
pub const DAMPING_DEPTH_M: f64 = 1e-3;

/// The vertical force F_y (N) at penetration `d` (m) and vertical velocity `vy` (m/s).
#[inline]
fn normal_force(p: &ContactPointParameters, d: f64, vy: f64) -> f64 {
    if d <= 0.0 {
        return 0.0;
    }
    let engagement = (d / DAMPING_DEPTH_M).min(1.0);
    (p.k_y_n_per_m * d - p.c_y_ns_per_m * engagement * vy).max(0.0)
}

/// The contact state of one point.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct PointContact {
    /// Whether the point is on (or in) the ground.
    pub active: bool,
    /// The horizontal anchor x₀ (m).
    pub anchor_x: f64,
}

/// The contact model of the four points.
#[derive(Clone, Debug)]
pub struct GroundContact {
    points: [ContactPointParameters; NP],
}

impl GroundContact {
    /// The model with the resolved parameters.
    pub fn new(parameters: &ContactParameters) -> Self {
        GroundContact {
            points: parameters.points().map(|(_, p)| p.clone()),
        }
    }

    /// The parameters of point `i`.
    pub fn point(&self, i: usize) -> &ContactPointParameters {
        &self.points[i]
    }

    /// The force (F_x, F_y) on point `i` (N), given its position and velocity.
    #[inline]
    pub fn force(
        &self,
        i: usize,
        state: &PointContact,
        position: [f64; 2],
        velocity: [f64; 2],
    ) -> [f64; 2] {
        if !state.active {
            return [0.0, 0.0];
        }
        let p = &self.points[i];
        let normal = normal_force(p, -position[1], velocity[1]);
        let tangential =
            -p.k_x_n_per_m * (position[0] - state.anchor_x) - p.c_x_ns_per_m * velocity[0];
        let limit = p.mu * normal;
        [tangential.clamp(-limit, limit), normal]
    }

    /// Slides the anchor of point `i` where the spring force exceeds the friction limit, so
    /// that `−k_x (x − x₀) − c_x ẋ = ±μ F_y` (called after each accepted integration step).
    pub fn slide_anchor(
        &self,
        i: usize,
        state: &mut PointContact,
        position: [f64; 2],
        velocity: [f64; 2],
    ) {
        if !state.active {
            return;
        }
        let p = &self.points[i];
        let normal = normal_force(p, -position[1], velocity[1]);
        let spring = -p.k_x_n_per_m * (position[0] - state.anchor_x) - p.c_x_ns_per_m * velocity[0];
        let limit = p.mu * normal;
        if spring.abs() > limit {
            let bound = limit.copysign(spring);
            state.anchor_x = position[0] + (bound + p.c_x_ns_per_m * velocity[0]) / p.k_x_n_per_m;
        }
    }
}
