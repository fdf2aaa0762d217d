//! Conditions: what changes relative to normal walking. A condition file may override joint
//! actuation (passive stiffness, damping and rest angle, limits, torque limit, a lock), contact
//! and the clinical convention, and change segments (added masses with their position, a length
//! scale) — all without code changes. The builtins are `normal` and `afo_right`
//! (`subjects/conditions/*.toml`).

use serde::{Deserialize, Serialize};

use super::actuation::{
    ActuationOverrides, ContactSpec, ConventionSpec, JointsSpec, validate_overrides,
};
use super::error::{InputError, InputErrorKind, SourceContext, check_range};
use super::names::{Segment, SegmentKind, Side};
use super::tomlpath::name_the_fields_range;

/// A mass added to a segment (an orthosis part, a prosthesis, a load).
///
/// Mass: `mass_kg`, or `orthosis_mass_fraction` × the subject's orthosis mass. Position, in the
/// segment frame (origin at the proximal joint): for the HAT, thigh and shank, along the segment
/// axis (`along_m` from the proximal joint, or `along_fraction` of the segment length); for a
/// foot, `x_m` and `y_m` in the foot frame, or `sole_fraction` along the sole from the heel (0) to
/// the ball (1). `inertia_kgm2` is the added body's own inertia about its COM (default 0: a point
/// mass). The segment's mass, COM and inertia are combined by the parallel-axis theorem.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AddedMassSpec {
    /// What it is.
    pub label: Option<String>,
    /// Mass (kg).
    pub mass_kg: Option<f64>,
    /// Fraction of the subject's orthosis mass.
    pub orthosis_mass_fraction: Option<f64>,
    /// Distance from the proximal joint along the segment axis (m); HAT, thigh, shank.
    pub along_m: Option<f64>,
    /// Fraction of the segment length along its axis; HAT, thigh, shank.
    pub along_fraction: Option<f64>,
    /// Foot frame x (m, forward along the sole).
    pub x_m: Option<f64>,
    /// Foot frame y (m, up; the sole is at −ankle_height).
    pub y_m: Option<f64>,
    /// On the sole, from heel (0) to ball (1).
    pub sole_fraction: Option<f64>,
    /// Own inertia about its COM (kg·m²).
    pub inertia_kgm2: Option<f64>,
    /// Where the values come from.
    pub source: Option<String>,
}

/// Changes to one segment.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentSpec {
    /// Multiplies the segment's lengths (and COM offsets); inertia scales with its square, mass
    /// is unchanged. Applied before added masses.
    pub length_scale: Option<f64>,
    /// Multiplies the segment's own mass and its inertia about its COM (tissue removed or a
    /// lighter replacement: a residual limb, a prosthetic part); the COM stays where it is.
    /// Applied after `length_scale`, before added masses.
    pub mass_scale: Option<f64>,
    /// Masses added to the segment.
    #[serde(default)]
    pub added_masses: Vec<AddedMassSpec>,
    /// Where the values come from.
    pub source: Option<String>,
}

/// Segment changes by segment name.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentsSpec {
    /// HAT.
    pub hat: Option<SegmentSpec>,
    /// Right thigh.
    pub thigh_r: Option<SegmentSpec>,
    /// Right shank.
    pub shank_r: Option<SegmentSpec>,
    /// Right foot.
    pub foot_r: Option<SegmentSpec>,
    /// Left thigh.
    pub thigh_l: Option<SegmentSpec>,
    /// Left shank.
    pub shank_l: Option<SegmentSpec>,
    /// Left foot.
    pub foot_l: Option<SegmentSpec>,
}

impl SegmentsSpec {
    /// The spec of one segment.
    pub fn get(&self, segment: Segment) -> Option<&SegmentSpec> {
        match segment.name().as_str() {
            "hat" => self.hat.as_ref(),
            "thigh_r" => self.thigh_r.as_ref(),
            "shank_r" => self.shank_r.as_ref(),
            "foot_r" => self.foot_r.as_ref(),
            "thigh_l" => self.thigh_l.as_ref(),
            "shank_l" => self.shank_l.as_ref(),
            "foot_l" => self.foot_l.as_ref(),
            _ => None,
        }
    }

    /// True when no segment is changed.
    pub fn is_empty(&self) -> bool {
        Segment::ALL.iter().all(|s| self.get(*s).is_none())
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ConditionFile {
    name: String,
    description: String,
    source: Option<String>,
    measured_gait: Option<String>,
    target_speed_scale: Option<f64>,
    #[serde(default)]
    keep_body_mass: bool,
    #[serde(default)]
    joints: JointsSpec,
    contact: Option<ContactSpec>,
    convention: Option<ConventionSpec>,
    #[serde(default)]
    segments: SegmentsSpec,
}

/// A walking condition.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Condition {
    /// Name (`normal`, `afo_right`).
    pub name: String,
    /// What it models.
    pub description: String,
    /// Where its values come from.
    pub source: Option<String>,
    /// The key of the subject's measured gait to compare with (default: `name`).
    pub measured_gait: String,
    /// When the targets come from the subject's normal walking (it has no measured gait of
    /// this condition, or the condition names `normal` as its measured gait) and no
    /// configuration gives them: the speed target is the normal speed times this s and the
    /// step length the normal step × √s, at the subject's own walk ratio (a condition known
    /// to slow walking down, such as a prosthesis). `None`: the normal walking as it is.
    pub target_speed_scale: Option<f64>,
    /// Whether the segments without a `mass_scale` take up the mass the scaled ones lose, in
    /// proportion to their own masses (and their inertias with them), so that the body keeps
    /// the subject's measured mass: for a subject whose measured mass already includes a
    /// lighter replacement (a prosthesis user's own file). `false`: the body is lighter by
    /// what the scales remove (an able-bodied subject given the replacement).
    pub keep_body_mass: bool,
    /// Actuation overrides (joints, contact, convention).
    pub overrides: ActuationOverrides,
    /// Segment changes.
    pub segments: SegmentsSpec,
    /// The file it was read from (`subjects/conditions/NAME.toml` for builtins).
    pub file: String,
    /// The built-in name it was loaded by (`afo_right`), or `None` when read from a file.
    #[serde(skip)]
    pub builtin: Option<&'static str>,
    #[serde(skip)]
    pub(crate) ctx: SourceContext,
}

/// Parse and validate a condition file's text.
pub(crate) fn parse_condition(file: &str, text: &str) -> Result<Condition, InputError> {
    parse_condition_once(file, text, true)
}

/// [`parse_condition`]; with `retry`, an integer too long for TOML makes the text be read
/// again to name its field's range ([`name_the_fields_range`], whose readings do not retry).
fn parse_condition_once(file: &str, text: &str, retry: bool) -> Result<Condition, InputError> {
    let ctx = SourceContext::new(file, text);
    if super::tomlpath::is_effectively_empty(text) {
        return Err(InputError::new(file, InputErrorKind::Empty));
    }
    let raw: ConditionFile = toml::from_str(text).map_err(|e| {
        name_the_fields_range(text, ctx.toml_error(&e), retry, |retried| {
            parse_condition_once(file, retried, false)
        })
    })?;
    let condition = Condition {
        measured_gait: raw.measured_gait.unwrap_or_else(|| raw.name.clone()),
        target_speed_scale: raw.target_speed_scale,
        keep_body_mass: raw.keep_body_mass,
        name: raw.name,
        description: raw.description,
        source: raw.source,
        overrides: ActuationOverrides {
            joints: raw.joints,
            contact: raw.contact,
            convention: raw.convention,
        },
        segments: raw.segments,
        file: file.to_string(),
        builtin: None,
        ctx,
    };
    validate(&condition)?;
    Ok(condition)
}

fn validate(c: &Condition) -> Result<(), InputError> {
    let ctx = &c.ctx;
    if c.name.is_empty()
        || !c
            .name
            .chars()
            .all(|ch| ch.is_ascii_lowercase() || ch.is_ascii_digit() || ch == '_')
    {
        return Err(ctx
            .error(InputErrorKind::OutOfRange, "name")
            .value(format!("\"{}\"", c.name))
            .allowed("lower-case letters, digits and '_'"));
    }
    if let Some(scale) = c.target_speed_scale {
        check_range(ctx, "target_speed_scale", scale, 0.3, 1.5, "")?;
    }
    let scaled = |segment: Segment| c.segments.get(segment).and_then(|s| s.mass_scale);
    if c.keep_body_mass
        && Segment::ALL
            .into_iter()
            .all(|segment| scaled(segment).is_some())
    {
        return Err(ctx
            .error(InputErrorKind::Inconsistent, "keep_body_mass")
            .value("true")
            .detail(
                "every segment has a mass_scale, so none is left to take up the removed mass; \
                 leave at least one segment unscaled or set keep_body_mass = false",
            ));
    }
    validate_overrides(ctx, "", &c.overrides)?;
    // Each side's orthosis parts share one orthosis mass (an orthosis per leg: a condition
    // with both legs braced gives each leg's parts fractions of the same mass).
    let mut fractions: [(f64, Option<String>); 3] = Default::default();
    for segment in Segment::ALL {
        if let Some(spec) = c.segments.get(segment) {
            validate_segment(ctx, &format!("segments.{segment}"), segment, spec)?;
            let group = match segment.side {
                Some(Side::Right) => 0,
                Some(Side::Left) => 1,
                None => 2,
            };
            for (i, m) in spec.added_masses.iter().enumerate() {
                if let Some(f) = m.orthosis_mass_fraction {
                    fractions[group].0 += f;
                    fractions[group].1 = Some(format!(
                        "segments.{segment}.added_masses[{i}].orthosis_mass_fraction"
                    ));
                }
            }
        }
    }
    for (sum, field) in fractions {
        if let Some(field) = field
            && sum > 1.0 + 1e-9
        {
            return Err(ctx
                .error(InputErrorKind::Inconsistent, &field)
                .value(format!("fractions summing to {}", super::error::readable_number((sum * 1e6).round() / 1e6)))
                .detail("one side's added masses share one orthosis mass: their orthosis_mass_fraction values must sum to at most 1"));
        }
    }
    Ok(())
}

fn validate_segment(
    ctx: &SourceContext,
    path: &str,
    segment: Segment,
    spec: &SegmentSpec,
) -> Result<(), InputError> {
    if let Some(s) = spec.length_scale {
        check_range(ctx, &format!("{path}.length_scale"), s, 0.5, 1.5, "")?;
    }
    if let Some(s) = spec.mass_scale {
        check_range(ctx, &format!("{path}.mass_scale"), s, 0.05, 2.0, "")?;
    }
    let is_foot = segment.kind == SegmentKind::Foot;
    for (i, m) in spec.added_masses.iter().enumerate() {
        let p = format!("{path}.added_masses[{i}]");
        match (m.mass_kg, m.orthosis_mass_fraction) {
            (Some(kg), None) => check_range(ctx, &format!("{p}.mass_kg"), kg, 0.0, 50.0, "kg")?,
            (None, Some(f)) => {
                check_range(ctx, &format!("{p}.orthosis_mass_fraction"), f, 0.0, 1.0, "")?
            }
            _ => {
                return Err(ctx
                    .error(InputErrorKind::Inconsistent, &p)
                    .detail("give exactly one of mass_kg and orthosis_mass_fraction"));
            }
        }
        let axial = m.along_m.is_some() as u8 + m.along_fraction.is_some() as u8;
        let planar = (m.x_m.is_some() || m.y_m.is_some()) as u8 + m.sole_fraction.is_some() as u8;
        if is_foot {
            if axial > 0 || planar != 1 || (m.x_m.is_some() != m.y_m.is_some()) {
                return Err(ctx
                    .error(InputErrorKind::Inconsistent, &p)
                    .detail("a foot mass needs its position as x_m and y_m, or as sole_fraction"));
            }
        } else if planar > 0 || axial != 1 {
            return Err(ctx.error(InputErrorKind::Inconsistent, &p).detail(format!(
                "{segment} has its COM on its axis: give the position as along_m or along_fraction"
            )));
        }
        let opt = |name: &str, v: Option<f64>, lo: f64, hi: f64, unit: &str| match v {
            Some(v) => check_range(ctx, &format!("{p}.{name}"), v, lo, hi, unit),
            None => Ok(()),
        };
        opt("along_m", m.along_m, -1.5, 1.5, "m")?;
        opt("along_fraction", m.along_fraction, -0.5, 1.5, "")?;
        opt("x_m", m.x_m, -0.5, 0.5, "m")?;
        opt("y_m", m.y_m, -0.5, 0.5, "m")?;
        opt("sole_fraction", m.sole_fraction, -0.5, 1.5, "")?;
        opt("inertia_kgm2", m.inertia_kgm2, 0.0, 10.0, "kg·m²")?;
    }
    Ok(())
}
