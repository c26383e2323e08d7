//! The two inference backends behind one trait, and loading either.

use std::path::Path;

use crate::embed::PyException;
use crate::native_backend::NativeBackend;
use crate::torch_backend::{TorchBackend, TorchError};

/// Slave (θ, θ̇, τ) / command vectors: 9 entries.
pub const DIMS: usize = 9;

/// Which backend runs the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BackendKind {
    /// The exported model in torch (`bilate.policy.Policy`, CPython embedded).
    Torch,
    /// The same files in the Rust LSTM of `crates/policy` (no Python).
    Native,
}

impl BackendKind {
    /// `torch` / `native`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Torch => "torch",
            Self::Native => "native",
        }
    }
}

/// Why one step (or reset) failed. Only the torch backend can fail: a Python exception.
#[derive(Debug, Clone, thiserror::Error)]
#[error("policy step failed: {0}")]
pub struct StepError(#[from] pub PyException);

/// A policy run step by step with carried recurrent state.
pub trait Backend {
    /// The model's method (`sm-4ch`, `ss-4ch`, `sm-wo-force`).
    fn method(&self) -> &str;
    /// Forgets the recurrent state (a new episode).
    fn reset(&mut self) -> Result<(), StepError>;
    /// Slave state → command; advances the state. `slave` is finite.
    fn act(&mut self, slave: &[f64; DIMS]) -> Result<[f64; DIMS], StepError>;
}

/// Why a model could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// model.json / model.safetensors refused (both backends check the folder this way first).
    #[error(transparent)]
    Model(#[from] policy::LoadError),
    /// The torch side refused (interpreter, imports, or the Python loader).
    #[error(transparent)]
    Torch(#[from] TorchError),
}

/// Loads `model` on `kind`; `venv` is the torch backend's venv (see `crate::embed`).
pub fn load(
    kind: BackendKind,
    model: &Path,
    venv: Option<&Path>,
) -> Result<Box<dyn Backend>, LoadError> {
    Ok(match kind {
        BackendKind::Native => Box::new(NativeBackend::load(model)?),
        BackendKind::Torch => Box::new(load_torch(model, venv)?),
    })
}

/// The torch backend itself (for what only it offers, `TorchBackend::time_in_python`).
pub fn load_torch(model: &Path, venv: Option<&Path>) -> Result<TorchBackend, LoadError> {
    // The folder's files, checked without Python first: the common mistakes (no such folder,
    // no model.json, bad JSON) get the same message on both backends.
    policy::ModelHeader::read(model)?;
    Ok(TorchBackend::load(model, venv)?)
}
