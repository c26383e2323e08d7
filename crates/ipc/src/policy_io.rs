//! The daemon's side of the policy services: the loop's non-blocking [`PolicyIo`], and
//! [`IceoryxPolicyIo`], which creates `<prefix>state`, `<prefix>command` and the `command`
//! event service with the contract's settings and holds the `state` publisher, the `command`
//! subscriber and the event's listener (clients notify it after each command they send).

use bilateral::{CommandFrame, StateFrame};
use iceoryx2::node::Node;
use iceoryx2::port::listener::{Listener, ListenerCreateError};
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::{Subscriber, SubscriberCreateError};
use iceoryx2::prelude::FileDescriptorBased;
use iceoryx2::service::builder::event::EventOpenOrCreateError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;
use thiserror::Error;

use crate::loop_service::LoopService;
use crate::names::{BadServiceName, ServiceNames, service_name};
use crate::node::{NodeError, node_of};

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

/// How the daemon sizes the policy services (from its `[ipc]` config table).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PolicyServices {
    /// Prefix of the service names.
    pub prefix: String,
    /// Most clients at once (publishers of `command`, subscribers of `state`), dead ones
    /// included until swept.
    pub max_clients: usize,
    /// Command samples the daemon's subscriber buffers (safe overflow: oldest overwritten).
    pub command_buffer: usize,
}

/// Why [`IceoryxPolicyIo::open`] failed.
#[derive(Debug, Error)]
pub enum PolicyIoOpenError {
    /// The node could not be created.
    #[error(transparent)]
    Node(#[from] NodeError),
    /// The prefix gives no valid service name.
    #[error(transparent)]
    Name(#[from] BadServiceName),
    /// A service could not be created or opened.
    #[error("iceoryx2: cannot open service {service}: {source}")]
    Service {
        /// The service.
        service: String,
        /// iceoryx2's reason.
        source: PublishSubscribeOpenOrCreateError,
    },
    /// The `state` publisher could not be created.
    #[error("iceoryx2: cannot create the publisher of {service}: {source}")]
    Publisher {
        /// The service.
        service: String,
        /// iceoryx2's reason.
        source: PublisherCreateError,
    },
    /// The `command` subscriber could not be created.
    #[error("iceoryx2: cannot create the subscriber of {service}: {source}")]
    Subscriber {
        /// The service.
        service: String,
        /// iceoryx2's reason.
        source: SubscriberCreateError,
    },
    /// The `command` event service could not be created or opened.
    #[error("iceoryx2: cannot open event service {service}: {source}")]
    Event {
        /// The service.
        service: String,
        /// iceoryx2's reason.
        source: EventOpenOrCreateError,
    },
    /// The `command` event listener could not be created.
    #[error("iceoryx2: cannot create the listener of event service {service}: {source}")]
    Listener {
        /// The service.
        service: String,
        /// iceoryx2's reason.
        source: ListenerCreateError,
    },
}

/// The daemon's `state` publisher, `command` subscriber and `command` event listener, on
/// [`LoopService`] (`ipc::Service` whose per-sample shared state reuses its block: publishing
/// and receiving allocate nothing once warm; clients use `ipc::Service` as before).
pub struct IceoryxPolicyIo {
    publisher: Publisher<LoopService, StateFrame, ()>,
    subscriber: Subscriber<LoopService, CommandFrame, ()>,
    command_events: Listener<LoopService>,
    // Last: the ports must drop before their node.
    _node: Node<LoopService>,
}

impl IceoryxPolicyIo {
    /// Creates (or opens) the three services under `services.prefix` (`state`, `command` and
    /// the `command` event) and the three ports, on a node of its own named `node_name`.
    pub fn open(services: &PolicyServices, node_name: &str) -> Result<Self, PolicyIoOpenError> {
        let names = ServiceNames::new(&services.prefix);
        let node = node_of::<LoopService>(node_name)?;
        let clients = services.max_clients;
        let buffer = services.command_buffer;
        let opened = |service: &str| {
            let service = service.to_owned();
            move |source| PolicyIoOpenError::Service { service, source }
        };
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
            .map_err(opened(&names.state))?;
        let command = node
            .service_builder(&service_name(&names.command)?)
            .publish_subscribe::<CommandFrame>()
            .enable_safe_overflow(true)
            .max_publishers(clients)
            .max_subscribers(2)
            .max_nodes(clients + 4)
            .subscriber_max_buffer_size(buffer)
            .history_size(0)
            .open_or_create()
            .map_err(opened(&names.command))?;
        let publisher = state.publisher_builder().create().map_err(|source| {
            PolicyIoOpenError::Publisher { service: names.state.clone(), source }
        })?;
        let subscriber =
            command.subscriber_builder().buffer_size(buffer).create().map_err(|source| {
                PolicyIoOpenError::Subscriber { service: names.command.clone(), source }
            })?;
        // Last: a client that finds the event service finds the other two as well.
        let event = node
            .service_builder(&service_name(&names.command)?)
            .event()
            .max_notifiers(clients)
            .max_listeners(2)
            .max_nodes(clients + 4)
            .open_or_create()
            .map_err(|source| PolicyIoOpenError::Event {
                service: names.command.clone(),
                source,
            })?;
        let command_events = event.listener_builder().create().map_err(|source| {
            PolicyIoOpenError::Listener { service: names.command.clone(), source }
        })?;
        Ok(Self { publisher, subscriber, command_events, _node: node })
    }

    /// The file descriptor of the `command` event listener: readable while a client's
    /// notification (one per command sent) is pending. For `poll(2)` only; it lives as long
    /// as `self`.
    pub fn command_event_fd(&self) -> i32 {
        // SAFETY: only read, never closed here; the listener owns it for its lifetime.
        unsafe { self.command_events.file_descriptor().native_handle() }
    }

    /// Consumes the pending `command` notifications (never blocks); how many there were.
    pub fn take_command_events(&self) -> u64 {
        self.command_events.try_wait(|_| {}).unwrap_or(0)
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
