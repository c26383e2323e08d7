//! Documented ranges of the numbers in a TOML file, checked generically: the typed, parsed
//! value is serialised back to TOML and every number in it (table fields and array elements
//! alike) is looked up in the file's range table by its dotted key. A number whose key has no
//! row is refused, so a new field cannot go unchecked. The scenario's table is
//! [`crate::scenario::SCENARIO_RANGES`]; the daemon's config uses the same machinery with its
//! own table. `docs/ranges.md` is rendered from the tables ([`markdown`]; a test keeps it
//! equal).

use std::fmt;

/// One end of a [`Range`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum End {
    /// The bound itself is allowed.
    Incl(f64),
    /// The bound itself is not allowed.
    Excl(f64),
}

/// The values a number may take: finite, between `lo` and `hi`, and `+inf` too when
/// `inf_allowed` (where infinity means "none", e.g. no torque limit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// Lower end.
    pub lo: End,
    /// Upper end.
    pub hi: End,
    /// `+inf` is accepted too.
    pub inf_allowed: bool,
}

impl Range {
    /// `[lo, hi]`.
    pub const fn closed(lo: f64, hi: f64) -> Self {
        Self { lo: End::Incl(lo), hi: End::Incl(hi), inf_allowed: false }
    }

    /// `(lo, hi]`.
    pub const fn above(lo: f64, hi: f64) -> Self {
        Self { lo: End::Excl(lo), hi: End::Incl(hi), inf_allowed: false }
    }

    /// `[lo, hi)`.
    pub const fn below(lo: f64, hi: f64) -> Self {
        Self { lo: End::Incl(lo), hi: End::Excl(hi), inf_allowed: false }
    }

    /// The same range, `+inf` accepted too.
    pub const fn or_inf(self) -> Self {
        Self { inf_allowed: true, ..self }
    }

    /// Whether `v` is in the range (NaN never is; `±inf` only `+inf` with `inf_allowed`).
    pub fn contains(&self, v: f64) -> bool {
        if v == f64::INFINITY {
            return self.inf_allowed;
        }
        let lo_ok = match self.lo {
            End::Incl(lo) => v >= lo,
            End::Excl(lo) => v > lo,
        };
        let hi_ok = match self.hi {
            End::Incl(hi) => v <= hi,
            End::Excl(hi) => v < hi,
        };
        v.is_finite() && lo_ok && hi_ok
    }
}

/// A number as people read it: integers in full, others in Rust's shortest round-trip form
/// (`1e300`, not 301 digits).
pub fn show(v: f64) -> String {
    if v.is_finite() && v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{}", v as i64)
    } else {
        format!("{v:?}")
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (open, lo) = match self.lo {
            End::Incl(v) => ('[', v),
            End::Excl(v) => ('(', v),
        };
        let (close, hi) = match self.hi {
            End::Incl(v) => (']', v),
            End::Excl(v) => (')', v),
        };
        write!(f, "{open}{}, {}{close}", show(lo), show(hi))?;
        if self.inf_allowed {
            write!(f, " or inf")?;
        }
        Ok(())
    }
}

/// One row of a range table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// Dotted key (`partner.pushbacks`); an array's row covers each of its elements.
    pub key: &'static str,
    /// Allowed values.
    pub range: Range,
    /// What the bound protects or what a special value means (may be empty).
    pub note: &'static str,
}

/// A number outside its documented range (or without one).
#[derive(Debug, Clone, PartialEq)]
pub struct OutOfRange {
    /// Dotted key.
    pub key: String,
    /// What is wrong, with the value and the range.
    pub reason: String,
}

/// The row of `key`.
pub fn row<'a>(rows: &'a [Row], key: &str) -> Option<&'a Row> {
    rows.iter().find(|r| r.key == key)
}

/// Checks every number in `value` against `rows` (the first offender is returned).
pub fn check(value: &toml::Value, rows: &[Row]) -> Result<(), OutOfRange> {
    walk(value, "", None, rows)
}

/// Serialises `typed` (a parsed config or scenario) and [`check`]s it.
pub fn check_serialized<T: serde::Serialize>(typed: &T, rows: &[Row]) -> Result<(), OutOfRange> {
    let value = toml::Value::try_from(typed).map_err(|e| OutOfRange {
        key: "(file)".into(),
        reason: format!("cannot be represented as TOML: {e}"),
    })?;
    check(&value, rows)
}

/// One step from a TOML value into it.
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    /// A table's key.
    Key(String),
    /// An array's index.
    Index(usize),
}

/// A number somewhere in a TOML value.
#[derive(Debug, Clone, PartialEq)]
pub struct Leaf {
    /// Dotted key (array elements under their array's key), as in a range table.
    pub key: String,
    /// How to reach it.
    pub path: Vec<Step>,
    /// A TOML integer (else a float).
    pub integer: bool,
}

/// Every number in `value`, in order (for tests that try bad values on each).
pub fn numeric_leaves(value: &toml::Value) -> Vec<Leaf> {
    fn collect(v: &toml::Value, key: &str, path: &mut Vec<Step>, out: &mut Vec<Leaf>) {
        match v {
            toml::Value::Table(t) => {
                for (k, x) in t {
                    path.push(Step::Key(k.clone()));
                    collect(x, &join(key, k), path, out);
                    path.pop();
                }
            }
            toml::Value::Array(a) => {
                for (i, x) in a.iter().enumerate() {
                    path.push(Step::Index(i));
                    collect(x, key, path, out);
                    path.pop();
                }
            }
            toml::Value::Integer(_) | toml::Value::Float(_) => {
                out.push(Leaf { key: key.to_owned(), path: path.clone(), integer: v.is_integer() })
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    collect(value, "", &mut Vec::new(), &mut out);
    out
}

/// `value` with the number at `leaf` replaced by `with`.
pub fn with_leaf(value: &toml::Value, leaf: &Leaf, with: toml::Value) -> toml::Value {
    let mut out = value.clone();
    let mut at = &mut out;
    for step in &leaf.path {
        at = match step {
            Step::Key(k) => &mut at[k.as_str()],
            Step::Index(i) => &mut at[*i],
        };
    }
    *at = with;
    out
}

/// Every dotted key with a number in `value`, in order, without repeats.
pub fn numeric_keys(value: &toml::Value) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for leaf in numeric_leaves(value) {
        if !out.contains(&leaf.key) {
            out.push(leaf.key);
        }
    }
    out
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() { key.to_owned() } else { format!("{path}.{key}") }
}

fn walk(
    value: &toml::Value,
    path: &str,
    index: Option<usize>,
    rows: &[Row],
) -> Result<(), OutOfRange> {
    let (v, text) = match value {
        toml::Value::Table(t) => {
            for (k, x) in t {
                walk(x, &join(path, k), None, rows)?;
            }
            return Ok(());
        }
        toml::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                walk(x, path, Some(i), rows)?;
            }
            return Ok(());
        }
        toml::Value::Integer(i) => (*i as f64, i.to_string()),
        toml::Value::Float(f) => (*f, show(*f)),
        _ => return Ok(()),
    };
    let element = index.map(|i| format!("element {i} ")).unwrap_or_default();
    let fail = |reason: String| Err(OutOfRange { key: path.to_owned(), reason });
    match row(rows, path) {
        None => fail(format!("{element}has no documented range (got {text})")),
        Some(r) if !r.range.contains(v) => {
            fail(format!("{element}must be within {}, got {text}", r.range))
        }
        Some(_) => Ok(()),
    }
}

/// The table as Markdown rows (`| key | range | note |`), as `docs/ranges.md` holds them.
pub fn markdown(rows: &[Row]) -> String {
    let mut out = String::from("| key | range | note |\n|---|---|---|\n");
    for r in rows {
        out.push_str(&format!("| `{}` | {} | {} |\n", r.key, r.range, r.note));
    }
    out
}

/// One line naming the key of a TOML/serde error: `unknown field `perod_s` in [loop]`, or
/// `` `loop.period_s`: invalid type: … ``.
pub fn describe_toml_error(text: &str, e: &toml::de::Error) -> String {
    let message = e.message().lines().next().unwrap_or("invalid TOML").trim();
    let message = shorten_numbers(message);
    let Some(span) = e.span() else { return message };
    let start = span.start.min(text.len());
    let before = &text[..start];
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let line =
        &text[line_start..text[line_start..].find('\n').map_or(text.len(), |i| line_start + i)];
    let table = before[..line_start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .map(|l| l.trim_matches(|c| c == '[' || c == ']').trim().to_string())
        .filter(|_| !line.trim_start().starts_with('['));
    if message.starts_with("unknown field") {
        let short = message.split(", expected").next().unwrap_or(&message).to_string();
        return match table {
            Some(t) => format!("{short} in [{t}]"),
            None if line.trim_start().starts_with('[') => format!("{short} in {}", line.trim()),
            None => format!("{short} at the top level"),
        };
    }
    let key = line.split_once('=').map(|(k, _)| k.trim().trim_matches('"').to_string());
    match (table, key) {
        (Some(t), Some(k)) if !line.trim_start().starts_with('[') => {
            format!("`{t}.{k}`: {message}")
        }
        (None, Some(k)) if !line.trim_start().starts_with('[') => format!("`{k}`: {message}"),
        _ => format!("{message} (line {})", before.matches('\n').count() + 1),
    }
}

/// `text` with every number of more than 20 digits (serde prints floats in full: 1e300 as
/// 301 digits) in its shortest form (`1e300`).
pub fn shorten_numbers(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(start) = rest.find(|c: char| c.is_ascii_digit()) {
        out.push_str(&rest[..start]);
        let len = rest[start..]
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .unwrap_or(rest.len() - start);
        let digits = &rest[start..start + len];
        match digits.parse::<f64>() {
            Ok(v) if len > 20 => out.push_str(&show(v)),
            _ => out.push_str(digits),
        }
        rest = &rest[start + len..];
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_contain_what_they_say() {
        let r = Range::above(0.0, 1.0);
        assert!(!r.contains(0.0) && r.contains(1e-300) && r.contains(1.0) && !r.contains(1.5));
        assert!(!r.contains(f64::NAN) && !r.contains(f64::INFINITY));
        assert!(!r.contains(f64::NEG_INFINITY));
        let r = Range::below(0.0, 0.9).or_inf();
        assert!(r.contains(0.0) && !r.contains(0.9) && r.contains(f64::INFINITY));
        assert!(!r.contains(f64::NEG_INFINITY) && !r.contains(f64::NAN));
        assert_eq!(Range::above(0.0, 0.1).to_string(), "(0, 0.1]");
        assert_eq!(Range::closed(1.0, 64.0).or_inf().to_string(), "[1, 64] or inf");
        assert_eq!(show(1e300), "1e300");
        assert_eq!(show(f64::MAX), "1.7976931348623157e308");
        let long = format!("floating point `-{:.1}`, expected u32 (line 3)", 1e300);
        assert_eq!(shorten_numbers(&long), "floating point `-1e300`, expected u32 (line 3)");
    }

    #[test]
    fn every_number_is_checked_and_named_with_its_element() {
        const ROWS: &[Row] = &[
            Row { key: "a.x", range: Range::closed(0.0, 1.0), note: "" },
            Row { key: "a.v", range: Range::closed(0.0, 1.0), note: "" },
        ];
        let ok: toml::Value = toml::from_str("[a]\nx = 1\nv = [0.5, 0.0]\n").unwrap();
        assert_eq!(check(&ok, ROWS), Ok(()));
        let mut keys = numeric_keys(&ok);
        keys.sort();
        assert_eq!(keys, ["a.v", "a.x"]);
        let bad: toml::Value = toml::from_str("[a]\nx = 1\nv = [0.5, nan]\n").unwrap();
        let e = check(&bad, ROWS).unwrap_err();
        assert_eq!(e.key, "a.v");
        assert_eq!(e.reason, "element 1 must be within [0, 1], got NaN");
        let new: toml::Value = toml::from_str("[a]\ny = 0.5\n").unwrap();
        let e = check(&new, ROWS).unwrap_err();
        assert_eq!(
            (e.key.as_str(), e.reason.as_str()),
            ("a.y", "has no documented range (got 0.5)")
        );
    }
}
