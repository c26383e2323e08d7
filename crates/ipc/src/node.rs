//! iceoryx2 nodes: every port of bilate lives on a node with signal handling disabled (the
//! daemon and the policy host own SIGTERM/SIGINT), and dead nodes are swept.

use iceoryx2::node::{Node, NodeBuilder, NodeCreationFailure, NodeState};
use iceoryx2::prelude::{
    CallbackProgression, Config, LogLevel, NodeName, SemanticStringError, SignalHandlingMode, ipc,
    set_log_level_from_env_or,
};
use thiserror::Error;

/// Why [`node`] could not create a node.
#[derive(Debug, Error)]
pub enum NodeError {
    /// iceoryx2 refused the name.
    #[error("iceoryx2: cannot use node name {name:?}: {source}")]
    Name {
        /// The name.
        name: String,
        /// iceoryx2's reason.
        source: SemanticStringError,
    },
    /// iceoryx2 could not create the node.
    #[error("iceoryx2: cannot create a node: {0}")]
    Create(#[source] NodeCreationFailure),
}

/// An iceoryx2 node with signal handling disabled. iceoryx2's own log goes to stderr at
/// `Error` level unless `IOX2_LOG_LEVEL` says otherwise.
pub fn node(name: &str) -> Result<Node<ipc::Service>, NodeError> {
    node_of::<ipc::Service>(name)
}

/// [`node`] for another service type (the daemon's ports use [`crate::LoopService`]).
pub fn node_of<S: iceoryx2::service::Service>(name: &str) -> Result<Node<S>, NodeError> {
    static LOG_LEVEL: std::sync::Once = std::sync::Once::new();
    LOG_LEVEL.call_once(|| set_log_level_from_env_or(LogLevel::Error));
    let node_name =
        NodeName::new(name).map_err(|source| NodeError::Name { name: name.to_owned(), source })?;
    NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<S>()
        .map_err(NodeError::Create)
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
