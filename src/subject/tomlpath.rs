//! Locating fields in TOML text: the line of a dotted path, the dotted path at a byte offset, and
//! the conversion of `toml` errors into [`InputError`]s that name file, line, field and value.

use toml::Spanned;
use toml::de::{DeTable, DeValue};

use super::error::{InputError, InputErrorKind, SourceContext};

/// One step of a dotted path: a key, or an index into an array.
#[derive(Debug, Clone, PartialEq)]
enum Step {
    Key(String),
    Index(usize),
}

/// Split `a.b[2].c` into steps `a`, `b`, `[2]`, `c`.
fn parse_path(path: &str) -> Vec<Step> {
    let mut steps = Vec::new();
    for part in path.split('.') {
        let mut rest = part;
        if let Some(open) = rest.find('[') {
            let key = &rest[..open];
            if !key.is_empty() {
                steps.push(Step::Key(key.to_string()));
            }
            rest = &rest[open..];
            while let Some(stripped) = rest.strip_prefix('[') {
                let Some(close) = stripped.find(']') else {
                    break;
                };
                if let Ok(i) = stripped[..close].parse::<usize>() {
                    steps.push(Step::Index(i));
                }
                rest = &stripped[close + 1..];
            }
        } else if !rest.is_empty() {
            steps.push(Step::Key(rest.to_string()));
        }
    }
    steps
}

/// True when the text holds no key at all (empty, whitespace, comments only).
pub(crate) fn is_effectively_empty(text: &str) -> bool {
    text.trim().is_empty() || DeTable::parse(text).is_ok_and(|t| t.get_ref().is_empty())
}

/// 1-based line of byte `offset` in `text`.
pub(crate) fn line_of_offset(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// A value found by [`walk`] (`None`: the root table) and the span of its key or element.
type Walked<'t, 'a> = (
    Option<&'t Spanned<DeValue<'a>>>,
    Option<std::ops::Range<usize>>,
);

/// The value at `path` under `root` (`None` for the empty path: the root itself) and the
/// span where its key (or array element) is written, if the path exists.
fn walk<'t, 'a>(root: &'t DeTable<'a>, path: &str) -> Option<Walked<'t, 'a>> {
    let mut span = None;
    let mut value: Option<&'t Spanned<DeValue<'a>>> = None;
    for step in parse_path(path) {
        match step {
            Step::Key(key) => {
                let table = match value {
                    None => root,
                    Some(v) => v.get_ref().as_table()?,
                };
                let (k, v) = table.iter().find(|(k, _)| k.get_ref().as_ref() == key)?;
                span = Some(k.span());
                value = Some(v);
            }
            Step::Index(i) => {
                let item = value?.get_ref().as_array()?.get(i)?;
                span = Some(item.span());
                value = Some(item);
            }
        }
    }
    Some((value, span))
}

/// The line where the key (or array element) at `path` is written, if the text parses and the
/// path exists.
pub(crate) fn line_of_path(text: &str, path: &str) -> Option<usize> {
    let root = DeTable::parse(text).ok()?;
    let (_, span) = walk(root.get_ref(), path)?;
    span.map(|s| line_of_offset(text, s.start))
}

/// The dotted path of the key written at byte `offset`, or else of the deepest value that
/// contains it.
pub(crate) fn path_at_offset(text: &str, offset: usize) -> Option<String> {
    let root = DeTable::parse(text).ok()?;
    let steps = find_in_table(root.get_ref(), offset)?;
    let mut out = String::new();
    for step in steps {
        match step {
            Step::Key(k) => {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(&k);
            }
            Step::Index(i) => out.push_str(&format!("[{i}]")),
        }
    }
    if out.is_empty() { None } else { Some(out) }
}

/// Depth-first: a key whose own span holds `offset` wins anywhere in the tree (table headers
/// give implicit parent tables no useful span); otherwise the deepest value that holds it.
fn find_in_table(table: &DeTable<'_>, offset: usize) -> Option<Vec<Step>> {
    for (k, v) in table.iter() {
        if k.span().contains(&offset) {
            return Some(vec![Step::Key(k.get_ref().to_string())]);
        }
        if let Some(mut sub) = find_in_value(v, offset, false) {
            sub.insert(0, Step::Key(k.get_ref().to_string()));
            return Some(sub);
        }
    }
    for (k, v) in table.iter() {
        if v.span().contains(&offset) {
            let mut steps = vec![Step::Key(k.get_ref().to_string())];
            if let Some(sub) = find_in_value(v, offset, true) {
                steps.extend(sub);
            }
            return Some(steps);
        }
    }
    None
}

/// Search inside a value; with `by_value`, also accept array elements whose span holds `offset`.
fn find_in_value(value: &Spanned<DeValue<'_>>, offset: usize, by_value: bool) -> Option<Vec<Step>> {
    match value.get_ref() {
        DeValue::Table(t) => {
            let found = find_in_table(t, offset)?;
            // Without a key match the value fallback is only taken at the top level.
            if by_value || matches!(found.last(), Some(Step::Key(_))) {
                Some(found)
            } else {
                None
            }
        }
        DeValue::Array(a) => {
            for (i, item) in a.iter().enumerate() {
                if let Some(mut sub) = find_in_value(item, offset, false) {
                    sub.insert(0, Step::Index(i));
                    return Some(sub);
                }
            }
            if by_value {
                for (i, item) in a.iter().enumerate() {
                    if item.span().contains(&offset) {
                        let mut steps = vec![Step::Index(i)];
                        if let Some(sub) = find_in_value(item, offset, true) {
                            steps.extend(sub);
                        }
                        return Some(steps);
                    }
                }
            }
            None
        }
        _ => None,
    }
}

/// Of the keys of the table at `table_path` (`""` for the root) that are not in `known`, the
/// one written first in `text`, with its byte offset.
fn first_unknown_key(text: &str, table_path: &str, known: &[&str]) -> Option<(String, usize)> {
    let root = DeTable::parse(text).ok()?;
    let table = match walk(root.get_ref(), table_path)? {
        (None, _) => root.get_ref(),
        (Some(value), _) => value.get_ref().as_table()?,
    };
    table
        .iter()
        .filter(|(k, _)| !known.contains(&k.get_ref().as_ref()))
        .map(|(k, _)| (k.get_ref().to_string(), k.span().start))
        .min_by_key(|(_, offset)| *offset)
}

/// The first back-quoted name in a serde message, e.g. `foo` in "unknown field `foo`, ...".
fn quoted_name(message: &str) -> Option<&str> {
    let start = message.find('`')? + 1;
    let len = message[start..].find('`')?;
    Some(&message[start..start + len])
}

/// The names serde's unknown-variant message lists: "`a` or `b`" from "unknown variant `x`,
/// expected `a` or `b`", "`a`, `b`, `c`" from "… expected one of `a`, `b`, `c`"; `None` for
/// another message.
pub(crate) fn variant_names(message: &str) -> Option<String> {
    if !message.starts_with("unknown variant") {
        return None;
    }
    message
        .split_once("expected")
        .map(|(_, rest)| rest.trim().trim_start_matches("one of").trim().to_string())
}

/// The offset of the last character of the key of the outermost array that holds `offset`
/// (an element's), found by walking back over brackets to the `=` before the array's opening
/// `[`: the key written just before that `=` (the last part of a dotted key, which
/// [`path_at_offset`] completes; not the first part, which would name its parent table);
/// `None` outside an array. Unbalanced brackets inside comments or strings between the two
/// can mislead it (then the error names no field, or one on an earlier line).
fn array_key_offset(text: &str, offset: usize) -> Option<usize> {
    let before = text.get(..offset)?;
    let mut depth = 0usize;
    let mut inside = false;
    for (i, c) in before.char_indices().rev() {
        match c {
            ']' => depth += 1,
            '[' if depth == 0 => inside = true,
            '[' => depth -= 1,
            '=' if depth == 0 && inside => {
                let key = before[..i].trim_end();
                let last = key.chars().next_back()?;
                return Some(key.len() - last.len_utf8());
            }
            _ => {}
        }
    }
    None
}

/// The detail of an integer too long for TOML (see [`name_the_fields_range`]).
const TOO_LONG_INTEGER_DETAIL: &str =
    "a larger number is written as a decimal (1e20), then checked against the field's own range";

/// The detail of a decimal beyond the range of 64-bit floats (see [`name_the_fields_range`]).
const TOO_LARGE_FLOAT_DETAIL: &str = "a number beyond the range of 64-bit floating-point numbers";

/// An integer too long for TOML (the parser cannot store it) reported in the terms of its
/// field: the text is read again with that integer written as a decimal (its digits and
/// `.0`, the same number) and, for a whole-number field, as the extreme of its sign of each
/// integer width in turn (i64, then 32, 16 and 8 bits); the first reading in which `parse`
/// rejects the same field as out of range gives the error (its allowed range, with the
/// digits as written) that replaces `error`. That range is the field's own where `parse`
/// checks one; for a whole-number field whose type cannot hold the extreme it is the type's
/// ([`integer_outside_its_type`]), which a file's reader may then replace by the field's
/// own (`Subject`'s whole numbers). Any other outcome leaves `error` as it is: a field
/// without an upper bound; digits written with `_` (the parser's value has none) or on a
/// line without `=` (inside a multi-line array); or a second too-long integer further on,
/// which the re-reading meets first. A decimal beyond the range of 64-bit floats (`1e400`)
/// is read again as the largest decimal of its sign (`1e308`) in the same way, and a name
/// field given another type (`sex = 7`) as the string `"?"`, whose unknown-name error lists
/// the names the field takes. Without
/// `retry`, `error` as it is: `parse` reads with `retry` false, so a file is read at most six
/// times (once, then up to five re-readings).
pub(crate) fn name_the_fields_range<T>(
    text: &str,
    error: InputError,
    retry: bool,
    parse: impl Fn(&str) -> Result<T, InputError>,
) -> InputError {
    if !retry {
        return error;
    }
    let out_of_range = error.kind == InputErrorKind::OutOfRange;
    let too_long = out_of_range && error.detail.as_deref() == Some(TOO_LONG_INTEGER_DETAIL);
    let too_large = out_of_range && error.detail.as_deref() == Some(TOO_LARGE_FLOAT_DETAIL);
    let names_wanted = error.kind == InputErrorKind::WrongType
        && error.allowed.is_none()
        && error
            .detail
            .as_deref()
            .is_some_and(|d| d.contains("string or table"));
    let (Some(line), Some(digits), Some(field)) = (error.line, &error.value, &error.field) else {
        return error;
    };
    let integer = digits
        .chars()
        .all(|c| c.is_ascii_digit() || c == '-' || c == '+');
    let replacements: Vec<String> = if too_long && integer {
        // The same number as a decimal, then the extreme of its sign of each integer width a
        // whole-number field may have (each width's out-of-range value is a type error).
        let extremes: [i64; 4] = if digits.starts_with('-') {
            [i64::MIN, i32::MIN.into(), i16::MIN.into(), i8::MIN.into()]
        } else {
            [i64::MAX, u32::MAX.into(), u16::MAX.into(), u8::MAX.into()]
        };
        std::iter::once(format!("{digits}.0"))
            .chain(extremes.iter().map(i64::to_string))
            .collect()
    } else if too_large {
        let sign = if digits.starts_with('-') { "-" } else { "" };
        vec![format!("{sign}1e308")]
    } else if names_wanted {
        // A name field given a number (`sex = 7`): a string no name can be makes the reader
        // list the names.
        vec![r#""?""#.to_string()]
    } else {
        return error;
    };
    for replacement in replacements {
        let Some(retried) = replace_value_on_line(text, line, digits, &replacement) else {
            return error;
        };
        match parse(&retried) {
            Err(field_error)
                if names_wanted
                    && field_error.kind == InputErrorKind::UnknownName
                    && field_error.field.as_deref() == Some(&**field)
                    && field_error.allowed.is_some() =>
            {
                return InputError {
                    allowed: field_error.allowed,
                    detail: None,
                    ..error
                };
            }
            Err(field_error)
                if field_error.kind == InputErrorKind::OutOfRange
                    && field_error.field.as_deref() == Some(&**field)
                    && field_error.allowed.is_some() =>
            {
                return InputError {
                    value: Some(digits.clone()),
                    line: Some(line),
                    ..field_error
                };
            }
            // A whole-number field rejects the decimal: try the integer next (a decimal too
            // large for a float has no integer to try: the field's type error is the answer).
            Err(field_error)
                if field_error.kind == InputErrorKind::WrongType
                    && field_error.field.as_deref() == Some(&**field) =>
            {
                if too_large {
                    return InputError {
                        value: Some(digits.clone()),
                        line: Some(line),
                        ..field_error
                    };
                }
            }
            _ => return error,
        }
    }
    error
}

/// `text` with the first `written` after the `=` of line `line` (1-based) replaced by
/// `replacement`, or `None` when that line holds no such value.
fn replace_value_on_line(
    text: &str,
    line: usize,
    written: &str,
    replacement: &str,
) -> Option<String> {
    let before = line.checked_sub(1)?;
    let start = text
        .split_inclusive('\n')
        .take(before)
        .map(str::len)
        .sum::<usize>();
    let source_line = text[start..].split_inclusive('\n').next()?;
    let eq = source_line.find('=')?;
    let at = start + eq + source_line[eq..].find(written)?;
    Some(format!(
        "{}{replacement}{}",
        &text[..at],
        &text[at + written.len()..]
    ))
}

/// Convert a TOML syntax or deserialisation error into an [`InputError`].
pub(crate) fn convert_toml_error(ctx: &SourceContext, err: &toml::de::Error) -> InputError {
    let message = err.message().trim().to_string();
    let span = err.span();
    let line = span.as_ref().map(|s| line_of_offset(&ctx.text, s.start));
    let path = span
        .as_ref()
        .and_then(|s| path_at_offset(&ctx.text, s.start));
    let written = span.as_ref().and_then(|s| {
        let text = ctx.text.get(s.clone())?.trim();
        (!text.is_empty() && text.len() <= 60 && !text.contains('\n')).then(|| text.to_string())
    });
    let join = |base: &Option<String>, name: &str| match base {
        Some(b) if b == name || b.ends_with(&format!(".{name}")) => b.clone(),
        Some(b) => format!("{b}.{name}"),
        None => name.to_string(),
    };

    if DeTable::parse(&ctx.text).is_err() {
        let mut detail = first_line(&message);
        // The parser's message does not say which key; its span covers it.
        if detail == "duplicate key"
            && let Some(key) = &written
        {
            detail = format!("duplicate key `{key}` (a key or table given twice)");
        }
        let mut e = InputError::new(&ctx.file, InputErrorKind::Syntax)
            .line(line)
            .detail(detail);
        if let Some(p) = path {
            e = e.field(p);
        }
        return e;
    }
    if message.starts_with("unknown field") {
        let name = quoted_name(&message).unwrap_or("?");
        let expected = message
            .split_once("expected")
            .map(|(_, rest)| rest.trim().trim_start_matches("one of").trim().to_string());
        let mut field = join(&path, name);
        let mut line = line;
        // The parser meets a table's keys in name order: report the unknown one written first.
        if let Some(known) = &expected {
            // serde lists them as "`a`, `b`, `c`" or "`a` or `b`": the back-quoted names.
            let known: Vec<&str> = known.split('`').skip(1).step_by(2).collect();
            let table = field.strip_suffix(name).unwrap_or("").trim_end_matches('.');
            if let Some((first, offset)) = first_unknown_key(&ctx.text, table, &known) {
                field = if table.is_empty() {
                    first
                } else {
                    format!("{table}.{first}")
                };
                line = Some(line_of_offset(&ctx.text, offset));
            }
        }
        let mut e = InputError::new(&ctx.file, InputErrorKind::UnknownField)
            .line(line)
            .field(field);
        if let Some(exp) = expected {
            e = e.allowed(exp);
        }
        return e;
    }
    if message.starts_with("missing field") {
        let name = quoted_name(&message).unwrap_or("?");
        return InputError::new(&ctx.file, InputErrorKind::MissingField)
            .line(line)
            .field(join(&path, name));
    }
    if message.starts_with("unknown variant") {
        let name = quoted_name(&message).unwrap_or("?");
        let expected = variant_names(&message);
        let mut e = InputError::new(&ctx.file, InputErrorKind::UnknownName)
            .line(line)
            .value(format!("\"{name}\""));
        if let Some(p) = path {
            e = e.field(p);
        }
        if let Some(exp) = expected {
            e = e.allowed(exp);
        }
        return e;
    }
    if message.starts_with("invalid type: integer") && message.contains("as i128") {
        // TOML integers are 64-bit: the parser reads a longer one and cannot store it.
        let mut e = InputError::new(&ctx.file, InputErrorKind::OutOfRange)
            .line(line)
            .allowed(format!("of TOML integers {}..={}", i64::MIN, i64::MAX))
            .detail(TOO_LONG_INTEGER_DETAIL);
        if let Some(p) = path {
            e = e.field(p);
        }
        if let Some(digits) = quoted_name(&message) {
            e = e.value(digits);
        }
        return e;
    }
    if message.starts_with("floating-point number overflowed") {
        let mut e = InputError::new(&ctx.file, InputErrorKind::OutOfRange)
            .line(line)
            .allowed("of 64-bit floating-point numbers, magnitudes up to about 1.8e308")
            .detail(TOO_LARGE_FLOAT_DETAIL);
        // An element of an array, on the key's line or on a later line of a multi-line
        // array: the key of the array that holds it names the field.
        let path = path.or_else(|| {
            let key_offset = array_key_offset(&ctx.text, span.as_ref()?.start)?;
            path_at_offset(&ctx.text, key_offset)
        });
        if let Some(p) = path {
            e = e.field(p);
        }
        if let Some(w) = written {
            e = e.value(w);
        }
        return e;
    }
    if let Some(e) = integer_outside_its_type(ctx, &message, line, path.as_deref(), &written) {
        return e;
    }
    let first = first_line(&message);
    let (what, expected) = match first.split_once(", expected") {
        Some((what, expected)) => (what.trim().to_string(), Some(expected.trim().to_string())),
        None => (first.clone(), None),
    };
    let mut e = InputError::new(&ctx.file, InputErrorKind::WrongType)
        .line(line)
        .detail(what);
    if let Some(p) = path {
        e = e.field(p);
    }
    if let Some(w) = written {
        e = e.value(w);
    }
    if let Some(expected) = expected {
        let readable = match expected.as_str() {
            "f64" | "f32" => "a number".to_string(),
            "u32" | "u64" | "usize" | "i64" => "a whole number".to_string(),
            "a string" => "a string".to_string(),
            other => other.to_string(),
        };
        e = e.allowed(readable);
    }
    e
}

/// An integer that TOML stores but the field's integer type cannot ("invalid value: integer
/// `-3`, expected u32"): out of range, the type's range allowed (a file's reader may name the
/// field's own, `Subject`'s for its whole numbers). A value inside a one-line inline table of
/// at most 60 characters (a statistic's `{ mean = …, n = -6 }`, which serde reports as the
/// whole table) names the key that holds it when exactly one key does.
fn integer_outside_its_type(
    ctx: &SourceContext,
    message: &str,
    line: Option<usize>,
    path: Option<&str>,
    written: &Option<String>,
) -> Option<InputError> {
    let rest = message.strip_prefix("invalid value: integer `")?;
    let (digits, rest) = rest.split_once('`')?;
    let expected = rest
        .strip_prefix(", expected ")?
        .split_whitespace()
        .next()?;
    let (lowest, highest): (i128, i128) = match expected {
        "u8" => (0, u8::MAX.into()),
        "u16" => (0, u16::MAX.into()),
        "u32" => (0, u32::MAX.into()),
        "u64" | "usize" => (0, u64::MAX.into()),
        "i8" => (i8::MIN.into(), i8::MAX.into()),
        "i16" => (i16::MIN.into(), i16::MAX.into()),
        "i32" => (i32::MIN.into(), i32::MAX.into()),
        _ => return None,
    };
    let mut field = path.map(str::to_string);
    if let (Some(table), Some(text)) = (&field, written)
        && text.starts_with('{')
    {
        // The key holding that value, when exactly one does (else the table is named).
        let keys: Vec<&str> = text
            .trim_matches(|c| c == '{' || c == '}')
            .split(',')
            .filter_map(|pair| pair.split_once('='))
            .filter(|(_, value)| value.trim() == digits)
            .map(|(key, _)| key.trim())
            .collect();
        if let [key] = keys[..] {
            field = Some(format!("{table}.{key}"));
        }
    }
    let mut e = InputError::new(&ctx.file, InputErrorKind::OutOfRange)
        .line(line)
        .value(digits)
        .allowed(format!("{lowest}..={highest} (a whole number)"));
    if let Some(f) = field {
        e = e.field(f);
    }
    Some(e)
}

fn first_line(message: &str) -> String {
    message.lines().next().unwrap_or("").trim().to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The value after the line's `=` is replaced, not digits in its key or in another line;
    /// a CRLF line keeps its ending; no `=`, no such digits or no such line gives `None`.
    #[test]
    fn a_value_is_replaced_on_its_own_line_only() {
        let text = "a12 = 12 # 12\r\nb = 12\n[t]\n";
        assert_eq!(
            replace_value_on_line(text, 1, "12", "12.0").as_deref(),
            Some("a12 = 12.0 # 12\r\nb = 12\n[t]\n")
        );
        assert_eq!(
            replace_value_on_line(text, 2, "12", "9").as_deref(),
            Some("a12 = 12 # 12\r\nb = 9\n[t]\n")
        );
        assert_eq!(replace_value_on_line(text, 3, "12", "9"), None);
        assert_eq!(replace_value_on_line(text, 2, "13", "9"), None);
        assert_eq!(replace_value_on_line(text, 9, "12", "9"), None);
        assert_eq!(replace_value_on_line(text, 0, "12", "9"), None);
    }

    const DOC: &str = "id = \"x\"\n[anthropometry]\nheight_m = 3.1\nmass_kg = 70\n\n[[segments.foot_r.added_masses]]\nmass_kg = 1\n";

    #[test]
    fn lines_of_paths() {
        assert_eq!(line_of_path(DOC, "id"), Some(1));
        assert_eq!(line_of_path(DOC, "anthropometry.height_m"), Some(3));
        assert_eq!(line_of_path(DOC, "anthropometry.mass_kg"), Some(4));
        assert_eq!(
            line_of_path(DOC, "segments.foot_r.added_masses[0].mass_kg"),
            Some(7)
        );
        assert_eq!(line_of_path(DOC, "anthropometry.nope"), None);
    }

    #[test]
    fn the_first_unknown_key_is_the_one_written_first() {
        let text = "zeta = 1\nid = \"x\"\nalpha = 2\n[[segments.foot_r.added_masses]]\nmass_kg = 1\nwhere = 2\nat = 3\n";
        let (name, offset) = first_unknown_key(text, "", &["id", "segments"]).unwrap();
        assert_eq!((name.as_str(), line_of_offset(text, offset)), ("zeta", 1));
        let nested = "segments.foot_r.added_masses[0]";
        let (name, offset) = first_unknown_key(text, nested, &["mass_kg"]).unwrap();
        assert_eq!((name.as_str(), line_of_offset(text, offset)), ("where", 6));
        assert_eq!(
            first_unknown_key(text, nested, &["mass_kg", "where", "at"]),
            None
        );
        assert_eq!(first_unknown_key(text, "segments.nope", &[]), None);
    }

    /// An element on the key's line, on a later line of a multi-line array and inside a
    /// nested array finds the outermost array's key; a plain value finds none. The path
    /// named is the whole key's: a dotted key at the root and an array in an inline table
    /// name the array, not their parent tables.
    #[test]
    fn an_array_element_finds_its_key() {
        let text = "a = 1\n[t]\nr = [1,\n  [2, 3],\n  4,\n]\ns = [5]\n";
        let key_at = |value: &str| {
            let offset = text.find(value).unwrap();
            array_key_offset(text, offset).map(|k| &text[k..k + 1])
        };
        assert_eq!(key_at("1,"), Some("r"));
        assert_eq!(key_at("3]"), Some("r"));
        assert_eq!(key_at("4,"), Some("r"));
        assert_eq!(key_at("5]"), Some("s"));
        assert_eq!(key_at("1\n"), None);
        let path_of = |text: &str, value: &str| {
            let offset = text.find(value).unwrap();
            path_at_offset(text, array_key_offset(text, offset)?)
        };
        let dotted = "c.range = [\n  -30,\n  7,\n]\n";
        assert_eq!(path_of(dotted, "7,").as_deref(), Some("c.range"));
        let inline = "[costs]\nss = { w = [1, 7] }\n";
        assert_eq!(path_of(inline, "7]").as_deref(), Some("costs.ss.w"));
        let quoted = "[t]\n\"é r\" = [\n  7,\n]\n";
        assert_eq!(path_of(quoted, "7,").as_deref(), Some("t.é r"));
    }

    #[test]
    fn path_at_an_offset() {
        let offset = DOC.find("3.1").unwrap();
        assert_eq!(
            path_at_offset(DOC, offset).as_deref(),
            Some("anthropometry.height_m")
        );
    }

    #[test]
    fn split_paths() {
        assert_eq!(
            parse_path("a.b[2].c"),
            vec![
                Step::Key("a".into()),
                Step::Key("b".into()),
                Step::Index(2),
                Step::Key("c".into())
            ]
        );
    }
}
