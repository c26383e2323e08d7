//! `bench`: one policy step on both backends side by side, same seeded inputs.
//!
//! Both backends load the same model; each step draws one slave state (uniform over the
//! model's input normalisation range, `policy::synthetic::SplitMix64` with a fixed seed) and
//! times `act` on torch, then on native, interleaved so both see the same machine load.
//! The torch time includes everything one serve step costs: attaching to the interpreter,
//! the Python call and the conversions; then the same steps run again with `Policy.act`
//! timed inside Python, which is the torch step alone (the difference: the PyO3 boundary).

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use crate::backend::{self, Backend, BackendKind, DIMS, LoadError, StepError};
use crate::stats::{Summary, summarize};

/// What to benchmark.
#[derive(Debug, Clone)]
pub struct BenchConfig {
    /// Model folder.
    pub model: PathBuf,
    /// Timed steps per backend.
    pub steps: usize,
    /// Untimed steps first (then both reset).
    pub warmup: usize,
    /// Seed of the inputs.
    pub seed: u64,
    /// The torch backend's venv.
    pub venv: Option<PathBuf>,
}

/// Why the benchmark failed.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// A backend could not load the model.
    #[error(transparent)]
    Load(#[from] LoadError),
    /// A step raised.
    #[error(transparent)]
    Step(#[from] StepError),
}

/// The result: step times of both backends and how far their commands differ.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    /// The model's method.
    pub method: String,
    /// Timed steps per backend.
    pub steps: usize,
    /// torch via PyO3: one step as the serve loop makes it (attach, call, conversions).
    pub torch: Summary,
    /// `Policy.act` alone, timed inside the embedded Python (same inputs, after a reset).
    pub torch_in_python: Summary,
    /// native Rust.
    pub native: Summary,
    /// Largest |torch − native| over every command entry of every timed step.
    pub max_abs_diff: f64,
}

/// Runs the benchmark.
pub fn bench(config: &BenchConfig) -> Result<BenchReport, BenchError> {
    let venv = config.venv.as_deref();
    let mut torch = backend::load_torch(&config.model, venv)?;
    let mut native = backend::load(BackendKind::Native, &config.model, venv)?;
    let inputs = inputs(&config.model, config.warmup + config.steps, config.seed)
        .map_err(LoadError::from)?;
    let (warmup, timed) = inputs.split_at(config.warmup);
    for x in warmup {
        torch.act(x)?;
        native.act(x)?;
    }
    torch.reset()?;
    native.reset()?;
    let (mut t_ns, mut n_ns) = (Vec::with_capacity(timed.len()), Vec::with_capacity(timed.len()));
    let mut max_abs_diff = 0.0f64;
    for x in timed {
        let (a, ta) = timed_act(&mut torch, x)?;
        let (b, tb) = timed_act(native.as_mut(), x)?;
        t_ns.push(ta);
        n_ns.push(tb);
        for (p, q) in a.iter().zip(&b) {
            max_abs_diff = max_abs_diff.max((p - q).abs());
        }
    }
    // The same steps again, timed inside Python: what the PyO3 boundary adds.
    torch.reset()?;
    let mut in_python = torch.time_in_python(timed)?;
    Ok(BenchReport {
        method: torch.method().to_owned(),
        steps: timed.len(),
        torch: summarize(&mut t_ns),
        torch_in_python: summarize(&mut in_python),
        native: summarize(&mut n_ns),
        max_abs_diff,
    })
}

fn timed_act(policy: &mut dyn Backend, x: &[f64; DIMS]) -> Result<([f64; DIMS], u64), StepError> {
    let start = Instant::now();
    let y = policy.act(x)?;
    Ok((y, start.elapsed().as_nanos() as u64))
}

/// `n` slave states uniform over the model's input range (offset ± scale per channel; the
/// channels a 6-dim model ignores get ±0.1).
fn inputs(model: &Path, n: usize, seed: u64) -> Result<Vec<[f64; DIMS]>, policy::LoadError> {
    let header = policy::ModelHeader::read(model)?;
    let norm = &header.input_norm;
    let mut rng = policy::synthetic::SplitMix64::new(seed);
    Ok((0..n)
        .map(|_| {
            std::array::from_fn(|j| match (norm.offset.get(j), norm.scale.get(j)) {
                (Some(o), Some(s)) => o + s * rng.symmetric(),
                _ => 0.1 * rng.symmetric(),
            })
        })
        .collect())
}

/// The human-readable table (`bench` without `--json`).
impl std::fmt::Display for BenchReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "policy step, {} model, {} steps each (torch and native interleaved, same inputs) [µs]",
            self.method, self.steps
        )?;
        writeln!(f, "{:<16} {:>10} {:>10} {:>10} {:>10}", "backend", "p50", "p99", "max", "mean")?;
        for (name, s) in [
            ("torch via PyO3", &self.torch),
            ("  Policy.act", &self.torch_in_python),
            ("native Rust", &self.native),
        ] {
            writeln!(
                f,
                "{name:<16} {:>10.2} {:>10.2} {:>10.2} {:>10.2}",
                s.p50_us, s.p99_us, s.max_us, s.mean_us
            )?;
        }
        writeln!(f, "max |torch - native| over all commands: {:.3e}", self.max_abs_diff)
    }
}
