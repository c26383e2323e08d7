//! Real-time set-up of the loop thread: SCHED_FIFO, mlockall, CPU affinity, a prefaulted
//! stack. Each step is attempted; one that is not permitted yields a one-line warning and the
//! loop runs without it (normal priority, unlocked memory, any CPU).

use crate::config::RtConfig;

/// What [`apply`] achieved.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RtReport {
    /// The thread runs under SCHED_FIFO.
    pub fifo: bool,
    /// Memory is locked.
    pub memory_locked: bool,
    /// The affinity mask was set.
    pub affinity: bool,
    /// One warning line per step that failed.
    pub warnings: Vec<String>,
}

fn errno_text() -> String {
    let e = std::io::Error::last_os_error();
    match e.raw_os_error() {
        Some(libc::EPERM) => "EPERM: not permitted".into(),
        _ => e.to_string(),
    }
}

/// Applies `config` to the calling thread (mlockall to the whole process).
pub fn apply(config: &RtConfig) -> RtReport {
    let mut report = RtReport::default();
    if config.lock_memory {
        // SAFETY: plain system call with constant flags.
        if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
            report.memory_locked = true;
        } else {
            report.warnings.push(format!(
                "bilated: warning: mlockall failed ({}); memory is not locked, page faults may delay the loop (raise LimitMEMLOCK)",
                errno_text()
            ));
        }
    }
    if !config.cpu_affinity.is_empty() {
        // SAFETY: cpu_set_t is plain data; CPU_SET indices were validated < CPU_SETSIZE.
        let rc = unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            for &cpu in &config.cpu_affinity {
                libc::CPU_SET(cpu, &mut set);
            }
            libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
        };
        if rc == 0 {
            report.affinity = true;
        } else {
            report.warnings.push(format!(
                "bilated: warning: CPU affinity {:?} not applied ({}); the loop may run on any CPU",
                config.cpu_affinity,
                errno_text()
            ));
        }
    }
    if config.sched_fifo {
        let param = libc::sched_param { sched_priority: config.priority };
        // SAFETY: `param` is valid; pthread_self() is the calling thread.
        let rc =
            unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
        if rc == 0 {
            report.fifo = true;
        } else {
            let why = if rc == libc::EPERM {
                "EPERM: not permitted".to_string()
            } else {
                std::io::Error::from_raw_os_error(rc).to_string()
            };
            report.warnings.push(format!(
                "bilated: warning: SCHED_FIFO priority {} not permitted ({why}); the loop runs at normal priority (grant CAP_SYS_NICE or LimitRTPRIO)",
                config.priority
            ));
        }
    }
    // Timer slack (50 µs by default for normal threads) delays every absolute-deadline
    // wake-up; SCHED_FIFO threads have none, give the normal-priority fallback none either.
    // SAFETY: plain prctl on the calling thread.
    unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong) };
    prefault_stack();
    report
}

/// Touches 256 KiB of stack so its pages exist (and are locked) before the loop runs.
#[inline(never)]
fn prefault_stack() {
    let mut buf = [0u8; 256 * 1024];
    // black_box: the writes must happen.
    std::hint::black_box(&mut buf);
}
