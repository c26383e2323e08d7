//! Issue test 3: the client is killed mid-run. The daemon puts the slave in hold within the
//! hold timeout (60 ms = 3 policy periods, counted in sample time), safe-stops after the
//! safe-stop timeout, keeps its loop running throughout, and resumes when a client returns —
//! seen in the status and in the /events and /slave/command channels.

mod common;

use common::{Daemon, LONG};
use ipc::CommandState;
use recorder::{CommandSource, EventKind, read_file};

const MS: u64 = 1_000_000;

#[test]
fn a_killed_client_means_hold_then_safe_stop_and_a_returning_client_resumes() {
    let mut d = Daemon::start("loss", "autonomous", "[watchdog]\nsafe_stop_after_s = 0.5\n", None);
    let mut first = common::rust_client(&d.prefix);
    d.wait_for("fresh commands", |s| {
        s.command_state == CommandState::Fresh as u32 && s.commands_accepted >= 10
    });
    first.0.kill().unwrap();
    first.0.wait().unwrap();

    let held = d.wait_for("hold", |s| s.stale_holds >= 1);
    assert_eq!(held.selected_mode, 3, "still autonomous");
    let stopped = d.wait_for("safe stop", |s| s.command_state == CommandState::SafeStop as u32);
    assert_eq!(stopped.stale_safe_stops, 1);
    assert_eq!(stopped.mode, 4, "the controller is in safe stop");
    let later =
        d.wait_for("loop progress in safe stop", |s| s.iterations > stopped.iterations + 100);
    assert_eq!(later.command_state, CommandState::SafeStop as u32);

    let _second = common::rust_client(&d.prefix);
    let resumed =
        d.wait_for("resume", |s| s.command_state == CommandState::Fresh as u32 && s.resumes >= 1);
    assert_eq!(resumed.mode, 3, "autonomous again");
    d.wait_for("more commands", |s| s.commands_accepted >= resumed.commands_accepted + 5);
    d.signal(libc::SIGTERM);
    let exit = d.wait_exit(LONG);
    assert!(exit.status.success(), "{}", exit.stderr);

    let rec = read_file(&d.recordings()[0]).unwrap();
    let event = |kind: EventKind, prefix: &str| {
        rec.events
            .iter()
            .find(|e| e.kind == kind && e.detail.starts_with(prefix))
            .unwrap_or_else(|| panic!("no {kind:?} event `{prefix}…` in {:?}", rec.events))
            .t_ns
    };
    let t_hold = event(EventKind::Stale, "hold:");
    let t_stop = event(EventKind::SafeStop, "safe stop:");
    let t_fresh = event(EventKind::Stale, "fresh:");
    assert!(t_hold < t_stop && t_stop < t_fresh);
    // The last command before the hold answered the state at t_state; the hold came as soon
    // as that command was older than 60 ms (the next 1 ms sample), the safe stop after 500 ms.
    let last_seq =
        rec.command_frames.iter().filter(|c| c.time_ns < t_hold).map(|c| c.seq).max().unwrap();
    let t_state = rec.state_frames.iter().find(|s| s.seq == last_seq).unwrap().time_ns;
    let hold_after = t_hold - t_state;
    assert!(hold_after > 60 * MS && hold_after <= 62 * MS, "hold {hold_after} ns after the state");
    let stop_after = t_stop - t_state;
    assert!(stop_after > 500 * MS && stop_after <= 502 * MS, "safe stop {stop_after} ns after");
    // What the slave law used: hold, then safe stop, then the policy again; and the loop
    // recorded every period throughout (no gap in the 1 ms samples).
    let source_at = |t: u64| rec.commands.iter().find(|c| c.t_ns == t).unwrap().source;
    assert_eq!(source_at(t_hold), CommandSource::Hold);
    assert_eq!(source_at(t_stop), CommandSource::SafeStop);
    assert_eq!(source_at(t_fresh), CommandSource::Policy);
    for w in rec.slave.windows(2) {
        assert_eq!(w[1].t_ns - w[0].t_ns, MS, "a sample every period");
    }
}
