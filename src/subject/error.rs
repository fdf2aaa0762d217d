//! Input errors: what was wrong, where (file, line, dotted field path), and what is allowed.
//!
//! Every problem found while reading a subject, condition or defaults file is reported as one
//! [`InputError`]; nothing in this module panics on user input. The `gait` program maps an
//! `InputError` to exit status 2 ("bad input, nothing simulated").

use std::fmt;

/// What kind of problem an [`InputError`] reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputErrorKind {
    /// The file could not be read (missing, permission, ...).
    Io,
    /// The file is empty (or only whitespace and comments).
    Empty,
    /// The file is not UTF-8 text (a binary file?).
    NotText,
    /// The TOML syntax is invalid.
    Syntax,
    /// A key that the schema does not know (`deny_unknown_fields`).
    UnknownField,
    /// A required key is absent.
    MissingField,
    /// A value has the wrong TOML type (string where a number is expected, ...).
    WrongType,
    /// A number is NaN or infinite.
    NotFinite,
    /// A number is outside its allowed range.
    OutOfRange,
    /// Values that are each valid but contradict each other (rocker longer than the foot, ...).
    Inconsistent,
    /// An unknown builtin name (subject, condition, normative source, ...).
    UnknownName,
}

/// One bad input, with enough context to fix it. (Strings are boxed to keep the error small.)
///
/// Display is one line, e.g.
/// `subjects/x.toml:7: anthropometry.height_m = 3.1 is outside the allowed range 1.0..=2.3 m`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct InputError {
    /// The file the input came from (a path as given, or `subjects/NAME.toml` for builtins).
    pub file: Box<str>,
    /// 1-based line number, when known (from the TOML parser or by locating the key).
    pub line: Option<usize>,
    /// Dotted path of the offending field, e.g. `anthropometry.height_m`.
    pub field: Option<Box<str>>,
    /// The offending value as written (or formatted), when there is one.
    pub value: Option<Box<str>>,
    /// What is allowed: a range with unit (`1.0..=2.3 m`), a type, or a list of names.
    pub allowed: Option<Box<str>>,
    /// The kind of problem.
    pub kind: InputErrorKind,
    /// Extra detail (the parser's message, an explanation of a consistency rule).
    pub detail: Option<Box<str>>,
}

impl InputError {
    /// A new error of `kind` in `file`, with everything else unset.
    pub fn new(file: impl Into<String>, kind: InputErrorKind) -> Self {
        Self {
            file: file.into().into_boxed_str(),
            line: None,
            field: None,
            value: None,
            allowed: None,
            kind,
            detail: None,
        }
    }

    /// Set the dotted field path.
    pub fn field(mut self, field: impl Into<String>) -> Self {
        self.field = Some(field.into().into_boxed_str());
        self
    }

    /// Set the offending value.
    pub fn value(mut self, value: impl fmt::Display) -> Self {
        self.value = Some(value.to_string().into_boxed_str());
        self
    }

    /// Set the allowed range or form.
    pub fn allowed(mut self, allowed: impl Into<String>) -> Self {
        self.allowed = Some(allowed.into().into_boxed_str());
        self
    }

    /// Set the detail text.
    pub fn detail(mut self, detail: impl Into<String>) -> Self {
        self.detail = Some(detail.into().into_boxed_str());
        self
    }

    /// Set the line number (1-based).
    pub fn line(mut self, line: Option<usize>) -> Self {
        self.line = line;
        self
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        write!(f, ": ")?;
        let subject = match (&self.field, &self.value) {
            (Some(field), Some(value)) => format!("{} = {}", one_line(field), one_line(value)),
            (Some(field), None) => one_line(field),
            (None, Some(value)) => format!("value {}", one_line(value)),
            (None, None) => String::new(),
        };
        let lead = if subject.is_empty() {
            String::new()
        } else {
            format!("{subject} ")
        };
        match self.kind {
            InputErrorKind::Io => write!(f, "cannot be read")?,
            InputErrorKind::Empty => write!(f, "the file is empty")?,
            InputErrorKind::NotText => write!(f, "the file is not UTF-8 text (binary?)")?,
            InputErrorKind::Syntax => write!(f, "{lead}invalid TOML")?,
            InputErrorKind::UnknownField => write!(f, "{lead}is not a known field")?,
            InputErrorKind::MissingField => write!(f, "{lead}is missing (required)")?,
            InputErrorKind::WrongType => write!(f, "{lead}has the wrong type")?,
            InputErrorKind::NotFinite => write!(f, "{lead}is not a finite number")?,
            InputErrorKind::OutOfRange => write!(f, "{lead}is outside the allowed range")?,
            InputErrorKind::Inconsistent => write!(f, "{lead}is inconsistent")?,
            InputErrorKind::UnknownName => write!(f, "{lead}is not a known name")?,
        }
        if let Some(allowed) = &self.allowed {
            match self.kind {
                InputErrorKind::OutOfRange => write!(f, " {allowed}")?,
                _ => write!(f, " (allowed: {allowed})")?,
            }
        }
        if let Some(detail) = &self.detail {
            write!(f, ": {}", one_line(detail))?;
        }
        Ok(())
    }
}

/// `text` on one line: control characters (a multi-line TOML string's newlines) escaped as
/// `\n`, `\t`, `\u{…}`, so that an error message is always a single line.
fn one_line(text: &str) -> String {
    text.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// Check that `value` is finite and inside `lo..=hi`; the error names `field` and `unit`.
pub(crate) fn check_range(
    ctx: &SourceContext,
    field: &str,
    value: f64,
    lo: f64,
    hi: f64,
    unit: &str,
) -> Result<(), InputError> {
    let allowed = format_range(lo, hi, unit);
    if !value.is_finite() {
        return Err(ctx
            .error(InputErrorKind::NotFinite, field)
            .value(value)
            .allowed(allowed));
    }
    if value < lo || value > hi {
        return Err(ctx
            .error(InputErrorKind::OutOfRange, field)
            .value(readable_number(value))
            .allowed(allowed));
    }
    Ok(())
}

/// `value` as written for a reader: in scientific notation when it is huge or tiny (1e300
/// is `1e300`, not its 301 digits), else as Rust prints it (shortest round-trip form).
pub(crate) fn readable_number(value: f64) -> String {
    let magnitude = value.abs();
    if magnitude >= 1e9 || (magnitude > 0.0 && magnitude < 1e-6) {
        format!("{value:e}")
    } else {
        value.to_string()
    }
}

/// `lo..=hi unit`, rounded to 4 decimals, with at least one decimal so that `1.0..=2.3 m` reads
/// as a range of real numbers.
pub(crate) fn format_range(lo: f64, hi: f64, unit: &str) -> String {
    let range = format!("{}..={}", format_number(lo), format_number(hi));
    if unit.is_empty() {
        range
    } else {
        format!("{range} {unit}")
    }
}

/// A number rounded to 4 decimals, trailing zeros removed, at least one decimal.
pub(crate) fn format_number(x: f64) -> String {
    if !x.is_finite() || x.abs() >= 1e9 {
        return format!("{x}");
    }
    if x != 0.0 && x.abs() < 1e-4 {
        // Four decimals would print a small bound as 0.
        return format!("{x:e}");
    }
    let mut s = format!("{x:.4}");
    while s.ends_with('0') && !s.ends_with(".0") {
        s.pop();
    }
    if s == "-0.0" { "0.0".to_string() } else { s }
}

/// The text of one input file and its name, for locating fields and lines in errors.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SourceContext {
    pub file: String,
    pub text: String,
}

impl SourceContext {
    pub fn new(file: impl Into<String>, text: impl Into<String>) -> Self {
        Self {
            file: file.into(),
            text: text.into(),
        }
    }

    /// An error of `kind` at `field`, with the line of that field when it is in the file.
    pub fn error(&self, kind: InputErrorKind, field: &str) -> InputError {
        InputError::new(&self.file, kind)
            .field(field)
            .line(crate::subject::tomlpath::line_of_path(&self.text, field))
    }

    /// Convert a TOML deserialisation error into an [`InputError`] with file, line and field.
    pub fn toml_error(&self, err: &toml::de::Error) -> InputError {
        crate::subject::tomlpath::convert_toml_error(self, err)
    }
}

#[cfg(test)]
mod tests {
    use super::readable_number;

    #[test]
    fn huge_and_tiny_values_are_printed_in_scientific_notation() {
        assert_eq!(readable_number(1e300), "1e300");
        assert_eq!(readable_number(-2.5e12), "-2.5e12");
        assert_eq!(readable_number(3e-9), "3e-9");
        assert_eq!(readable_number(78.02), "78.02");
        assert_eq!(readable_number(-0.5), "-0.5");
        assert_eq!(readable_number(0.0), "0");
    }
}
