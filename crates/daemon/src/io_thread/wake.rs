//! How the I/O thread sleeps and is woken: an eventfd the loop writes (one non-blocking
//! `write(2)`, no allocation, no lock), `ppoll(2)` on it and on the `command` event
//! listener's descriptor with a nanosecond timeout, and the thread's scheduling policy.

use std::os::fd::{AsRawFd, FromRawFd, OwnedFd, RawFd};
use std::time::Duration;

/// A non-blocking, close-on-exec eventfd with counter 0.
pub(super) fn eventfd() -> std::io::Result<OwnedFd> {
    // SAFETY: plain system call; the returned descriptor is owned by the OwnedFd alone.
    let fd = unsafe { libc::eventfd(0, libc::EFD_NONBLOCK | libc::EFD_CLOEXEC) };
    if fd < 0 {
        return Err(std::io::Error::last_os_error());
    }
    // SAFETY: `fd` is a fresh, open descriptor nobody else owns.
    Ok(unsafe { OwnedFd::from_raw_fd(fd) })
}

/// Adds 1 to the eventfd's counter, making it readable. Never blocks (EFD_NONBLOCK: at worst
/// EAGAIN when the counter is about to overflow, which still leaves it readable).
pub(super) fn signal_eventfd(fd: &OwnedFd) {
    let one = 1u64;
    // SAFETY: writes 8 bytes from a valid u64 to an open eventfd.
    let _ = unsafe { libc::write(fd.as_raw_fd(), (&raw const one).cast(), 8) };
}

/// Resets the eventfd's counter to 0 (not readable any more). Never blocks.
pub(super) fn drain_eventfd(fd: &OwnedFd) {
    let mut count = 0u64;
    // SAFETY: reads at most 8 bytes into a valid u64 from an open eventfd.
    let _ = unsafe { libc::read(fd.as_raw_fd(), (&raw mut count).cast(), 8) };
}

/// Sleeps until one of `fds` is readable, a signal arrives, or `timeout` has passed.
pub(super) fn wait_readable(fds: &[RawFd; 2], timeout: Duration) {
    let mut polled = fds.map(|fd| libc::pollfd { fd, events: libc::POLLIN, revents: 0 });
    let ts = libc::timespec {
        tv_sec: timeout.as_secs() as libc::time_t,
        tv_nsec: timeout.subsec_nanos() as libc::c_long,
    };
    // SAFETY: `polled` and `ts` are valid for the call; no signal mask is changed.
    unsafe {
        libc::ppoll(polled.as_mut_ptr(), polled.len() as libc::nfds_t, &ts, std::ptr::null())
    };
}

/// Puts the calling thread under SCHED_FIFO at `fifo_priority`, or under SCHED_OTHER for
/// `None` (a thread spawned by a real-time loop would otherwise inherit the loop's priority).
/// One warning line when SCHED_FIFO is not permitted; the thread then runs at normal priority.
pub(super) fn set_scheduling(fifo_priority: Option<i32>) -> Option<String> {
    let (policy, priority) = match fifo_priority {
        Some(p) => (libc::SCHED_FIFO, p),
        None => (libc::SCHED_OTHER, 0),
    };
    let param = libc::sched_param { sched_priority: priority };
    // SAFETY: `param` is valid; pthread_self() is the calling thread.
    let rc = unsafe { libc::pthread_setschedparam(libc::pthread_self(), policy, &param) };
    if rc == 0 || fifo_priority.is_none() {
        return None;
    }
    let why = if rc == libc::EPERM {
        "EPERM: not permitted".to_string()
    } else {
        std::io::Error::from_raw_os_error(rc).to_string()
    };
    Some(format!(
        "bilated: warning: SCHED_FIFO priority {priority} not permitted for the I/O thread ({why}); it runs at normal priority"
    ))
}
