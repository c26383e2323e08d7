//! The policy services on an I/O thread of their own (`bilated-ipc`): the loop thread meets
//! it through wait-free SPSC rings and makes no iceoryx2 call (`ipc.io_thread`). The services
//! and ports themselves are the `ipc` crate's; how the thread sleeps and at which priority is
//! [`wake`]'s.

mod wake;

use std::os::fd::{AsRawFd, OwnedFd};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use bilateral::{CommandFrame, StateFrame};
use ipc::{IceoryxPolicyIo, PolicyIo, PolicyIoOpenError, PolicyServices};
use thiserror::Error;

/// Why [`ThreadedPolicyIo::spawn`] failed.
#[derive(Debug, Error)]
pub enum IoThreadError {
    /// The services or ports could not be opened (on the I/O thread).
    #[error(transparent)]
    Open(#[from] PolicyIoOpenError),
    /// The loop's wake-up descriptor (an eventfd) could not be created.
    #[error("cannot create the I/O thread's eventfd: {0}")]
    Wake(#[source] std::io::Error),
    /// The thread could not be spawned.
    #[error("cannot spawn the I/O thread: {0}")]
    Spawn(#[source] std::io::Error),
    /// The thread ended before it reported.
    #[error("the I/O thread ended before opening the services")]
    Ended,
}

/// How the I/O thread waits and at which priority.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct IoThreadConfig {
    /// Longest sleep without a wake-up: how late a command from a client that does not
    /// notify the `command` event service reaches the loop (`ipc.io_poll_us`).
    pub poll: Duration,
    /// SCHED_FIFO priority of the thread (1..=99); `None`: normal scheduling (SCHED_OTHER),
    /// whatever the spawning thread had. The daemon gives it one below a real-time loop's.
    pub fifo_priority: Option<i32>,
}

/// The policy services on a thread of their own, met through wait-free SPSC rings, so the
/// loop thread makes no iceoryx2 call at all: iceoryx2 0.10 allocates a small shared-state
/// block on the heap for every loaned sample (`ChunkMutSharedState::new`), i.e. on every
/// publish. The thread sleeps in `ppoll(2)` on an eventfd that [`PolicyIo::publish_state`]
/// writes and on the `command` event listener that clients notify after each command, so it
/// moves every frame as soon as it is there; it also wakes every `poll` (clients that send
/// without notifying).
pub struct ThreadedPolicyIo {
    states: rtrb::Producer<StateFrame>,
    commands: rtrb::Consumer<CommandFrame>,
    wake: Arc<OwnedFd>,
    stop: Arc<AtomicBool>,
    overflowed: Arc<AtomicU64>,
    warning: Option<String>,
    handle: Option<std::thread::JoinHandle<()>>,
}

impl ThreadedPolicyIo {
    /// Starts the I/O thread with [`IceoryxPolicyIo::open`]`(services, node_name)`.
    pub fn spawn(
        services: &PolicyServices,
        node_name: &str,
        config: IoThreadConfig,
    ) -> Result<Self, IoThreadError> {
        let (states, mut state_rx) = rtrb::RingBuffer::<StateFrame>::new(16);
        let (mut command_tx, commands) = rtrb::RingBuffer::<CommandFrame>::new(64);
        let wake = Arc::new(wake::eventfd().map_err(IoThreadError::Wake)?);
        let stop = Arc::new(AtomicBool::new(false));
        let overflowed = Arc::new(AtomicU64::new(0));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let (services, node_name) = (services.clone(), node_name.to_string());
        let (thread_wake, thread_stop, thread_overflowed) =
            (Arc::clone(&wake), Arc::clone(&stop), Arc::clone(&overflowed));
        let handle = std::thread::Builder::new()
            .name("bilated-ipc".into())
            .spawn(move || {
                let warning = wake::set_scheduling(config.fifo_priority);
                let mut io = match IceoryxPolicyIo::open(&services, &node_name) {
                    Ok(io) => {
                        let _ = ready_tx.send(Ok(warning));
                        io
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        return;
                    }
                };
                let fds = [thread_wake.as_raw_fd(), io.command_event_fd()];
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
                    // A state queued or a command notified since the passes above makes a
                    // descriptor readable, so ppoll returns at once: no wake-up is lost.
                    wake::wait_readable(&fds, config.poll);
                    wake::drain_eventfd(&thread_wake);
                    io.take_command_events();
                }
            })
            .map_err(IoThreadError::Spawn)?;
        match ready_rx.recv() {
            Ok(Ok(warning)) => {
                Ok(Self { states, commands, wake, stop, overflowed, warning, handle: Some(handle) })
            }
            Ok(Err(e)) => Err(e.into()),
            Err(_) => Err(IoThreadError::Ended),
        }
    }

    /// One line when the requested SCHED_FIFO priority was not permitted (the thread then
    /// runs at normal priority); `None` when it was, or none was requested.
    pub fn warning(&self) -> Option<&str> {
        self.warning.as_deref()
    }
}

impl PolicyIo for ThreadedPolicyIo {
    fn publish_state(&mut self, frame: &StateFrame) -> bool {
        let ok = self.states.push(*frame).is_ok();
        // One eventfd write: never blocks, never allocates.
        wake::signal_eventfd(&self.wake);
        ok
    }

    fn receive_command(&mut self) -> Option<CommandFrame> {
        self.commands.pop().ok()
    }

    fn commands_overflowed(&self) -> u64 {
        self.overflowed.load(Ordering::Relaxed)
    }
}

impl Drop for ThreadedPolicyIo {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            wake::signal_eventfd(&self.wake);
            let _ = h.join();
        }
    }
}
