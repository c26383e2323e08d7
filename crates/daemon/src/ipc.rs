//! iceoryx2 services of the daemon, all under one prefix (default `bilate/`):
//!
//! | service | pattern | payload | direction |
//! |---|---|---|---|
//! | `<prefix>state` | publish-subscribe | `bilateral::StateFrame` (`bilate::StateFrame`) | daemon → clients, every policy period |
//! | `<prefix>command` | publish-subscribe | `bilateral::CommandFrame` (`bilate::CommandFrame`) | clients → daemon |
//! | `<prefix>control` | request-response | [`ControlRequest`] → [`ControlResponse`] | operator tools → daemon |
//!
//! Both pub-sub services use safe overflow (a full buffer overwrites its oldest sample), so
//! neither side ever blocks the other. Every node is created with iceoryx2's signal
//! handling disabled (the daemon owns SIGTERM/SIGINT).

use std::time::{Duration, Instant};

use bilateral::{CommandFrame, StateFrame};
use iceoryx2::node::{Node, NodeBuilder, NodeState};
use iceoryx2::port::client::Client;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::server::Server;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::{
    CallbackProgression, Config, NodeName, ServiceName, SignalHandlingMode, ipc,
};
use thiserror::Error;

use crate::config::IpcConfig;
use crate::control::{ControlRequest, ControlResponse};

/// Why an iceoryx2 node, service or port could not be set up.
#[derive(Debug, Error)]
#[error("iceoryx2: cannot {what}: {detail}")]
pub struct IpcError {
    /// What was being done (`open service bilate/state`).
    pub what: String,
    /// iceoryx2's error.
    pub detail: String,
}

fn err(what: impl Into<String>) -> impl FnOnce(&dyn std::fmt::Debug) -> IpcError {
    let what = what.into();
    move |e| IpcError { what, detail: format!("{e:?}") }
}

/// The three service names for a prefix.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    /// `<prefix>state`.
    pub state: String,
    /// `<prefix>command`.
    pub command: String,
    /// `<prefix>control`.
    pub control: String,
}

impl ServiceNames {
    /// Names under `prefix` (`bilate/` → `bilate/state`, …).
    pub fn new(prefix: &str) -> Self {
        Self {
            state: format!("{prefix}state"),
            command: format!("{prefix}command"),
            control: format!("{prefix}control"),
        }
    }
}

fn service_name(name: &str) -> Result<ServiceName, IpcError> {
    ServiceName::new(name).map_err(|e| err(format!("use service name {name:?}"))(&e))
}

/// An iceoryx2 node with signal handling disabled. iceoryx2's own log goes to stderr at
/// `Error` level unless `IOX2_LOG_LEVEL` says otherwise.
pub fn node(name: &str) -> Result<Node<ipc::Service>, IpcError> {
    static LOG_LEVEL: std::sync::Once = std::sync::Once::new();
    LOG_LEVEL.call_once(|| {
        iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error)
    });
    let node_name = NodeName::new(name).map_err(|e| err(format!("use node name {name:?}"))(&e))?;
    NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| err("create a node")(&e))
}

/// What [`sweep_dead_nodes`] found.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SweepReport {
    /// Dead nodes found (processes that ended without cleaning up, e.g. `kill -9`).
    pub dead: u64,
    /// Dead nodes whose stale resources were removed.
    pub cleaned: u64,
    /// Dead nodes that could not be cleaned (no permission, or being cleaned elsewhere).
    pub failed: u64,
}

/// Removes the shared-memory resources that dead nodes (killed processes) left behind, and
/// the dead nodes' ports from every service, so services can be reopened cleanly.
pub fn sweep_dead_nodes(node: &Node<ipc::Service>) -> SweepReport {
    let mut dead = 0;
    let _ = Node::<ipc::Service>::list(Config::global_config(), |state| {
        if matches!(state, NodeState::Dead(_)) {
            dead += 1;
        }
        CallbackProgression::Continue
    });
    let c = node.try_cleanup_dead_nodes();
    SweepReport { dead, cleaned: c.cleanups, failed: c.failed_cleanups }
}

/// The loop's side of the policy services, non-blocking.
pub trait PolicyIo {
    /// Publishes one state frame; `false` when it could not (never blocks).
    fn publish_state(&mut self, frame: &StateFrame) -> bool;
    /// The next received command frame, if any (never blocks).
    fn receive_command(&mut self) -> Option<CommandFrame>;
    /// Command frames received from iceoryx2 but dropped before the loop saw them (a client
    /// sending faster than the loop takes them). Frames iceoryx2 itself overwrote in the
    /// subscriber buffer (safe overflow) are not visible to the daemon and not counted.
    fn commands_overflowed(&self) -> u64 {
        0
    }
}

/// No IPC (tests, or a loop without clients).
#[derive(Debug, Default)]
pub struct NullIo;

impl PolicyIo for NullIo {
    fn publish_state(&mut self, _: &StateFrame) -> bool {
        true
    }
    fn receive_command(&mut self) -> Option<CommandFrame> {
        None
    }
}

/// The daemon's `state` publisher and `command` subscriber.
pub struct IceoryxPolicyIo {
    publisher: Publisher<ipc::Service, StateFrame, ()>,
    subscriber: Subscriber<ipc::Service, CommandFrame, ()>,
    // Last: the ports must drop before their node.
    _node: Node<ipc::Service>,
}

impl IceoryxPolicyIo {
    /// Creates (or opens) both services under `config.prefix` and the two ports, on a node
    /// of its own named `node_name`.
    pub fn open(config: &IpcConfig, node_name: &str) -> Result<Self, IpcError> {
        let names = ServiceNames::new(&config.prefix);
        let node = node(node_name)?;
        let clients = config.max_clients;
        let state = node
            .service_builder(&service_name(&names.state)?)
            .publish_subscribe::<StateFrame>()
            .enable_safe_overflow(true)
            .max_publishers(2)
            .max_subscribers(clients)
            .max_nodes(clients + 4)
            .subscriber_max_buffer_size(4)
            .history_size(1)
            .open_or_create()
            .map_err(|e| err(format!("open service {}", names.state))(&e))?;
        let command = node
            .service_builder(&service_name(&names.command)?)
            .publish_subscribe::<CommandFrame>()
            .enable_safe_overflow(true)
            .max_publishers(clients)
            .max_subscribers(2)
            .max_nodes(clients + 4)
            .subscriber_max_buffer_size(config.command_buffer)
            .history_size(0)
            .open_or_create()
            .map_err(|e| err(format!("open service {}", names.command))(&e))?;
        let publisher = state
            .publisher_builder()
            .create()
            .map_err(|e| err(format!("create the publisher of {}", names.state))(&e))?;
        let subscriber =
            command
                .subscriber_builder()
                .buffer_size(config.command_buffer)
                .create()
                .map_err(|e| err(format!("create the subscriber of {}", names.command))(&e))?;
        Ok(Self { publisher, subscriber, _node: node })
    }
}

impl PolicyIo for IceoryxPolicyIo {
    fn publish_state(&mut self, frame: &StateFrame) -> bool {
        match self.publisher.loan_uninit() {
            Ok(sample) => sample.write_payload(*frame).send().is_ok(),
            Err(_) => false,
        }
    }

    fn receive_command(&mut self) -> Option<CommandFrame> {
        match self.subscriber.receive() {
            Ok(Some(sample)) => Some(*sample.payload()),
            _ => None,
        }
    }
}

/// The control server (daemon side).
pub struct ControlServer {
    server: Server<ipc::Service, ControlRequest, (), ControlResponse, ()>,
    node: Node<ipc::Service>,
}

impl ControlServer {
    /// Creates the control service under `prefix` on `node`.
    pub fn open(node: Node<ipc::Service>, prefix: &str) -> Result<Self, IpcError> {
        let name = ServiceNames::new(prefix).control;
        let service = node
            .service_builder(&service_name(&name)?)
            .request_response::<ControlRequest, ControlResponse>()
            .max_clients(16)
            .max_servers(1)
            .max_nodes(20)
            .open_or_create()
            .map_err(|e| err(format!("open service {name}"))(&e))?;
        let server = service
            .server_builder()
            .create()
            .map_err(|e| err(format!("create the server of {name}"))(&e))?;
        Ok(Self { server, node })
    }

    /// The node the server lives on (for sweeping dead nodes).
    pub fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }

    /// Answers every pending request with `handle`; returns how many (never blocks except
    /// inside `handle`).
    pub fn poll(&self, mut handle: impl FnMut(&ControlRequest) -> ControlResponse) -> usize {
        let mut n = 0;
        while let Ok(Some(active)) = self.server.receive() {
            let response = handle(active.payload());
            let _ = active.send_copy(response);
            n += 1;
        }
        n
    }
}

/// A control client (tools, tests).
pub struct ControlClient {
    client: Client<ipc::Service, ControlRequest, (), ControlResponse, ()>,
    _node: Node<ipc::Service>,
}

/// Why a control request got no answer.
#[derive(Debug, Error)]
pub enum ControlClientError {
    /// Setting up the client failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// Sending failed.
    #[error("cannot send the control request: {0}")]
    Send(String),
    /// No answer in time.
    #[error("no answer from the daemon within {0:?}")]
    Timeout(Duration),
}

impl ControlClient {
    /// Opens the control service under `prefix`, waiting up to `timeout` for the daemon to
    /// create it.
    pub fn open(prefix: &str, timeout: Duration) -> Result<Self, ControlClientError> {
        let name = ServiceNames::new(prefix).control;
        let node = node(&format!("bilated-ctl-{}", std::process::id()))?;
        let start = Instant::now();
        let service = loop {
            match node
                .service_builder(&service_name(&name)?)
                .request_response::<ControlRequest, ControlResponse>()
                .open()
            {
                Ok(s) => break s,
                Err(e) if start.elapsed() >= timeout => {
                    return Err(err(format!("open service {name}"))(&e).into());
                }
                Err(_) => std::thread::sleep(Duration::from_millis(20)),
            }
        };
        let client = service
            .client_builder()
            .create()
            .map_err(|e| err(format!("create a client of {name}"))(&e))?;
        Ok(Self { client, _node: node })
    }

    /// Sends `request` and waits up to `timeout` for the answer.
    pub fn request(
        &self,
        request: &ControlRequest,
        timeout: Duration,
    ) -> Result<ControlResponse, ControlClientError> {
        let pending = self
            .client
            .send_copy(*request)
            .map_err(|e| ControlClientError::Send(format!("{e:?}")))?;
        let start = Instant::now();
        loop {
            if let Ok(Some(response)) = pending.receive() {
                return Ok(*response.payload());
            }
            if start.elapsed() >= timeout {
                return Err(ControlClientError::Timeout(timeout));
            }
            std::thread::sleep(Duration::from_micros(500));
        }
    }
}

/// Why [`PolicyClient::open`] gave up.
#[derive(Debug, Error)]
pub enum PolicyClientError {
    /// iceoryx2 refused the node, a service name or a port.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The daemon's service did not appear within the timeout.
    #[error(
        "service {service} not found within {timeout_s} s: is bilated running with ipc.prefix = {prefix:?}?"
    )]
    NotFound {
        /// The service waited for.
        service: String,
        /// Its prefix.
        prefix: String,
        /// The timeout [s].
        timeout_s: f64,
    },
    /// The caller's stop condition became true while waiting.
    #[error("stopped while waiting for service {0}")]
    Stopped(String),
}

/// A policy client's side: `state` subscriber and `command` publisher (the policy host,
/// examples, benches).
pub struct PolicyClient {
    /// Receives state frames.
    pub subscriber: Subscriber<ipc::Service, StateFrame, ()>,
    /// Sends command frames.
    pub publisher: Publisher<ipc::Service, CommandFrame, ()>,
    _node: Node<ipc::Service>,
}

impl PolicyClient {
    /// Opens the daemon's `state` and `command` services under `prefix` (waiting up to
    /// `timeout` for them to exist).
    pub fn open(prefix: &str, timeout: Duration) -> Result<Self, PolicyClientError> {
        Self::open_as(&format!("bilate-client-{}", std::process::id()), prefix, timeout, || false)
    }

    /// [`PolicyClient::open`] on a node named `node_name`, giving up early (`Stopped`) when
    /// `stop()` turns true while waiting (e.g. a SIGTERM flag).
    pub fn open_as(
        node_name: &str,
        prefix: &str,
        timeout: Duration,
        stop: impl Fn() -> bool,
    ) -> Result<Self, PolicyClientError> {
        let names = ServiceNames::new(prefix);
        let node = node(node_name)?;
        let start = Instant::now();
        let retry = |service: &str| {
            if stop() {
                Err(PolicyClientError::Stopped(service.to_owned()))
            } else if start.elapsed() >= timeout {
                Err(PolicyClientError::NotFound {
                    service: service.to_owned(),
                    prefix: prefix.to_owned(),
                    timeout_s: timeout.as_secs_f64(),
                })
            } else {
                std::thread::sleep(Duration::from_millis(20));
                Ok(())
            }
        };
        let state = loop {
            match node
                .service_builder(&service_name(&names.state)?)
                .publish_subscribe::<StateFrame>()
                .open()
            {
                Ok(s) => break s,
                Err(_) => retry(&names.state)?,
            }
        };
        let command = loop {
            match node
                .service_builder(&service_name(&names.command)?)
                .publish_subscribe::<CommandFrame>()
                .open()
            {
                Ok(s) => break s,
                Err(_) => retry(&names.command)?,
            }
        };
        let subscriber = state
            .subscriber_builder()
            .create()
            .map_err(|e| err("create a state subscriber")(&e))?;
        let publisher = command
            .publisher_builder()
            .create()
            .map_err(|e| err("create a command publisher")(&e))?;
        Ok(Self { subscriber, publisher, _node: node })
    }

    /// The next state frame received, oldest first, if any (never blocks).
    pub fn next_state(&self) -> Option<StateFrame> {
        match self.subscriber.receive() {
            Ok(Some(sample)) => Some(*sample.payload()),
            _ => None,
        }
    }

    /// The newest state frame received since the last call, if any (older ones skipped).
    pub fn latest_state(&self) -> Option<StateFrame> {
        self.latest_state_counting(&mut 0)
    }

    /// [`PolicyClient::latest_state`], adding the number of older frames skipped to `skipped`.
    pub fn latest_state_counting(&self, skipped: &mut u64) -> Option<StateFrame> {
        let mut latest = None;
        while let Some(s) = self.next_state() {
            if latest.is_some() {
                *skipped += 1;
            }
            latest = Some(s);
        }
        latest
    }

    /// Sends one command frame.
    pub fn send(&self, frame: &CommandFrame) -> bool {
        self.publisher.send_copy(*frame).is_ok()
    }
}

/// The policy services on a thread of their own, met through wait-free SPSC rings, so the
/// loop thread makes no iceoryx2 call at all: iceoryx2 0.10 allocates a small shared-state
/// block on the heap for every loaned sample (`ChunkMutSharedState::new`), i.e. on every
/// publish. The loop wakes the I/O thread (unpark) when it queues a state; the thread also
/// forwards received commands every `poll` interval (the loop reads commands once per
/// period either way).
pub struct ThreadedPolicyIo {
    states: rtrb::Producer<StateFrame>,
    commands: rtrb::Consumer<CommandFrame>,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    overflowed: std::sync::Arc<std::sync::atomic::AtomicU64>,
    handle: Option<std::thread::JoinHandle<()>>,
}

impl ThreadedPolicyIo {
    /// Starts the I/O thread with [`IceoryxPolicyIo::open`]`(config, node_name)`.
    pub fn spawn(config: &IpcConfig, node_name: &str, poll: Duration) -> Result<Self, IpcError> {
        use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
        let (states, mut state_rx) = rtrb::RingBuffer::<StateFrame>::new(16);
        let (mut command_tx, commands) = rtrb::RingBuffer::<CommandFrame>::new(64);
        let stop = std::sync::Arc::new(AtomicBool::new(false));
        let overflowed = std::sync::Arc::new(AtomicU64::new(0));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let (config, node_name, thread_stop, thread_overflowed) = (
            config.clone(),
            node_name.to_string(),
            std::sync::Arc::clone(&stop),
            std::sync::Arc::clone(&overflowed),
        );
        let handle = std::thread::Builder::new()
            .name("bilated-ipc".into())
            .spawn(move || {
                let mut io = match IceoryxPolicyIo::open(&config, &node_name) {
                    Ok(io) => {
                        let _ = ready_tx.send(Ok(()));
                        io
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        return;
                    }
                };
                while !thread_stop.load(Ordering::Relaxed) {
                    while let Ok(frame) = state_rx.pop() {
                        io.publish_state(&frame);
                    }
                    while let Some(frame) = io.receive_command() {
                        // A full ring (a flooding client, or a stalled loop) drops the
                        // newest frame and counts it; the loop counts what it receives.
                        if command_tx.push(frame).is_err() {
                            thread_overflowed.fetch_add(1, Ordering::Relaxed);
                        }
                    }
                    // Woken at once by `publish_state` (unpark), else every `poll`.
                    std::thread::park_timeout(poll);
                }
            })
            .map_err(|e| IpcError { what: "spawn the I/O thread".into(), detail: e.to_string() })?;
        match ready_rx.recv() {
            Ok(Ok(())) => Ok(Self { states, commands, stop, overflowed, handle: Some(handle) }),
            Ok(Err(e)) => Err(e),
            Err(_) => {
                Err(IpcError { what: "start the I/O thread".into(), detail: "it ended".into() })
            }
        }
    }
}

impl PolicyIo for ThreadedPolicyIo {
    fn publish_state(&mut self, frame: &StateFrame) -> bool {
        let ok = self.states.push(*frame).is_ok();
        // A futex wake when the I/O thread sleeps; never blocks, never allocates.
        if let Some(h) = &self.handle {
            h.thread().unpark();
        }
        ok
    }

    fn receive_command(&mut self) -> Option<CommandFrame> {
        self.commands.pop().ok()
    }

    fn commands_overflowed(&self) -> u64 {
        self.overflowed.load(std::sync::atomic::Ordering::Relaxed)
    }
}

impl Drop for ThreadedPolicyIo {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            h.thread().unpark();
            let _ = h.join();
        }
    }
}
