//! The torch backend: `bilate.policy.Policy` in the embedded CPython, one torch thread.

use std::path::{Path, PathBuf};

use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::backend::{Backend, DIMS, StepError};
use crate::embed::{self, EmbedError, PyException};

/// The Python module of the `bilate` package that holds the torch backend's Python half
/// (`python/train/bilate/policy_host_helper.py`): `load(folder)` returns the method and three
/// callables. `act` takes a tuple of 9 floats and returns a list of 9 (the conversion numpy ↔
/// Python floats stays in Python, where it is cheapest).
pub const HELPER_MODULE: &str = "bilate.policy_host_helper";

/// Why the torch backend could not load a model.
#[derive(Debug, thiserror::Error)]
pub enum TorchError {
    /// The interpreter or its venv could not be set up.
    #[error(transparent)]
    Embed(#[from] EmbedError),
    /// [`HELPER_MODULE`], or what it imports (torch, numpy, `bilate.policy`), is not
    /// importable from the venv.
    #[error(
        "cannot import {HELPER_MODULE} (venv {venv}): {exception}{}",
        import_hint(missing.as_deref())
    )]
    Import {
        /// The venv in use (`-`: none).
        venv: String,
        /// The import's exception.
        exception: PyException,
        /// The module a `ModuleNotFoundError` names (`bilate`, `torch`, ...), if one does.
        missing: Option<String>,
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

/// What to do about a module that is not there: `bilate` itself, or this helper in a `bilate`
/// older than the host, needs the package (re)installed in the venv; so do torch or numpy,
/// the package's own dependencies.
fn import_hint(missing: Option<&str>) -> String {
    match missing {
        Some("bilate") => {
            " (the bilate package is not installed in this venv: make venv)".to_owned()
        }
        Some(name) if name == HELPER_MODULE => {
            " (the venv's bilate is older than this host: install this repository's, make venv)"
                .to_owned()
        }
        Some(name) => format!(" (a dependency of bilate, {name}, is missing: make venv)"),
        None => String::new(),
    }
}

/// The module a `ModuleNotFoundError` (an `ImportError`) names in its `name` attribute.
fn missing_module(py: Python<'_>, err: &PyErr) -> Option<String> {
    if !err.is_instance_of::<pyo3::exceptions::PyImportError>(py) {
        return None;
    }
    let name = err.value(py).getattr("name").ok()?;
    name.extract::<Option<String>>().ok().flatten()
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
            let helper = py.import(HELPER_MODULE).map_err(|e| TorchError::Import {
                venv: venv_name,
                exception: PyException::new(py, &e),
                missing: missing_module(py, &e),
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

#[cfg(test)]
mod tests {
    use super::*;

    fn import_error(missing: Option<&str>) -> String {
        TorchError::Import {
            venv: "/v".to_owned(),
            exception: PyException {
                kind: "ModuleNotFoundError".to_owned(),
                message: format!("No module named '{}'", missing.unwrap_or("x")),
            },
            missing: missing.map(str::to_owned),
        }
        .to_string()
    }

    #[test]
    fn an_import_error_names_the_missing_module_and_what_to_do() {
        let no_bilate = import_error(Some("bilate"));
        assert_eq!(
            no_bilate,
            "cannot import bilate.policy_host_helper (venv /v): ModuleNotFoundError: No module \
             named 'bilate' (the bilate package is not installed in this venv: make venv)"
        );
        assert!(
            import_error(Some(HELPER_MODULE))
                .ends_with("older than this host: install this repository's, make venv)")
        );
        assert!(import_error(Some("torch")).contains("a dependency of bilate, torch, is missing"));
        assert!(import_error(None).ends_with("No module named 'x'"), "no hint without a name");
    }

    #[test]
    fn the_helper_module_is_a_file_of_the_bilate_package() {
        let relative = HELPER_MODULE.replace('.', "/") + ".py";
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../python/train").join(relative);
        let source = std::fs::read_to_string(&path).expect("the helper module exists");
        assert!(source.contains("\ndef load("), "{} defines load(folder)", path.display());
    }
}
