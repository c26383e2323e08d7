//! The loop's logic on a fake clock (no wall time): schedule, state frames, command use,
//! staleness, overruns, wake-up latency, mode changes and recording through the mailbox.

#[path = "common/rig.rs"]
mod rig;

use std::sync::atomic::AtomicBool;

use daemon::config::ModeName;
use daemon::rt_loop::LoopRequest;
use ipc::{CommandState, ControlError};
use recorder::{CommandSource, EventKind, Recorder, RecorderConfig, RunMetadata, read_file};
use rig::rig;

const TARGET: [f64; 3] = [0.25, 0.65, 0.35];

#[test]
fn an_autonomous_run_follows_the_policy_on_the_schedule() {
    let mut r = rig(ModeName::Autonomous, TARGET, None, None);
    r.clock.set_wake_latency_ns(7_000);
    let stop = AtomicBool::new(false);
    let out = r.rt.run(&mut r.clock, &stop, Some(3000));
    assert_eq!(out.iterations, 3000);
    let s = out.status;
    assert_eq!(s.states_published, 150, "one state per 20 ms");
    assert_eq!(s.commands_accepted, 150, "every state answered and used");
    assert_eq!((s.stale_holds, s.stale_safe_stops, s.dropped_total()), (0, 0, 0));
    assert_eq!(s.command_state, CommandState::Fresh as u32);
    for (j, (got, want)) in s.slave_theta.iter().zip(TARGET).enumerate() {
        assert!((got - want).abs() < 1e-4, "joint {}: {got} vs {want}", j + 1);
    }
    // The fake clock: every wake-up exactly 7 µs late, no overrun.
    assert_eq!((s.wakeup_p50_ns, s.wakeup_max_ns, s.overruns), (7_000, 7_000, 0));
    // State times are the schedule t0 + k·T, k = 0, 20, 40, …
    let published = r.published.borrow();
    let t0 = published[0].time_ns;
    for (i, f) in published.iter().enumerate() {
        assert_eq!((f.seq, f.time_ns), (i as u64 + 1, t0 + i as u64 * 20_000_000));
    }
}

#[test]
fn silence_holds_then_safe_stops_and_a_late_iteration_is_an_overrun() {
    let mut r = rig(ModeName::Autonomous, TARGET, None, Some((1500, 1_500_000)));
    let stop = AtomicBool::new(false);
    r.rt.run(&mut r.clock, &stop, Some(500));
    *r.silent.borrow_mut() = true;
    let out = r.rt.run(&mut r.clock, &stop, Some(1500));
    let s = out.status;
    // A new run starts a new episode: the slave holds before any command, then safe-stops
    // after 1 s of silence; no resume (the policy stays silent).
    assert_eq!(s.episode, 2);
    assert_eq!(s.stale_safe_stops, 1);
    assert_eq!(s.command_state, CommandState::SafeStop as u32);
    assert_eq!(s.mode, 4);
    // Iteration 1500 of the backend (the 1000th of this run) took 1.5 ms more: one overrun.
    assert_eq!(s.overruns, 1);
    assert!(s.work_max_ns >= 1_500_000);
}

#[test]
fn mode_changes_episodes_and_recording_go_through_the_mailbox() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("loop.mcap");
    let mut r = rig(ModeName::Hold, TARGET, None, None);
    let stop = AtomicBool::new(false);
    r.rt.run(&mut r.clock, &stop, Some(100));
    assert_eq!(r.rt.status().command_state, CommandState::Unused as u32);

    let (recorder, sink) =
        Recorder::start(&path, RecorderConfig::default(), RunMetadata::default()).unwrap();
    assert!(
        r.control
            .requests
            .push(LoopRequest::Attach { sink, detail: "recording started".into() })
            .is_ok()
    );
    assert!(
        r.control
            .requests
            .push(LoopRequest::SetMode(ModeName::Teleop4ch, bilateral::Method::Sm4ch))
            .is_ok()
    );
    r.rt.run(&mut r.clock, &stop, Some(2000));
    for _ in 0..2 {
        let reply = r.control.replies.pop().unwrap();
        assert_eq!(reply.error, ControlError::None);
    }
    let teleop = r.rt.status();
    assert_eq!((teleop.mode, teleop.recording), (1, 1));
    // The simulated operator moved the master; 4ch made the slave follow.
    assert!(
        (teleop.master_theta[0] - 0.1).abs() > 0.05,
        "master did not move: {:?}",
        teleop.master_theta
    );
    for j in 0..3 {
        assert!(
            (teleop.master_theta[j] - teleop.slave_theta[j]).abs() < 0.02,
            "joint {j}: {teleop:?}"
        );
    }
    assert!(
        r.control
            .requests
            .push(LoopRequest::SetMode(ModeName::Autonomous, bilateral::Method::Sm4ch))
            .is_ok()
    );
    assert!(r.control.requests.push(LoopRequest::EStop).is_ok());
    assert!(
        r.control
            .requests
            .push(LoopRequest::SetMode(ModeName::Hold, bilateral::Method::Sm4ch))
            .is_ok()
    );
    assert!(r.control.requests.push(LoopRequest::Detach).is_ok());
    r.rt.run(&mut r.clock, &stop, Some(10));
    let errors: Vec<_> = (0..4).map(|_| r.control.replies.pop().unwrap()).collect();
    assert_eq!(errors[0].status.episode, 1, "autonomous opened episode 1");
    assert_eq!(errors[1].status.estop, 1);
    assert_eq!(
        errors[2].error,
        ControlError::EstopLatched,
        "no mode change while the e-stop is latched"
    );
    let sink = errors[3].sink.as_ref().map(|_| ());
    assert!(sink.is_some(), "the sink came back");
    drop(errors);
    recorder.finish().unwrap();

    let rec = read_file(&path).unwrap();
    assert_eq!(
        rec.message_count("/slave/joints"),
        2000,
        "attached for exactly the 2000 iterations of the second run"
    );
    assert!(rec.commands.iter().any(|c| c.source == CommandSource::Master), "teleop recorded");
    let kinds: Vec<_> = rec.events.iter().map(|e| e.kind).collect();
    for k in [EventKind::Recording, EventKind::Phase, EventKind::SafeStop] {
        assert!(kinds.contains(&k), "{k:?} missing from {kinds:?}");
    }
    assert_eq!(rec.message_count("/loop_stats"), 2, "one per 1000 iterations");
}
