//! Model parameters from anthropometry.
//!
//! [`ScriptParameters`] reproduces the thesis's Appendix B MATLAB script (lines 29–50) exactly,
//! with Winter's (2009, Table 4.1) mass fractions and radii of gyration:
//!
//! | name | formula |
//! | --- | --- |
//! | bodymass | body mass M |
//! | F_C | 0.33 · rocker (heel to ankle, horizontal) |
//! | F_H | malleolus height |
//! | F_L | rocker (heel to ball) |
//! | F_M | 0.0145 · M |
//! | F_I | F_M · (0.475 · F_H)² |
//! | F_W | foot width |
//! | S_L | leg length − thigh length |
//! | S_R1 | ankle diameter / 2 |
//! | S_R2 | thigh distal circumference / 2π |
//! | S_M | 0.0465 · M |
//! | S_I | S_M · (0.302 · S_L)² |
//! | T_L | thigh length |
//! | T_R1 | thigh distal circumference / 2π |
//! | T_R2 | thigh proximal circumference / 2π |
//! | T_M | 0.100 · M |
//! | T_I | T_M · (0.475 · T_L)² |
//! | HAT_L | (0.818 − 0.530) · height |
//! | HAT_M | 0.678 · M |
//! | HAT_I | HAT_M · (0.496 · HAT_L)² |
//! | HAT_a, HAT_b | 0.2, 0.11 (constants of the script) |
//!
//! The script departs from Winter's table in two places, kept as the default
//! ([`InertiaConvention::Script`]): the thigh's radius of gyration about its COM is 0.475 of its
//! length (Winter: 0.323), and the foot's is 0.475 of the ankle height F_H (Winter: 0.475 of the
//! foot segment length, ankle to ball). [`InertiaConvention::Winter`] uses Winter's values.
//!
//! COM locations follow Winter's table: thigh and shank 0.433 of the length from the proximal
//! joint, HAT 0.626 of HAT_L from the hip; the foot COM is at the midpoint of ankle and ball.
//!
//! [`model_parameters`] maps these to the named parameters of the `sagittal7` layout (SI; segment
//! frames at the proximal joint; legs along local −y, HAT along +y), applying the condition's
//! segment changes.

use serde::{Deserialize, Serialize};

use super::anthropometry::{Quantity, ResolvedAnthropometry, Subject};
use super::condition::{AddedMassSpec, Condition};
use super::error::{InputError, InputErrorKind};
use super::names::{Segment, SegmentKind, Side};

/// Which radii of gyration to use for the thigh and foot inertias.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InertiaConvention {
    /// The thesis script: thigh k = 0.475 · T_L; foot k = 0.475 · F_H.
    #[default]
    Script,
    /// Winter (2009) Table 4.1: thigh k = 0.323 · T_L; foot k = 0.475 · (ankle-to-ball distance).
    Winter,
}

/// Options of the parameter mapping.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ParameterOptions {
    /// Radii of gyration of thigh and foot.
    pub inertia: InertiaConvention,
    /// Gravitational acceleration (m/s²).
    pub gravity_mps2: f64,
}

impl Default for ParameterOptions {
    fn default() -> Self {
        Self {
            inertia: InertiaConvention::Script,
            gravity_mps2: 9.81,
        }
    }
}

/// Winter (2009) Table 4.1 constants used beyond the script.
pub mod winter_table {
    /// Thigh COM / length from the proximal (hip) end.
    pub const THIGH_COM: f64 = 0.433;
    /// Shank COM / length from the proximal (knee) end.
    pub const SHANK_COM: f64 = 0.433;
    /// HAT COM / length from the greater trochanter (hip).
    pub const HAT_COM: f64 = 0.626;
    /// Thigh radius of gyration about the COM / length (Winter; the script uses 0.475).
    pub const THIGH_GYRATION: f64 = 0.323;
    /// Foot radius of gyration about the COM / foot segment length.
    pub const FOOT_GYRATION: f64 = 0.475;
}

/// The parameters exactly as the thesis's Appendix B script computes them (SI). Names follow the
/// script (its `S-L`, `S-R1`, `S-R2`, `S-M` are written with `_` here).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[allow(non_snake_case)]
pub struct ScriptParameters {
    /// Body mass (kg).
    pub bodymass: f64,
    /// Heel to ankle, horizontal (m): 0.33 · rocker.
    pub F_C: f64,
    /// Ankle height (m): malleolus height.
    pub F_H: f64,
    /// Heel to ball (m): rocker.
    pub F_L: f64,
    /// Foot mass (kg): 0.0145 · M.
    pub F_M: f64,
    /// Foot inertia (kg·m²): F_M · (0.475 · F_H)².
    pub F_I: f64,
    /// Foot width (m).
    pub F_W: f64,
    /// Shank length (m): leg − thigh.
    pub S_L: f64,
    /// Shank distal radius (m): ankle diameter / 2.
    pub S_R1: f64,
    /// Shank proximal radius (m): thigh distal circumference / 2π.
    pub S_R2: f64,
    /// Shank mass (kg): 0.0465 · M.
    pub S_M: f64,
    /// Shank inertia (kg·m²): S_M · (0.302 · S_L)².
    pub S_I: f64,
    /// Thigh length (m).
    pub T_L: f64,
    /// Thigh distal radius (m): thigh distal circumference / 2π.
    pub T_R1: f64,
    /// Thigh proximal radius (m): thigh proximal circumference / 2π.
    pub T_R2: f64,
    /// Thigh mass (kg): 0.100 · M.
    pub T_M: f64,
    /// Thigh inertia (kg·m²): T_M · (0.475 · T_L)².
    pub T_I: f64,
    /// HAT length (m): (0.818 − 0.530) · height.
    pub HAT_L: f64,
    /// HAT mass (kg): 0.678 · M.
    pub HAT_M: f64,
    /// HAT inertia (kg·m²): HAT_M · (0.496 · HAT_L)².
    pub HAT_I: f64,
    /// Script constant 0.2 (m; HAT drawing size, not used by the dynamics).
    pub HAT_a: f64,
    /// Script constant 0.11 (m; HAT drawing size, not used by the dynamics).
    pub HAT_b: f64,
}

impl ScriptParameters {
    /// Compute from resolved anthropometry, line by line as the script does.
    pub fn from_anthropometry(a: &ResolvedAnthropometry) -> Self {
        let bodymass = a.mass_kg.value;
        let height = a.height_m.value;
        let f_c = 0.33 * a.foot_rocker_m.value;
        let f_h = a.malleolus_height_m.value;
        let f_l = a.foot_rocker_m.value;
        let f_m = 0.0145 * bodymass;
        let f_i = f_m * (0.475 * f_h).powi(2);
        let s_l = a.leg_length_m.value - a.thigh_length_m.value;
        let s_m = 0.0465 * bodymass;
        let t_l = a.thigh_length_m.value;
        let t_m = 0.100 * bodymass;
        let hat_l = (0.818 - 0.530) * height;
        let hat_m = 0.678 * bodymass;
        Self {
            bodymass,
            F_C: f_c,
            F_H: f_h,
            F_L: f_l,
            F_M: f_m,
            F_I: f_i,
            F_W: a.foot_width_m.value,
            S_L: s_l,
            S_R1: a.ankle_diameter_m.value / 2.0,
            S_R2: a.thigh_distal_circumference_m.value / (2.0 * std::f64::consts::PI),
            S_M: s_m,
            S_I: s_m * (0.302 * s_l).powi(2),
            T_L: t_l,
            T_R1: a.thigh_distal_circumference_m.value / (2.0 * std::f64::consts::PI),
            T_R2: a.thigh_proximal_circumference_m.value / (2.0 * std::f64::consts::PI),
            T_M: t_m,
            T_I: t_m * (0.475 * t_l).powi(2),
            HAT_L: hat_l,
            HAT_M: hat_m,
            HAT_I: hat_m * (0.496 * hat_l).powi(2),
            HAT_a: 0.2,
            HAT_b: 0.11,
        }
    }

    /// Compute for a subject (estimating what it does not give).
    pub fn from_subject(subject: &Subject) -> Self {
        Self::from_anthropometry(&subject.resolved_anthropometry())
    }

    /// (script name, value) in the script's order.
    pub fn named(&self) -> [(&'static str, f64); 22] {
        [
            ("bodymass", self.bodymass),
            ("F_C", self.F_C),
            ("F_H", self.F_H),
            ("F_L", self.F_L),
            ("F_M", self.F_M),
            ("F_I", self.F_I),
            ("F_W", self.F_W),
            ("S_L", self.S_L),
            ("S_R1", self.S_R1),
            ("S_R2", self.S_R2),
            ("S_M", self.S_M),
            ("S_I", self.S_I),
            ("T_L", self.T_L),
            ("T_R1", self.T_R1),
            ("T_R2", self.T_R2),
            ("T_M", self.T_M),
            ("T_I", self.T_I),
            ("HAT_L", self.HAT_L),
            ("HAT_M", self.HAT_M),
            ("HAT_I", self.HAT_I),
            ("HAT_a", self.HAT_a),
            ("HAT_b", self.HAT_b),
        ]
    }
}

/// One named model parameter.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParameterValue {
    /// The value (SI).
    pub value: f64,
    /// Its unit (`kg`, `kg·m²`, `m`, `m/s²`).
    pub unit: &'static str,
    /// True when it depends on an estimated (not measured) input.
    pub estimated: bool,
    /// How it was computed.
    pub source: String,
}

/// The named parameters of the `sagittal7` layout, in a stable order (gravity, HAT, then right
/// and left thigh, shank, foot).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelParameters {
    entries: Vec<(String, ParameterValue)>,
}

impl ModelParameters {
    /// The value of a parameter by name.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.entry(name).map(|p| p.value)
    }

    /// The full entry of a parameter by name.
    pub fn entry(&self, name: &str) -> Option<&ParameterValue> {
        self.entries.iter().find(|(n, _)| n == name).map(|(_, p)| p)
    }

    /// All parameters in their stable order.
    pub fn iter(&self) -> impl Iterator<Item = (&str, &ParameterValue)> {
        self.entries.iter().map(|(n, p)| (n.as_str(), p))
    }

    /// The names in order.
    pub fn names(&self) -> Vec<&str> {
        self.entries.iter().map(|(n, _)| n.as_str()).collect()
    }

    /// Number of parameters.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// True when empty (never, for a built parameter set).
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The values of `names` in that order (for generated code that takes a parameter vector);
    /// the error names the first unknown name.
    pub fn values_of(&self, names: &[&str]) -> Result<Vec<f64>, String> {
        names
            .iter()
            .map(|n| {
                self.get(n)
                    .ok_or_else(|| format!("unknown model parameter `{n}`"))
            })
            .collect()
    }

    /// Total mass of the model (kg): the sum of the segment masses (body plus added masses).
    pub fn total_mass_kg(&self) -> f64 {
        self.iter()
            .filter(|(n, _)| n.ends_with("_mass"))
            .map(|(_, p)| p.value)
            .sum()
    }

    fn push(&mut self, name: String, unit: &'static str, q: Q) {
        self.entries.push((
            name,
            ParameterValue {
                value: q.value,
                unit,
                estimated: q.estimated,
                source: q.source,
            },
        ));
    }
}

/// A derived value with its provenance.
#[derive(Debug, Clone)]
struct Q {
    value: f64,
    estimated: bool,
    source: String,
}

impl Q {
    fn new(value: f64, estimated: bool, source: impl Into<String>) -> Self {
        Self {
            value,
            estimated,
            source: source.into(),
        }
    }

    fn annotate(&mut self, value: f64, estimated: bool, note: &str) {
        self.value = value;
        self.estimated |= estimated;
        self.source = format!("{}; {note}", self.source);
    }
}

fn est(qs: &[&Quantity]) -> bool {
    qs.iter().any(|q| q.estimated)
}

/// Inertial and geometric description of one segment in its own frame.
struct SegmentModel {
    mass: Q,
    inertia: Q,
    /// COM (x, y) in the segment frame.
    com: (Q, Q),
    /// HAT, thigh, shank: length; foot: unused.
    length: Option<Q>,
    /// Foot only: heel_back, toe_forward, ankle_height.
    foot: Option<(Q, Q, Q)>,
}

/// Build the named `sagittal7` parameters for `subject` walking under `condition`.
pub fn model_parameters(
    subject: &Subject,
    condition: &Condition,
    options: &ParameterOptions,
) -> Result<ModelParameters, InputError> {
    if !(options.gravity_mps2.is_finite() && (1.0..=20.0).contains(&options.gravity_mps2)) {
        return Err(
            InputError::new("parameter options", InputErrorKind::OutOfRange)
                .field("gravity_mps2")
                .value(options.gravity_mps2)
                .allowed("1.0..=20.0 m/s²"),
        );
    }
    let a = subject.resolved_anthropometry();
    let sp = ScriptParameters::from_anthropometry(&a);
    let mut out = ModelParameters {
        entries: Vec::with_capacity(35),
    };
    out.push(
        "gravity".into(),
        "m/s²",
        Q::new(
            options.gravity_mps2,
            false,
            "standard gravity (parameter options)",
        ),
    );
    let base_models = Segment::ALL.map(|segment| base_segment(segment, &sp, &a, options.inertia));
    let body_mass_factor = body_mass_factor(&base_models, condition);
    for (segment, mut model) in Segment::ALL.into_iter().zip(base_models) {
        apply_condition(&mut model, segment, condition, &a, body_mass_factor)?;
        let n = segment.name();
        let SegmentModel {
            mass,
            inertia,
            com,
            length,
            foot,
        } = model;
        out.push(format!("{n}_mass"), "kg", mass);
        out.push(format!("{n}_inertia"), "kg·m²", inertia);
        match segment.kind {
            SegmentKind::Foot => {
                out.push(format!("{n}_com_x"), "m", com.0);
                out.push(format!("{n}_com_y"), "m", com.1);
                if let Some((heel, toe, ankle)) = foot {
                    out.push(format!("{n}_heel_back"), "m", heel);
                    out.push(format!("{n}_toe_forward"), "m", toe);
                    out.push(format!("{n}_ankle_height"), "m", ankle);
                }
            }
            SegmentKind::Hat => {
                out.push(format!("{n}_com"), "m", com.1);
                if let Some(l) = length {
                    out.push(format!("{n}_length"), "m", l);
                }
            }
            SegmentKind::Thigh | SegmentKind::Shank => {
                let mut c = com.1;
                c.value = -c.value;
                out.push(format!("{n}_com"), "m", c);
                if let Some(l) = length {
                    out.push(format!("{n}_length"), "m", l);
                }
            }
        }
    }
    Ok(out)
}

fn base_segment(
    segment: Segment,
    sp: &ScriptParameters,
    a: &ResolvedAnthropometry,
    inertia: InertiaConvention,
) -> SegmentModel {
    let zero = || Q::new(0.0, false, "on the segment axis");
    match segment.kind {
        SegmentKind::Hat => SegmentModel {
            mass: Q::new(
                sp.HAT_M,
                false,
                "HAT_M = 0.678 · bodymass (App. B script; Winter Table 4.1)",
            ),
            inertia: Q::new(
                sp.HAT_I,
                false,
                "HAT_I = HAT_M · (0.496 · HAT_L)² (App. B script; Winter Table 4.1)",
            ),
            com: (
                zero(),
                Q::new(
                    winter_table::HAT_COM * sp.HAT_L,
                    false,
                    "0.626 · HAT_L from the hip (Winter Table 4.1, HAT COM from the greater trochanter)",
                ),
            ),
            length: Some(Q::new(
                sp.HAT_L,
                false,
                "HAT_L = (0.818 − 0.530) · height (App. B script)",
            )),
            foot: None,
        },
        SegmentKind::Thigh => {
            let e = est(&[&a.thigh_length_m]);
            let (i, src) = match inertia {
                InertiaConvention::Script => (
                    sp.T_I,
                    "T_I = T_M · (0.475 · T_L)² (App. B script; Winter's table has 0.323)",
                ),
                InertiaConvention::Winter => (
                    sp.T_M * (winter_table::THIGH_GYRATION * sp.T_L).powi(2),
                    "T_M · (0.323 · T_L)² (Winter Table 4.1; InertiaConvention::Winter)",
                ),
            };
            SegmentModel {
                mass: Q::new(
                    sp.T_M,
                    false,
                    "T_M = 0.100 · bodymass (App. B script; Winter Table 4.1)",
                ),
                inertia: Q::new(i, e, src),
                com: (
                    zero(),
                    Q::new(
                        -winter_table::THIGH_COM * sp.T_L,
                        e,
                        "0.433 · T_L from the hip (Winter Table 4.1)",
                    ),
                ),
                length: Some(Q::new(
                    sp.T_L,
                    e,
                    format!("T_L = thigh length; {}", a.thigh_length_m.source),
                )),
                foot: None,
            }
        }
        SegmentKind::Shank => {
            let e = est(&[&a.leg_length_m, &a.thigh_length_m]);
            SegmentModel {
                mass: Q::new(
                    sp.S_M,
                    false,
                    "S_M = 0.0465 · bodymass (App. B script; Winter Table 4.1)",
                ),
                inertia: Q::new(
                    sp.S_I,
                    e,
                    "S_I = S_M · (0.302 · S_L)² (App. B script; Winter Table 4.1)",
                ),
                com: (
                    zero(),
                    Q::new(
                        -winter_table::SHANK_COM * sp.S_L,
                        e,
                        "0.433 · S_L from the knee (Winter Table 4.1)",
                    ),
                ),
                length: Some(Q::new(
                    sp.S_L,
                    e,
                    "S_L = leg length − thigh length (App. B script)",
                )),
                foot: None,
            }
        }
        SegmentKind::Foot => {
            let e_h = est(&[&a.malleolus_height_m]);
            let e_r = est(&[&a.foot_rocker_m]);
            let toe_forward = sp.F_L - sp.F_C;
            let (i, e_i, src) = match inertia {
                InertiaConvention::Script => (
                    sp.F_I,
                    e_h,
                    "F_I = F_M · (0.475 · F_H)² (App. B script: from the ankle height)".to_string(),
                ),
                InertiaConvention::Winter => {
                    let d = libm::hypot(toe_forward, sp.F_H);
                    (
                        sp.F_M * (winter_table::FOOT_GYRATION * d).powi(2),
                        e_h || e_r,
                        format!(
                            "F_M · (0.475 · {d:.4} m)², ankle-to-ball distance (Winter Table 4.1; \
                             InertiaConvention::Winter)"
                        ),
                    )
                }
            };
            SegmentModel {
                mass: Q::new(
                    sp.F_M,
                    false,
                    "F_M = 0.0145 · bodymass (App. B script; Winter Table 4.1)",
                ),
                inertia: Q::new(i, e_i, src),
                com: (
                    Q::new(
                        toe_forward / 2.0,
                        e_r,
                        "(F_L − F_C)/2: midpoint of ankle and ball",
                    ),
                    Q::new(-sp.F_H / 2.0, e_h, "−F_H/2: midpoint of ankle and ball"),
                ),
                length: None,
                foot: Some((
                    Q::new(sp.F_C, e_r, "F_C = 0.33 · rocker (App. B script)"),
                    Q::new(
                        toe_forward,
                        e_r,
                        "F_L − F_C = 0.67 · rocker (App. B script)",
                    ),
                    Q::new(
                        sp.F_H,
                        e_h,
                        format!("F_H = malleolus height; {}", a.malleolus_height_m.source),
                    ),
                )),
            }
        }
    }
}

/// The factor f by which a condition with `keep_body_mass` scales the masses (and inertias)
/// of the segments it gives no `mass_scale` (their models before the condition:
/// `base_models`, in `Segment::ALL`'s order), so that the body's segment masses keep their sum:
/// with the scaled segments' masses mᵢ and scales sᵢ and the others' masses m_k,
/// f = (Σ m_k + Σ (1 − sᵢ) mᵢ) / Σ m_k. 1 without `keep_body_mass` (or without scales).
fn body_mass_factor(base_models: &[SegmentModel], condition: &Condition) -> f64 {
    if !condition.keep_body_mass {
        return 1.0;
    }
    let (mut kept, mut removed) = (0.0, 0.0);
    for (segment, model) in Segment::ALL.into_iter().zip(base_models) {
        let mass = model.mass.value;
        match condition
            .segments
            .get(segment)
            .and_then(|spec| spec.mass_scale)
        {
            Some(scale) => removed += (1.0 - scale) * mass,
            None => kept += mass,
        }
    }
    (kept + removed) / kept
}

fn apply_condition(
    model: &mut SegmentModel,
    segment: Segment,
    condition: &Condition,
    a: &ResolvedAnthropometry,
    body_mass_factor: f64,
) -> Result<(), InputError> {
    let tag = format!("condition {}", condition.name);
    let spec = condition.segments.get(segment);
    if body_mass_factor != 1.0 && spec.and_then(|spec| spec.mass_scale).is_none() {
        // Before any added mass: the body's own mass is kept, an orthosis adds to it.
        let note = format!("× {body_mass_factor:.4} keeping the body mass ({tag})");
        let m = &mut model.mass;
        m.annotate(m.value * body_mass_factor, false, &note);
        let i = &mut model.inertia;
        i.annotate(i.value * body_mass_factor, false, &note);
    }
    let Some(spec) = spec else {
        return Ok(());
    };
    if let Some(s) = spec.length_scale {
        let note = format!("× {s} length scale ({tag})");
        let note2 = format!("× {s}² length scale ({tag})");
        if let Some(l) = &mut model.length {
            l.annotate(l.value * s, false, &note);
        }
        if let Some((h, t, k)) = &mut model.foot {
            h.annotate(h.value * s, false, &note);
            t.annotate(t.value * s, false, &note);
            k.annotate(k.value * s, false, &note);
        }
        let (cx, cy) = &mut model.com;
        cx.annotate(cx.value * s, false, &note);
        cy.annotate(cy.value * s, false, &note);
        let i = &mut model.inertia;
        i.annotate(i.value * s * s, false, &note2);
    }
    if let Some(s) = spec.mass_scale {
        // m → s·m and I_com → s·I_com: the same body with its density scaled.
        let note = format!("× {s} mass scale ({tag})");
        let m = &mut model.mass;
        m.annotate(m.value * s, false, &note);
        let i = &mut model.inertia;
        i.annotate(i.value * s, false, &note);
    }
    for (idx, m) in spec.added_masses.iter().enumerate() {
        let path = format!("segments.{segment}.added_masses[{idx}]");
        let (mass, mass_est) = match (m.mass_kg, m.orthosis_mass_fraction) {
            (Some(kg), _) => (kg, false),
            (None, Some(f)) => (f * a.orthosis_mass_kg.value, a.orthosis_mass_kg.estimated),
            (None, None) => {
                return Err(condition
                    .ctx
                    .error(InputErrorKind::MissingField, &path)
                    .detail("give mass_kg or orthosis_mass_fraction"));
            }
        };
        let (px, py) = added_position(model, segment, m);
        let m0 = model.mass.value;
        let (cx, cy) = (model.com.0.value, model.com.1.value);
        let total = m0 + mass;
        if total <= 0.0 {
            continue;
        }
        let nx = (m0 * cx + mass * px) / total;
        let ny = (m0 * cy + mass * py) / total;
        // Parallel-axis theorem about the new COM.
        let i_new = model.inertia.value
            + m0 * ((cx - nx).powi(2) + (cy - ny).powi(2))
            + m.inertia_kgm2.unwrap_or(0.0)
            + mass * ((px - nx).powi(2) + (py - ny).powi(2));
        let label = m.label.clone().unwrap_or_else(|| "added mass".into());
        let note = format!("+ {label} {mass:.3} kg at ({px:.4}, {py:.4}) m ({tag}, {path})");
        model.mass.annotate(total, mass_est, &note);
        model.com.0.annotate(nx, mass_est, &note);
        model.com.1.annotate(ny, mass_est, &note);
        model
            .inertia
            .annotate(i_new, mass_est, &format!("{note}, parallel-axis theorem"));
    }
    Ok(())
}

/// Position of an added mass in the segment frame.
fn added_position(model: &SegmentModel, segment: Segment, m: &AddedMassSpec) -> (f64, f64) {
    // Direction of the segment axis: legs hang along −y, the HAT points along +y.
    let dir = match segment.kind {
        SegmentKind::Hat => 1.0,
        _ => -1.0,
    };
    let length = model.length.as_ref().map(|l| l.value).unwrap_or(0.0);
    if let Some(d) = m.along_m {
        return (0.0, dir * d);
    }
    if let Some(f) = m.along_fraction {
        return (0.0, dir * f * length);
    }
    if let (Some(x), Some(y)) = (m.x_m, m.y_m) {
        return (x, y);
    }
    if let (Some(f), Some((heel, toe, ankle))) = (m.sole_fraction, &model.foot) {
        return (-heel.value + f * (heel.value + toe.value), -ankle.value);
    }
    (0.0, 0.0)
}

/// The parameter names of one side's leg, in order (for documentation and tests).
pub fn leg_parameter_names(side: Side) -> Vec<String> {
    let s = side.suffix();
    let mut v = Vec::new();
    for seg in ["thigh", "shank"] {
        for p in ["mass", "inertia", "com", "length"] {
            v.push(format!("{seg}_{s}_{p}"));
        }
    }
    for p in [
        "mass",
        "inertia",
        "com_x",
        "com_y",
        "heel_back",
        "toe_forward",
        "ankle_height",
    ] {
        v.push(format!("foot_{s}_{p}"));
    }
    v
}
