//! `replay`: the backend on a state sequence from text, for comparing it with Python.
//!
//! Input lines: 9 numbers (slave θ, θ̇, τ; separated by spaces or commas) → one output line
//! with the 9 command entries (shortest round-trip decimal); `reset` → forget the recurrent
//! state (no output); blank lines and `#` comments are skipped.

use std::io::{BufRead, Write};
use std::path::Path;

use crate::backend::{self, BackendKind, DIMS, LoadError, StepError};

/// Why a replay failed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The model could not be loaded.
    #[error(transparent)]
    Load(#[from] LoadError),
    /// An input line is neither `reset` nor 9 finite numbers.
    #[error("stdin line {line}: expected 9 finite numbers or `reset`, got {text:?}")]
    Parse {
        /// 1-based line number.
        line: usize,
        /// The line.
        text: String,
    },
    /// A step raised.
    #[error("stdin line {line}: {source}")]
    Step {
        /// 1-based line number.
        line: usize,
        /// The step's error.
        source: StepError,
    },
    /// Reading stdin or writing stdout failed.
    #[error("i/o: {0}")]
    Io(#[from] std::io::Error),
}

/// Replays `input` through `model` on `kind`, writing commands to `output`; returns the
/// number of steps.
pub fn replay(
    kind: BackendKind,
    model: &Path,
    venv: Option<&Path>,
    input: impl BufRead,
    mut output: impl Write,
) -> Result<u64, ReplayError> {
    let mut policy = backend::load(kind, model, venv)?;
    let mut steps = 0;
    for (i, text) in input.lines().enumerate() {
        let (line, text) = (i + 1, text?);
        let trimmed = text.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') {
            continue;
        }
        if trimmed == "reset" {
            policy.reset().map_err(|source| ReplayError::Step { line, source })?;
            continue;
        }
        let x = parse(trimmed).ok_or_else(|| ReplayError::Parse { line, text: text.clone() })?;
        let y = policy.act(&x).map_err(|source| ReplayError::Step { line, source })?;
        let words: Vec<String> = y.iter().map(|v| format!("{v:?}")).collect();
        writeln!(output, "{}", words.join(" "))?;
        steps += 1;
    }
    output.flush()?;
    Ok(steps)
}

fn parse(text: &str) -> Option<[f64; DIMS]> {
    let values: Vec<f64> = text
        .split(|c: char| c == ',' || c.is_whitespace())
        .filter(|w| !w.is_empty())
        .map(str::parse)
        .collect::<Result<_, _>>()
        .ok()?;
    let x: [f64; DIMS] = values.try_into().ok()?;
    x.iter().all(|v| v.is_finite()).then_some(x)
}
