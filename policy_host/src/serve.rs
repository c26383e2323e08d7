//! `serve`: subscribe to `<prefix>state`, answer each frame on `<prefix>command`.
//!
//! The daemon never waits on the host (publish-subscribe with safe overflow on both
//! services): the host polls its subscriber, drains what is queued and answers only the
//! newest frame (older ones are stale: the daemon has moved on), resets the policy's
//! recurrent state when the frame's episode changes, and sleeps 200 µs when nothing came.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use ipc::{CommandFrame, PolicyClient, PolicyClientError, StateFrame};
use serde::Serialize;

use crate::backend::{self, Backend, BackendKind, DIMS, LoadError};
use crate::signals;
use crate::stats::Histogram;

const IDLE_SLEEP: Duration = Duration::from_micros(200);

/// What to serve.
#[derive(Debug, Clone)]
pub struct ServeConfig {
    /// Model folder (model.json + model.safetensors).
    pub model: PathBuf,
    /// Inference backend.
    pub backend: BackendKind,
    /// Service name prefix of the daemon (its `ipc.prefix`).
    pub prefix: String,
    /// How long to wait for the daemon's services to appear.
    pub connect_timeout: Duration,
    /// Stop after answering this many frames (0: until SIGTERM/SIGINT).
    pub max_frames: u64,
    /// The torch backend's venv (see `crate::embed::venv_path`).
    pub venv: Option<PathBuf>,
}

/// Why serving failed (before the first frame: every failure is bad input or no daemon).
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// The prefix cannot name services.
    #[error("prefix must be non-empty without spaces, got {0:?}")]
    BadPrefix(String),
    /// The model could not be loaded.
    #[error(transparent)]
    Load(#[from] LoadError),
    /// The daemon's services could not be opened (not running, or iceoryx2 refused).
    #[error(transparent)]
    Connect(PolicyClientError),
}

/// The counters printed as JSON when the host stops (the keys the Python host printed, and
/// more).
#[derive(Debug, Clone, Serialize)]
pub struct ServeReport {
    /// Command frames sent.
    pub answered: u64,
    /// Policy resets (the first frame's episode counts).
    pub episodes: u64,
    /// Slowest policy step [ms].
    pub worst_step_ms: f64,
    /// The model's method.
    pub method: String,
    /// Backend (`torch` / `native`).
    pub backend: &'static str,
    /// Median policy step [µs] (0.25 µs bins).
    pub p50_step_us: f64,
    /// 99th-percentile policy step [µs].
    pub p99_step_us: f64,
    /// State frames skipped because a newer one was queued.
    pub stale_dropped: u64,
    /// State frames not answered: a non-finite slave state or command, or a failed step.
    pub unanswered: u64,
    /// Commands iceoryx2 refused to send.
    pub send_failed: u64,
}

/// The daemon's services, or `None` when SIGTERM/SIGINT came while waiting for them.
fn connect(prefix: &str, timeout: Duration) -> Result<Option<PolicyClient>, ServeError> {
    let node = format!("bilate-policy-host-{}", std::process::id());
    match PolicyClient::open_as(&node, prefix, timeout, signals::stop_requested) {
        Ok(client) => Ok(Some(client)),
        Err(PolicyClientError::Stopped(_)) => Ok(None),
        Err(e) => Err(ServeError::Connect(e)),
    }
}

/// Loads the model, connects, calls `ready(method)` and answers frames until SIGTERM/SIGINT
/// (`crate::signals`, installed here) or `max_frames`; returns the counters (all zero when
/// stopped while waiting for the daemon).
pub fn serve(config: &ServeConfig, ready: impl FnOnce(&str)) -> Result<ServeReport, ServeError> {
    if config.prefix.is_empty() || config.prefix.chars().any(char::is_whitespace) {
        return Err(ServeError::BadPrefix(config.prefix.clone()));
    }
    signals::install();
    let mut policy = backend::load(config.backend, &config.model, config.venv.as_deref())?;
    signals::install(); // again, in case an imported package replaced the handlers
    let client = connect(&config.prefix, config.connect_timeout)?;
    let mut report = ServeReport {
        answered: 0,
        episodes: 0,
        worst_step_ms: 0.0,
        method: policy.method().to_owned(),
        backend: config.backend.as_str(),
        p50_step_us: 0.0,
        p99_step_us: 0.0,
        stale_dropped: 0,
        unanswered: 0,
        send_failed: 0,
    };
    let Some(client) = client else {
        return Ok(report); // stopped before the daemon appeared: nothing answered
    };
    ready(policy.method());
    let mut steps = Histogram::default();
    let mut episode = None;
    let mut first_error = true;
    while !signals::stop_requested()
        && (config.max_frames == 0 || report.answered < config.max_frames)
    {
        let Some(state) = client.latest_state_counting(&mut report.stale_dropped) else {
            std::thread::sleep(IDLE_SLEEP);
            continue;
        };
        match answer(policy.as_mut(), &state, &mut episode, &mut report, &mut steps) {
            Ok(Some(frame)) if client.send(&frame) => report.answered += 1,
            Ok(Some(_)) => report.send_failed += 1,
            Ok(None) => report.unanswered += 1,
            Err(e) => {
                report.unanswered += 1;
                if std::mem::take(&mut first_error) {
                    eprintln!("bilate-policy-host: warning: frame {} not answered: {e}", state.seq);
                }
            }
        }
    }
    let summary = steps.summary();
    report.worst_step_ms = summary.max_us / 1e3;
    report.p50_step_us = summary.p50_us;
    report.p99_step_us = summary.p99_us;
    Ok(report)
}

/// The command answering `state` (`None`: a non-finite slave state or command, not answered).
fn answer(
    policy: &mut dyn Backend,
    state: &StateFrame,
    episode: &mut Option<u32>,
    report: &mut ServeReport,
    steps: &mut Histogram,
) -> Result<Option<CommandFrame>, backend::StepError> {
    if *episode != Some(state.episode) {
        policy.reset()?;
        report.episodes += 1;
        *episode = Some(state.episode);
    }
    if !state.slave.iter().all(|v| v.is_finite()) {
        return Ok(None);
    }
    let start = Instant::now();
    let cmd = policy.act(&state.slave)?;
    steps.add(start.elapsed().as_nanos() as u64);
    if !cmd.iter().all(|v| v.is_finite()) {
        return Ok(None);
    }
    // Always 9 entries, as `Policy.act` returns them (6-dim models: τ = 0).
    let dims = DIMS as u32;
    Ok(Some(CommandFrame {
        seq: state.seq,
        time_ns: state.time_ns,
        episode: state.episode,
        dims,
        cmd,
    }))
}
