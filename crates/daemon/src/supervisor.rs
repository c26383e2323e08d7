//! The daemon's process structure around the loop. Two threads:
//!
//! - `bilated-rt`: real-time set-up ([`rt::apply`]), its own iceoryx2 node with the `state`
//!   publisher and `command` subscriber, the backend, the controller, then [`RtLoop::run`].
//! - the calling thread (control, normal priority): sweeps stale iceoryx2 resources of dead
//!   nodes (at start and every few seconds), serves `<prefix>control`, opens and closes
//!   recordings (disk work never happens on the loop thread), refills the event-string
//!   pool, and talks to systemd (`READY=1` after the first loop iteration, `WATCHDOG=1` only
//!   while iterations progress, `STOPPING=1`).
//!
//! The two meet only through wait-free SPSC rings (the mailbox) and atomics.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::thread;
use std::time::{Duration, Instant};

use bilateral::{Arbiter, BilateralController, ControllerConfigError, Method};
use ipc::{
    ControlError, ControlRequest, ControlResponse, ControlServer, ControlServerError,
    IceoryxPolicyIo, LoopStatus, NodeError, PolicyIo, PolicyIoOpenError, RequestKind, SweepReport,
};
use recorder::{RecordSink, Recorder, RecorderReport, RunMetadata, StartError, WriterStatus};
use thiserror::Error;

use crate::access;
use crate::backend;
use crate::clock::MonotonicClock;
use crate::config::{DaemonConfig, ModeName};
use crate::events::{self, EventPoolFiller};
use crate::io_thread::{IoThreadConfig, IoThreadError, ThreadedPolicyIo};
use crate::notify::{self, Notifier};
use crate::rt::{self, RtReport};
use crate::rt_loop::{
    self, LoopOutcome, LoopReply, LoopRequest, LoopSettings, LoopShared, MailboxClient, RtLoop,
};

mod control;

/// Why the daemon could not run.
#[derive(Debug, Error)]
pub enum RunError {
    /// The control thread's iceoryx2 node could not be created.
    #[error(transparent)]
    Node(#[from] NodeError),
    /// The control service could not be created.
    #[error(transparent)]
    ControlService(#[from] ControlServerError),
    /// The policy services could not be created (on the loop thread).
    #[error(transparent)]
    PolicyServices(#[from] PolicyIoOpenError),
    /// The policy services' I/O thread could not start.
    #[error(transparent)]
    IoThread(#[from] IoThreadError),
    /// The first recording could not start.
    #[error("{}: cannot start recording: {source}", path.display())]
    Recorder {
        /// The file.
        path: PathBuf,
        /// Why.
        source: StartError,
    },
    /// The recording directory cannot be created.
    #[error("{}: cannot create the recording directory: {source}", path.display())]
    RecordingDir {
        /// The directory.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The controller refused its configuration.
    #[error(transparent)]
    Controller(#[from] ControllerConfigError),
    /// The loop thread could not be spawned.
    #[error("cannot spawn the loop thread: {0}")]
    Spawn(#[source] std::io::Error),
    /// The loop thread panicked (a bug).
    #[error("the loop thread panicked")]
    LoopPanicked,
}

/// How long to run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Stop after this many seconds of loop time (iterations = duration / period).
    pub duration_s: Option<f64>,
}

/// One closed recording.
#[derive(Debug)]
pub struct RecordingReport {
    /// The file (the first one, for a rotated set).
    pub path: PathBuf,
    /// What the recorder says.
    pub report: Option<RecorderReport>,
}

/// What a run did.
#[derive(Debug)]
pub struct RunReport {
    /// The loop's outcome.
    pub outcome: LoopOutcome,
    /// Recordings closed during and at the end of the run.
    pub recordings: Vec<RecordingReport>,
    /// Dead iceoryx2 nodes swept at start.
    pub sweep: SweepReport,
    /// Real-time set-up.
    pub rt: RtReport,
}

struct Recording {
    recorder: Recorder,
    path: PathBuf,
}

struct Control<'a> {
    config: &'a DaemonConfig,
    mailbox: MailboxClient,
    shared: Arc<LoopShared>,
    recording: Option<Recording>,
    closed: Vec<RecordingReport>,
    file_counter: u32,
    stale_replies: usize,
    last_status: LoopStatus,
    recording_failures: u64,
}

/// Runs the daemon until `stop` is set (SIGTERM/SIGINT) or the duration is over.
pub fn run(
    config: &DaemonConfig,
    options: &RunOptions,
    stop: &'static AtomicBool,
) -> Result<RunReport, RunError> {
    let ctl_node = ipc::node(&format!("bilated-{}", std::process::id()))?;
    let sweep = ipc::sweep_dead_nodes(&ctl_node);
    if sweep.dead > 0 {
        eprintln!(
            "bilated: removed the stale iceoryx2 resources of {} dead node(s) ({} could not be removed)",
            sweep.cleaned, sweep.failed
        );
    }
    // The first node of a domain creates iceoryx2's world-accessible management segment:
    // restrict it before any service exists (docs/security.md).
    let access = access::restrict_shared_memory();
    for path in &access.foreign_open {
        eprintln!(
            "bilated: warning: {} is accessible to every user and owned by another one; only its owner (or root) can restrict it (docs/security.md)",
            path.display()
        );
    }
    let server = ControlServer::open(ctl_node, &config.ipc.prefix)?;
    let (mailbox, mailbox_client) = rt_loop::mailbox();
    let shared = Arc::new(LoopShared::default());
    let (pool, mut filler) = events::pool(64);
    let mut control = Control {
        config,
        mailbox: mailbox_client,
        shared: Arc::clone(&shared),
        recording: None,
        closed: Vec::new(),
        file_counter: 0,
        stale_replies: 0,
        last_status: LoopStatus::default(),
        recording_failures: 0,
    };
    let mut first_sink = None;
    if config.recording.start {
        let (recording, sink) = control.open_recording(None)?;
        control.recording = Some(recording);
        first_sink = Some(sink);
    }

    let period_s = config.control.period_s;
    let max_iterations = options.duration_s.map(|d| (d / period_s).round().max(0.0) as u64);
    let (ready_tx, ready_rx) = mpsc::channel::<Result<RtReport, RunError>>();
    let loop_config = config.clone();
    let loop_shared = Arc::clone(&shared);
    let handle = thread::Builder::new()
        .name("bilated-rt".into())
        .stack_size(4 << 20)
        .spawn(move || -> Option<(LoopOutcome, Option<RecordSink>)> {
            let mut rt_report = rt::apply(&loop_config.rt);
            let built =
                build_loop(&loop_config, &mut rt_report, mailbox, pool, first_sink, loop_shared);
            let mut rt_loop = match built {
                Ok(l) => l,
                Err(e) => {
                    let _ = ready_tx.send(Err(e));
                    return None;
                }
            };
            let _ = ready_tx.send(Ok(rt_report));
            let outcome = rt_loop.run(&mut MonotonicClock, stop, max_iterations);
            Some((outcome, rt_loop.take_sink()))
        })
        .map_err(RunError::Spawn)?;
    let rt_report = match ready_rx.recv() {
        Ok(Ok(r)) => r,
        Ok(Err(e)) => {
            let _ = handle.join();
            control.finish_recording();
            return Err(e);
        }
        Err(_) => return Err(RunError::LoopPanicked),
    };
    for w in &rt_report.warnings {
        eprintln!("{w}");
    }

    control.serve(&server, &mut filler, &handle);

    let joined = handle.join().map_err(|_| RunError::LoopPanicked)?;
    let (mut outcome, sink) = joined.ok_or(RunError::LoopPanicked)?;
    control.drain_replies();
    drop(sink);
    control.finish_recording();
    outcome.status.recording_failures = control.recording_failures;
    Ok(RunReport { outcome, recordings: control.closed, sweep, rt: rt_report })
}

/// Builds the loop on the loop thread, after [`rt::apply`] (`rt`: what it achieved; the I/O
/// thread's warning, if any, is added to it).
fn build_loop(
    config: &DaemonConfig,
    rt: &mut RtReport,
    mailbox: rt_loop::Mailbox,
    pool: events::EventPool,
    sink: Option<RecordSink>,
    shared: Arc<LoopShared>,
) -> Result<RtLoop, RunError> {
    let node_name = format!("bilated-rt-{}", std::process::id());
    let io: Box<dyn PolicyIo> = if config.ipc.io_thread {
        // Spawned by the loop thread, it would inherit the loop's SCHED_FIFO priority and
        // could delay the loop on a shared CPU: one below it, or normal with a normal loop.
        let io_config = IoThreadConfig {
            poll: Duration::from_micros(config.ipc.io_poll_us),
            fifo_priority: rt.fifo.then(|| (config.rt.priority - 1).max(1)),
        };
        let io = ThreadedPolicyIo::spawn(&config.ipc.policy_services(), &node_name, io_config)?;
        rt.warnings.extend(io.warning().map(str::to_owned));
        Box::new(io)
    } else {
        Box::new(IceoryxPolicyIo::open(&config.ipc.policy_services(), &node_name)?)
    };
    let mut backend = backend::build(&config.backend);
    let (theta_m, theta_s) = backend.measure();
    let l = &config.control;
    let mode = l.mode.to_mode(l.method);
    let mut controller = BilateralController::new(config.controller, mode, theta_m, theta_s)?;
    controller.warm_start_gravity();
    let arbiter =
        Arbiter::new(config.controller.safety, config.staleness(), config.watchdog.seq_window);
    let period_ns = (l.period_s * 1e9).round() as u64;
    let settings = LoopSettings {
        period_ns,
        policy_every_n: config.policy_every_n(),
        stats_every_n: ((l.stats_window_s / l.period_s).round() as u64).max(1),
        world_every_n: u64::from(config.recording.world_every_n),
        mode: l.mode,
        method: l.method,
        max_commands_per_iteration: config.ipc.command_buffer + 2,
    };
    Ok(RtLoop::new(settings, backend, controller, arbiter, io, Some(mailbox), pool, sink, shared))
}

/// An error and its sources on one line (`…: write failed: I/O error…: No space left on
/// device (os error 28)`).
pub fn error_chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        let part = s.to_string();
        if !text.contains(&part) {
            text.push_str(": ");
            text.push_str(&part);
        }
        source = s.source();
    }
    text
}

/// The run metadata written into every recording.
pub fn run_metadata(config: &DaemonConfig) -> RunMetadata {
    let l = &config.control;
    let sim = &config.backend.sim;
    let environment = toml::to_string(&sim.environment).unwrap_or_default();
    RunMetadata {
        seed: 0,
        method: if l.mode == ModeName::Autonomous { l.method.name().into() } else { String::new() },
        mode: l.mode.name().into(),
        scenario_name: format!("sim/{}", environment.trim().trim_matches('"')),
        code_version: env!("CARGO_PKG_VERSION").into(),
        period_s: l.period_s,
        scenario_toml: toml::to_string(&config.backend).unwrap_or_default(),
        config_toml: config.to_toml(),
        extra: [
            ("ipc_prefix".to_string(), config.ipc.prefix.clone()),
            ("host".to_string(), "bilated".to_string()),
        ]
        .into(),
    }
}
