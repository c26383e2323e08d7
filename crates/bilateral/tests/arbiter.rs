//! The command arbiter through its public API: fresh → hold → safe stop by command age and
//! back, acceptance in order (validity, episode, seq window, newer seq) with the counter each
//! rejection feeds, the seq window, and episodes (`bilateral::arbiter`).

use bilateral::{
    Arbiter, CommandFrame, Rejection, SafetyLimits, Staleness,
    StalenessAction::{Fresh, Hold, SafeStop},
    Transition,
    arbiter::{Accepted, DropCounter},
};

const MS: u64 = 1_000_000;

fn arbiter() -> Arbiter {
    let mut a = Arbiter::new(
        SafetyLimits::default(),
        Staleness { hold_after_s: 0.060, safe_stop_after_s: 1.0 },
        4,
    );
    a.new_episode(0);
    a
}

fn frame(seq: u64, time_ns: u64, episode: u32) -> CommandFrame {
    let mut cmd = [0.0; 9];
    cmd[..3].copy_from_slice(&[0.1, 0.6, 0.3]);
    CommandFrame { seq, time_ns, episode, dims: 9, cmd }
}

#[test]
fn a_fresh_answer_is_used_then_goes_stale_then_safe_stops_and_resumes() {
    let mut a = arbiter();
    assert_eq!(a.state(), Some(Hold), "an episode starts in hold");
    let d = a.decide(10 * MS);
    assert_eq!((d.action, d.command, d.transition), (Hold, None, None), "no command yet");
    a.note_state(1, 20 * MS);
    a.offer(&frame(1, 20 * MS, 1)).unwrap();
    let d = a.decide(21 * MS);
    assert_eq!(d.transition, Some(Transition::Fresh { from: Hold, resume: false }));
    assert_eq!(d.command.unwrap().theta()[1], 0.6);
    let d = a.decide(80 * MS);
    assert_eq!((d.action, d.transition), (Fresh, None), "exactly 60 ms old: still fresh");
    assert_eq!(a.decide(81 * MS).transition, Some(Transition::Hold { from: Fresh }));
    assert_eq!(a.decide(1020 * MS).transition, None);
    let d = a.decide(1021 * MS);
    assert_eq!(d.transition, Some(Transition::SafeStop { from: Hold }));
    assert!(d.transition.unwrap().to() == SafeStop && d.command.is_none());
    // A new answer resumes.
    a.note_state(2, 1040 * MS);
    a.offer(&frame(2, 1040 * MS, 1)).unwrap();
    let t = a.decide(1041 * MS).transition.unwrap();
    assert_eq!(t, Transition::Fresh { from: SafeStop, resume: true });
    assert!(t.leaves_safe_stop());
    let c = *a.counters();
    assert_eq!((c.stale_holds, c.stale_safe_stops, c.resumes), (1, 1, 1));
}

#[test]
fn a_late_answer_during_a_safe_stop_leads_to_hold() {
    let mut a = arbiter();
    assert_eq!(a.decide(1001 * MS).transition, Some(Transition::SafeStop { from: Hold }));
    a.note_state(1, 1000 * MS);
    a.offer(&frame(1, 1000 * MS, 1)).unwrap();
    let t = a.decide(1070 * MS).transition.unwrap();
    assert_eq!(t, Transition::Hold { from: SafeStop }, "accepted, 70 ms old");
    assert!(t.leaves_safe_stop());
    assert_eq!(a.counters().accepted, 1, "a late command counts as accepted");
}

#[test]
fn bad_frames_are_dropped_counted_and_never_used() {
    let mut a = arbiter();
    a.note_state(1, 20 * MS);
    let mut nan = frame(1, 20 * MS, 1);
    nan.cmd[4] = f64::NAN;
    let mut far = frame(1, 20 * MS, 1);
    far.cmd[0] = 3.0;
    let mut dims = frame(1, 20 * MS, 1);
    dims.dims = 7;
    for f in [nan, far, dims] {
        let r = a.offer(&f).unwrap_err();
        assert!(matches!(r, Rejection::Invalid(_)));
        assert_eq!(r.counter(), DropCounter::Invalid);
    }
    assert_eq!(a.offer(&frame(9, 20 * MS, 1)), Err(Rejection::UnknownSeq));
    assert_eq!(a.offer(&frame(1, 21 * MS, 1)), Err(Rejection::UnknownSeq), "time must match");
    assert_eq!(a.offer(&frame(1, 20 * MS, 0)), Err(Rejection::Episode));
    assert_eq!(a.decide(21 * MS).command, None);
    a.offer(&frame(1, 20 * MS, 1)).unwrap();
    assert_eq!(a.offer(&frame(1, 20 * MS, 1)), Err(Rejection::OldSeq));
    let c = *a.counters();
    assert_eq!((c.received, c.accepted, c.dropped_invalid), (8, 1, 3));
    assert_eq!((c.dropped_unknown_seq, c.dropped_episode, c.dropped_old_seq), (2, 1, 1));
    assert_eq!(c.dropped_total(), 7);
    for (w, n) in [(DropCounter::UnknownSeq, 2), (DropCounter::OldSeq, 1)] {
        assert_eq!(c.dropped(w), n, "{}", w.name());
    }
}

#[test]
fn only_the_last_states_of_the_window_can_be_answered() {
    let mut a = arbiter();
    for seq in 1..=6 {
        a.note_state(seq, seq * 20 * MS);
    }
    assert_eq!(a.offer(&frame(2, 40 * MS, 1)), Err(Rejection::UnknownSeq), "left the window");
    assert_eq!(a.offer(&frame(3, 60 * MS, 1)), Ok(Accepted { superseded: false }));
    assert_eq!(a.offer(&frame(5, 100 * MS, 1)), Ok(Accepted { superseded: true }));
    assert_eq!(a.counters().superseded, 1, "seq 3 was replaced before use");
    assert_eq!(a.last_seq(), Some(5));
}

#[test]
fn a_new_episode_forgets_the_command_and_rejects_old_episode_answers() {
    let mut a = arbiter();
    a.note_state(1, 20 * MS);
    a.offer(&frame(1, 20 * MS, 1)).unwrap();
    assert_eq!(a.decide(21 * MS).action, Fresh);
    a.end_episode();
    assert_eq!(a.state(), None);
    assert_eq!(a.decide(22 * MS).transition, None, "no episode: no transition");
    assert_eq!(a.last_seq(), Some(1), "kept until the next episode");
    a.new_episode(30 * MS);
    assert_eq!((a.episode(), a.state(), a.last_seq()), (2, Some(Hold), None));
    assert_eq!(a.decide(31 * MS).command, None);
    a.note_state(2, 40 * MS);
    assert_eq!(a.offer(&frame(2, 40 * MS, 1)), Err(Rejection::Episode));
    a.begin_episode(0, 50 * MS);
    assert_eq!(a.offer(&frame(2, 40 * MS, 0)), Ok(Accepted { superseded: false }));
    let d = a.decide(51 * MS);
    assert_eq!(d.transition, Some(Transition::Fresh { from: Hold, resume: false }));
}
