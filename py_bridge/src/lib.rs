//! `bilate_sim`: Python bindings of bilate's simulated world. A thin conversion layer over
//! `sim_touch` (dora's split: the core stays in Rust crates; Python exceptions exist only
//! here, and every message names the bad argument).

mod batch;

use std::path::PathBuf;

use bilateral::{CommandFrame, ControllerConfig, Method, Mode, StateFrame};
use pyo3::{
    exceptions::{PyOSError, PyValueError},
    prelude::*,
    types::PyDict,
};
use recorder::RunMetadata;
use sim_touch::{
    Drive, Policy, PolicyTiming, Scenario, ScenarioError, TrialSummary,
    record::McapTrialSink,
    recording::{RecordError, TrialRecording, trial_metadata},
    run_trial as rust_run_trial,
};

/// Drives accepted by `run_trial`.
pub(crate) const DRIVES: &str = "teleop-4ch, teleop-possym, hold, autonomous, shared-4ch";

/// `law=`: a name of `bilateral::Method`'s table; the error lists them all
/// ("law must be sm-4ch, ss-4ch or sm-wo-force, got '…'").
pub(crate) fn parse_law(law: &str) -> PyResult<Method> {
    law.parse().map_err(|_| {
        let [first @ .., last] = Method::NAMES;
        PyValueError::new_err(format!("law must be {} or {last}, got '{law}'", first.join(", ")))
    })
}

pub(crate) fn load_scenario(scenario: &str) -> PyResult<Scenario> {
    Scenario::load(std::path::Path::new(scenario)).map_err(|e| match e {
        ScenarioError::Io { .. } => PyOSError::new_err(format!("scenario: {e}")),
        other => PyValueError::new_err(format!("scenario: {other}")),
    })
}

/// A Python object with `act(slave: list[float]) -> sequence of 9 floats` and optionally
/// `reset()`, called every policy period with the GIL held.
pub(crate) struct PyPolicy {
    pub(crate) obj: Py<PyAny>,
    pub(crate) dims: u32,
    pub(crate) error: Option<PyErr>,
}

impl Policy for PyPolicy {
    fn reset(&mut self) {
        Python::attach(|py| {
            let obj = self.obj.bind(py);
            if obj.hasattr("reset").unwrap_or(false) {
                if let Err(e) = obj.call_method0("reset") {
                    self.error.get_or_insert(e);
                }
            }
        });
    }

    fn command(&mut self, state: &StateFrame) -> CommandFrame {
        let mut frame = CommandFrame {
            seq: state.seq,
            time_ns: state.time_ns,
            episode: state.episode,
            dims: self.dims,
            cmd: [f64::NAN; 9],
        };
        if self.error.is_some() {
            return frame; // rejected by validation: the slave holds
        }
        let out = Python::attach(|py| -> PyResult<Vec<f64>> {
            let slave = state.slave.to_vec();
            self.obj.bind(py).call_method1("act", (slave,))?.extract::<Vec<f64>>()
        });
        match out {
            Ok(v) if v.len() == 9 || v.len() == 6 => frame.cmd[..v.len()].copy_from_slice(&v),
            Ok(v) => {
                self.error = Some(PyValueError::new_err(format!(
                    "policy.act must return 6 or 9 numbers, returned {}",
                    v.len()
                )))
            }
            Err(e) => self.error = Some(e),
        }
        frame
    }
}

pub(crate) fn summary_dict<'py>(py: Python<'py>, s: &TrialSummary) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("success", s.verdict.success)?;
    d.set_item("reason", s.verdict.reason.map(|r| r.name()))?;
    d.set_item("time_s", s.verdict.time_s)?;
    d.set_item("peak_food_force_n", s.peak_food_force_n)?;
    d.set_item("peak_spoon_plate_n", s.peak_spoon_plate_n)?;
    d.set_item("hash", format!("{:016x}", s.hash))?;
    d.set_item("samples", s.samples)?;
    d.set_item("rejected_commands", s.rejected_commands)?;
    d.set_item("partner_transport_s", s.partner_transport_s)?;
    Ok(d)
}

/// The recording of one trial to `out` (refused if it exists).
pub(crate) fn recording_for(
    out: &std::path::Path,
    scenario: &Scenario,
    seed: u64,
    drive: &str,
) -> PyResult<TrialRecording> {
    TrialRecording::create(out, metadata(scenario, seed, drive)).map_err(record_error)
}

/// The self-description of a trial `bilate_sim` records.
pub(crate) fn metadata(scenario: &Scenario, seed: u64, drive: &str) -> RunMetadata {
    let config_toml = format!("# bilate_sim.run_trial\nmethod = \"{drive}\"\nseed = {seed}\n");
    trial_metadata(scenario, seed, drive, config_toml)
}

/// A recording's error as the Python exception, naming the argument `out`.
pub(crate) fn record_error(e: RecordError) -> PyErr {
    PyOSError::new_err(match e {
        RecordError::Exists(out) => format!("out: {} exists; not overwriting", out.display()),
        RecordError::Incomplete { out, lost, .. } => {
            format!("out: {}: recording incomplete ({lost} records lost)", out.display())
        }
        other => format!("out: {other}"),
    })
}

/// Completes a recording; one that fails leaves no file.
pub(crate) fn finish(recording: TrialRecording) -> PyResult<()> {
    recording.finish().map_err(|e| {
        if let Some(partial) = e.partial() {
            let _ = std::fs::remove_file(partial);
        }
        record_error(e)
    })
}

/// Checks a policy's period and latency [s] and the shared-control share.
pub(crate) fn check_timing(period_s: f64, latency_s: f64, beta: f64) -> PyResult<()> {
    if !(0.0..=1.0).contains(&beta) {
        return Err(PyValueError::new_err(format!("beta must be in [0, 1], got {beta}")));
    }
    if !(period_s >= 1e-3 && period_s.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "period_s must be at least 0.001, got {period_s}"
        )));
    }
    if !(latency_s >= 0.0 && latency_s.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "latency_s must be non-negative, got {latency_s}"
        )));
    }
    Ok(())
}

/// Runs one 7 s lock-step trial of `scenario` (a TOML file) and returns the judge's verdict
/// and trial figures as a dict. `drive`: teleop-4ch, teleop-possym, hold, autonomous or
/// shared-4ch (the operator under 4ch, the slave command mixed `beta` master, 1 − `beta` policy)
/// (then `policy` is an object with `act(slave9) -> command9` and optionally `reset()`,
/// called every `period_s` with its answer applied `latency_s` later). `out` records the
/// trial to an MCAP file.
#[pyfunction]
#[pyo3(signature = (scenario, drive, seed=0, out=None, policy=None, law="sm-4ch", period_s=0.02, latency_s=0.02, beta=0.5))]
#[allow(clippy::too_many_arguments)]
fn run_trial<'py>(
    py: Python<'py>,
    scenario: &str,
    drive: &str,
    seed: u64,
    out: Option<PathBuf>,
    policy: Option<Py<PyAny>>,
    law: &str,
    period_s: f64,
    latency_s: f64,
    beta: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let sc = load_scenario(scenario)?;
    let method = parse_law(law)?;
    check_timing(period_s, latency_s, beta)?;
    let mut recording = match &out {
        Some(p) => Some(recording_for(p, &sc, seed, drive)?),
        None => None,
    };
    let timing = PolicyTiming { period_s, latency_s };
    let sink = recording.as_mut().map(TrialRecording::sink);
    let summary = match simulate(py, &sc, drive, seed, policy, method, timing, beta, sink) {
        Ok(s) => s,
        Err(e) => {
            if let Some(r) = recording {
                r.discard();
            }
            return Err(e);
        }
    };
    if let Some(r) = recording {
        finish(r)?;
    }
    summary_dict(py, &summary)
}

/// The trial of `run_trial`, its arguments checked and converted.
#[allow(clippy::too_many_arguments)]
fn simulate(
    py: Python<'_>,
    sc: &Scenario,
    drive: &str,
    seed: u64,
    policy: Option<Py<PyAny>>,
    method: Method,
    timing: PolicyTiming,
    beta: f64,
    sink: Option<&mut McapTrialSink>,
) -> PyResult<TrialSummary> {
    let controller = ControllerConfig::default();
    let run = |drive: Drive<'_>, sink: Option<&mut McapTrialSink>| {
        rust_run_trial(
            sc,
            drive,
            seed,
            &controller,
            sink.map(|s| s as &mut dyn sim_touch::TrialSink),
        )
        .map_err(|e| PyValueError::new_err(format!("scenario: {e}")))
    };
    let mut sink = sink;
    Ok(match drive {
        "teleop-4ch" | "teleop-possym" | "hold" => {
            if policy.is_some() {
                return Err(PyValueError::new_err(format!(
                    "policy is only used with drive='autonomous', not '{drive}'"
                )));
            }
            let mode = match drive {
                "teleop-4ch" => Some(Mode::Teleop4ch),
                "teleop-possym" => Some(Mode::TeleopPossym),
                _ => None,
            };
            // No Python runs during the trial: let other Python threads go on.
            py.detach(|| run(mode.map_or(Drive::Hold, Drive::Teleop), sink.take()))?
        }
        "autonomous" | "shared-4ch" => {
            let Some(obj) = policy else {
                return Err(PyValueError::new_err(format!(
                    "policy is required with drive='{drive}'"
                )));
            };
            if !obj.bind(py).hasattr("act")? {
                return Err(PyValueError::new_err("policy must have an act(slave) method"));
            }
            let mut p = PyPolicy { obj, dims: method.dims(), error: None };
            let d = if drive == "autonomous" {
                Drive::Autonomous { method, policy: &mut p, timing }
            } else {
                Drive::Shared { policy: &mut p, timing, beta }
            };
            let s = run(d, sink)?;
            if let Some(e) = p.error {
                return Err(e);
            }
            s
        }
        other => {
            return Err(PyValueError::new_err(format!(
                "drive must be one of {DRIVES}, got '{other}'"
            )));
        }
    })
}

/// The native Rust LSTM (`crates/policy`) over the same model folder as the torch policy:
/// `act(slave9) -> command9` with the LSTM state carried, `reset()` for a new episode.
#[pyclass(name = "NativePolicy", unsendable)]
struct PyNativePolicy {
    inner: policy::NativePolicy,
}

#[pymethods]
impl PyNativePolicy {
    #[new]
    fn new(model_dir: PathBuf) -> PyResult<Self> {
        let inner = policy::NativePolicy::load(&model_dir)
            .map_err(|e| PyValueError::new_err(format!("model_dir: {e}")))?;
        Ok(Self { inner })
    }

    /// The model's method ("sm-4ch", "ss-4ch", "sm-wo-force").
    #[getter]
    fn method(&self) -> &'static str {
        self.inner.header().method.name()
    }

    /// Forget the LSTM state (a new episode).
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// One policy step: the slave's (θ, θ̇, τ) → the command (θ, θ̇, τ).
    fn act(&mut self, slave: Vec<f64>) -> PyResult<Vec<f64>> {
        let s: [f64; 9] = slave.as_slice().try_into().map_err(|_| {
            PyValueError::new_err(format!("slave must have 9 numbers, got {}", slave.len()))
        })?;
        if s.iter().any(|x| !x.is_finite()) {
            return Err(PyValueError::new_err("slave must be finite"));
        }
        Ok(self.inner.step(&s).to_vec())
    }
}

/// Validates a scenario file and returns it resolved (every default filled in) as TOML.
#[pyfunction]
fn check_scenario(scenario: &str) -> PyResult<String> {
    Ok(load_scenario(scenario)?.to_toml())
}

/// bilate's simulated serving world (Rust), lock-step trials from Python.
#[pymodule]
fn bilate_sim(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run_trial, m)?)?;
    m.add_function(wrap_pyfunction!(batch::run_batch, m)?)?;
    m.add_function(wrap_pyfunction!(check_scenario, m)?)?;
    m.add_class::<PyNativePolicy>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
