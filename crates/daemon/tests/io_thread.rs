//! The I/O thread (`ThreadedPolicyIo`) moves frames when it is woken, not when its poll
//! timer fires: with a poll of an hour, a queued state reaches a client and a notified
//! command reaches the loop's side (a broken wake-up would leave them waiting an hour; the
//! test gives up after 30 s). And it runs under the scheduling policy it was given, not the
//! one it would inherit from a real-time loop.

use std::sync::Mutex;
use std::time::{Duration, Instant};

use bilateral::{CommandFrame, StateFrame};
use daemon::config::IpcConfig;
use daemon::io_thread::{IoThreadConfig, ThreadedPolicyIo};
use ipc::{PolicyClient, PolicyIo};

const HOUR: Duration = Duration::from_secs(3600);
const GIVE_UP: Duration = Duration::from_secs(30);

// One I/O thread at a time: the scheduling tests find it by its name.
static SERIAL: Mutex<()> = Mutex::new(());

fn spawn(prefix: &str, fifo_priority: Option<i32>) -> ThreadedPolicyIo {
    let services = IpcConfig { prefix: prefix.to_owned(), ..IpcConfig::default() };
    let config = IoThreadConfig { poll: HOUR, fifo_priority };
    ThreadedPolicyIo::spawn(&services.policy_services(), "io-thread-test", config).unwrap()
}

fn until<T>(mut f: impl FnMut() -> Option<T>, what: &str) -> T {
    let start = Instant::now();
    loop {
        if let Some(v) = f() {
            return v;
        }
        assert!(start.elapsed() < GIVE_UP, "{what}: not woken");
        std::thread::sleep(Duration::from_micros(200));
    }
}

#[test]
fn states_and_notified_commands_move_without_waiting_for_the_poll() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let prefix = format!("bt-io-wake-{}/", std::process::id());
    let mut io = spawn(&prefix, None);
    let client = PolicyClient::open(&prefix, GIVE_UP).unwrap();
    for seq in 1..=20 {
        // Each state is queued once: only the eventfd wake-up can get it published.
        io.publish_state(&StateFrame { seq, time_ns: seq * 10, ..StateFrame::default() });
        let state = until(|| client.next_state(), "state");
        assert_eq!(state.seq, seq);
        let answer = CommandFrame { seq, time_ns: state.time_ns, dims: 9, ..Default::default() };
        // Sent once: only the command event's notification wakes the thread for it.
        assert!(client.send(&answer));
        assert_eq!(until(|| io.receive_command(), "command"), answer);
    }
    assert_eq!(io.commands_overflowed(), 0);
}

/// The scheduling policy and priority of this process's thread named `name`.
fn thread_policy(name: &str) -> (i32, i32) {
    for task in std::fs::read_dir("/proc/self/task").unwrap() {
        let task = task.unwrap().path();
        if std::fs::read_to_string(task.join("comm")).unwrap().trim() != name {
            continue;
        }
        let tid: i32 = task.file_name().unwrap().to_str().unwrap().parse().unwrap();
        let mut param = libc::sched_param { sched_priority: 0 };
        // SAFETY: plain system calls on a thread id of this process, `param` valid.
        let policy = unsafe { libc::sched_getscheduler(tid) };
        assert_eq!(unsafe { libc::sched_getparam(tid, &mut param) }, 0);
        return (policy, param.sched_priority);
    }
    panic!("no thread named {name}");
}

#[test]
fn the_thread_runs_at_the_fifo_priority_it_was_given_or_says_why_not() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    // From a thread of its own: the test harness runs tests in parallel.
    std::thread::spawn(|| {
        let prefix = format!("bt-io-fifo-{}/", std::process::id());
        let io = spawn(&prefix, Some(7));
        match io.warning() {
            None => assert_eq!(thread_policy("bilated-ipc"), (libc::SCHED_FIFO, 7)),
            Some(w) => {
                assert!(w.contains("SCHED_FIFO priority 7 not permitted"), "{w}");
                assert_eq!(thread_policy("bilated-ipc"), (libc::SCHED_OTHER, 0));
            }
        }
    })
    .join()
    .unwrap();
}

#[test]
fn spawned_by_a_real_time_thread_without_a_priority_it_runs_at_normal_priority() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    std::thread::spawn(|| {
        let param = libc::sched_param { sched_priority: 5 };
        // SAFETY: `param` is valid; pthread_self() is this thread.
        let rt =
            unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
        if rt != 0 {
            eprintln!("SCHED_FIFO not permitted here: nothing to inherit, nothing to check");
            return;
        }
        let prefix = format!("bt-io-other-{}/", std::process::id());
        let io = spawn(&prefix, None);
        assert_eq!(io.warning(), None);
        assert_eq!(thread_policy("bilated-ipc"), (libc::SCHED_OTHER, 0));
    })
    .join()
    .unwrap();
}
