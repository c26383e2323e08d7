//! The policy services on an I/O thread of their own (`bilated-ipc`): the loop thread meets
//! it through wait-free SPSC rings and makes no iceoryx2 call (`ipc.io_thread`). The services
//! and ports themselves are the `ipc` crate's.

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
    /// The thread could not be spawned.
    #[error("cannot spawn the I/O thread: {0}")]
    Spawn(#[source] std::io::Error),
    /// The thread ended before it reported.
    #[error("the I/O thread ended before opening the services")]
    Ended,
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
    stop: Arc<AtomicBool>,
    overflowed: Arc<AtomicU64>,
    handle: Option<std::thread::JoinHandle<()>>,
}

impl ThreadedPolicyIo {
    /// Starts the I/O thread with [`IceoryxPolicyIo::open`]`(services, node_name)`.
    pub fn spawn(
        services: &PolicyServices,
        node_name: &str,
        poll: Duration,
    ) -> Result<Self, IoThreadError> {
        let (states, mut state_rx) = rtrb::RingBuffer::<StateFrame>::new(16);
        let (mut command_tx, commands) = rtrb::RingBuffer::<CommandFrame>::new(64);
        let stop = Arc::new(AtomicBool::new(false));
        let overflowed = Arc::new(AtomicU64::new(0));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let (services, node_name, thread_stop, thread_overflowed) =
            (services.clone(), node_name.to_string(), Arc::clone(&stop), Arc::clone(&overflowed));
        let handle = std::thread::Builder::new()
            .name("bilated-ipc".into())
            .spawn(move || {
                let mut io = match IceoryxPolicyIo::open(&services, &node_name) {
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
            .map_err(IoThreadError::Spawn)?;
        match ready_rx.recv() {
            Ok(Ok(())) => Ok(Self { states, commands, stop, overflowed, handle: Some(handle) }),
            Ok(Err(e)) => Err(e.into()),
            Err(_) => Err(IoThreadError::Ended),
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
        self.overflowed.load(Ordering::Relaxed)
    }
}

impl Drop for ThreadedPolicyIo {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            h.thread().unpark();
            let _ = h.join();
        }
    }
}
