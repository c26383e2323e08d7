//! systemd's readiness/watchdog protocol (`sd_notify`), implemented directly: one datagram
//! per message to the Unix socket named by `$NOTIFY_SOCKET` (a path, or an abstract socket
//! written `@name`). Without `$NOTIFY_SOCKET` every call is a no-op.

use std::io;
use std::os::unix::net::UnixDatagram;
use std::path::PathBuf;
use std::time::Duration;

/// Where the notifications go.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum NotifyTarget {
    /// A socket file.
    Path(PathBuf),
    /// A Linux abstract socket (`@name` in `$NOTIFY_SOCKET`; the name without the `@`).
    Abstract(Vec<u8>),
}

impl NotifyTarget {
    /// Parses a `$NOTIFY_SOCKET` value.
    pub fn parse(value: &str) -> Option<Self> {
        if value.is_empty() {
            None
        } else if let Some(name) = value.strip_prefix('@') {
            Some(Self::Abstract(name.as_bytes().to_vec()))
        } else if value.starts_with('/') {
            Some(Self::Path(PathBuf::from(value)))
        } else {
            None
        }
    }
}

/// Sends `READY=1`, `WATCHDOG=1`, `STATUS=…`, `STOPPING=1`.
#[derive(Debug)]
pub struct Notifier {
    socket: UnixDatagram,
    target: NotifyTarget,
}

impl Notifier {
    /// From `$NOTIFY_SOCKET`; `Ok(None)` when it is unset (not run by systemd).
    pub fn from_env() -> io::Result<Option<Self>> {
        match std::env::var("NOTIFY_SOCKET").ok().as_deref().and_then(NotifyTarget::parse) {
            Some(target) => Ok(Some(Self::new(target)?)),
            None => Ok(None),
        }
    }

    /// A notifier for `target`.
    pub fn new(target: NotifyTarget) -> io::Result<Self> {
        Ok(Self { socket: UnixDatagram::unbound()?, target })
    }

    /// Sends one message (e.g. `"READY=1\nSTATUS=running"`).
    pub fn send(&self, message: &str) -> io::Result<()> {
        let bytes = message.as_bytes();
        match &self.target {
            NotifyTarget::Path(p) => self.socket.send_to(bytes, p).map(|_| ()),
            NotifyTarget::Abstract(name) => {
                use std::os::linux::net::SocketAddrExt;
                let addr = std::os::unix::net::SocketAddr::from_abstract_name(name)?;
                self.socket.send_to_addr(bytes, &addr).map(|_| ())
            }
        }
    }
}

/// The watchdog interval systemd asks for (`$WATCHDOG_USEC`, for this process if
/// `$WATCHDOG_PID` is unset or ours); pings go out at half of it.
pub fn watchdog_interval() -> Option<Duration> {
    if let Ok(pid) = std::env::var("WATCHDOG_PID") {
        if pid.trim().parse::<u32>().ok() != Some(std::process::id()) {
            return None;
        }
    }
    let usec: u64 = std::env::var("WATCHDOG_USEC").ok()?.trim().parse().ok()?;
    (usec > 0).then(|| Duration::from_micros(usec))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn notify_socket_values_parse() {
        assert_eq!(
            NotifyTarget::parse("/run/systemd/notify"),
            Some(NotifyTarget::Path("/run/systemd/notify".into()))
        );
        assert_eq!(NotifyTarget::parse("@abc"), Some(NotifyTarget::Abstract(b"abc".to_vec())));
        assert_eq!(NotifyTarget::parse(""), None);
        assert_eq!(NotifyTarget::parse("relative"), None);
    }

    #[test]
    fn messages_arrive_on_a_path_socket_and_an_abstract_socket() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("notify.sock");
        let server = UnixDatagram::bind(&path).unwrap();
        Notifier::new(NotifyTarget::Path(path)).unwrap().send("READY=1").unwrap();
        let mut buf = [0u8; 64];
        let n = server.recv(&mut buf).unwrap();
        assert_eq!(&buf[..n], b"READY=1");

        use std::os::linux::net::SocketAddrExt;
        let name = format!("bilated-test-{}", std::process::id());
        let addr = std::os::unix::net::SocketAddr::from_abstract_name(name.as_bytes()).unwrap();
        let server = UnixDatagram::bind_addr(&addr).unwrap();
        let target = NotifyTarget::parse(&format!("@{name}")).unwrap();
        Notifier::new(target).unwrap().send("WATCHDOG=1").unwrap();
        let n = server.recv(&mut buf).unwrap();
        assert_eq!(&buf[..n], b"WATCHDOG=1");
    }
}
