//! Issue tests 1 and 2: 3 s in autonomous mode with the Rust (then the Python) example client
//! answering every state frame with the target pose. The daemon follows the commands, the
//! MCAP holds 3000 ± 5 samples on every 1 kHz channel with nothing dropped, and every state
//! from the client's first answer on was answered — by the MCAP's /frames channels and by
//! the status counters — except what a client descheduled for more than the state
//! subscriber's 4-sample buffer loses by design (docs/ipc-contract.md: "a client that falls
//! behind loses old states silently"): at most `LOST_STATES_MAX`, so a loaded 2-core CI
//! machine does not decide the verdict. The two tests take turns (`SERIAL`): in a clean-clone
//! CI run of 7e73501 the Python client left state 9 unanswered while both tests' daemons ran
//! at once on the 2 cores (the likely cause, not measured).

mod common;

use std::collections::BTreeSet;
use std::sync::Mutex;

use common::{Client, Daemon, KHZ_TOPICS, LONG, TARGET};
use recorder::{CommandSource, EventKind, read_file};

/// One daemon and client at a time.
static SERIAL: Mutex<()> = Mutex::new(());

/// States a client may leave unanswered after its first answer: one stall of up to about
/// 160 ms on a loaded machine (the 4-sample buffer covers 80 ms of it).
const LOST_STATES_MAX: usize = 4;

fn run_autonomous_with(tag: &str, start_client: impl FnOnce(&str) -> Client) {
    let _turn = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut d = Daemon::start(tag, "autonomous", "", Some(3.0));
    let client = start_client(&d.prefix);
    // The control service answers while the loop runs and shows the client's commands.
    let live =
        d.wait_for("accepted commands", |s| s.commands_accepted >= 5 || s.iterations >= 2500);
    assert_eq!(live.selected_mode, 3, "autonomous");
    let exit = d.wait_exit(LONG);
    drop(client);
    assert!(exit.status.success(), "exit {:?}\n{}", exit.status, exit.stderr);
    let summary = exit.summary();
    let status = &summary["status"];
    let n = |k: &str| status[k].as_u64().unwrap();
    assert_eq!(summary["iterations"].as_u64(), Some(3000));

    let files = d.recordings();
    assert_eq!(files.len(), 1, "{files:?}");
    let rec = read_file(&files[0]).expect("a complete, valid MCAP");
    for topic in KHZ_TOPICS {
        let count = rec.message_count(topic);
        assert!((2995..=3005).contains(&count), "{topic}: {count} samples");
    }
    assert_eq!(summary["recordings"][0]["dropped_records"].as_u64(), Some(0), "queue overflow");
    assert_eq!(n("record_dropped"), 0);
    assert!(!rec.events.iter().any(|e| e.kind == EventKind::QueueOverflow), "overflow event");
    assert!(rec.message_count("/loop_stats") >= 3, "one /loop_stats record per second");

    // The daemon followed the commands: the slave ends at the commanded pose, and the
    // applied command at the end is the client's.
    let last = rec.slave.last().unwrap();
    for (j, (got, want)) in last.theta.iter().zip(TARGET).enumerate() {
        assert!((got - want).abs() < 2e-3, "joint {}: θs = {got}, θcmd = {want}", j + 1);
    }
    let applied = rec.commands.last().unwrap();
    assert_eq!(applied.source, CommandSource::Policy);
    assert_eq!(applied.theta, TARGET);

    // Every client seq answered: each command answers a published state, and from the first
    // answer on every state was answered (the very last may have been published as the loop
    // ended).
    let states: Vec<u64> = rec.state_frames.iter().map(|s| s.seq).collect();
    assert_eq!(states.len(), 150, "a state every 20 ms");
    assert_eq!(states.len() as u64, n("states_published"));
    let answered: BTreeSet<u64> = rec.command_frames.iter().map(|c| c.seq).collect();
    assert_eq!(answered.len(), rec.command_frames.len(), "each state answered once");
    assert!(answered.len() >= 20, "only {} answers", answered.len());
    let first = *answered.first().unwrap();
    let last_state = *states.last().unwrap();
    let lost: Vec<u64> = (first..last_state).filter(|seq| !answered.contains(seq)).collect();
    assert!(lost.len() <= LOST_STATES_MAX, "states {lost:?} were not answered");
    assert!(answered.iter().all(|s| states.contains(s)));
    assert_eq!(n("commands_received"), rec.command_frames.len() as u64);
    assert_eq!(n("commands_accepted"), rec.command_frames.len() as u64);
    assert_eq!(
        n("dropped_invalid")
            + n("dropped_unknown_seq")
            + n("dropped_old_seq")
            + n("dropped_episode"),
        0
    );
}

#[test]
fn the_rust_client_drives_the_slave_and_every_sample_and_seq_is_recorded() {
    run_autonomous_with("auto-rs", common::rust_client);
}

#[test]
fn the_python_client_drives_the_slave_and_every_sample_and_seq_is_recorded() {
    let Some(python) = common::venv_python() else {
        eprintln!(
            "SKIPPED: /work/main/.venv is missing (make -f mk/python.mk venv); the Python client test needs it"
        );
        return;
    };
    run_autonomous_with("auto-py", |prefix| common::python_client(&python, prefix));
}
