//! Passive joint actuation, joint locks, torque limits and ground contact: the typed defaults of
//! `subjects/defaults.toml`, the partial overrides that subject and condition files may give, and
//! the resolved per-joint values (model convention, SI) that the plant implements.
//!
//! # The joint torque model
//!
//! For a joint with model angle θ (rad) and rate θ̇ (rad/s), the passive torque is the sum of
//!
//! 1. a linear spring-damper: τ_lin = −k (θ − θ_rest) − b θ̇;
//! 2. exponential joint-limit springs beyond the normal range [lo, hi]: with δ = lo − θ > 0
//!    (below) or δ = θ − hi > 0 (above) and e = exp(α δ) − 1,
//!    τ_lim = +k_e e − c_e e θ̇ below lo, τ_lim = −k_e e − c_e e θ̇ above hi (each bound has its
//!    own k_e, α, c_e; zero inside the range, continuous at the bounds);
//! 3. a hard stop beyond the absolute limits [lo_abs, hi_abs]: with δ_h = lo_abs − θ > 0 or
//!    δ_h = θ − hi_abs > 0, τ_stop = ±k_h δ_h − c_h θ̇ (+ below, − above) while δ_h > 0;
//! 4. optionally a lock (a rigid orthosis, a fused joint): τ_lock = −k_L (θ − θ_L) − b_L θ̇.
//!
//! The active (controller) torque is limited per joint: |τ_active| ≤ τ_max.
//!
//! Files give angles in the clinical convention, in degrees (hip flexion, knee flexion, ankle
//! dorsiflexion positive; see [`super::convention`]); the resolved [`JointActuation`] holds them in
//! the model convention, in radians, so that for the knee (clinical = −model) the clinical
//! "below" limit becomes the model upper limit.
//!
//! # Ground contact
//!
//! Each contact point (heel and toe of each foot) has a vertical spring-damper (k_y, c_y), a
//! horizontal spring-damper (k_x, c_x) and a friction coefficient μ; see
//! [`ContactPointParameters`].

use serde::{Deserialize, Serialize};

use super::convention::{
    ClinicalOptions, JointKind, clinical_deg_to_model, clinical_range_to_model,
};
use super::error::{InputError, InputErrorKind, SourceContext, check_range};
use super::names::{Joint, Side};

// ---------------------------------------------------------------------------------------------
// File-level specs (every field optional: a layer sets only what it changes)
// ---------------------------------------------------------------------------------------------

/// An exponential joint-limit spring beyond one bound of the normal range (file form).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitSpringSpec {
    /// k_e (N·m): torque scale of e = exp(α δ) − 1.
    pub k_nm: Option<f64>,
    /// α (1/rad): exponential rate.
    pub alpha_per_rad: Option<f64>,
    /// c_e (N·m·s/rad): damping per unit e.
    pub c_nms_per_rad: Option<f64>,
}

/// A joint held at an angle by a stiff rotational spring-damper (file form).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LockSpec {
    /// The held angle, clinical convention (degrees).
    pub angle_deg: Option<f64>,
    /// k_L (N·m/rad); default from `[lock]` in defaults.toml.
    pub stiffness_nm_per_rad: Option<f64>,
    /// b_L (N·m·s/rad); default from `[lock]` in defaults.toml.
    pub damping_nms_per_rad: Option<f64>,
    /// Where the values come from.
    pub source: Option<String>,
}

/// Passive properties, limits and torque limit of one joint (file form; clinical degrees).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointSpec {
    /// k (N·m/rad) of the linear passive spring.
    pub passive_stiffness_nm_per_rad: Option<f64>,
    /// b (N·m·s/rad) of the linear passive damper.
    pub passive_damping_nms_per_rad: Option<f64>,
    /// θ_rest of the linear spring (clinical degrees).
    pub rest_angle_deg: Option<f64>,
    /// Normal range [lo, hi] (clinical degrees); the exponential limit springs act outside it.
    pub normal_range_deg: Option<[f64; 2]>,
    /// Limit spring below the clinical lower bound (e.g. hip extension, knee hyperextension,
    /// ankle plantarflexion).
    pub limit_below: Option<LimitSpringSpec>,
    /// Limit spring above the clinical upper bound (hip, knee flexion; ankle dorsiflexion).
    pub limit_above: Option<LimitSpringSpec>,
    /// Absolute limits [lo_abs, hi_abs] (clinical degrees) where the hard stop acts.
    pub hard_stop_deg: Option<[f64; 2]>,
    /// k_h (N·m/rad) of the hard stop.
    pub hard_stop_stiffness_nm_per_rad: Option<f64>,
    /// c_h (N·m·s/rad) of the hard stop.
    pub hard_stop_damping_nms_per_rad: Option<f64>,
    /// τ_max per kg of body mass (N·m/kg); replaced by `torque_limit_nm` when that is given.
    pub torque_limit_nm_per_kg: Option<f64>,
    /// τ_max (N·m), absolute.
    pub torque_limit_nm: Option<f64>,
    /// Hold the joint at an angle (a rigid orthosis, an arthrodesis).
    pub lock: Option<LockSpec>,
    /// Remove a lock that an earlier layer set (`unlock = true`).
    pub unlock: Option<bool>,
    /// Where the values come from.
    pub source: Option<String>,
}

/// Joint specs: by kind (`hip`, `knee`, `ankle`: both sides) and by joint (`hip_r`, ...).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointsSpec {
    /// Both hips.
    pub hip: Option<JointSpec>,
    /// Both knees.
    pub knee: Option<JointSpec>,
    /// Both ankles.
    pub ankle: Option<JointSpec>,
    /// Right hip.
    pub hip_r: Option<JointSpec>,
    /// Right knee.
    pub knee_r: Option<JointSpec>,
    /// Right ankle.
    pub ankle_r: Option<JointSpec>,
    /// Left hip.
    pub hip_l: Option<JointSpec>,
    /// Left knee.
    pub knee_l: Option<JointSpec>,
    /// Left ankle.
    pub ankle_l: Option<JointSpec>,
}

impl JointsSpec {
    /// The spec for all joints of `kind`, and its key.
    pub fn by_kind(&self, kind: JointKind) -> (&'static str, Option<&JointSpec>) {
        match kind {
            JointKind::Hip => ("hip", self.hip.as_ref()),
            JointKind::Knee => ("knee", self.knee.as_ref()),
            JointKind::Ankle => ("ankle", self.ankle.as_ref()),
        }
    }

    /// The spec for one joint, and its key.
    pub fn by_joint(&self, joint: Joint) -> (&'static str, Option<&JointSpec>) {
        use JointKind::*;
        use Side::*;
        match (joint.kind, joint.side) {
            (Hip, Right) => ("hip_r", self.hip_r.as_ref()),
            (Knee, Right) => ("knee_r", self.knee_r.as_ref()),
            (Ankle, Right) => ("ankle_r", self.ankle_r.as_ref()),
            (Hip, Left) => ("hip_l", self.hip_l.as_ref()),
            (Knee, Left) => ("knee_l", self.knee_l.as_ref()),
            (Ankle, Left) => ("ankle_l", self.ankle_l.as_ref()),
        }
    }

    /// Every spec present, with its key.
    pub fn entries(&self) -> Vec<(&'static str, &JointSpec)> {
        let mut out = Vec::new();
        for kind in JointKind::ALL {
            if let (k, Some(s)) = self.by_kind(kind) {
                out.push((k, s));
            }
        }
        for joint in Joint::ALL {
            if let (k, Some(s)) = self.by_joint(joint) {
                out.push((k, s));
            }
        }
        out
    }

    /// True when no joint is overridden.
    pub fn is_empty(&self) -> bool {
        self.entries().is_empty()
    }
}

/// Contact properties of one point (file form).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactPointSpec {
    /// k_y (N/m), vertical stiffness.
    pub k_y_n_per_m: Option<f64>,
    /// c_y (N·s/m), vertical damping.
    pub c_y_ns_per_m: Option<f64>,
    /// k_x (N/m), horizontal stiffness.
    pub k_x_n_per_m: Option<f64>,
    /// c_x (N·s/m), horizontal damping.
    pub c_x_ns_per_m: Option<f64>,
    /// μ, friction coefficient.
    pub mu: Option<f64>,
    /// Where the values come from.
    pub source: Option<String>,
}

/// Ground contact (file form): values for every point, then optional per-point overrides.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    /// k_y (N/m) for all points.
    pub k_y_n_per_m: Option<f64>,
    /// c_y (N·s/m) for all points.
    pub c_y_ns_per_m: Option<f64>,
    /// k_x (N/m) for all points.
    pub k_x_n_per_m: Option<f64>,
    /// c_x (N·s/m) for all points.
    pub c_x_ns_per_m: Option<f64>,
    /// μ for all points.
    pub mu: Option<f64>,
    /// Where the values come from.
    pub source: Option<String>,
    /// Right heel only.
    pub heel_r: Option<ContactPointSpec>,
    /// Right toe (ball) only.
    pub toe_r: Option<ContactPointSpec>,
    /// Left heel only.
    pub heel_l: Option<ContactPointSpec>,
    /// Left toe (ball) only.
    pub toe_l: Option<ContactPointSpec>,
}

impl ContactSpec {
    fn common(&self) -> ContactPointSpec {
        ContactPointSpec {
            k_y_n_per_m: self.k_y_n_per_m,
            c_y_ns_per_m: self.c_y_ns_per_m,
            k_x_n_per_m: self.k_x_n_per_m,
            c_x_ns_per_m: self.c_x_ns_per_m,
            mu: self.mu,
            source: self.source.clone(),
        }
    }

    fn point(&self, name: &str) -> Option<&ContactPointSpec> {
        match name {
            "heel_r" => self.heel_r.as_ref(),
            "toe_r" => self.toe_r.as_ref(),
            "heel_l" => self.heel_l.as_ref(),
            "toe_l" => self.toe_l.as_ref(),
            _ => None,
        }
    }
}

/// The clinical-convention options (file form).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConventionSpec {
    /// See [`ClinicalOptions::pelvic_tilt_offset_deg`].
    pub pelvic_tilt_offset_deg: Option<f64>,
    /// Where the value comes from.
    pub source: Option<String>,
}

/// What a subject or condition file may override of the defaults.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuationOverrides {
    /// Joint overrides.
    #[serde(default)]
    pub joints: JointsSpec,
    /// Contact overrides.
    pub contact: Option<ContactSpec>,
    /// Convention overrides.
    pub convention: Option<ConventionSpec>,
}

impl ActuationOverrides {
    /// True when nothing is overridden.
    pub fn is_empty(&self) -> bool {
        self.joints.is_empty() && self.contact.is_none() && self.convention.is_none()
    }
}

/// Default lock stiffness and damping (`[lock]` in defaults.toml).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LockDefaults {
    /// k_L (N·m/rad).
    pub stiffness_nm_per_rad: f64,
    /// b_L (N·m·s/rad).
    pub damping_nms_per_rad: f64,
    /// How the values were chosen.
    pub source: String,
}

/// Orthosis defaults (`[orthosis]` in defaults.toml).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OrthosisDefaults {
    /// Mass (kg) used when a subject file gives `orthosis_mass_kg = "n/a"`.
    pub default_mass_kg: f64,
    /// Where the value comes from.
    pub source: String,
}

/// The whole of `subjects/defaults.toml`, as written (clinical degrees).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DefaultsFile {
    /// Clinical convention.
    pub convention: ConventionSpec,
    /// Joint defaults (by kind; per-joint entries allowed).
    pub joints: JointsSpec,
    /// Default lock spring-damper.
    pub lock: LockDefaults,
    /// Ground contact.
    pub contact: ContactSpec,
    /// Orthosis.
    pub orthosis: OrthosisDefaults,
}

/// The parsed embedded defaults, with the text they came from (for error locations).
#[derive(Debug, Clone)]
pub struct Defaults {
    /// The parsed file.
    pub file: DefaultsFile,
    pub(crate) ctx: SourceContext,
}

// ---------------------------------------------------------------------------------------------
// Resolved values (model convention, SI)
// ---------------------------------------------------------------------------------------------

/// An exponential limit spring beyond one bound (resolved).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LimitSpring {
    /// k_e (N·m).
    pub k_nm: f64,
    /// α (1/rad).
    pub alpha_per_rad: f64,
    /// c_e (N·m·s/rad).
    pub c_nms_per_rad: f64,
}

/// A lock (resolved): τ_lock = −k_L (θ − θ_L) − b_L θ̇.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct JointLock {
    /// θ_L, model convention (rad).
    pub angle_rad: f64,
    /// k_L (N·m/rad).
    pub stiffness_nm_per_rad: f64,
    /// b_L (N·m·s/rad).
    pub damping_nms_per_rad: f64,
}

/// Penetration over which the hard-stop damping ramps in (rad): 1°.
pub const HARD_STOP_DAMPING_RAMP_RAD: f64 = 0.017_453_292_519_943_295;

/// The passive model, limits, lock and torque limit of one joint, in the model convention (rad).
///
/// Torque (N·m) on the distal segment relative to the proximal one, positive counter-clockwise:
///
/// - [`linear_torque`](Self::linear_torque): −k (θ − θ_rest) − b θ̇
/// - [`limit_torque`](Self::limit_torque): e = exp(α δ) − 1; +k_e e − c_e e θ̇ for δ = lo − θ > 0;
///   −k_e e − c_e e θ̇ for δ = θ − hi > 0
/// - [`hard_stop_torque`](Self::hard_stop_torque): +k_h δ_h − c_h r θ̇ for δ_h = lo_abs − θ > 0;
///   −k_h δ_h − c_h r θ̇ for δ_h = θ − hi_abs > 0, with r = min(1, δ_h / 1°)
/// - [`lock_torque`](Self::lock_torque): −k_L (θ − θ_L) − b_L θ̇ when locked
/// - [`clamp_active`](Self::clamp_active): |τ_active| ≤ τ_max
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointActuation {
    /// Which joint.
    pub joint: Joint,
    /// k (N·m/rad).
    pub passive_stiffness_nm_per_rad: f64,
    /// b (N·m·s/rad).
    pub passive_damping_nms_per_rad: f64,
    /// θ_rest (rad, model).
    pub rest_angle_rad: f64,
    /// [lo, hi] (rad, model), lo < hi.
    pub normal_range_rad: [f64; 2],
    /// Spring below lo (model).
    pub limit_lower: LimitSpring,
    /// Spring above hi (model).
    pub limit_upper: LimitSpring,
    /// [lo_abs, hi_abs] (rad, model).
    pub hard_stop_rad: [f64; 2],
    /// k_h (N·m/rad).
    pub hard_stop_stiffness_nm_per_rad: f64,
    /// c_h (N·m·s/rad).
    pub hard_stop_damping_nms_per_rad: f64,
    /// τ_max (N·m).
    pub torque_limit_nm: f64,
    /// The lock, if the joint is held.
    pub lock: Option<JointLock>,
    /// The files and tables the values came from, in the order applied.
    pub sources: Vec<String>,
}

impl JointActuation {
    /// τ_lin = −k (θ − θ_rest) − b θ̇ (N·m).
    pub fn linear_torque(&self, theta: f64, theta_dot: f64) -> f64 {
        -self.passive_stiffness_nm_per_rad * (theta - self.rest_angle_rad)
            - self.passive_damping_nms_per_rad * theta_dot
    }

    /// The exponential joint-limit torque (N·m); zero inside the normal range.
    pub fn limit_torque(&self, theta: f64, theta_dot: f64) -> f64 {
        let [lo, hi] = self.normal_range_rad;
        if theta < lo {
            let s = self.limit_lower;
            let e = libm::expm1(s.alpha_per_rad * (lo - theta));
            s.k_nm * e - s.c_nms_per_rad * e * theta_dot
        } else if theta > hi {
            let s = self.limit_upper;
            let e = libm::expm1(s.alpha_per_rad * (theta - hi));
            -s.k_nm * e - s.c_nms_per_rad * e * theta_dot
        } else {
            0.0
        }
    }

    /// The hard-stop torque (N·m); zero inside the absolute limits.
    pub fn hard_stop_torque(&self, theta: f64, theta_dot: f64) -> f64 {
        self.hard_stop_with_derivatives(theta, theta_dot).0
    }

    /// The hard-stop torque and its derivatives with respect to θ and θ̇:
    /// τ = s·k_h·δ − c_h·min(1, δ/δ_ramp)·θ̇ for a penetration δ > 0 past the stop (s = +1 at
    /// the lower stop, −1 at the upper). The damping ramps in over the first
    /// [`HARD_STOP_DAMPING_RAMP_RAD`] of penetration, so the torque is continuous in θ (a
    /// damping that switched on at full strength would make fixed-step predictions
    /// discontinuous in their parameters).
    pub fn hard_stop_with_derivatives(&self, theta: f64, theta_dot: f64) -> (f64, f64, f64) {
        let [lo, hi] = self.hard_stop_rad;
        let k = self.hard_stop_stiffness_nm_per_rad;
        let c = self.hard_stop_damping_nms_per_rad;
        let (delta, sign) = if theta < lo {
            (lo - theta, 1.0)
        } else if theta > hi {
            (theta - hi, -1.0)
        } else {
            return (0.0, 0.0, 0.0);
        };
        let (ramp, d_ramp_d_delta) = if delta < HARD_STOP_DAMPING_RAMP_RAD {
            (
                delta / HARD_STOP_DAMPING_RAMP_RAD,
                1.0 / HARD_STOP_DAMPING_RAMP_RAD,
            )
        } else {
            (1.0, 0.0)
        };
        let torque = sign * k * delta - c * ramp * theta_dot;
        // dδ/dθ = −sign.
        let d_theta = -k + c * d_ramp_d_delta * theta_dot * sign;
        let d_rate = -c * ramp;
        (torque, d_theta, d_rate)
    }

    /// The lock torque (N·m); zero when the joint is free.
    pub fn lock_torque(&self, theta: f64, theta_dot: f64) -> f64 {
        match self.lock {
            Some(l) => {
                -l.stiffness_nm_per_rad * (theta - l.angle_rad) - l.damping_nms_per_rad * theta_dot
            }
            None => 0.0,
        }
    }

    /// All passive torques: linear + limit + hard stop + lock (N·m).
    pub fn passive_torque(&self, theta: f64, theta_dot: f64) -> f64 {
        self.linear_torque(theta, theta_dot)
            + self.limit_torque(theta, theta_dot)
            + self.hard_stop_torque(theta, theta_dot)
            + self.lock_torque(theta, theta_dot)
    }

    /// The active torque clamped to ±τ_max (N·m).
    pub fn clamp_active(&self, tau: f64) -> f64 {
        tau.clamp(-self.torque_limit_nm, self.torque_limit_nm)
    }
}

/// Contact properties of one point (resolved).
///
/// The plant applies, while the point is below the ground (penetration d = −y > 0, never pulling):
/// F_y = max(0, k_y d − c_y ẏ); F_x = −k_x (x − x_touchdown) − c_x ẋ, limited to |F_x| ≤ μ F_y.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContactPointParameters {
    /// k_y (N/m).
    pub k_y_n_per_m: f64,
    /// c_y (N·s/m).
    pub c_y_ns_per_m: f64,
    /// k_x (N/m).
    pub k_x_n_per_m: f64,
    /// c_x (N·s/m).
    pub c_x_ns_per_m: f64,
    /// μ.
    pub mu: f64,
    /// Sources, in the order applied.
    pub sources: Vec<String>,
}

/// Ground contact of the four points.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContactParameters {
    /// Right heel.
    pub heel_r: ContactPointParameters,
    /// Right toe (ball).
    pub toe_r: ContactPointParameters,
    /// Left heel.
    pub heel_l: ContactPointParameters,
    /// Left toe (ball).
    pub toe_l: ContactPointParameters,
}

impl ContactParameters {
    /// The four points with their names: heel_r, toe_r, heel_l, toe_l.
    pub fn points(&self) -> [(&'static str, &ContactPointParameters); 4] {
        [
            ("heel_r", &self.heel_r),
            ("toe_r", &self.toe_r),
            ("heel_l", &self.heel_l),
            ("toe_l", &self.toe_l),
        ]
    }
}

/// Everything resolved: convention, six joints (in [`Joint::ALL`] order) and contact.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ActuationDefaults {
    /// The model → clinical mapping in force.
    pub clinical: ClinicalOptions,
    /// The six joints, hip_r, knee_r, ankle_r, hip_l, knee_l, ankle_l.
    pub joints: Vec<JointActuation>,
    /// Ground contact.
    pub contact: ContactParameters,
}

impl ActuationDefaults {
    /// The actuation of one joint.
    pub fn joint(&self, joint: Joint) -> &JointActuation {
        let i = Joint::ALL.iter().position(|j| *j == joint).unwrap_or(0);
        &self.joints[i]
    }
}

// ---------------------------------------------------------------------------------------------
// Resolution
// ---------------------------------------------------------------------------------------------

/// One layer of overrides: the file context, the path prefix of its tables and the overrides.
pub(crate) struct Layer<'a> {
    pub ctx: &'a SourceContext,
    pub prefix: &'a str,
    pub overrides: &'a ActuationOverrides,
}

fn overlay_limit(base: &mut LimitSpringSpec, top: &LimitSpringSpec) {
    if top.k_nm.is_some() {
        base.k_nm = top.k_nm;
    }
    if top.alpha_per_rad.is_some() {
        base.alpha_per_rad = top.alpha_per_rad;
    }
    if top.c_nms_per_rad.is_some() {
        base.c_nms_per_rad = top.c_nms_per_rad;
    }
}

fn overlay_joint(base: &mut JointSpec, top: &JointSpec) {
    macro_rules! take {
        ($($f:ident),*) => { $( if top.$f.is_some() { base.$f = top.$f.clone(); } )* };
    }
    take!(
        passive_stiffness_nm_per_rad,
        passive_damping_nms_per_rad,
        rest_angle_deg,
        normal_range_deg,
        hard_stop_deg,
        hard_stop_stiffness_nm_per_rad,
        hard_stop_damping_nms_per_rad,
        source
    );
    if let Some(t) = &top.limit_below {
        overlay_limit(base.limit_below.get_or_insert_with(Default::default), t);
    }
    if let Some(t) = &top.limit_above {
        overlay_limit(base.limit_above.get_or_insert_with(Default::default), t);
    }
    // A later per-kg limit replaces an earlier absolute one, and vice versa.
    if top.torque_limit_nm.is_some() {
        base.torque_limit_nm = top.torque_limit_nm;
        base.torque_limit_nm_per_kg = None;
    } else if top.torque_limit_nm_per_kg.is_some() {
        base.torque_limit_nm_per_kg = top.torque_limit_nm_per_kg;
        base.torque_limit_nm = None;
    }
    if top.unlock == Some(true) {
        base.lock = None;
    }
    if let Some(l) = &top.lock {
        let mut lock = base.lock.clone().unwrap_or_default();
        if l.angle_deg.is_some() {
            lock.angle_deg = l.angle_deg;
        }
        if l.stiffness_nm_per_rad.is_some() {
            lock.stiffness_nm_per_rad = l.stiffness_nm_per_rad;
        }
        if l.damping_nms_per_rad.is_some() {
            lock.damping_nms_per_rad = l.damping_nms_per_rad;
        }
        if l.source.is_some() {
            lock.source = l.source.clone();
        }
        base.lock = Some(lock);
    }
}

fn overlay_point(base: &mut ContactPointSpec, top: &ContactPointSpec) {
    macro_rules! take {
        ($($f:ident),*) => { $( if top.$f.is_some() { base.$f = top.$f.clone(); } )* };
    }
    take!(
        k_y_n_per_m,
        c_y_ns_per_m,
        k_x_n_per_m,
        c_x_ns_per_m,
        mu,
        source
    );
}

/// Check the values of one joint spec for finiteness and range.
fn validate_joint_spec(ctx: &SourceContext, path: &str, s: &JointSpec) -> Result<(), InputError> {
    let f = |name: &str| format!("{path}.{name}");
    let opt = |name: &str, v: Option<f64>, lo: f64, hi: f64, unit: &str| match v {
        Some(v) => check_range(ctx, &f(name), v, lo, hi, unit),
        None => Ok(()),
    };
    opt(
        "passive_stiffness_nm_per_rad",
        s.passive_stiffness_nm_per_rad,
        0.0,
        1e5,
        "N·m/rad",
    )?;
    opt(
        "passive_damping_nms_per_rad",
        s.passive_damping_nms_per_rad,
        0.0,
        1e4,
        "N·m·s/rad",
    )?;
    opt("rest_angle_deg", s.rest_angle_deg, -180.0, 180.0, "deg")?;
    for (name, pair) in [
        ("normal_range_deg", s.normal_range_deg),
        ("hard_stop_deg", s.hard_stop_deg),
    ] {
        if let Some([lo, hi]) = pair {
            check_range(ctx, &format!("{}[0]", f(name)), lo, -180.0, 180.0, "deg")?;
            check_range(ctx, &format!("{}[1]", f(name)), hi, -180.0, 180.0, "deg")?;
            if lo >= hi {
                return Err(ctx
                    .error(InputErrorKind::Inconsistent, &f(name))
                    .value(format!("[{lo}, {hi}]"))
                    .detail("the lower bound must be below the upper bound"));
            }
        }
    }
    for (name, spring) in [
        ("limit_below", &s.limit_below),
        ("limit_above", &s.limit_above),
    ] {
        if let Some(sp) = spring {
            let p = f(name);
            if let Some(v) = sp.k_nm {
                check_range(ctx, &format!("{p}.k_nm"), v, 0.0, 1e4, "N·m")?;
            }
            if let Some(v) = sp.alpha_per_rad {
                check_range(ctx, &format!("{p}.alpha_per_rad"), v, 0.0, 200.0, "1/rad")?;
            }
            if let Some(v) = sp.c_nms_per_rad {
                check_range(ctx, &format!("{p}.c_nms_per_rad"), v, 0.0, 1e4, "N·m·s/rad")?;
            }
        }
    }
    opt(
        "hard_stop_stiffness_nm_per_rad",
        s.hard_stop_stiffness_nm_per_rad,
        0.0,
        1e7,
        "N·m/rad",
    )?;
    opt(
        "hard_stop_damping_nms_per_rad",
        s.hard_stop_damping_nms_per_rad,
        0.0,
        1e5,
        "N·m·s/rad",
    )?;
    opt(
        "torque_limit_nm_per_kg",
        s.torque_limit_nm_per_kg,
        0.0,
        10.0,
        "N·m/kg",
    )?;
    opt("torque_limit_nm", s.torque_limit_nm, 0.0, 2000.0, "N·m")?;
    if let Some(l) = &s.lock {
        let p = f("lock");
        if let Some(v) = l.angle_deg {
            check_range(ctx, &format!("{p}.angle_deg"), v, -180.0, 180.0, "deg")?;
        }
        if let Some(v) = l.stiffness_nm_per_rad {
            check_range(
                ctx,
                &format!("{p}.stiffness_nm_per_rad"),
                v,
                0.0,
                1e7,
                "N·m/rad",
            )?;
        }
        if let Some(v) = l.damping_nms_per_rad {
            check_range(
                ctx,
                &format!("{p}.damping_nms_per_rad"),
                v,
                0.0,
                1e5,
                "N·m·s/rad",
            )?;
        }
    }
    Ok(())
}

fn validate_point_spec(
    ctx: &SourceContext,
    path: &str,
    s: &ContactPointSpec,
) -> Result<(), InputError> {
    let opt = |name: &str, v: Option<f64>, lo: f64, hi: f64, unit: &str| match v {
        Some(v) => check_range(ctx, &format!("{path}.{name}"), v, lo, hi, unit),
        None => Ok(()),
    };
    opt("k_y_n_per_m", s.k_y_n_per_m, 0.0, 1e8, "N/m")?;
    opt("c_y_ns_per_m", s.c_y_ns_per_m, 0.0, 1e6, "N·s/m")?;
    opt("k_x_n_per_m", s.k_x_n_per_m, 0.0, 1e8, "N/m")?;
    opt("c_x_ns_per_m", s.c_x_ns_per_m, 0.0, 1e6, "N·s/m")?;
    opt("mu", s.mu, 0.0, 3.0, "")?;
    Ok(())
}

/// Validate every value of an overrides block (finite, in range, bounds ordered).
pub(crate) fn validate_overrides(
    ctx: &SourceContext,
    prefix: &str,
    o: &ActuationOverrides,
) -> Result<(), InputError> {
    let join = |rest: &str| {
        if prefix.is_empty() {
            rest.to_string()
        } else {
            format!("{prefix}.{rest}")
        }
    };
    for (key, spec) in o.joints.entries() {
        validate_joint_spec(ctx, &join(&format!("joints.{key}")), spec)?;
    }
    if let Some(c) = &o.contact {
        validate_point_spec(ctx, &join("contact"), &c.common())?;
        for name in ["heel_r", "toe_r", "heel_l", "toe_l"] {
            if let Some(p) = c.point(name) {
                validate_point_spec(ctx, &join(&format!("contact.{name}")), p)?;
            }
        }
    }
    if let Some(cv) = &o.convention
        && let Some(v) = cv.pelvic_tilt_offset_deg
    {
        check_range(
            ctx,
            &join("convention.pelvic_tilt_offset_deg"),
            v,
            -30.0,
            30.0,
            "deg",
        )?;
    }
    Ok(())
}

impl Defaults {
    /// The defaults as an overrides block (the bottom layer of every resolution).
    fn as_overrides(&self) -> ActuationOverrides {
        ActuationOverrides {
            joints: self.file.joints.clone(),
            contact: Some(self.file.contact.clone()),
            convention: Some(self.file.convention.clone()),
        }
    }

    /// Validate the defaults file itself.
    pub(crate) fn validate(&self) -> Result<(), InputError> {
        validate_overrides(&self.ctx, "", &self.as_overrides())?;
        let l = &self.file.lock;
        check_range(
            &self.ctx,
            "lock.stiffness_nm_per_rad",
            l.stiffness_nm_per_rad,
            0.0,
            1e7,
            "N·m/rad",
        )?;
        check_range(
            &self.ctx,
            "lock.damping_nms_per_rad",
            l.damping_nms_per_rad,
            0.0,
            1e5,
            "N·m·s/rad",
        )?;
        check_range(
            &self.ctx,
            "orthosis.default_mass_kg",
            self.file.orthosis.default_mass_kg,
            0.0,
            5.0,
            "kg",
        )?;
        // Resolving with no overrides proves that every required value is present.
        self.resolve_layers(&[], 70.0).map(|_| ())
    }

    /// Resolve defaults ← each layer in order, for a body of `body_mass_kg` (torque limits).
    pub(crate) fn resolve_layers(
        &self,
        layers: &[Layer<'_>],
        body_mass_kg: f64,
    ) -> Result<ActuationDefaults, InputError> {
        let base = self.as_overrides();
        let mut all: Vec<Layer<'_>> = vec![Layer {
            ctx: &self.ctx,
            prefix: "",
            overrides: &base,
        }];
        for l in layers {
            all.push(Layer {
                ctx: l.ctx,
                prefix: l.prefix,
                overrides: l.overrides,
            });
        }
        let join = |prefix: &str, rest: &str| {
            if prefix.is_empty() {
                rest.to_string()
            } else {
                format!("{prefix}.{rest}")
            }
        };

        // Convention.
        let mut clinical = ClinicalOptions::default();
        for l in &all {
            if let Some(v) = l
                .overrides
                .convention
                .as_ref()
                .and_then(|c| c.pelvic_tilt_offset_deg)
            {
                clinical.pelvic_tilt_offset_deg = v;
            }
        }

        // Joints.
        let mut joints = Vec::with_capacity(6);
        for joint in Joint::ALL {
            let mut spec = JointSpec::default();
            let mut sources = Vec::new();
            let mut last: (&SourceContext, String) = (&self.ctx, String::new());
            for l in &all {
                for (key, s) in [
                    l.overrides.joints.by_kind(joint.kind),
                    l.overrides.joints.by_joint(joint),
                ] {
                    if let Some(s) = s {
                        overlay_joint(&mut spec, s);
                        let path = join(l.prefix, &format!("joints.{key}"));
                        let src = s.source.clone().unwrap_or_else(|| "no source given".into());
                        sources.push(format!("{} [{path}]: {src}", l.ctx.file));
                        last = (l.ctx, path);
                    }
                }
            }
            joints.push(resolve_joint(
                joint,
                &spec,
                &clinical,
                &self.file.lock,
                body_mass_kg,
                sources,
                last.0,
                &last.1,
            )?);
        }

        // Contact.
        let mut points = Vec::with_capacity(4);
        for name in ["heel_r", "toe_r", "heel_l", "toe_l"] {
            let mut spec = ContactPointSpec::default();
            let mut sources = Vec::new();
            let mut last: (&SourceContext, String) = (&self.ctx, "contact".into());
            for l in &all {
                if let Some(c) = &l.overrides.contact {
                    let common = c.common();
                    overlay_point(&mut spec, &common);
                    let path = join(l.prefix, "contact");
                    sources.push(format!(
                        "{} [{path}]: {}",
                        l.ctx.file,
                        common
                            .source
                            .clone()
                            .unwrap_or_else(|| "no source given".into())
                    ));
                    last = (l.ctx, path.clone());
                    if let Some(p) = c.point(name) {
                        overlay_point(&mut spec, p);
                        let path = format!("{path}.{name}");
                        sources.push(format!(
                            "{} [{path}]: {}",
                            l.ctx.file,
                            p.source.clone().unwrap_or_else(|| "no source given".into())
                        ));
                        last = (l.ctx, path);
                    }
                }
            }
            let need = |v: Option<f64>, field: &str| {
                v.ok_or_else(|| {
                    last.0
                        .error(InputErrorKind::MissingField, &format!("{}.{field}", last.1))
                        .detail("no layer (defaults, subject, condition) sets it")
                })
            };
            points.push(ContactPointParameters {
                k_y_n_per_m: need(spec.k_y_n_per_m, "k_y_n_per_m")?,
                c_y_ns_per_m: need(spec.c_y_ns_per_m, "c_y_ns_per_m")?,
                k_x_n_per_m: need(spec.k_x_n_per_m, "k_x_n_per_m")?,
                c_x_ns_per_m: need(spec.c_x_ns_per_m, "c_x_ns_per_m")?,
                mu: need(spec.mu, "mu")?,
                sources,
            });
        }
        let mut it = points.into_iter();
        let (Some(heel_r), Some(toe_r), Some(heel_l), Some(toe_l)) =
            (it.next(), it.next(), it.next(), it.next())
        else {
            unreachable!("four contact points were built")
        };
        Ok(ActuationDefaults {
            clinical,
            joints,
            contact: ContactParameters {
                heel_r,
                toe_r,
                heel_l,
                toe_l,
            },
        })
    }
}

#[allow(clippy::too_many_arguments)]
fn resolve_joint(
    joint: Joint,
    spec: &JointSpec,
    clinical: &ClinicalOptions,
    lock_defaults: &LockDefaults,
    body_mass_kg: f64,
    sources: Vec<String>,
    ctx: &SourceContext,
    path: &str,
) -> Result<JointActuation, InputError> {
    let missing = |field: &str| {
        ctx.error(InputErrorKind::MissingField, &format!("{path}.{field}"))
            .detail(format!(
                "no layer (defaults, subject, condition) sets it for {joint}"
            ))
    };
    let need = |v: Option<f64>, field: &str| v.ok_or_else(|| missing(field));
    let spring = |s: &Option<LimitSpringSpec>, field: &str| -> Result<LimitSpring, InputError> {
        let s = s.clone().unwrap_or_default();
        Ok(LimitSpring {
            k_nm: need(s.k_nm, &format!("{field}.k_nm"))?,
            alpha_per_rad: need(s.alpha_per_rad, &format!("{field}.alpha_per_rad"))?,
            c_nms_per_rad: need(s.c_nms_per_rad, &format!("{field}.c_nms_per_rad"))?,
        })
    };
    let kind = joint.kind;
    let normal_deg = spec
        .normal_range_deg
        .ok_or_else(|| missing("normal_range_deg"))?;
    let stop_deg = spec.hard_stop_deg.ok_or_else(|| missing("hard_stop_deg"))?;
    if stop_deg[0] > normal_deg[0] || stop_deg[1] < normal_deg[1] {
        return Err(ctx
            .error(
                InputErrorKind::Inconsistent,
                &format!("{path}.hard_stop_deg"),
            )
            .value(format!("[{}, {}]", stop_deg[0], stop_deg[1]))
            .detail(format!(
                "the hard stops must lie outside the normal range [{}, {}] deg",
                normal_deg[0], normal_deg[1]
            )));
    }
    let below = spring(&spec.limit_below, "limit_below")?;
    let above = spring(&spec.limit_above, "limit_above")?;
    // Clinical "below" is the model lower bound when clinical = +model, the upper one otherwise.
    let (limit_lower, limit_upper) = if kind.clinical_sign() > 0.0 {
        (below, above)
    } else {
        (above, below)
    };
    let torque_limit_nm = match (spec.torque_limit_nm, spec.torque_limit_nm_per_kg) {
        (Some(nm), _) => nm,
        (None, Some(per_kg)) => per_kg * body_mass_kg,
        (None, None) => return Err(missing("torque_limit_nm_per_kg")),
    };
    let lock = match &spec.lock {
        None => None,
        Some(l) => {
            let angle_deg = l.angle_deg.ok_or_else(|| missing("lock.angle_deg"))?;
            if angle_deg < stop_deg[0] || angle_deg > stop_deg[1] {
                return Err(ctx
                    .error(
                        InputErrorKind::Inconsistent,
                        &format!("{path}.lock.angle_deg"),
                    )
                    .value(angle_deg)
                    .detail(format!(
                        "a lock must hold the joint inside its hard stops [{}, {}] deg",
                        stop_deg[0], stop_deg[1]
                    )));
            }
            Some(JointLock {
                angle_rad: clinical_deg_to_model(kind, angle_deg, clinical),
                stiffness_nm_per_rad: l
                    .stiffness_nm_per_rad
                    .unwrap_or(lock_defaults.stiffness_nm_per_rad),
                damping_nms_per_rad: l
                    .damping_nms_per_rad
                    .unwrap_or(lock_defaults.damping_nms_per_rad),
            })
        }
    };
    Ok(JointActuation {
        joint,
        passive_stiffness_nm_per_rad: need(
            spec.passive_stiffness_nm_per_rad,
            "passive_stiffness_nm_per_rad",
        )?,
        passive_damping_nms_per_rad: need(
            spec.passive_damping_nms_per_rad,
            "passive_damping_nms_per_rad",
        )?,
        rest_angle_rad: clinical_deg_to_model(
            kind,
            need(spec.rest_angle_deg, "rest_angle_deg")?,
            clinical,
        ),
        normal_range_rad: clinical_range_to_model(kind, normal_deg, clinical),
        limit_lower,
        limit_upper,
        hard_stop_rad: clinical_range_to_model(kind, stop_deg, clinical),
        hard_stop_stiffness_nm_per_rad: need(
            spec.hard_stop_stiffness_nm_per_rad,
            "hard_stop_stiffness_nm_per_rad",
        )?,
        hard_stop_damping_nms_per_rad: need(
            spec.hard_stop_damping_nms_per_rad,
            "hard_stop_damping_nms_per_rad",
        )?,
        torque_limit_nm,
        lock,
        sources,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn knee() -> JointActuation {
        JointActuation {
            joint: Joint::new(JointKind::Knee, Side::Right),
            passive_stiffness_nm_per_rad: 2.0,
            passive_damping_nms_per_rad: 0.5,
            rest_angle_rad: 0.0,
            normal_range_rad: [-2.0, 0.1],
            limit_lower: LimitSpring {
                k_nm: 1.0,
                alpha_per_rad: 10.0,
                c_nms_per_rad: 0.1,
            },
            limit_upper: LimitSpring {
                k_nm: 3.0,
                alpha_per_rad: 20.0,
                c_nms_per_rad: 0.2,
            },
            hard_stop_rad: [-2.5, 0.2],
            hard_stop_stiffness_nm_per_rad: 1000.0,
            hard_stop_damping_nms_per_rad: 10.0,
            torque_limit_nm: 100.0,
            lock: None,
            sources: vec![],
        }
    }

    #[test]
    fn torque_formulas() {
        let j = knee();
        assert_eq!(j.linear_torque(0.5, 1.0), -2.0 * 0.5 - 0.5);
        assert_eq!(j.limit_torque(-1.0, 3.0), 0.0);
        let e = (20.0f64 * 0.05).exp() - 1.0;
        assert!((j.limit_torque(0.15, 0.0) + 3.0 * e).abs() < 1e-12);
        let e = (10.0f64 * 0.5).exp() - 1.0;
        assert!((j.limit_torque(-2.5, 1.0) - (1.0 * e - 0.1 * e)).abs() < 1e-9);
        assert!((j.hard_stop_torque(0.3, 0.0) + 100.0).abs() < 1e-9);
        assert!((j.hard_stop_torque(-2.6, -1.0) - (100.0 + 10.0)).abs() < 1e-9);
        assert_eq!(j.clamp_active(250.0), 100.0);
        assert_eq!(j.clamp_active(-250.0), -100.0);
    }
}
