//! `run_batch`: N lock-step trials stepped together (`sim_touch::batch`), so a policy can
//! answer all of them in one batched call per policy period. The scheduling (threads, the
//! trials' recordings, what a failure discards) is `sim_touch::batch::run_batch`'s; this module
//! converts the Python arguments, answers the trials' frames from Python (the GIL is released
//! while the trials run and taken for each answer) and turns the batch's errors into Python
//! exceptions.

use std::path::PathBuf;

use bilateral::{CommandFrame, ControllerConfig, Method, Mode, StateFrame};
use pyo3::{exceptions::PyValueError, prelude::*, types::PyDict};
use sim_touch::{
    DriveSpec, Policy, PolicyTiming, Scenario,
    batch::{BatchError, BatchPolicy, BatchTrial, RecordTo, Round},
};

use crate::{
    PyNativePolicy, PyPolicy, load_scenario, metadata, parse_law, record_error, summary_dict,
};

/// How the trials' policy is called.
enum Answerer {
    /// No policy (teleoperation, hold).
    Nobody,
    /// One object: `act_batch(slaves) -> N commands`, optionally `reset(n)`.
    Batched {
        obj: Py<PyAny>,
        /// The dims of its commands.
        dims: u32,
    },
    /// One policy per trial.
    PerTrial {
        policies: Vec<TrialPolicy>,
        /// The dims of their commands.
        dims: u32,
    },
}

enum TrialPolicy {
    /// A Python object with `act(slave9)`.
    Py(PyPolicy),
    /// `bilate_sim.NativePolicy`: stepped in Rust, no Python call.
    Native(Py<PyNativePolicy>),
}

fn empty_command(frame: &StateFrame, dims: u32) -> CommandFrame {
    CommandFrame {
        seq: frame.seq,
        time_ns: frame.time_ns,
        episode: frame.episode,
        dims,
        cmd: [f64::NAN; 9],
    }
}

fn command_of(frame: &StateFrame, dims: u32, v: &[f64], i: usize) -> PyResult<CommandFrame> {
    if v.len() != 9 && v.len() != 6 {
        return Err(PyValueError::new_err(format!(
            "policy.act_batch: command {i} must have 6 or 9 numbers, got {}",
            v.len()
        )));
    }
    let mut c = empty_command(frame, dims);
    c.cmd[..v.len()].copy_from_slice(v);
    Ok(c)
}

impl BatchPolicy for Answerer {
    type Error = PyErr;

    /// Answers this round's frames, with the GIL.
    fn answer(&mut self, round: &mut Round<'_>) -> PyResult<()> {
        Python::attach(|py| self.answer_with(py, round))
    }
}

impl Answerer {
    fn answer_with(&mut self, py: Python<'_>, round: &mut Round<'_>) -> PyResult<()> {
        match self {
            Answerer::Nobody => Ok(()),
            Answerer::Batched { obj, dims } => {
                let rows: Vec<Vec<f64>> = round.slaves().map(|s| s.to_vec()).collect();
                let out = obj.bind(py).call_method1("act_batch", (rows,))?;
                let cmds: Vec<Vec<f64>> = out.extract().map_err(|_| {
                    PyValueError::new_err(
                        "policy.act_batch must return a sequence of sequences of numbers",
                    )
                })?;
                if cmds.len() != round.len() {
                    return Err(PyValueError::new_err(format!(
                        "policy.act_batch returned {} commands for {} trials",
                        cmds.len(),
                        round.len()
                    )));
                }
                for (i, v) in cmds.iter().enumerate() {
                    if let Some(f) = round.frame(i) {
                        let c = command_of(f, *dims, v, i)?;
                        round.answer(i, c);
                    }
                }
                Ok(())
            }
            Answerer::PerTrial { policies, dims } => {
                for (i, p) in policies.iter_mut().enumerate() {
                    let Some(f) = round.frame(i) else { continue };
                    let c = match p {
                        TrialPolicy::Py(p) => {
                            let c = p.command(f);
                            if let Some(e) = p.error.take() {
                                return Err(e);
                            }
                            c
                        }
                        TrialPolicy::Native(n) => {
                            let mut n = n.bind(py).borrow_mut();
                            command_of(f, *dims, &n.inner.step(&f.slave), 0)?
                        }
                    };
                    round.answer(i, c);
                }
                Ok(())
            }
        }
    }
}

/// The batch's policy as given from Python.
fn answerer(py: Python<'_>, policy: Option<Py<PyAny>>, n: usize, dims: u32) -> PyResult<Answerer> {
    let Some(obj) = policy else { return Ok(Answerer::Nobody) };
    let b = obj.bind(py);
    if b.hasattr("act_batch")? {
        if b.hasattr("reset")? {
            b.call_method1("reset", (n,))?;
        }
        return Ok(Answerer::Batched { obj, dims });
    }
    let items: Vec<Bound<'_, PyAny>> = b.extract().map_err(|_| {
        PyValueError::new_err(
            "policy must have act_batch(slaves) or be a sequence of policies with act(slave)",
        )
    })?;
    if items.len() != n {
        return Err(PyValueError::new_err(format!(
            "policy: {} policies for {n} trials",
            items.len()
        )));
    }
    let mut out = Vec::with_capacity(n);
    for (i, item) in items.into_iter().enumerate() {
        if let Ok(native) = item.cast::<PyNativePolicy>() {
            native.borrow_mut().inner.reset();
            out.push(TrialPolicy::Native(native.clone().unbind()));
        } else if item.hasattr("act")? {
            let mut p = PyPolicy { obj: item.unbind(), dims, error: None };
            p.reset();
            if let Some(e) = p.error.take() {
                return Err(e);
            }
            out.push(TrialPolicy::Py(p));
        } else {
            return Err(PyValueError::new_err(format!("policy[{i}] has no act(slave) method")));
        }
    }
    Ok(Answerer::PerTrial { policies: out, dims })
}

/// The drive of a batch, and the dims of its commands.
fn drive_spec(drive: &str, method: Method, timing: PolicyTiming, beta: f64) -> PyResult<DriveSpec> {
    Ok(match drive {
        "teleop-4ch" => DriveSpec::Teleop(Mode::Teleop4ch),
        "teleop-possym" => DriveSpec::Teleop(Mode::TeleopPossym),
        "hold" => DriveSpec::Hold,
        "autonomous" => DriveSpec::Autonomous { method, timing },
        "shared-4ch" => DriveSpec::Shared { timing, beta },
        other => {
            return Err(PyValueError::new_err(format!(
                "drive must be one of {}, got '{other}'",
                crate::DRIVES
            )));
        }
    })
}

/// The scenario of every trial: one file for all, or one per seed.
fn scenarios(scenario: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<Scenario>> {
    if let Ok(one) = scenario.extract::<PathBuf>() {
        let sc = load_scenario(&one.to_string_lossy())?;
        return Ok(vec![sc; n]);
    }
    let many: Vec<PathBuf> = scenario.extract().map_err(|_| {
        PyValueError::new_err("scenario must be a path or a sequence of paths (one per seed)")
    })?;
    if many.len() != n {
        return Err(PyValueError::new_err(format!(
            "scenario: {} scenario files for {n} seeds",
            many.len()
        )));
    }
    many.iter().map(|p| load_scenario(&p.to_string_lossy())).collect()
}

/// Runs `len(seeds)` trials stepped together and returns their verdicts in seed order.
/// `scenario`: one TOML file for all, or one per seed. `drive` as in `run_trial`; with
/// `autonomous`/`shared-4ch`, `policy` is either one batch policy (`act_batch(slaves)` with
/// the N slave 9-vectors of a policy period → N commands, optionally `reset(n)` first; a trial
/// that has ended repeats its last state and its answer is ignored), or a sequence of N
/// per-trial policies (`act(slave9)`, `reset()`; `NativePolicy` objects run without Python).
/// `out_dir` records each trial as `{scenario name}-{seed}.mcap`. `threads` (0: all cores)
/// run the trials between policy calls.
#[pyfunction]
#[pyo3(signature = (scenario, drive, seeds, out_dir=None, policy=None, law="sm-4ch", period_s=0.02, latency_s=0.02, beta=0.5, threads=0))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_batch<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    drive: &str,
    seeds: Vec<u64>,
    out_dir: Option<PathBuf>,
    policy: Option<Py<PyAny>>,
    law: &str,
    period_s: f64,
    latency_s: f64,
    beta: f64,
    threads: usize,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let n = seeds.len();
    let scs = scenarios(scenario, n)?;
    let method = parse_law(law)?;
    crate::check_timing(period_s, latency_s, beta)?;
    let spec = drive_spec(drive, method, PolicyTiming { period_s, latency_s }, beta)?;
    let wants_policy = matches!(spec, DriveSpec::Autonomous { .. } | DriveSpec::Shared { .. });
    match (&policy, wants_policy) {
        (Some(_), false) => {
            return Err(PyValueError::new_err(format!(
                "policy is only used with drive='autonomous' or 'shared-4ch', not '{drive}'"
            )));
        }
        (None, true) => {
            return Err(PyValueError::new_err(format!("policy is required with drive='{drive}'")));
        }
        _ => {}
    }
    if n == 0 {
        return Ok(Vec::new());
    }
    let mut who = answerer(py, policy, n, method.dims())?;
    let trials: Vec<BatchTrial<'_>> = scs
        .iter()
        .zip(&seeds)
        .map(|(sc, &seed)| BatchTrial {
            scenario: sc,
            seed,
            record: out_dir.as_ref().map(|d| RecordTo {
                out: d.join(format!("{}-{seed}.mcap", sc.name)),
                metadata: metadata(sc, seed, drive),
            }),
        })
        .collect();
    let controller = ControllerConfig::default();
    let run = || sim_touch::batch::run_batch(&trials, spec, &controller, threads, &mut who);
    match py.detach(run) {
        Ok(summaries) => summaries.iter().map(|s| summary_dict(py, s)).collect(),
        Err(BatchError::Policy(e)) => Err(e),
        Err(BatchError::Trial { scenario, source, .. }) => {
            Err(PyValueError::new_err(format!("scenario {scenario}: {source}")))
        }
        Err(BatchError::Record { source, .. }) => Err(record_error(source)),
    }
}
