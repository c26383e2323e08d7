//! Starting the embedded CPython: which venv, its site-packages, no signal handlers.
//!
//! The interpreter is the libpython the binary was linked against (found at run time through
//! the rpath `build.rs` embeds). Its standard library comes from that libpython's own prefix.
//! Packages come from one venv only, as `venv/bin/python` would see them: the interpreter
//! starts without `site` (so neither the base interpreter's site-packages nor the user's are
//! on `sys.path`), then `site.addsitedir(venv/lib/pythonX.Y/site-packages)` adds the venv's,
//! processing its `.pth` files (the editable install of `bilate`). The venv is `--venv`, else
//! `$VIRTUAL_ENV`, else the venv of the interpreter the binary was built with.
//!
//! Python is initialised through the PyConfig API (PEP 587: `PyConfig_InitPythonConfig`,
//! `site_import = 0` when a venv is given — what `python -S` does, in place of the legacy
//! `Py_NoSiteFlag` that Python 3.12 deprecated — and `install_signal_handlers = 0`, so
//! SIGTERM/SIGINT stay the host's, `crate::signals`), then `Py_InitializeFromConfig`; pyo3's
//! `Python::initialize` afterwards sees a running interpreter and only records it.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use pyo3::prelude::*;
use pyo3::types::PyList;

/// A Python exception converted at the boundary: its type name and message, one line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{kind}: {message}")]
pub struct PyException {
    /// The exception's type name (`ModelError`, `ModuleNotFoundError`, ...).
    pub kind: String,
    /// `str(exception)`, whitespace collapsed to one line.
    pub message: String,
}

impl PyException {
    /// Converts `err` (never prints a traceback).
    pub fn new(py: Python<'_>, err: &PyErr) -> Self {
        let kind = err
            .get_type(py)
            .name()
            .map(|n| n.to_string())
            .unwrap_or_else(|_| "Exception".to_owned());
        let message = err.value(py).to_string();
        Self { kind, message: one_line(&message) }
    }
}

/// Collapses whitespace (multi-line exception messages) into one line.
pub fn one_line(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Why the embedded interpreter could not be set up.
#[derive(Debug, Clone, thiserror::Error)]
pub enum EmbedError {
    /// The venv folder does not exist.
    #[error("venv {}: no such folder (pass --venv or set VIRTUAL_ENV)", path.display())]
    NoVenv {
        /// The venv.
        path: PathBuf,
    },
    /// The venv has no site-packages for this interpreter's version.
    #[error(
        "venv {}: no {} (a venv of another Python? this host embeds Python {version})",
        venv.display(), site_packages.display()
    )]
    NoSitePackages {
        /// The venv.
        venv: PathBuf,
        /// The folder expected.
        site_packages: PathBuf,
        /// `major.minor` of the embedded interpreter.
        version: String,
    },
    /// `Py_InitializeFromConfig` failed.
    #[error("cannot start the embedded Python: {0}")]
    Init(String),
    /// Setting up `sys.path` raised.
    #[error("cannot set up the embedded Python: {0}")]
    Python(PyException),
}

/// The venv whose packages the host imports: `flag`, else `$VIRTUAL_ENV`, else the build's.
pub fn venv_path(flag: Option<&Path>) -> Option<PathBuf> {
    if let Some(path) = flag {
        return Some(path.to_owned());
    }
    if let Some(v) = std::env::var_os("VIRTUAL_ENV").filter(|v| !v.is_empty()) {
        return Some(PathBuf::from(v));
    }
    let built = env!("BILATE_DEFAULT_VENV");
    (!built.is_empty()).then(|| PathBuf::from(built))
}

static STARTED: OnceLock<Result<Option<PathBuf>, EmbedError>> = OnceLock::new();

/// Starts the interpreter once per process with `venv`'s packages (`None`: the interpreter's
/// normal `site`). Later calls return the first call's outcome.
pub fn start(venv: Option<&Path>) -> Result<(), EmbedError> {
    STARTED.get_or_init(|| start_once(venv).map(|()| venv.map(Path::to_owned))).clone().map(drop)
}

fn start_once(venv: Option<&Path>) -> Result<(), EmbedError> {
    if let Some(v) = venv.filter(|v| !v.is_dir()) {
        return Err(EmbedError::NoVenv { path: v.to_owned() });
    }
    initialize(venv.is_none())?;
    Python::attach(|py| {
        let version = py.version_info();
        let version = format!("{}.{}", version.major, version.minor);
        let py_err = |e: PyErr| EmbedError::Python(PyException::new(py, &e));
        let sys = py.import("sys").map_err(py_err)?;
        // Some packages read sys.argv, which an embedded interpreter lacks.
        sys.setattr("argv", PyList::new(py, ["bilate-policy-host"]).map_err(py_err)?)
            .map_err(py_err)?;
        if let Some(venv) = venv {
            let site_packages =
                venv.join("lib").join(format!("python{version}")).join("site-packages");
            if !site_packages.is_dir() {
                return Err(EmbedError::NoSitePackages {
                    venv: venv.to_owned(),
                    site_packages,
                    version,
                });
            }
            let site = py.import("site").map_err(py_err)?;
            site.call_method1("addsitedir", (site_packages.to_string_lossy().as_ref(),))
                .map_err(py_err)?;
            sys.setattr("prefix", venv.to_string_lossy().as_ref()).map_err(py_err)?;
            sys.setattr("exec_prefix", venv.to_string_lossy().as_ref()).map_err(py_err)?;
        }
        Ok(())
    })
}

/// Starts CPython from a `PyConfig` (no signal handlers; `site` only when `site_import`), then
/// releases the GIL as `Python::initialize` would, and lets pyo3 record the running interpreter.
fn initialize(site_import: bool) -> Result<(), EmbedError> {
    use pyo3::ffi;
    // SAFETY: called once per process (`STARTED`), before any other Python API; the config is
    // initialised by `PyConfig_InitPythonConfig` before any field is written and cleared after
    // use; the status's message is a static C string owned by CPython.
    unsafe {
        if ffi::Py_IsInitialized() == 0 {
            let mut config = std::mem::MaybeUninit::<ffi::PyConfig>::uninit();
            ffi::PyConfig_InitPythonConfig(config.as_mut_ptr());
            let mut config = config.assume_init();
            config.site_import = i32::from(site_import);
            config.install_signal_handlers = 0;
            config.parse_argv = 0;
            let status = ffi::Py_InitializeFromConfig(&config);
            ffi::PyConfig_Clear(&mut config);
            if ffi::PyStatus_Exception(status) != 0 {
                let text = if status.err_msg.is_null() {
                    format!("exit status {}", status.exitcode)
                } else {
                    std::ffi::CStr::from_ptr(status.err_msg).to_string_lossy().into_owned()
                };
                return Err(EmbedError::Init(text));
            }
            ffi::PyEval_SaveThread();
        }
    }
    Python::initialize();
    Ok(())
}
