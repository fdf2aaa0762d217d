//! Subject files: anthropometry (thesis Table B.3 and the Appendix B script), demographics and
//! measured gait per condition (thesis Appendix B.2–B.5, Table 4.1); validation; estimates of
//! missing measurements from Winter's segment proportions; accessors of the measured values.

use std::collections::BTreeMap;
use std::fmt;

use serde::{Deserialize, Deserializer, Serialize};

use super::actuation::ActuationOverrides;
use super::error::{InputError, InputErrorKind, SourceContext, check_range, format_range};
use super::names::Side;
use super::tomlpath::name_the_fields_range;

// ---------------------------------------------------------------------------------------------
// Values that may be "n/a"
// ---------------------------------------------------------------------------------------------

/// A value that the source gives, or marks as not available (`"n/a"` in the file).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Avail<T> {
    /// The value as measured.
    Value(T),
    /// The source says N/A (or NO_DATA): not measured.
    NotAvailable,
}

impl<T: Copy> Avail<T> {
    /// The value, if measured.
    pub fn value(&self) -> Option<T> {
        match self {
            Avail::Value(v) => Some(*v),
            Avail::NotAvailable => None,
        }
    }
}

fn is_na(s: &str) -> bool {
    matches!(
        s.trim().to_ascii_lowercase().as_str(),
        "n/a" | "na" | "no_data"
    )
}

impl<'de, T: serde::de::DeserializeOwned> Deserialize<'de> for Avail<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let v = toml::Value::deserialize(d)?;
        if let toml::Value::String(s) = &v {
            if is_na(s) {
                return Ok(Avail::NotAvailable);
            }
            return Err(D::Error::custom(format!(
                "invalid value: string \"{s}\", expected a number or \"n/a\""
            )));
        }
        T::deserialize(v)
            .map(Avail::Value)
            .map_err(|e| D::Error::custom(e.message().to_string()))
    }
}

/// A measured statistic: mean, with SD and count when the source gives them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stat {
    /// Mean (or the single value).
    pub mean: f64,
    /// One standard deviation, when given.
    pub sd: Option<f64>,
    /// Number of measured cycles/steps (the report's "(count)"), when given.
    pub n: Option<u32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StatTable {
    mean: f64,
    sd: Option<f64>,
    n: Option<u32>,
}

impl<'de> Deserialize<'de> for Stat {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let v = toml::Value::deserialize(d)?;
        match v {
            toml::Value::Float(x) => Ok(Stat {
                mean: x,
                sd: None,
                n: None,
            }),
            toml::Value::Integer(i) => Ok(Stat {
                mean: i as f64,
                sd: None,
                n: None,
            }),
            toml::Value::Table(_) => {
                let t = StatTable::deserialize(v).map_err(|e| D::Error::custom(e.message()))?;
                Ok(Stat {
                    mean: t.mean,
                    sd: t.sd,
                    n: t.n,
                })
            }
            other => Err(D::Error::custom(format!(
                "invalid type: {}, expected a number or a table {{ mean, sd, n }}",
                other.type_str()
            ))),
        }
    }
}

impl fmt::Display for Stat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.mean)?;
        if let Some(sd) = self.sd {
            write!(f, " ± {sd}")?;
        }
        if let Some(n) = self.n {
            write!(f, " ({n})")?;
        }
        Ok(())
    }
}

/// A left/right pair.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sided<T> {
    /// Left side.
    pub left: T,
    /// Right side.
    pub right: T,
}

impl<T> Sided<T> {
    /// The value of one side.
    pub fn get(&self, side: Side) -> &T {
        match side {
            Side::Left => &self.left,
            Side::Right => &self.right,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The file
// ---------------------------------------------------------------------------------------------

/// Biological sex as recorded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sex {
    /// Male.
    Male,
    /// Female.
    Female,
    /// Not recorded.
    #[serde(rename = "n/a")]
    NotAvailable,
}

/// Age and sex (Table B.3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Demographics {
    /// Age (years).
    pub age_years: Avail<u32>,
    /// Sex.
    pub sex: Sex,
}

/// The anthropometric measurements (Table B.3, Table B.2 landmarks; the App. B script).
///
/// Every field is required; a value that the source marks N/A is written `"n/a"` and is then
/// estimated (see [`Subject::resolved_anthropometry`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Anthropometry {
    /// Standing height (m).
    pub height_m: f64,
    /// Body mass (kg).
    pub mass_kg: f64,
    /// Mass of the subject's orthosis (kg).
    pub orthosis_mass_kg: Avail<f64>,
    /// ASIS to ASIS (m).
    pub inter_asis_m: Avail<f64>,
    /// ASIS to lateral malleolus (m).
    pub leg_length_m: Avail<f64>,
    /// Greater trochanter to lateral femoral epicondyle (m).
    pub thigh_length_m: Avail<f64>,
    /// Medial to lateral femoral epicondyle (m).
    pub knee_diameter_m: Avail<f64>,
    /// Medial to lateral malleolus (m).
    pub ankle_diameter_m: Avail<f64>,
    /// Thigh circumference just distal to the ischial tuberosity (m).
    pub thigh_proximal_circumference_m: Avail<f64>,
    /// Thigh circumference just proximal to the patella (m).
    pub thigh_distal_circumference_m: Avail<f64>,
    /// Height of the malleolus (ankle joint) above the ground (m); in the script, not the table.
    pub malleolus_height_m: Avail<f64>,
    /// Calcaneal tuberosity to the distal end of the hallux, measured on the AFO (m).
    pub foot_length_m: Avail<f64>,
    /// First to fifth metatarsal head, measured on the AFO (m).
    pub foot_width_m: Avail<f64>,
    /// Calcaneal tuberosity to the first metatarsal head ("rocker"), measured on the AFO (m).
    pub foot_rocker_m: Avail<f64>,
    /// Other records of the same measurements (rounded table values, a second source), kept for
    /// the record and shown; never used for parameters.
    #[serde(default)]
    pub other_records: Vec<OtherRecord>,
}

/// Another record of some measurements (e.g. Table B.3's rounding of the script's values).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OtherRecord {
    /// Where these values are printed.
    pub source: String,
    /// Why they are not the ones used.
    pub note: Option<String>,
    /// Height (m).
    pub height_m: Option<f64>,
    /// Body mass (kg).
    pub mass_kg: Option<f64>,
    /// Knee diameter (m).
    pub knee_diameter_m: Option<f64>,
    /// Ankle diameter (m).
    pub ankle_diameter_m: Option<f64>,
    /// Foot rocker (m).
    pub foot_rocker_m: Option<f64>,
    /// Foot length (m).
    pub foot_length_m: Option<f64>,
    /// Leg length (m).
    pub leg_length_m: Option<f64>,
    /// Thigh length (m).
    pub thigh_length_m: Option<f64>,
}

/// Measured spatiotemporal gait parameters of one condition (a gait report, or Table 4.1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasuredGait {
    /// Where the values come from (report, table).
    pub source: String,
    /// Walking speed (m/s).
    pub speed_mps: Option<Avail<Stat>>,
    /// Walking speed in statures per second (1/s).
    pub speed_statures_per_s: Option<Avail<Stat>>,
    /// Stride length (m).
    pub stride_length_m: Option<Avail<Stat>>,
    /// Stride width (m).
    pub stride_width_m: Option<Avail<Stat>>,
    /// Step length (m), when measured directly.
    pub step_length_m: Option<Avail<Stat>>,
    /// Cycle time, the report's "Actual" (s).
    pub cycle_time_s: Option<Avail<Stat>>,
    /// Cycle time, the report's "Computed" (s).
    pub cycle_time_computed_s: Option<Avail<Stat>>,
    /// Cycle time per side (s).
    pub cycle_time_per_side_s: Option<Sided<Avail<Stat>>>,
    /// Stance time per side (s).
    pub stance_time_s: Option<Sided<Avail<Stat>>>,
    /// Swing time per side (s).
    pub swing_time_s: Option<Sided<Avail<Stat>>>,
    /// Strides per minute per side (1/min).
    pub strides_per_min: Option<Sided<Avail<Stat>>>,
    /// Double limb support per cycle (s): the total of both double-support periods.
    pub double_support_s: Option<Avail<Stat>>,
    /// Remarks.
    #[serde(default)]
    pub notes: Vec<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SubjectFile {
    id: String,
    name: String,
    description: String,
    #[serde(default)]
    notes: Vec<String>,
    demographics: Demographics,
    anthropometry: Anthropometry,
    #[serde(default)]
    gait: BTreeMap<String, MeasuredGait>,
    #[serde(default)]
    overrides: ActuationOverrides,
}

/// A subject: who, body measurements, measured gait per condition, actuation overrides.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Subject {
    /// Short id (`subject2`).
    pub id: String,
    /// Display name.
    pub name: String,
    /// One paragraph: who, where the data come from.
    pub description: String,
    /// Remarks (choices made, caveats).
    pub notes: Vec<String>,
    /// Age and sex.
    pub demographics: Demographics,
    /// Body measurements.
    pub anthropometry: Anthropometry,
    /// Measured gait, keyed by condition name (`normal`, `afo_right`).
    pub gait: BTreeMap<String, MeasuredGait>,
    /// Overrides of `subjects/defaults.toml` for this subject.
    pub overrides: ActuationOverrides,
    /// The file it was read from (`subjects/NAME.toml` for builtins).
    pub file: String,
    /// Plausibility warnings (values valid but unusual); shown by `gait subject show`.
    pub warnings: Vec<String>,
    /// The built-in name it was loaded by (`subject2`), or `None` when read from a file.
    #[serde(skip)]
    pub builtin: Option<&'static str>,
    #[serde(skip)]
    pub(crate) ctx: SourceContext,
}

// ---------------------------------------------------------------------------------------------
// Winter's proportions and the estimates of missing values
// ---------------------------------------------------------------------------------------------

/// Segment lengths as fractions of height H, Winter (2009) Fig. 4.1 (after Drillis & Contini).
pub mod winter {
    /// Greater trochanter height / H.
    pub const HIP_HEIGHT: f64 = 0.530;
    /// Knee (femoral condyles) height / H.
    pub const KNEE_HEIGHT: f64 = 0.285;
    /// Ankle (malleolus) height / H.
    pub const ANKLE_HEIGHT: f64 = 0.039;
    /// Shoulder (glenohumeral) height / H.
    pub const SHOULDER_HEIGHT: f64 = 0.818;
    /// Foot length / H.
    pub const FOOT_LENGTH: f64 = 0.152;
    /// Foot width / H.
    pub const FOOT_WIDTH: f64 = 0.055;
    /// Thigh length (hip to knee) / H = 0.530 − 0.285.
    pub const THIGH_LENGTH: f64 = HIP_HEIGHT - KNEE_HEIGHT;
    /// Shank length (knee to ankle) / H = 0.285 − 0.039.
    pub const SHANK_LENGTH: f64 = KNEE_HEIGHT - ANKLE_HEIGHT;
    /// Leg length (hip to ankle) / H = 0.530 − 0.039; the reference for the measured leg length.
    pub const LEG_LENGTH: f64 = HIP_HEIGHT - ANKLE_HEIGHT;
}

/// Ratio foot rocker / foot length measured on the thesis's Subjects 1 and 2 (Table B.3:
/// 0.20/0.27 = 0.741, script 0.185/0.25 = 0.740); Winter gives no heel-to-ball proportion.
pub const ROCKER_PER_FOOT_LENGTH: f64 = 0.74;
/// Ankle diameter / H, mean of Subjects 1 and 2 (0.067/1.83, 0.07/1.78): 0.038.
pub const ANKLE_DIAMETER_PER_HEIGHT: f64 = 0.038;
/// Thigh proximal circumference / H, mean of Subjects 1 and 2 (0.63/1.83, 0.66/1.78): 0.357.
pub const THIGH_PROXIMAL_CIRCUMFERENCE_PER_HEIGHT: f64 = 0.357;
/// Thigh distal circumference / H, mean of Subjects 1 and 2 (0.43/1.83, 0.45/1.78): 0.244.
pub const THIGH_DISTAL_CIRCUMFERENCE_PER_HEIGHT: f64 = 0.244;

/// Tolerance of a measured segment length relative to Winter's proportion of height: a value
/// outside `LENGTH_ERROR_BAND` × (Winter's fraction × H) is rejected as a unit error or typo.
///
/// Between adults, segment-to-stature ratios vary by a few percent (one SD roughly 3–5 %), and
/// skin-landmark measurement adds centimetres; the thesis's own subjects deviate from Winter's
/// proportions by −10 % (Subject 1 leg length 0.81 m at 1.83 m: 0.90 × 0.491 H) to +38 %
/// (Subject 2 thigh length 0.60 m at 1.78 m: 1.38 × 0.245 H). The error band −40 %..+50 % admits
/// them with margin while catching centimetres-for-metres and swapped fields.
pub const LENGTH_ERROR_BAND: (f64, f64) = (0.6, 1.5);
/// Values outside ±15 % (about 3 SD of real variation) of Winter's proportion are accepted with
/// a warning.
pub const LENGTH_WARNING_BAND: (f64, f64) = (0.85, 1.15);

/// A value used to build the model, with whether it was measured or estimated and how.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Quantity {
    /// The value (SI).
    pub value: f64,
    /// True when estimated (not measured).
    pub estimated: bool,
    /// Where it comes from: the file field, or the estimating formula.
    pub source: String,
}

impl Quantity {
    fn measured(value: f64, field: &str) -> Self {
        Self {
            value,
            estimated: false,
            source: format!("measured ({field})"),
        }
    }

    fn estimated(value: f64, formula: impl Into<String>) -> Self {
        Self {
            value,
            estimated: true,
            source: format!("estimated: {}", formula.into()),
        }
    }
}

/// Every anthropometric value the parameter script needs, measured or estimated.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResolvedAnthropometry {
    /// Height (m).
    pub height_m: Quantity,
    /// Body mass (kg).
    pub mass_kg: Quantity,
    /// Orthosis mass (kg).
    pub orthosis_mass_kg: Quantity,
    /// ASIS to lateral malleolus (m).
    pub leg_length_m: Quantity,
    /// Greater trochanter to lateral femoral epicondyle (m).
    pub thigh_length_m: Quantity,
    /// Ankle diameter (m).
    pub ankle_diameter_m: Quantity,
    /// Thigh proximal circumference (m).
    pub thigh_proximal_circumference_m: Quantity,
    /// Thigh distal circumference (m).
    pub thigh_distal_circumference_m: Quantity,
    /// Malleolus height (m).
    pub malleolus_height_m: Quantity,
    /// Foot length (m).
    pub foot_length_m: Quantity,
    /// Foot width (m).
    pub foot_width_m: Quantity,
    /// Foot rocker, heel to ball (m).
    pub foot_rocker_m: Quantity,
}

impl ResolvedAnthropometry {
    /// (name, quantity, unit) in display order.
    pub fn entries(&self) -> Vec<(&'static str, &Quantity, &'static str)> {
        vec![
            ("height_m", &self.height_m, "m"),
            ("mass_kg", &self.mass_kg, "kg"),
            ("orthosis_mass_kg", &self.orthosis_mass_kg, "kg"),
            ("leg_length_m", &self.leg_length_m, "m"),
            ("thigh_length_m", &self.thigh_length_m, "m"),
            ("ankle_diameter_m", &self.ankle_diameter_m, "m"),
            (
                "thigh_proximal_circumference_m",
                &self.thigh_proximal_circumference_m,
                "m",
            ),
            (
                "thigh_distal_circumference_m",
                &self.thigh_distal_circumference_m,
                "m",
            ),
            ("malleolus_height_m", &self.malleolus_height_m, "m"),
            ("foot_length_m", &self.foot_length_m, "m"),
            ("foot_width_m", &self.foot_width_m, "m"),
            ("foot_rocker_m", &self.foot_rocker_m, "m"),
        ]
    }
}

// ---------------------------------------------------------------------------------------------
// Parsing and validation
// ---------------------------------------------------------------------------------------------

/// Parse and validate a subject file's text. `file` names it in errors.
pub(crate) fn parse_subject(file: &str, text: &str) -> Result<Subject, InputError> {
    parse_subject_once(file, text, true)
}

/// [`parse_subject`]; with `retry`, an integer too long for TOML makes the text be read again
/// to name its field's range ([`name_the_fields_range`], whose readings do not retry).
fn parse_subject_once(file: &str, text: &str, retry: bool) -> Result<Subject, InputError> {
    let ctx = SourceContext::new(file, text);
    if super::tomlpath::is_effectively_empty(text) {
        return Err(InputError::new(file, InputErrorKind::Empty));
    }
    let raw: SubjectFile = toml::from_str(text).map_err(|e| {
        let error = name_the_fields_range(text, ctx.toml_error(&e), retry, |retried| {
            parse_subject_once(file, retried, false)
        });
        match (
            error.kind,
            error.field.as_deref().and_then(missing_field_hint),
        ) {
            (InputErrorKind::MissingField, Some(hint)) => error.allowed(hint),
            // The whole numbers' own ranges (`validate`), where the integer type's range was
            // named (`tomlpath`'s "(a whole number)"; a re-read too-long number already names
            // its field's own range).
            (InputErrorKind::OutOfRange, _)
                if error
                    .allowed
                    .as_deref()
                    .is_some_and(|a| a.ends_with("(a whole number)")) =>
            {
                match error.field.as_deref() {
                    Some("demographics.age_years") => error.allowed(AGE_ALLOWED),
                    Some(f) if f.starts_with("gait.") && f.ends_with(".n") => {
                        error.allowed(N_ALLOWED)
                    }
                    // A statistic's table named whole (two of its keys hold the value): its
                    // sample count is the only whole number under `gait`.
                    Some(f) if f.starts_with("gait.") => {
                        let count = format!("{f}.n");
                        error.field(count).allowed(N_ALLOWED)
                    }
                    _ => error,
                }
            }
            _ => error,
        }
    })?;
    let mut subject = Subject {
        id: raw.id,
        name: raw.name,
        description: raw.description,
        notes: raw.notes,
        demographics: raw.demographics,
        anthropometry: raw.anthropometry,
        gait: raw.gait,
        overrides: raw.overrides,
        file: file.to_string(),
        warnings: Vec::new(),
        builtin: None,
        ctx,
    };
    subject.warnings = validate(&subject)?;
    Ok(subject)
}

/// Allowed standing height (m) and body mass (kg) of a subject.
const HEIGHT_RANGE_M: (f64, f64) = (1.0, 2.3);
const MASS_RANGE_KG: (f64, f64) = (20.0, 250.0);

/// The oldest age allowed (years), and the allowed range as the errors name it.
const AGE_MAX_YEARS: u32 = 120;
const AGE_ALLOWED: &str = "0..=120 years";

/// The allowed values of a statistic's sample count `n`.
const N_ALLOWED: &str =
    "1..=4294967295 (a sample count; write \"n/a\" when the report says NO_DATA)";

/// What a missing measurement may be written as: height and mass are required numbers; the
/// other measurements and the demographics may be `"n/a"` (then estimated, or not used).
fn missing_field_hint(field: &str) -> Option<String> {
    match field {
        "anthropometry.height_m" => Some(format_range(HEIGHT_RANGE_M.0, HEIGHT_RANGE_M.1, "m")),
        "anthropometry.mass_kg" => Some(format_range(MASS_RANGE_KG.0, MASS_RANGE_KG.1, "kg")),
        f if f.starts_with("anthropometry.") => Some(
            "a value, or \"n/a\" when it was not measured (then estimated: `gait subject show` \
             says how)"
                .into(),
        ),
        f if f.starts_with("demographics.") => {
            Some("a value, or \"n/a\" when it was not recorded".into())
        }
        _ => None,
    }
}

fn validate(s: &Subject) -> Result<Vec<String>, InputError> {
    let ctx = &s.ctx;
    let mut warnings = Vec::new();
    if s.id.trim().is_empty()
        || !s
            .id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        return Err(ctx
            .error(InputErrorKind::OutOfRange, "id")
            .value(format!("\"{}\"", s.id))
            .allowed("letters, digits, '_' and '-', not empty"));
    }
    if let Avail::Value(age) = s.demographics.age_years
        && age > AGE_MAX_YEARS
    {
        return Err(ctx
            .error(InputErrorKind::OutOfRange, "demographics.age_years")
            .value(age)
            .allowed(AGE_ALLOWED));
    }

    let a = &s.anthropometry;
    let ((h_lo, h_hi), (m_lo, m_hi)) = (HEIGHT_RANGE_M, MASS_RANGE_KG);
    check_range(ctx, "anthropometry.height_m", a.height_m, h_lo, h_hi, "m")?;
    check_range(ctx, "anthropometry.mass_kg", a.mass_kg, m_lo, m_hi, "kg")?;
    let h = a.height_m;
    let opt = |field: &str, v: Avail<f64>, lo: f64, hi: f64, unit: &str| match v {
        Avail::Value(x) => check_range(ctx, &format!("anthropometry.{field}"), x, lo, hi, unit),
        Avail::NotAvailable => Ok(()),
    };
    opt("orthosis_mass_kg", a.orthosis_mass_kg, 0.0, 5.0, "kg")?;
    opt("inter_asis_m", a.inter_asis_m, 0.15, 0.45, "m")?;
    opt("knee_diameter_m", a.knee_diameter_m, 0.05, 0.20, "m")?;
    opt("ankle_diameter_m", a.ankle_diameter_m, 0.03, 0.15, "m")?;
    opt(
        "thigh_proximal_circumference_m",
        a.thigh_proximal_circumference_m,
        0.25,
        1.2,
        "m",
    )?;
    opt(
        "thigh_distal_circumference_m",
        a.thigh_distal_circumference_m,
        0.2,
        1.0,
        "m",
    )?;

    // Lengths relative to Winter's proportions of height.
    let proportional = [
        (
            "leg_length_m",
            a.leg_length_m,
            winter::LEG_LENGTH,
            "hip to ankle 0.491",
        ),
        (
            "thigh_length_m",
            a.thigh_length_m,
            winter::THIGH_LENGTH,
            "thigh 0.245",
        ),
        (
            "malleolus_height_m",
            a.malleolus_height_m,
            winter::ANKLE_HEIGHT,
            "ankle height 0.039",
        ),
        (
            "foot_length_m",
            a.foot_length_m,
            winter::FOOT_LENGTH,
            "foot length 0.152",
        ),
        (
            "foot_width_m",
            a.foot_width_m,
            winter::FOOT_WIDTH,
            "foot width 0.055",
        ),
    ];
    for (field, v, fraction, what) in proportional {
        if let Avail::Value(x) = v {
            check_proportion(
                ctx,
                &format!("anthropometry.{field}"),
                x,
                fraction * h,
                what,
                h,
                &mut warnings,
            )?;
        }
    }
    if let (Avail::Value(leg), Avail::Value(thigh)) = (a.leg_length_m, a.thigh_length_m) {
        let shank = leg - thigh;
        let expected = winter::SHANK_LENGTH * h;
        let (lo, hi) = LENGTH_ERROR_BAND;
        if shank < lo * expected || shank > hi * expected {
            return Err(ctx
                .error(InputErrorKind::Inconsistent, "anthropometry.thigh_length_m")
                .value(thigh)
                .allowed(format_range(leg - hi * expected, leg - lo * expected, "m"))
                .detail(format!(
                    "the shank length leg_length_m − thigh_length_m = {shank:.3} m must be within \
                     {lo}..{hi} × Winter's 0.246 × height = {expected:.3} m"
                )));
        }
        let (wlo, whi) = LENGTH_WARNING_BAND;
        if shank < wlo * expected || shank > whi * expected {
            warnings.push(format!(
                "shank length (leg − thigh) {shank:.3} m is {:.2} × Winter's 0.246 × height",
                shank / expected
            ));
        }
    }
    if let (Avail::Value(rocker), Avail::Value(foot)) = (a.foot_rocker_m, a.foot_length_m)
        && (rocker >= foot || rocker < 0.5 * foot)
    {
        return Err(ctx
            .error(InputErrorKind::Inconsistent, "anthropometry.foot_rocker_m")
            .value(rocker)
            .allowed(format!("{:.3}..<{foot} m", 0.5 * foot))
            .detail(
                "the rocker (heel to ball) must be shorter than the foot and at least half of it",
            ));
    }
    if let Avail::Value(rocker) = a.foot_rocker_m {
        check_range(
            ctx,
            "anthropometry.foot_rocker_m",
            rocker,
            0.05 * h,
            0.2 * h,
            "m",
        )?;
    }
    if let (Avail::Value(w), Avail::Value(l)) = (a.foot_width_m, a.foot_length_m)
        && w >= l
    {
        return Err(ctx
            .error(InputErrorKind::Inconsistent, "anthropometry.foot_width_m")
            .value(w)
            .detail(format!(
                "the foot width must be less than the foot length {l} m"
            )));
    }
    if let (Avail::Value(p), Avail::Value(d)) = (
        a.thigh_proximal_circumference_m,
        a.thigh_distal_circumference_m,
    ) && d > p
    {
        warnings.push(format!(
            "thigh distal circumference {d} m exceeds the proximal one {p} m"
        ));
    }
    for (i, r) in a.other_records.iter().enumerate() {
        let p = format!("anthropometry.other_records[{i}]");
        if let Some(v) = r.height_m {
            check_range(ctx, &format!("{p}.height_m"), v, 1.0, 2.3, "m")?;
        }
        if let Some(v) = r.mass_kg {
            check_range(ctx, &format!("{p}.mass_kg"), v, 20.0, 250.0, "kg")?;
        }
        for (name, v) in [
            ("knee_diameter_m", r.knee_diameter_m),
            ("ankle_diameter_m", r.ankle_diameter_m),
            ("foot_rocker_m", r.foot_rocker_m),
            ("foot_length_m", r.foot_length_m),
            ("leg_length_m", r.leg_length_m),
            ("thigh_length_m", r.thigh_length_m),
        ] {
            if let Some(v) = v {
                check_range(ctx, &format!("{p}.{name}"), v, 0.0, 2.3, "m")?;
            }
        }
    }

    for (cond, g) in &s.gait {
        if cond.is_empty()
            || !cond
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
        {
            return Err(ctx
                .error(InputErrorKind::OutOfRange, &format!("gait.{cond}"))
                .allowed("a condition name of lower-case letters, digits and '_'"));
        }
        validate_gait(ctx, &format!("gait.{cond}"), g)?;
        validate_gait_consistency(ctx, &format!("gait.{cond}"), g, s.anthropometry.height_m)?;
    }
    if !s.gait.contains_key("normal") {
        // Every condition falls back on the normal gait for its targets and comparisons; a
        // record under another name may be a misspelt `normal`.
        let others: Vec<String> = s.gait.keys().map(|k| format!("[gait.{k}]")).collect();
        warnings.push(format!(
            "no [gait.normal]{}: a condition without its own record has no measured gait to \
             compare with, and `gait simulate` then needs a step length or a speed (or both) \
             from a configuration's [targets]",
            if others.is_empty() {
                String::new()
            } else {
                format!(" (the file has {})", others.join(", "))
            }
        ));
    }
    super::actuation::validate_overrides(ctx, "overrides", &s.overrides)?;
    Ok(warnings)
}

fn check_proportion(
    ctx: &SourceContext,
    field: &str,
    value: f64,
    expected: f64,
    what: &str,
    height: f64,
    warnings: &mut Vec<String>,
) -> Result<(), InputError> {
    let (lo, hi) = LENGTH_ERROR_BAND;
    check_range(ctx, field, value, lo * expected, hi * expected, "m").map_err(|e| {
        e.detail(format!(
            "{lo}..{hi} × Winter's {what} × height {height} m (a value outside is taken for a unit error or a typo)"
        ))
    })?;
    let (wlo, whi) = LENGTH_WARNING_BAND;
    if value < wlo * expected || value > whi * expected {
        warnings.push(format!(
            "{field} = {value} m is {:.2} × Winter's {what} × height ({expected:.3} m): unusual, \
             accepted",
            value / expected
        ));
    }
    Ok(())
}

/// The field a statistic's mean is read from: `FIELD.mean` when the file writes it as a
/// table (`{ mean = …, sd = … }`), else `FIELD` (a bare number).
fn mean_field(ctx: &SourceContext, field: &str) -> String {
    let in_table = super::tomlpath::line_of_path(&ctx.text, &format!("{field}.mean")).is_some();
    if in_table {
        format!("{field}.mean")
    } else {
        field.to_string()
    }
}

fn validate_stat(
    ctx: &SourceContext,
    field: &str,
    v: &Option<Avail<Stat>>,
    lo: f64,
    hi: f64,
    unit: &str,
) -> Result<(), InputError> {
    if let Some(Avail::Value(s)) = v {
        check_range(ctx, &mean_field(ctx, field), s.mean, lo, hi, unit)?;
        if let Some(sd) = s.sd {
            check_range(ctx, &format!("{field}.sd"), sd, 0.0, hi, unit)?;
        }
        if let Some(n) = s.n
            && n == 0
        {
            return Err(ctx
                .error(InputErrorKind::OutOfRange, &format!("{field}.n"))
                .value(n)
                .allowed(N_ALLOWED));
        }
    }
    Ok(())
}

fn validate_gait(ctx: &SourceContext, p: &str, g: &MeasuredGait) -> Result<(), InputError> {
    let f = |name: &str| format!("{p}.{name}");
    validate_stat(ctx, &f("speed_mps"), &g.speed_mps, 0.1, 3.0, "m/s")?;
    validate_stat(
        ctx,
        &f("speed_statures_per_s"),
        &g.speed_statures_per_s,
        0.05,
        2.0,
        "1/s",
    )?;
    validate_stat(
        ctx,
        &f("stride_length_m"),
        &g.stride_length_m,
        0.1,
        3.0,
        "m",
    )?;
    validate_stat(ctx, &f("stride_width_m"), &g.stride_width_m, 0.0, 0.6, "m")?;
    validate_stat(ctx, &f("step_length_m"), &g.step_length_m, 0.05, 1.5, "m")?;
    validate_stat(ctx, &f("cycle_time_s"), &g.cycle_time_s, 0.3, 5.0, "s")?;
    validate_stat(
        ctx,
        &f("cycle_time_computed_s"),
        &g.cycle_time_computed_s,
        0.3,
        5.0,
        "s",
    )?;
    validate_stat(
        ctx,
        &f("double_support_s"),
        &g.double_support_s,
        0.0,
        3.0,
        "s",
    )?;
    for (name, sided, lo, hi, unit) in [
        (
            "cycle_time_per_side_s",
            &g.cycle_time_per_side_s,
            0.3,
            5.0,
            "s",
        ),
        ("stance_time_s", &g.stance_time_s, 0.1, 4.0, "s"),
        ("swing_time_s", &g.swing_time_s, 0.1, 3.0, "s"),
        ("strides_per_min", &g.strides_per_min, 10.0, 120.0, "1/min"),
    ] {
        if let Some(sd) = sided {
            validate_stat(
                ctx,
                &format!("{}.left", f(name)),
                &Some(sd.left),
                lo,
                hi,
                unit,
            )?;
            validate_stat(
                ctx,
                &format!("{}.right", f(name)),
                &Some(sd.right),
                lo,
                hi,
                unit,
            )?;
        }
    }
    validate_gait_phases(ctx, p, g)
}

/// A side's stance and swing times, and the double support, each shorter than that side's
/// cycle (`cycle_time_per_side_s`, else `cycle_time_s`): each is a part of the cycle.
fn validate_gait_phases(ctx: &SourceContext, p: &str, g: &MeasuredGait) -> Result<(), InputError> {
    let cycle = mean(&g.cycle_time_s);
    for side in [Side::Left, Side::Right] {
        let side_name = side.name();
        let Some(side_cycle) = side_mean(&g.cycle_time_per_side_s, side).or(cycle) else {
            continue;
        };
        for (name, part) in [
            ("stance_time_s", &g.stance_time_s),
            ("swing_time_s", &g.swing_time_s),
        ] {
            if let Some(time) = side_mean(part, side)
                && time >= side_cycle
            {
                let field = mean_field(ctx, &format!("{p}.{name}.{side_name}"));
                return Err(ctx
                    .error(InputErrorKind::Inconsistent, &field)
                    .value(time)
                    .detail(format!(
                        "must be shorter than the {side_name} cycle time {side_cycle} s (a part of the cycle)"
                    )));
            }
        }
    }
    // The cycle as measured, else the shorter of the two sides' cycles.
    let cycle = cycle.or_else(|| {
        let left = side_mean(&g.cycle_time_per_side_s, Side::Left)?;
        let right = side_mean(&g.cycle_time_per_side_s, Side::Right)?;
        Some(left.min(right))
    });
    if let (Some(double), Some(cycle)) = (mean(&g.double_support_s), cycle)
        && double >= cycle
    {
        return Err(ctx
            .error(
                InputErrorKind::Inconsistent,
                &format!("{p}.double_support_s"),
            )
            .value(double)
            .detail(format!(
                "must be shorter than the cycle time {cycle} s (a part of the cycle)"
            )));
    }
    Ok(())
}

/// How far (relative) two measures of one quantity in a gait record may differ: the report's
/// means come from different strides and sides (the thesis's records agree within 1–3 %:
/// Subject 2's cycle 1.14 s against stride / speed 1.136 s and 60 / strides per minute
/// 1.13–1.15 s), and a speed may come from a separate timed walk; 25 % still catches a
/// mistyped value (0.3 for 1.3 s, a step entered as the stride), not a measurement's spread.
pub const GAIT_CONSISTENCY_TOLERANCE: f64 = 0.25;

/// One measure of a gait record's cycle time.
struct CycleEstimate {
    /// The field(s) it comes from, as the error names them.
    field: String,
    /// The field whose line the error points at.
    line_field: String,
    /// The value(s) as written, with units.
    value: String,
    /// The cycle time it gives (s).
    cycle_s: f64,
}

/// The record's timing and speed agree with each other within
/// [`GAIT_CONSISTENCY_TOLERANCE`]:
/// - twice `step_length_m` against `stride_length_m`, when both are given;
/// - the cycle times given by `cycle_time_s`, `cycle_time_computed_s`, each side's
///   `cycle_time_per_side_s`, 60 / each side's `strides_per_min` and stride / speed (stride
///   L m, or twice the step, and speed v m/s: L / v s): with two of them, the two; with
///   three or more, each against the median of the others, the one farthest from its
///   others' median named (the mistyped one, when one is);
/// - `speed_statures_per_s` · height against `speed_mps`.
///
/// A relative difference |a / b − 1| above the tolerance is an error.
fn validate_gait_consistency(
    ctx: &SourceContext,
    p: &str,
    g: &MeasuredGait,
    height_m: f64,
) -> Result<(), InputError> {
    let tolerance = GAIT_CONSISTENCY_TOLERANCE;
    let tolerance_pct = 100.0 * tolerance;
    let apart = |a: f64, b: f64| (a / b - 1.0).abs();
    let field = |name: &str| mean_field(ctx, &format!("{p}.{name}"));
    let inconsistent = |e: &CycleEstimate, detail: String| {
        ctx.error(InputErrorKind::Inconsistent, &e.field)
            .line(super::tomlpath::line_of_path(&ctx.text, &e.line_field))
            .value(e.value.clone())
            .detail(detail)
    };
    let (step, stride) = (mean(&g.step_length_m), mean(&g.stride_length_m));
    if let (Some(step), Some(stride)) = (step, stride)
        && apart(2.0 * step, stride) > tolerance
    {
        return Err(ctx
            .error(InputErrorKind::Inconsistent, &field("step_length_m"))
            .value(format!("{step} m"))
            .detail(format!(
                "a stride is two steps, and twice it is {:.3} m against {} = {stride} m, {:.0} % \
                 apart (at most {tolerance_pct:.0} %); one of the two is mistyped",
                2.0 * step,
                field("stride_length_m"),
                100.0 * apart(2.0 * step, stride)
            )));
    }
    let mut cycles: Vec<CycleEstimate> = Vec::new();
    let mut add = |name: String, value: Option<f64>, unit: &str, cycle: fn(f64) -> f64| {
        if let Some(v) = value {
            let field = field(&name);
            cycles.push(CycleEstimate {
                line_field: field.clone(),
                field,
                value: format!("{v} {unit}"),
                cycle_s: cycle(v),
            });
        }
    };
    add("cycle_time_s".into(), mean(&g.cycle_time_s), "s", |t| t);
    add(
        "cycle_time_computed_s".into(),
        mean(&g.cycle_time_computed_s),
        "s",
        |t| t,
    );
    for side in Side::BOTH {
        let suffix = side.name();
        let per_side = side_mean(&g.cycle_time_per_side_s, side);
        add(
            format!("cycle_time_per_side_s.{suffix}"),
            per_side,
            "s",
            |t| t,
        );
        let rate = side_mean(&g.strides_per_min, side);
        add(format!("strides_per_min.{suffix}"), rate, "1/min", |r| {
            60.0 / r
        });
    }
    let length = match (stride, step) {
        (Some(stride), _) => Some((field("stride_length_m"), stride, stride)),
        (None, Some(step)) => Some((field("step_length_m"), step, 2.0 * step)),
        (None, None) => None,
    };
    if let (Some((length_field, written, stride)), Some(speed)) = (length, mean(&g.speed_mps)) {
        let speed_field = field("speed_mps");
        cycles.push(CycleEstimate {
            field: format!("{length_field} / {speed_field}"),
            line_field: speed_field,
            value: format!("{written} m / {speed} m/s"),
            cycle_s: stride / speed,
        });
    }
    match &cycles[..] {
        [a, b] => {
            let deviation = apart(a.cycle_s.max(b.cycle_s), a.cycle_s.min(b.cycle_s));
            if deviation > tolerance {
                return Err(inconsistent(
                    a,
                    format!(
                        "it gives a cycle time of {:.3} s and {} = {} gives one of {:.3} s, \
                         {:.0} % apart (at most {tolerance_pct:.0} %); one of the two is mistyped",
                        a.cycle_s,
                        b.field,
                        b.value,
                        b.cycle_s,
                        100.0 * deviation
                    ),
                ));
            }
        }
        estimates if estimates.len() >= 3 => {
            // Each estimate against the median of the others.
            let others_median = |i: usize| {
                let mut others: Vec<f64> = estimates
                    .iter()
                    .enumerate()
                    .filter(|&(k, _)| k != i)
                    .map(|(_, e)| e.cycle_s)
                    .collect();
                others.sort_by(f64::total_cmp);
                let n = others.len();
                0.5 * (others[(n - 1) / 2] + others[n / 2])
            };
            let deviations: Vec<(f64, f64)> = (0..estimates.len())
                .map(|i| {
                    let median = others_median(i);
                    (apart(estimates[i].cycle_s, median), median)
                })
                .collect();
            let (worst, &(deviation, median)) = deviations
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.0.total_cmp(&b.1.0))
                .expect("three or more");
            if deviation > tolerance {
                let e = &estimates[worst];
                return Err(inconsistent(
                    e,
                    format!(
                        "it gives a cycle time of {:.3} s, {:.0} % from the median of the \
                         record's other timings, {median:.3} s (at most {tolerance_pct:.0} %)",
                        e.cycle_s,
                        100.0 * deviation
                    ),
                ));
            }
        }
        _ => {}
    }
    if let (Some(statures), Some(speed)) = (mean(&g.speed_statures_per_s), mean(&g.speed_mps))
        && apart(statures * height_m, speed) > tolerance
    {
        return Err(ctx
            .error(InputErrorKind::Inconsistent, &field("speed_statures_per_s"))
            .value(format!("{statures} 1/s"))
            .detail(format!(
                "times the height {height_m} m it is {:.3} m/s, while {} is {speed} m/s (at \
                 most {tolerance_pct:.0} % apart)",
                statures * height_m,
                field("speed_mps")
            )));
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Accessors
// ---------------------------------------------------------------------------------------------

fn mean(v: &Option<Avail<Stat>>) -> Option<f64> {
    v.as_ref().and_then(|a| a.value()).map(|s| s.mean)
}

fn side_mean(v: &Option<Sided<Avail<Stat>>>, side: Side) -> Option<f64> {
    v.as_ref().and_then(|s| s.get(side).value()).map(|s| s.mean)
}

impl Subject {
    /// The measured gait of a condition (`normal`, `afo_right`), if any.
    pub fn measured_gait(&self, condition: &str) -> Option<&MeasuredGait> {
        self.gait.get(condition)
    }

    /// Walking speed (m/s).
    pub fn walking_speed_mps(&self, condition: &str) -> Option<f64> {
        mean(&self.measured_gait(condition)?.speed_mps)
    }

    /// Stride length (m): measured, or twice the measured step length.
    pub fn stride_length_m(&self, condition: &str) -> Option<f64> {
        let g = self.measured_gait(condition)?;
        mean(&g.stride_length_m).or_else(|| mean(&g.step_length_m).map(|s| 2.0 * s))
    }

    /// Step length (m): measured (Subject 4: Table 4.1), or half the measured stride.
    pub fn step_length_m(&self, condition: &str) -> Option<f64> {
        self.step_length_source(condition).map(|(_, step)| step)
    }

    /// The field of the `[gait.CONDITION]` record [`step_length_m`](Self::step_length_m)
    /// comes from (`step_length_m` or `stride_length_m`), if either has a value.
    pub fn step_length_field(&self, condition: &str) -> Option<&'static str> {
        self.step_length_source(condition).map(|(field, _)| field)
    }

    /// The step length (m) and the record's field it comes from: the measured step, else
    /// half the measured stride.
    fn step_length_source(&self, condition: &str) -> Option<(&'static str, f64)> {
        let g = self.measured_gait(condition)?;
        mean(&g.step_length_m)
            .map(|step| ("step_length_m", step))
            .or_else(|| mean(&g.stride_length_m).map(|stride| ("stride_length_m", stride / 2.0)))
    }

    /// Cycle time (s): the report's actual cycle time, else its computed one, else stride length
    /// over speed (Subject 4: 2 · 0.7345 / 1.3854 = 1.060 s).
    pub fn cycle_time_s(&self, condition: &str) -> Option<f64> {
        let g = self.measured_gait(condition)?;
        mean(&g.cycle_time_s)
            .or_else(|| mean(&g.cycle_time_computed_s))
            .or_else(|| Some(self.stride_length_m(condition)? / self.walking_speed_mps(condition)?))
    }

    fn side_cycle_time_s(&self, condition: &str, side: Side) -> Option<f64> {
        let g = self.measured_gait(condition)?;
        side_mean(&g.cycle_time_per_side_s, side).or_else(|| self.cycle_time_s(condition))
    }

    /// Stance as % of that side's cycle time, where stance time was measured.
    pub fn stance_pct(&self, condition: &str, side: Side) -> Option<f64> {
        let g = self.measured_gait(condition)?;
        Some(100.0 * side_mean(&g.stance_time_s, side)? / self.side_cycle_time_s(condition, side)?)
    }

    /// Swing as % of that side's cycle time, where swing time was measured.
    pub fn swing_pct(&self, condition: &str, side: Side) -> Option<f64> {
        let g = self.measured_gait(condition)?;
        Some(100.0 * side_mean(&g.swing_time_s, side)? / self.side_cycle_time_s(condition, side)?)
    }

    /// Total double support as % of the cycle, where double support was measured.
    pub fn double_support_pct(&self, condition: &str) -> Option<f64> {
        let g = self.measured_gait(condition)?;
        Some(100.0 * mean(&g.double_support_s)? / self.cycle_time_s(condition)?)
    }

    /// Total double support (% of the cycle) implied by the stance times when it was not
    /// measured directly: (stance_left + stance_right − cycle) / cycle · 100.
    pub fn double_support_pct_from_stance(&self, condition: &str) -> Option<f64> {
        let g = self.measured_gait(condition)?;
        let cycle = self.cycle_time_s(condition)?;
        let l = side_mean(&g.stance_time_s, Side::Left)?;
        let r = side_mean(&g.stance_time_s, Side::Right)?;
        Some(100.0 * (l + r - cycle) / cycle)
    }

    /// Every anthropometric value the model needs: measured where the file gives it, estimated
    /// (from Winter's proportions of height, or the stated rule) where it says `"n/a"`.
    pub fn resolved_anthropometry(&self) -> ResolvedAnthropometry {
        let a = &self.anthropometry;
        let h = a.height_m;
        let pick = |v: Avail<f64>, field: &str, estimate: Quantity| match v {
            Avail::Value(x) => Quantity::measured(x, &format!("anthropometry.{field}")),
            Avail::NotAvailable => estimate,
        };
        let leg = pick(
            a.leg_length_m,
            "leg_length_m",
            Quantity::estimated(
                winter::LEG_LENGTH * h,
                format!("(0.530 − 0.039) × height = 0.491 × {h} m (Winter 2009, Fig. 4.1)"),
            ),
        );
        let thigh_estimate = if leg.estimated {
            Quantity::estimated(
                winter::THIGH_LENGTH * h,
                format!("(0.530 − 0.285) × height = 0.245 × {h} m (Winter 2009, Fig. 4.1)"),
            )
        } else {
            Quantity::estimated(
                leg.value * winter::THIGH_LENGTH / winter::LEG_LENGTH,
                format!(
                    "measured leg length {} m × 0.245/0.491 (Winter 2009, Fig. 4.1: thigh share of \
                     hip-to-ankle length)",
                    leg.value
                ),
            )
        };
        let thigh = pick(a.thigh_length_m, "thigh_length_m", thigh_estimate);
        let foot_length = pick(
            a.foot_length_m,
            "foot_length_m",
            Quantity::estimated(
                winter::FOOT_LENGTH * h,
                format!("0.152 × height {h} m (Winter 2009, Fig. 4.1)"),
            ),
        );
        let rocker = pick(
            a.foot_rocker_m,
            "foot_rocker_m",
            Quantity::estimated(
                ROCKER_PER_FOOT_LENGTH * foot_length.value,
                format!(
                    "0.74 × foot length {:.4} m (rocker/foot length of thesis Subjects 1, 2)",
                    foot_length.value
                ),
            ),
        );
        let orthosis = pick(
            a.orthosis_mass_kg,
            "orthosis_mass_kg",
            match super::load_defaults() {
                Ok(d) => Quantity::estimated(
                    d.file.orthosis.default_mass_kg,
                    format!("defaults.toml [orthosis]: {}", d.file.orthosis.source),
                ),
                Err(_) => Quantity::estimated(1.0, "1 kg (Subject 2's script value)"),
            },
        );
        ResolvedAnthropometry {
            height_m: Quantity::measured(h, "anthropometry.height_m"),
            mass_kg: Quantity::measured(a.mass_kg, "anthropometry.mass_kg"),
            orthosis_mass_kg: orthosis,
            leg_length_m: leg,
            thigh_length_m: thigh,
            ankle_diameter_m: pick(
                a.ankle_diameter_m,
                "ankle_diameter_m",
                Quantity::estimated(
                    ANKLE_DIAMETER_PER_HEIGHT * h,
                    format!("0.038 × height {h} m (mean ratio of thesis Subjects 1, 2)"),
                ),
            ),
            thigh_proximal_circumference_m: pick(
                a.thigh_proximal_circumference_m,
                "thigh_proximal_circumference_m",
                Quantity::estimated(
                    THIGH_PROXIMAL_CIRCUMFERENCE_PER_HEIGHT * h,
                    format!("0.357 × height {h} m (mean ratio of thesis Subjects 1, 2)"),
                ),
            ),
            thigh_distal_circumference_m: pick(
                a.thigh_distal_circumference_m,
                "thigh_distal_circumference_m",
                Quantity::estimated(
                    THIGH_DISTAL_CIRCUMFERENCE_PER_HEIGHT * h,
                    format!("0.244 × height {h} m (mean ratio of thesis Subjects 1, 2)"),
                ),
            ),
            malleolus_height_m: pick(
                a.malleolus_height_m,
                "malleolus_height_m",
                Quantity::estimated(
                    winter::ANKLE_HEIGHT * h,
                    format!("0.039 × height {h} m (Winter 2009, Fig. 4.1)"),
                ),
            ),
            foot_width_m: pick(
                a.foot_width_m,
                "foot_width_m",
                Quantity::estimated(
                    winter::FOOT_WIDTH * h,
                    format!("0.055 × height {h} m (Winter 2009, Fig. 4.1)"),
                ),
            ),
            foot_length_m: foot_length,
            foot_rocker_m: rocker,
        }
    }
}
