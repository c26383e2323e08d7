//! `ipc`: the contract of `bilated`'s iceoryx2 services, one definition for the daemon and
//! its clients (the policy host, `bilated ctl`, examples, tests). Every service lives under
//! one prefix (default [`DEFAULT_PREFIX`], `bilate/`):
//!
//! | service | pattern | payload | direction |
//! |---|---|---|---|
//! | `<prefix>state` | publish-subscribe | [`StateFrame`] (`bilate::StateFrame`) | daemon → clients, every policy period |
//! | `<prefix>command` | publish-subscribe | [`CommandFrame`] (`bilate::CommandFrame`) | clients → daemon |
//! | `<prefix>command` | event | none | clients → daemon, one notification per command sent |
//! | `<prefix>control` | request-response | [`ControlRequest`] → [`ControlResponse`] | operator tools → daemon |
//!
//! Both pub-sub services use safe overflow (a full buffer overwrites its oldest sample), so
//! neither side ever blocks the other. Every node is created with iceoryx2's signal
//! handling disabled (the process owns SIGTERM/SIGINT). The frames are `bilateral`'s
//! (re-exported here with its `iceoryx2` feature on); the control payloads are this crate's.
//! The full contract, checked against this code by `crates/daemon/tests/contract_doc*.rs`:
//! `docs/ipc-contract.md`.

pub mod control;
mod control_port;
pub mod loop_service;
mod names;
mod node;
mod policy_client;
mod policy_io;

pub use bilateral::frames::{
    COMMAND_FRAME_SIZE, CommandFrame, Flags, STATE_FRAME_SIZE, StateFrame,
};
pub use control::{
    CommandState, ControlError, ControlRequest, ControlResponse, LoopStatus, RequestKind, TEXT_LEN,
};
pub use control_port::{
    ControlClient, ControlClientError, ControlRequestError, ControlServer, ControlServerError,
};
pub use loop_service::LoopService;
pub use names::{BadServiceName, DEFAULT_PREFIX, ServiceNames};
pub use node::{NodeError, SweepReport, node, node_of, sweep_dead_nodes};
pub use policy_client::{PolicyClient, PolicyClientError};
pub use policy_io::{IceoryxPolicyIo, NullIo, PolicyIo, PolicyIoOpenError, PolicyServices};
