//! A policy client's side of the policy services: the `state` subscriber, the `command`
//! publisher and the `command` event's notifier, which wakes the daemon's I/O thread after
//! every command sent (the policy host, examples, benches, tests).

use std::time::{Duration, Instant};

use bilateral::{CommandFrame, StateFrame};
use iceoryx2::node::Node;
use iceoryx2::port::notifier::{Notifier, NotifierCreateError};
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::{Subscriber, SubscriberCreateError};
use iceoryx2::prelude::ipc;
use thiserror::Error;

use crate::names::{BadServiceName, ServiceNames, service_name};
use crate::node::{NodeError, node};

/// Why [`PolicyClient::open`] gave up.
#[derive(Debug, Error)]
pub enum PolicyClientError {
    /// The node could not be created.
    #[error(transparent)]
    Node(#[from] NodeError),
    /// The prefix gives no valid service name.
    #[error(transparent)]
    Name(#[from] BadServiceName),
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
    /// The `state` subscriber could not be created.
    #[error("iceoryx2: cannot create a state subscriber: {0}")]
    Subscriber(#[source] SubscriberCreateError),
    /// The `command` publisher could not be created.
    #[error("iceoryx2: cannot create a command publisher: {0}")]
    Publisher(#[source] PublisherCreateError),
    /// The `command` event notifier could not be created.
    #[error("iceoryx2: cannot create a command event notifier: {0}")]
    Notifier(#[source] NotifierCreateError),
}

/// A policy client's side: `state` subscriber, `command` publisher, `command` notifier.
pub struct PolicyClient {
    /// Receives state frames.
    pub subscriber: Subscriber<ipc::Service, StateFrame, ()>,
    /// Sends command frames ([`PolicyClient::send`] also notifies; a frame sent on this
    /// port alone reaches the daemon at its I/O thread's next poll, `ipc.io_poll_us`).
    pub publisher: Publisher<ipc::Service, CommandFrame, ()>,
    /// Notifies the `command` event service: wakes the daemon's I/O thread.
    pub notifier: Notifier<ipc::Service>,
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
        let event = loop {
            match node.service_builder(&service_name(&names.command)?).event().open() {
                Ok(s) => break s,
                Err(_) => retry(&names.command)?,
            }
        };
        let subscriber =
            state.subscriber_builder().create().map_err(PolicyClientError::Subscriber)?;
        let publisher =
            command.publisher_builder().create().map_err(PolicyClientError::Publisher)?;
        let notifier = event.notifier_builder().create().map_err(PolicyClientError::Notifier)?;
        Ok(Self { subscriber, publisher, notifier, _node: node })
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

    /// Sends one command frame and notifies the `command` event service (the daemon's I/O
    /// thread wakes for it at once). `false` when the frame could not be sent; a failed
    /// notification only delays the frame to the daemon's next poll.
    pub fn send(&self, frame: &CommandFrame) -> bool {
        let sent = self.publisher.send_copy(*frame).is_ok();
        if sent {
            let _ = self.notifier.notify();
        }
        sent
    }
}
