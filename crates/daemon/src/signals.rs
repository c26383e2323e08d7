//! SIGTERM/SIGINT → a stop flag (async-signal-safe: the handler only stores an atomic). The
//! loop checks the flag once per period; iceoryx2 nodes are created with signal handling
//! disabled so they never install handlers of their own.

use std::sync::atomic::{AtomicBool, Ordering};

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

/// The process-wide stop flag the handlers set.
pub fn stop_flag() -> &'static AtomicBool {
    &STOP
}

/// Installs the handlers for SIGTERM and SIGINT.
pub fn install() -> std::io::Result<()> {
    for sig in [libc::SIGTERM, libc::SIGINT] {
        // SAFETY: the handler is async-signal-safe (one atomic store); sigaction is zeroed
        // then filled; SA_RESTART is not set so blocking calls see EINTR.
        let rc = unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_signal as *const () as libc::sighandler_t;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(sig, &action, std::ptr::null_mut())
        };
        if rc != 0 {
            return Err(std::io::Error::last_os_error());
        }
    }
    Ok(())
}
