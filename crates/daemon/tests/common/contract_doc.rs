//! Reads the tables of `docs/ipc-contract.md` for `contract_doc.rs` and
//! `contract_doc_rules.rs`: a section's prose and first table, a table by its header, cells,
//! code spans, numbers, ranges, and a layout table checked against a struct's offsets.
#![allow(dead_code)]

use std::mem::size_of;

use ipc::LoopStatus;

pub const DOC: &str = include_str!("../../../../docs/ipc-contract.md");

// ---------------------------------------------------------------------------------------
// Reading the page

/// A section's heading line, the prose between it and its first table, and that table's body
/// rows (header and separator left out), each cell trimmed.
pub struct Section {
    pub text: String,
    pub rows: Vec<Vec<String>>,
}

/// The first section whose heading starts with `heading` (after the `#`s).
pub fn section(heading: &str) -> Section {
    let lines: Vec<&str> = DOC.lines().collect();
    let start = lines
        .iter()
        .position(|l| l.starts_with('#') && l.trim_start_matches('#').trim().starts_with(heading))
        .unwrap_or_else(|| panic!("docs/ipc-contract.md: no heading `{heading}`"));
    let mut text = String::from(lines[start]);
    let mut i = start + 1;
    while i < lines.len() && !lines[i].starts_with('|') {
        assert!(!lines[i].starts_with('#'), "`{heading}`: no table before the next heading");
        text.push('\n');
        text.push_str(lines[i]);
        i += 1;
    }
    let table: Vec<&str> = lines[i..].iter().take_while(|l| l.starts_with('|')).copied().collect();
    assert!(table.len() > 2, "`{heading}`: the table has no rows");
    let rows = table[2..].iter().map(|l| cells(l)).collect();
    Section { text, rows }
}

/// The body rows of the table whose header row starts with `| <header>`.
pub fn table(header: &str) -> Vec<Vec<String>> {
    let lines: Vec<&str> = DOC.lines().collect();
    let start = lines
        .iter()
        .position(|l| l.starts_with(&format!("| {header}")))
        .unwrap_or_else(|| panic!("docs/ipc-contract.md: no table `| {header}`"));
    let rows: Vec<_> = lines[start..]
        .iter()
        .take_while(|l| l.starts_with('|'))
        .skip(2)
        .map(|l| cells(l))
        .collect();
    assert!(!rows.is_empty(), "`| {header}`: the table has no rows");
    rows
}

/// The cells of one table row (`\|` inside a cell is a literal bar).
pub fn cells(line: &str) -> Vec<String> {
    let escaped = line.replace("\\|", "\u{0}");
    let inner = escaped.trim().trim_start_matches('|').trim_end_matches('|');
    inner.split('|').map(|c| c.replace('\u{0}', "|").trim().to_string()).collect()
}

/// Every `code span` of a cell.
pub fn spans(cell: &str) -> Vec<&str> {
    cell.split('`').skip(1).step_by(2).collect()
}

/// The first code span of a cell, or the whole cell.
pub fn name(cell: &str) -> &str {
    spans(cell).first().copied().unwrap_or(cell.trim())
}

pub fn number(cell: &str) -> f64 {
    cell.trim().parse().unwrap_or_else(|_| panic!("not a number: `{cell}`"))
}

pub fn int(cell: &str) -> u64 {
    cell.trim().parse().unwrap_or_else(|_| panic!("not an integer: `{cell}`"))
}

/// `[lo, hi]`.
pub fn range(cell: &str) -> [f64; 2] {
    let inner = cell.trim().trim_start_matches('[').trim_end_matches(']');
    let v: Vec<f64> = inner.split(',').map(number).collect();
    assert_eq!(v.len(), 2, "not a range: `{cell}`");
    [v[0], v[1]]
}

/// `N bytes, alignment A` somewhere in `text`.
pub fn size_and_alignment(text: &str) -> (usize, usize) {
    let at = text.find(" bytes, alignment ").unwrap_or_else(|| panic!("no size in {text:?}"));
    let before: String = text[..at].chars().rev().take_while(char::is_ascii_digit).collect();
    let after: String =
        text[at + " bytes, alignment ".len()..].chars().take_while(char::is_ascii_digit).collect();
    (before.chars().rev().collect::<String>().parse().unwrap(), after.parse().unwrap())
}

/// The size of a type as the page spells it (`u32`, `[f64; 9]`, `LoopStatus`).
pub fn type_size(ty: &str) -> usize {
    match ty {
        "u8" => 1,
        "u32" => 4,
        "u64" | "f64" => 8,
        "LoopStatus" => size_of::<LoopStatus>(),
        _ => {
            let inner = ty.strip_prefix('[').and_then(|t| t.strip_suffix(']'));
            let (elem, n) = inner.and_then(|t| t.split_once("; ")).unwrap_or_else(|| {
                panic!("unknown type `{ty}`");
            });
            type_size(elem) * n.parse::<usize>().unwrap()
        }
    }
}

/// Checks a layout table (field | type | offset | …) against the real struct: every
/// documented offset, the fields contiguous, the last one ending at the struct's size, and
/// the size and alignment the section states.
pub fn check_layout(
    heading: &str,
    size: usize,
    align: usize,
    offset: impl Fn(&str) -> Option<usize>,
) {
    let s = section(heading);
    assert_eq!(size_and_alignment(&s.text), (size, align), "`{heading}`: size, alignment");
    let mut next = 0;
    for row in &s.rows {
        let field = name(&row[0]);
        let documented = int(&row[2]) as usize;
        assert_eq!(offset(field), Some(documented), "`{heading}`: offset of `{field}`");
        assert_eq!(documented, next, "`{heading}`: a gap or overlap before `{field}`");
        next = documented + type_size(&row[1]);
    }
    assert_eq!(next, size, "`{heading}`: the fields do not fill the struct");
}

pub fn key_value(heading: &str) -> Vec<(String, String)> {
    section(heading).rows.iter().map(|r| (name(&r[0]).to_string(), r[1].clone())).collect()
}

/// Rows (code, name) of a code table.
pub fn code_rows(rows: &[Vec<String>]) -> Vec<(u32, String)> {
    rows.iter().map(|r| (int(&r[0]) as u32, name(&r[1]).to_string())).collect()
}

pub fn codes(heading: &str) -> Vec<(u32, String)> {
    code_rows(&section(heading).rows)
}
