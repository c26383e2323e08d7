//! The service names: every service of one daemon under one prefix.

use iceoryx2::prelude::ServiceName;
use iceoryx2::service::service_name::ServiceNameError;
use thiserror::Error;

/// The prefix a daemon uses unless its config says otherwise (`ipc.prefix`).
pub const DEFAULT_PREFIX: &str = "bilate/";

/// Why a name is not a valid iceoryx2 service name.
#[derive(Debug, Error)]
#[error("iceoryx2: cannot use service name {name:?}: {source}")]
pub struct BadServiceName {
    /// The name.
    pub name: String,
    /// iceoryx2's reason.
    pub source: ServiceNameError,
}

/// The three service names for a prefix.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    /// `<prefix>state`.
    pub state: String,
    /// `<prefix>command` (the name of both the command publish-subscribe service and the
    /// `command` event service clients notify after each command).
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

    /// `Ok` when iceoryx2 accepts all three names; else the first it refuses.
    pub fn check(&self) -> Result<(), BadServiceName> {
        for name in [&self.state, &self.command, &self.control] {
            service_name(name)?;
        }
        Ok(())
    }
}

/// `name` as an iceoryx2 service name.
pub(crate) fn service_name(name: &str) -> Result<ServiceName, BadServiceName> {
    ServiceName::new(name).map_err(|source| BadServiceName { name: name.to_owned(), source })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_names_are_the_prefix_and_the_service() {
        let names = ServiceNames::new(DEFAULT_PREFIX);
        assert_eq!(
            (names.state.as_str(), names.command.as_str(), names.control.as_str()),
            ("bilate/state", "bilate/command", "bilate/control")
        );
        assert!(names.check().is_ok());
        let long = ServiceNames::new(&"x".repeat(300));
        let e = long.check().unwrap_err();
        assert_eq!(e.name, long.state);
        assert_eq!(e.source, ServiceNameError::ExceedsMaximumLength);
    }
}
