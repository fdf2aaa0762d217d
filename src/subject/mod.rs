//! Subjects: anthropometry, derived model parameters, measured gait, conditions, defaults of the
//! passive and contact model, the clinical angle convention, and normative reference data.
//!
//! - Subject files (`subjects/subject1.toml`, `subject2.toml`, `subject4.toml`; builtins are
//!   embedded): [`load_subject`], [`builtin_subject`], [`Subject`], [`builtin_id_warning`], [`builtin_name_warning`].
//! - Model parameters exactly as the thesis's Appendix B script computes them
//!   ([`ScriptParameters`]) and the named `sagittal7` parameters ([`model_parameters`],
//!   [`ModelParameters`]).
//! - Conditions (`subjects/conditions/normal.toml`, `afo_right.toml`, or any file):
//!   [`load_condition`], [`Condition`].
//! - Defaults of passive joint actuation, locks, torque limits and contact
//!   (`subjects/defaults.toml`), overridable by subject and condition: [`load_defaults`],
//!   [`actuation()`], [`ActuationDefaults`], [`JointActuation`], [`ContactParameters`].
//! - Model ↔ clinical angles: [`convention`].
//! - Normative bands: [`normative`].
//! - What `gait subject show FILE` prints: [`show`].
//!
//! Every input problem is an [`InputError`] naming file, line, field, value and allowed range.

pub mod actuation;
pub mod anthropometry;
pub mod condition;
pub mod convention;
pub mod error;
pub mod names;
pub mod normative;
pub mod parameters;
mod show;
pub(crate) mod tomlpath;

use std::sync::OnceLock;

pub use actuation::{
    ActuationDefaults, ActuationOverrides, ContactParameters, ContactPointParameters, Defaults,
    JointActuation, JointLock, LimitSpring,
};
pub use anthropometry::{
    Anthropometry, Avail, Demographics, MeasuredGait, Quantity, ResolvedAnthropometry, Sex, Sided,
    Stat, Subject,
};
pub use condition::Condition;
pub use convention::{
    ClinicalOptions, JointKind, clinical_deg_to_model, clinical_range_to_model,
    model_to_clinical_deg,
};
pub use error::{InputError, InputErrorKind};
pub(crate) use error::{SourceContext, check_range};
pub use names::{Joint, Segment, SegmentKind, Side};
pub use normative::AngleSource;
pub use parameters::{
    InertiaConvention, ModelParameters, ParameterOptions, ParameterValue, ScriptParameters,
    model_parameters,
};
pub use show::show;

macro_rules! embedded {
    ($path:literal) => {
        include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/", $path))
    };
}

/// The builtin subjects: (name, repository path, text).
const BUILTIN_SUBJECTS: [(&str, &str, &str); 3] = [
    (
        "subject1",
        "subjects/subject1.toml",
        embedded!("subjects/subject1.toml"),
    ),
    (
        "subject2",
        "subjects/subject2.toml",
        embedded!("subjects/subject2.toml"),
    ),
    (
        "subject4",
        "subjects/subject4.toml",
        embedded!("subjects/subject4.toml"),
    ),
];

/// The builtin conditions: (name, repository path, text).
const BUILTIN_CONDITIONS: [(&str, &str, &str); 3] = [
    (
        "normal",
        "subjects/conditions/normal.toml",
        embedded!("subjects/conditions/normal.toml"),
    ),
    (
        "afo_right",
        "subjects/conditions/afo_right.toml",
        embedded!("subjects/conditions/afo_right.toml"),
    ),
    (
        "transtibial_right",
        "subjects/conditions/transtibial_right.toml",
        embedded!("subjects/conditions/transtibial_right.toml"),
    ),
];

const DEFAULTS_PATH: &str = "subjects/defaults.toml";
const DEFAULTS_TOML: &str = embedded!("subjects/defaults.toml");

/// Names of the builtin subjects.
pub fn builtin_subject_names() -> Vec<&'static str> {
    BUILTIN_SUBJECTS.iter().map(|(n, _, _)| *n).collect()
}

/// Names of the builtin conditions (`afo-right` is accepted for `afo_right`).
pub fn builtin_condition_names() -> Vec<&'static str> {
    BUILTIN_CONDITIONS.iter().map(|(n, _, _)| *n).collect()
}

/// The embedded text of a builtin subject file (for tests and `gait subject show`).
pub fn builtin_subject_text(name: &str) -> Option<&'static str> {
    BUILTIN_SUBJECTS
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|(_, _, t)| *t)
}

/// The builtin condition `name` (`afo-right` is accepted for `afo_right`): (name, repository
/// path, text).
fn builtin_condition_entry(name: &str) -> Option<(&'static str, &'static str, &'static str)> {
    let key = name.replace('-', "_");
    BUILTIN_CONDITIONS
        .iter()
        .find(|(n, _, _)| *n == key)
        .copied()
}

/// The embedded text of a builtin condition file (`afo-right` is accepted for `afo_right`).
pub fn builtin_condition_text(name: &str) -> Option<&'static str> {
    builtin_condition_entry(name).map(|(_, _, text)| text)
}

/// A builtin subject by name (`subject1`, `subject2`, `subject4`); needs no file system.
pub fn builtin_subject(name: &str) -> Result<Subject, InputError> {
    let Some(&(builtin, path, text)) = BUILTIN_SUBJECTS.iter().find(|(n, _, _)| *n == name) else {
        return Err(
            InputError::new("builtin subjects", InputErrorKind::UnknownName)
                .value(format!("\"{name}\""))
                .allowed(builtin_subject_names().join(", ")),
        );
    };
    let mut subject = anthropometry::parse_subject(path, text)?;
    subject.builtin = Some(builtin);
    Ok(subject)
}

/// Read a file as UTF-8 text, with clear errors for missing and binary files.
pub(crate) fn read_text(path: &str) -> Result<String, InputError> {
    let bytes = std::fs::read(path)
        .map_err(|e| InputError::new(path, InputErrorKind::Io).detail(e.to_string()))?;
    if bytes.contains(&0) {
        return Err(InputError::new(path, InputErrorKind::NotText));
    }
    String::from_utf8(bytes).map_err(|_| InputError::new(path, InputErrorKind::NotText))
}

/// Parse subject-file text; `file` names it in errors. Never panics.
pub fn parse_subject(file: &str, text: &str) -> Result<Subject, InputError> {
    anthropometry::parse_subject(file, text)
}

/// Parse condition-file text; `file` names it in errors. Never panics.
pub fn parse_condition(file: &str, text: &str) -> Result<Condition, InputError> {
    condition::parse_condition(file, text)
}

/// Load a subject: a builtin name (`subject1`, `subject2`, `subject4`) or a path to a TOML file.
pub fn load_subject(path_or_builtin: &str) -> Result<Subject, InputError> {
    if BUILTIN_SUBJECTS
        .iter()
        .any(|(n, _, _)| *n == path_or_builtin)
    {
        return builtin_subject(path_or_builtin);
    }
    let text = read_file_or_name(path_or_builtin, "subject", &builtin_subject_names())?;
    anthropometry::parse_subject(path_or_builtin, &text)
}

/// The warning for a subject read from a file under a built-in subject's id whose text is
/// not the built-in's (a copy of `subjects/subject2.toml` that was changed but kept
/// `id = "subject2"`): its run folders, summaries and study rows are labelled exactly like
/// the built-in's. `None` for a built-in, the built-in's own file read by its path, or an
/// id of its own.
pub fn builtin_id_warning(subject: &Subject) -> Option<String> {
    changed_copy_warning(
        &subject.file,
        &subject.ctx.text,
        subject.builtin.is_some(),
        builtin_subject_text(&subject.id)?,
        ("id", &subject.id, "the id of a built-in subject", "an id"),
    )
}

/// The warning for a condition read from a file under a built-in condition's name whose
/// text is not the built-in's (a changed copy of `transtibial_right.toml` that kept
/// `name = "transtibial_right"`), as [`builtin_id_warning`] for subjects.
pub fn builtin_name_warning(condition: &Condition) -> Option<String> {
    changed_copy_warning(
        &condition.file,
        &condition.ctx.text,
        condition.builtin.is_some(),
        builtin_condition_text(&condition.name)?,
        (
            "name",
            &condition.name,
            "the name of a built-in condition",
            "a name",
        ),
    )
}

/// The warning of [`builtin_id_warning`] and [`builtin_name_warning`]: a file (`file`, its
/// `text`) whose key (`key = "value"`, what that value is, what to give instead) is a
/// built-in's, with text other than the built-in's `builtin_text`; `None` for the built-in
/// itself (`is_builtin`) or its own file.
fn changed_copy_warning(
    file: &str,
    text: &str,
    is_builtin: bool,
    builtin_text: &str,
    (key, value, what, instead): (&str, &str, &str, &str),
) -> Option<String> {
    if is_builtin || text == builtin_text {
        return None;
    }
    Some(format!(
        "{file}: {key} = \"{value}\" is {what}, so this file's runs and study rows are \
         labelled like the built-in's; give the file {instead} of its own"
    ))
}

/// A builtin condition by name (`normal`, `afo_right`; `afo-right` is accepted).
pub fn builtin_condition(name: &str) -> Result<Condition, InputError> {
    let Some((builtin, path, text)) = builtin_condition_entry(name) else {
        return Err(
            InputError::new("builtin conditions", InputErrorKind::UnknownName)
                .value(format!("\"{name}\""))
                .allowed(builtin_condition_names().join(", ")),
        );
    };
    let mut condition = condition::parse_condition(path, text)?;
    condition.builtin = Some(builtin);
    Ok(condition)
}

/// Load a condition: a builtin name (`normal`, `afo_right`, `afo-right`) or a path to a file.
pub fn load_condition(name_or_path: &str) -> Result<Condition, InputError> {
    let key = name_or_path.replace('-', "_");
    if BUILTIN_CONDITIONS.iter().any(|(n, _, _)| *n == key) {
        return builtin_condition(name_or_path);
    }
    let text = read_file_or_name(name_or_path, "condition", &builtin_condition_names())?;
    condition::parse_condition(name_or_path, &text)
}

/// The text of a `kind` file (subject, condition) that is not one of the built-in `names`;
/// one that cannot be read may be a mistyped name, so the error says what is allowed.
fn read_file_or_name(path: &str, kind: &str, names: &[&str]) -> Result<String, InputError> {
    read_text(path).map_err(|error| match error.kind {
        InputErrorKind::Io => error.allowed(format!(
            "a {kind} file, or a built-in {kind}: {}",
            names.join(", ")
        )),
        _ => error,
    })
}

fn parse_defaults(file: &str, text: &str) -> Result<Defaults, InputError> {
    let ctx = SourceContext::new(file, text);
    let parsed: actuation::DefaultsFile = toml::from_str(text).map_err(|e| ctx.toml_error(&e))?;
    let defaults = Defaults { file: parsed, ctx };
    defaults.validate()?;
    Ok(defaults)
}

/// The embedded `subjects/defaults.toml`, parsed and validated (once).
pub fn load_defaults() -> Result<Defaults, InputError> {
    static CELL: OnceLock<Result<Defaults, InputError>> = OnceLock::new();
    CELL.get_or_init(|| parse_defaults(DEFAULTS_PATH, DEFAULTS_TOML))
        .clone()
}

impl Defaults {
    /// Resolve the defaults with the subject's and then the condition's overrides merged
    /// (later layers win, field by field), for the subject's body mass.
    pub fn resolve(
        &self,
        subject: &Subject,
        condition: &Condition,
    ) -> Result<ActuationDefaults, InputError> {
        let layers = [
            actuation::Layer {
                ctx: &subject.ctx,
                prefix: "overrides",
                overrides: &subject.overrides,
            },
            actuation::Layer {
                ctx: &condition.ctx,
                prefix: "",
                overrides: &condition.overrides,
            },
        ];
        self.resolve_layers(&layers, subject.anthropometry.mass_kg)
    }
}

/// Embedded defaults ← subject overrides ← condition overrides, resolved to model-convention
/// joint actuation and contact parameters.
pub fn actuation(
    subject: &Subject,
    condition: &Condition,
) -> Result<ActuationDefaults, InputError> {
    load_defaults()?.resolve(subject, condition)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_files_parse() {
        for name in builtin_subject_names() {
            builtin_subject(name).unwrap();
        }
        for name in builtin_condition_names() {
            builtin_condition(name).unwrap();
        }
        let d = load_defaults().unwrap();
        assert_eq!(d.file.orthosis.default_mass_kg, 1.0);
        assert!(d.file.joints.hip.is_some() && d.file.joints.knee.is_some());
    }

    #[test]
    fn defaults_missing_a_value_are_rejected() {
        let text = DEFAULTS_TOML.replace("passive_stiffness_nm_per_rad = 1.0      # chosen, as the hip\npassive_damping_nms_per_rad = 1.0       # chosen, as the hip\nrest_angle_deg = 0.0\n# OpenSim", "rest_angle_deg = 0.0\n# OpenSim");
        assert_ne!(text, DEFAULTS_TOML);
        let e = parse_defaults("defaults.toml", &text).unwrap_err();
        assert_eq!(e.kind, InputErrorKind::MissingField);
        assert!(
            e.to_string().contains("passive_stiffness_nm_per_rad"),
            "{e}"
        );
    }

    #[test]
    fn error_display_is_one_line() {
        let e = InputError::new("x.toml", InputErrorKind::OutOfRange)
            .line(Some(7))
            .field("anthropometry.height_m")
            .value(3.1)
            .allowed(error::format_range(1.0, 2.3, "m"));
        assert_eq!(
            e.to_string(),
            "x.toml:7: anthropometry.height_m = 3.1 is outside the allowed range 1.0..=2.3 m"
        );
        assert_eq!(error::format_number(0.515_57), "0.5156");
        assert_eq!(error::format_number(0.25), "0.25");
        assert_eq!(error::format_number(20.0), "20.0");
    }
}
