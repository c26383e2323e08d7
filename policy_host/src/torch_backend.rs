//! The torch backend: `bilate.policy.Policy` in the embedded CPython, one torch thread.

use std::path::{Path, PathBuf};

use pyo3::prelude::*;
use pyo3::types::{PyModule, PyTuple};

use crate::backend::{Backend, DIMS, StepError};
use crate::embed::{self, EmbedError, PyException};

/// Imports once, then `load(folder)` returns the method and two callables. `act` takes a
/// tuple of 9 floats and returns a list of 9 (the conversion numpy ↔ Python floats stays
/// in Python, where it is cheapest).
const HELPER: &std::ffi::CStr = c"
import time

import numpy as np
import torch
from bilate.policy import Policy

torch.set_num_threads(1)  # one step at a time: more threads only add latency


def load(folder):
    policy = Policy.load(folder)
    asarray, f64 = np.asarray, np.float64

    def act(xs):
        return policy.act(asarray(xs, dtype=f64)).tolist()

    def time_act(xss):
        out, clock = [], time.perf_counter_ns
        for xs in xss:
            x = asarray(xs, dtype=f64)
            start = clock()
            policy.act(x)
            out.append(clock() - start)
        return out

    return policy.method, act, policy.reset, time_act
";

/// Why the torch backend could not load a model.
#[derive(Debug, thiserror::Error)]
pub enum TorchError {
    /// The interpreter or its venv could not be set up.
    #[error(transparent)]
    Embed(#[from] EmbedError),
    /// torch, numpy or `bilate.policy` is not importable from the venv.
    #[error("cannot import torch and bilate.policy (venv {venv}): {exception}")]
    Import {
        /// The venv in use (`-`: none).
        venv: String,
        /// The import's exception.
        exception: PyException,
    },
    /// `Policy.load` refused the folder (its message names the file).
    #[error("{}", load_message(model, exception))]
    Load {
        /// The model folder.
        model: PathBuf,
        /// The loader's exception (`ModelError`, ...).
        exception: PyException,
    },
}

/// The loader's message as is when it names the file (bilate's `ModelError`s do), else
/// prefixed with the folder and the exception's type.
fn load_message(model: &Path, exception: &PyException) -> String {
    let folder = model.display().to_string();
    if exception.message.contains(&folder) {
        exception.message.clone()
    } else {
        format!("{folder}: {exception}")
    }
}

/// `bilate.policy.Policy` as a [`Backend`].
pub struct TorchBackend {
    method: String,
    act: Py<PyAny>,
    reset: Py<PyAny>,
    time_act: Py<PyAny>,
}

impl TorchBackend {
    /// Starts the interpreter (once) with `venv`'s packages and loads `model` in torch.
    pub fn load(model: &Path, venv: Option<&Path>) -> Result<Self, TorchError> {
        embed::start(venv)?;
        let venv_name = venv.map_or_else(|| "-".to_owned(), |v| v.display().to_string());
        Python::attach(|py| {
            let helper =
                PyModule::from_code(py, HELPER, c"bilate_policy_host.py", c"bilate_policy_host")
                    .map_err(|e| TorchError::Import {
                        venv: venv_name,
                        exception: PyException::new(py, &e),
                    })?;
            let loaded = helper
                .getattr("load")
                .and_then(|f| f.call1((model.to_string_lossy().as_ref(),)))
                .and_then(|r| r.extract::<(String, Py<PyAny>, Py<PyAny>, Py<PyAny>)>())
                .map_err(|e| TorchError::Load {
                    model: model.to_owned(),
                    exception: PyException::new(py, &e),
                })?;
            let (method, act, reset, time_act) = loaded;
            Ok(Self { method, act, reset, time_act })
        })
    }
}

impl TorchBackend {
    /// `Policy.act` on each of `inputs`, timed inside Python (`time.perf_counter_ns` around
    /// the call alone) [ns]: the torch step without the PyO3 boundary. Advances the state.
    pub fn time_in_python(&mut self, inputs: &[[f64; DIMS]]) -> Result<Vec<u64>, StepError> {
        Python::attach(|py| {
            let run = || -> PyResult<Vec<u64>> {
                let out = self.time_act.call1(py, (inputs.to_vec(),))?;
                out.extract::<Vec<u64>>(py)
            };
            run().map_err(|e| StepError(PyException::new(py, &e)))
        })
    }
}

impl Backend for TorchBackend {
    fn method(&self) -> &str {
        &self.method
    }

    fn reset(&mut self) -> Result<(), StepError> {
        Python::attach(|py| {
            self.reset.call0(py).map(drop).map_err(|e| StepError(PyException::new(py, &e)))
        })
    }

    fn act(&mut self, slave: &[f64; DIMS]) -> Result<[f64; DIMS], StepError> {
        Python::attach(|py| {
            let run = || -> PyResult<[f64; DIMS]> {
                let xs = PyTuple::new(py, slave)?;
                let out = self.act.call1(py, (xs,))?;
                out.extract::<[f64; DIMS]>(py)
            };
            run().map_err(|e| StepError(PyException::new(py, &e)))
        })
    }
}
