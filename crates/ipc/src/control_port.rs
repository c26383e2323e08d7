//! Both ends of the control service (`<prefix>control`, request-response): the daemon's
//! [`ControlServer`] and the operator tools' [`ControlClient`].

use std::time::{Duration, Instant};

use iceoryx2::node::Node;
use iceoryx2::port::client::{Client, RequestSendError};
use iceoryx2::port::server::Server;
use iceoryx2::prelude::ipc;
use iceoryx2::service::builder::request_response::{
    RequestResponseOpenError, RequestResponseOpenOrCreateError,
};
use iceoryx2::service::port_factory::client::ClientCreateError;
use iceoryx2::service::port_factory::server::ServerCreateError;
use thiserror::Error;

use crate::control::{ControlRequest, ControlResponse};
use crate::names::{BadServiceName, ServiceNames, service_name};
use crate::node::{NodeError, node};

/// Why [`ControlServer::open`] failed.
#[derive(Debug, Error)]
pub enum ControlServerError {
    /// The prefix gives no valid service name.
    #[error(transparent)]
    Name(#[from] BadServiceName),
    /// The service could not be created or opened.
    #[error("iceoryx2: cannot open service {service}: {source}")]
    Service {
        /// The service.
        service: String,
        /// iceoryx2's reason.
        source: RequestResponseOpenOrCreateError,
    },
    /// The server port could not be created.
    #[error("iceoryx2: cannot create the server of {service}: {source}")]
    Server {
        /// The service.
        service: String,
        /// iceoryx2's reason.
        source: ServerCreateError,
    },
}

/// The control server (daemon side).
pub struct ControlServer {
    server: Server<ipc::Service, ControlRequest, (), ControlResponse, ()>,
    node: Node<ipc::Service>,
}

impl ControlServer {
    /// Creates the control service under `prefix` on `node`.
    pub fn open(node: Node<ipc::Service>, prefix: &str) -> Result<Self, ControlServerError> {
        let name = ServiceNames::new(prefix).control;
        let service = node
            .service_builder(&service_name(&name)?)
            .request_response::<ControlRequest, ControlResponse>()
            .max_clients(16)
            .max_servers(1)
            .max_nodes(20)
            .open_or_create()
            .map_err(|source| ControlServerError::Service { service: name.clone(), source })?;
        let server = service
            .server_builder()
            .create()
            .map_err(|source| ControlServerError::Server { service: name, source })?;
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

/// Why [`ControlClient::open`] failed.
#[derive(Debug, Error)]
pub enum ControlClientError {
    /// The node could not be created.
    #[error(transparent)]
    Node(#[from] NodeError),
    /// The prefix gives no valid service name.
    #[error(transparent)]
    Name(#[from] BadServiceName),
    /// The service could not be opened within the timeout (no daemon with this prefix).
    #[error("iceoryx2: cannot open service {service}: {source}")]
    Service {
        /// The service.
        service: String,
        /// iceoryx2's reason, at the last try.
        source: RequestResponseOpenError,
    },
    /// The client port could not be created.
    #[error("iceoryx2: cannot create a client of {service}: {source}")]
    Client {
        /// The service.
        service: String,
        /// iceoryx2's reason.
        source: ClientCreateError,
    },
}

/// Why [`ControlClient::request`] got no answer.
#[derive(Debug, Error)]
pub enum ControlRequestError {
    /// Sending failed.
    #[error("cannot send the control request: {0}")]
    Send(#[source] RequestSendError),
    /// No answer in time.
    #[error("no answer from the daemon within {0:?}")]
    Timeout(Duration),
}

/// A control client (tools, tests).
pub struct ControlClient {
    client: Client<ipc::Service, ControlRequest, (), ControlResponse, ()>,
    _node: Node<ipc::Service>,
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
                Err(source) if start.elapsed() >= timeout => {
                    return Err(ControlClientError::Service { service: name, source });
                }
                Err(_) => std::thread::sleep(Duration::from_millis(20)),
            }
        };
        let client = service
            .client_builder()
            .create()
            .map_err(|source| ControlClientError::Client { service: name, source })?;
        Ok(Self { client, _node: node })
    }

    /// Sends `request` and waits up to `timeout` for the answer.
    pub fn request(
        &self,
        request: &ControlRequest,
        timeout: Duration,
    ) -> Result<ControlResponse, ControlRequestError> {
        let pending = self.client.send_copy(*request).map_err(ControlRequestError::Send)?;
        let start = Instant::now();
        loop {
            if let Ok(Some(response)) = pending.receive() {
                return Ok(*response.payload());
            }
            if start.elapsed() >= timeout {
                return Err(ControlRequestError::Timeout(timeout));
            }
            std::thread::sleep(Duration::from_micros(500));
        }
    }
}
