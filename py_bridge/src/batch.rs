//! `run_batch`: N lock-step trials stepped together (`sim_touch::Trial`), so a policy can
//! answer all of them in one batched call per policy period. Between policy periods the
//! trials run without the GIL, split over worker threads; each trial is independent and
//! seeded, so the results do not depend on the thread count.

use std::path::PathBuf;

use bilateral::{CommandFrame, ControllerConfig, Method, Mode, StateFrame};
use pyo3::{exceptions::PyValueError, prelude::*, types::PyDict};
use sim_touch::{
    DriveSpec, Policy, PolicyTiming, Scenario, Trial, TrialSink, record::McapTrialSink,
};

use crate::{PyNativePolicy, PyPolicy, finish, load_scenario, parse_law, sink_for, summary_dict};

/// How the trials' policy is called.
enum Answerer {
    /// No policy (teleoperation, hold).
    Nobody,
    /// One object: `act_batch(slaves) -> N commands`, optionally `reset(n)`.
    Batched(Py<PyAny>),
    /// One policy per trial.
    PerTrial(Vec<TrialPolicy>),
}

enum TrialPolicy {
    /// A Python object with `act(slave9)`.
    Py(PyPolicy),
    /// `bilate_sim.NativePolicy`: stepped in Rust, no Python call.
    Native(Py<PyNativePolicy>),
}

/// One trial of the batch.
struct Slot {
    trial: Trial,
    sink: Option<McapTrialSink>,
    out: Option<PathBuf>,
    /// The frame awaiting an answer this round, and the last one sent (ended trials repeat it).
    frame: Option<StateFrame>,
    last_slave: [f64; 9],
}

/// Removes the files of a batch that failed, so no half-written recording is left behind.
fn discard(slots: Vec<Slot>) {
    for s in slots {
        drop(s.sink);
        if let Some(p) = s.out {
            let _ = std::fs::remove_file(p);
        }
    }
}

/// Advances every unfinished trial to its next policy frame, over `threads` threads.
fn advance_all(slots: &mut [Slot], threads: usize) {
    let advance = |chunk: &mut [Slot]| {
        for s in chunk {
            if s.trial.is_done() {
                s.frame = None;
                continue;
            }
            s.frame = s.trial.advance(s.sink.as_mut().map(|k| k as &mut dyn TrialSink));
            if let Some(f) = &s.frame {
                s.last_slave = f.slave;
            }
        }
    };
    let per = slots.len().div_ceil(threads.max(1)).max(1);
    if threads <= 1 || slots.len() <= 1 {
        advance(slots);
        return;
    }
    std::thread::scope(|scope| {
        for chunk in slots.chunks_mut(per) {
            scope.spawn(move || advance(chunk));
        }
    });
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

/// Answers this round's frames.
fn answer_all(py: Python<'_>, slots: &mut [Slot], who: &mut Answerer, dims: u32) -> PyResult<()> {
    match who {
        Answerer::Nobody => Ok(()),
        Answerer::Batched(obj) => {
            let rows: Vec<Vec<f64>> = slots.iter().map(|s| s.last_slave.to_vec()).collect();
            let out = obj.bind(py).call_method1("act_batch", (rows,))?;
            let cmds: Vec<Vec<f64>> = out.extract().map_err(|_| {
                PyValueError::new_err(
                    "policy.act_batch must return a sequence of sequences of numbers",
                )
            })?;
            if cmds.len() != slots.len() {
                return Err(PyValueError::new_err(format!(
                    "policy.act_batch returned {} commands for {} trials",
                    cmds.len(),
                    slots.len()
                )));
            }
            for (i, (s, v)) in slots.iter_mut().zip(&cmds).enumerate() {
                if let Some(f) = s.frame.take() {
                    let c = command_of(&f, dims, v, i)?;
                    s.trial.answer(c);
                }
            }
            Ok(())
        }
        Answerer::PerTrial(policies) => {
            for (s, p) in slots.iter_mut().zip(policies.iter_mut()) {
                let Some(f) = s.frame.take() else { continue };
                let c = match p {
                    TrialPolicy::Py(p) => {
                        let c = p.command(&f);
                        if let Some(e) = p.error.take() {
                            return Err(e);
                        }
                        c
                    }
                    TrialPolicy::Native(n) => {
                        let mut n = n.bind(py).borrow_mut();
                        command_of(&f, dims, &n.inner.step(&f.slave), 0)?
                    }
                };
                s.trial.answer(c);
            }
            Ok(())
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
        return Ok(Answerer::Batched(obj));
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
    Ok(Answerer::PerTrial(out))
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
    let dims = method.dims();
    let mut who = answerer(py, policy, n, dims)?;
    let controller = ControllerConfig::default();
    let mut slots: Vec<Slot> = Vec::with_capacity(n);
    for (sc, &seed) in scs.iter().zip(&seeds) {
        let out = out_dir.as_ref().map(|d| d.join(format!("{}-{seed}.mcap", sc.name)));
        let sink = match out.as_deref().map(|p| sink_for(p, sc, seed, drive)).transpose() {
            Ok(s) => s,
            Err(e) => {
                discard(slots);
                return Err(e);
            }
        };
        let trial = match Trial::new(sc, spec, seed, &controller) {
            Ok(t) => t,
            Err(e) => {
                drop(sink);
                out.as_deref().map(std::fs::remove_file);
                discard(slots);
                return Err(PyValueError::new_err(format!("scenario {}: {e}", sc.name)));
            }
        };
        slots.push(Slot { trial, sink, out, frame: None, last_slave: [0.0; 9] });
    }
    let threads = match threads {
        0 => std::thread::available_parallelism().map_or(1, |t| t.get()),
        t => t,
    };
    loop {
        py.detach(|| advance_all(&mut slots, threads));
        if slots.iter().all(|s| s.frame.is_none()) {
            break;
        }
        if let Err(e) = answer_all(py, &mut slots, &mut who, dims) {
            discard(slots);
            return Err(e);
        }
    }
    let mut results = Vec::with_capacity(n);
    let mut finished = Vec::with_capacity(n);
    for mut s in slots {
        let summary = s.trial.finish(s.sink.as_mut().map(|k| k as &mut dyn TrialSink));
        finished.push((summary, s.sink, s.out));
    }
    let mut failure = None;
    for (summary, sink, out) in finished {
        if let (Some(sink), Some(p)) = (sink, &out) {
            if let Err(e) = finish(sink, p) {
                failure.get_or_insert(e);
            }
        }
        results.push(summary_dict(py, &summary)?);
    }
    match failure {
        Some(e) => Err(e),
        None => Ok(results),
    }
}
