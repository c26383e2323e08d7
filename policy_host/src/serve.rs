//! `serve`: subscribe to `<prefix>state`, answer each frame on `<prefix>command`.
//!
//! The daemon never waits on the host (publish-subscribe with safe overflow on both
//! services): the host polls its subscriber, drains what is queued and answers only the
//! newest frame (older ones are stale: the daemon has moved on), resets the policy's
//! recurrent state when the frame's episode changes, and sleeps 200 µs when nothing came.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use bilateral::{CommandFrame, StateFrame};
use iceoryx2::node::Node;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::{
    LogLevel, NodeBuilder, NodeName, ServiceName, SignalHandlingMode, ipc,
    set_log_level_from_env_or,
};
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
    /// The daemon's service did not appear in time.
    #[error(
        "service {service} not found within {timeout_s} s: is bilated running with ipc.prefix = {prefix:?}?"
    )]
    NotRunning {
        /// The service waited for.
        service: String,
        /// Its prefix.
        prefix: String,
        /// The timeout [s].
        timeout_s: f64,
    },
    /// iceoryx2 refused a node, service name or port.
    #[error("iceoryx2: cannot {what}: {detail}")]
    Ipc {
        /// What was being done.
        what: String,
        /// iceoryx2's error.
        detail: String,
    },
}

fn ipc_err(what: impl Into<String>) -> impl FnOnce(&dyn std::fmt::Debug) -> ServeError {
    let what = what.into();
    move |e| ServeError::Ipc { what, detail: format!("{e:?}") }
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

struct Ports {
    subscriber: Subscriber<ipc::Service, StateFrame, ()>,
    publisher: Publisher<ipc::Service, CommandFrame, ()>,
    _node: Node<ipc::Service>,
}

/// The ports, or `None` when SIGTERM/SIGINT came while waiting for the daemon.
fn connect(prefix: &str, timeout: Duration) -> Result<Option<Ports>, ServeError> {
    set_log_level_from_env_or(LogLevel::Error);
    let name = format!("bilate-policy-host-{}", std::process::id());
    let node_name = NodeName::new(&name).map_err(|e| ipc_err("use the node name")(&e))?;
    let node = NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| ipc_err("create a node")(&e))?;
    let start = Instant::now();
    let wait = |service: &str| {
        if signals::stop_requested() {
            return Err(None);
        }
        if start.elapsed() >= timeout {
            Err(Some(ServeError::NotRunning {
                service: service.to_owned(),
                prefix: prefix.to_owned(),
                timeout_s: timeout.as_secs_f64(),
            }))
        } else {
            std::thread::sleep(Duration::from_millis(20));
            Ok(())
        }
    };
    let service_name = |name: &str| {
        ServiceName::new(name).map_err(|e| ipc_err(format!("use service name {name:?}"))(&e))
    };
    let (state_name, command_name) = (format!("{prefix}state"), format!("{prefix}command"));
    let state = loop {
        match node
            .service_builder(&service_name(&state_name)?)
            .publish_subscribe::<StateFrame>()
            .open()
        {
            Ok(s) => break s,
            Err(_) => match wait(&state_name) {
                Ok(()) => {}
                Err(None) => return Ok(None),
                Err(Some(e)) => return Err(e),
            },
        }
    };
    let command = loop {
        match node
            .service_builder(&service_name(&command_name)?)
            .publish_subscribe::<CommandFrame>()
            .open()
        {
            Ok(s) => break s,
            Err(_) => match wait(&command_name) {
                Ok(()) => {}
                Err(None) => return Ok(None),
                Err(Some(e)) => return Err(e),
            },
        }
    };
    let subscriber = state
        .subscriber_builder()
        .create()
        .map_err(|e| ipc_err(format!("create the subscriber of {state_name}"))(&e))?;
    let publisher = command
        .publisher_builder()
        .create()
        .map_err(|e| ipc_err(format!("create the publisher of {command_name}"))(&e))?;
    Ok(Some(Ports { subscriber, publisher, _node: node }))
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
    let ports = connect(&config.prefix, config.connect_timeout)?;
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
    let Some(ports) = ports else {
        return Ok(report); // stopped before the daemon appeared: nothing answered
    };
    ready(policy.method());
    let mut steps = Histogram::default();
    let mut episode = None;
    let mut first_error = true;
    while !signals::stop_requested()
        && (config.max_frames == 0 || report.answered < config.max_frames)
    {
        let Some(state) = newest(&ports.subscriber, &mut report.stale_dropped) else {
            std::thread::sleep(IDLE_SLEEP);
            continue;
        };
        match answer(policy.as_mut(), &state, &mut episode, &mut report, &mut steps) {
            Ok(Some(frame)) => match ports.publisher.send_copy(frame) {
                Ok(_) => report.answered += 1,
                Err(_) => report.send_failed += 1,
            },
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

/// Drains the subscriber; the newest frame, counting the older ones as dropped.
fn newest(
    subscriber: &Subscriber<ipc::Service, StateFrame, ()>,
    dropped: &mut u64,
) -> Option<StateFrame> {
    let mut newest = None;
    while let Ok(Some(sample)) = subscriber.receive() {
        if newest.is_some() {
            *dropped += 1;
        }
        newest = Some(*sample.payload());
    }
    newest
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
