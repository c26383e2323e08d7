//! `Trial`, the trial that pauses at every policy period: driven by hand it is `run_trial`
//! bit for bit, trials stepped side by side do not affect each other, and a policy that never
//! answers makes the slave hold, then safe-stop (the daemon's arbiter; its transitions are
//! compared with the daemon's in `crates/daemon/tests/arbiter_both_paths.rs`).

mod common;
use bilateral::{ControllerConfig, Method, Mode};
use common::{demonstrate, replay, scenario};
use sim_touch::{DriveSpec, Policy, PolicyTiming, ReplayPolicy, Scenario, Trial, TrialSummary};

fn autonomous() -> DriveSpec {
    DriveSpec::Autonomous { method: Method::Sm4ch, timing: PolicyTiming::default() }
}

#[test]
fn stepped_by_hand_a_trial_is_run_trial_bit_for_bit() {
    let s = scenario("salad1", "");
    let (demo, frames) = demonstrate(&s, 7);
    let whole = replay(&s, 7, frames.clone(), 1.0);
    let mut policy = ReplayPolicy::new(frames, 1.0, 9);
    policy.reset();
    let mut trial = Trial::new(&s, autonomous(), 7, &ControllerConfig::default()).unwrap();
    let mut asked = 0;
    while let Some(frame) = trial.advance(None) {
        assert_eq!(frame.seq, asked, "frames are numbered in order");
        assert_eq!(trial.periods_run(), 20 * asked + 1, "one frame every 20 periods");
        asked += 1;
        trial.answer(policy.command(&frame));
    }
    assert!(trial.is_done());
    assert_eq!(asked, 350);
    let stepped = trial.finish(None);
    assert_eq!(stepped, whole);
    assert_ne!(stepped.hash, demo.hash, "the replay is its own trajectory (20 ms hold)");
}

#[test]
fn trials_stepped_side_by_side_are_independent() {
    let salad = scenario("salad1", "");
    let pasta = Scenario::from_toml(
        "name = \"pasta\"\nduration_s = 3.0\n[food]\nname = \"pasta\"\n",
        "test",
    )
    .expect("valid scenario");
    let (_, fa) = demonstrate(&salad, 1);
    let (_, fb) = demonstrate(&pasta, 2);
    let alone = [replay(&salad, 1, fa.clone(), 1.0), replay(&pasta, 2, fb.clone(), 1.0)];
    let cfg = ControllerConfig::default();
    let mut trials = [
        (Trial::new(&salad, autonomous(), 1, &cfg).unwrap(), ReplayPolicy::new(fa, 1.0, 9)),
        (Trial::new(&pasta, autonomous(), 2, &cfg).unwrap(), ReplayPolicy::new(fb, 1.0, 9)),
    ];
    for (_, p) in &mut trials {
        p.reset();
    }
    loop {
        let mut any = false;
        for (t, p) in &mut trials {
            if let Some(frame) = t.advance(None) {
                any = true;
                t.answer(p.command(&frame));
            }
        }
        if !any {
            break;
        }
    }
    let [(a, _), (b, _)] = trials;
    let together: [TrialSummary; 2] = [a.finish(None), b.finish(None)];
    assert_eq!(together, alone);
    assert_eq!(together[1].samples, 3000, "the shorter trial ends first");
}

#[test]
fn unanswered_frames_hold_then_safe_stop_the_slave_and_stray_answers_are_ignored() {
    let s = scenario("salad1", "");
    let cfg = ControllerConfig::default();
    let mut silent = Trial::new(&s, autonomous(), 3, &cfg).unwrap();
    let mut frames = 0;
    while silent.advance(None).is_some() {
        frames += 1;
    }
    let held = silent.finish(None);
    assert_eq!(frames, 350);
    assert!(!held.verdict.success, "nobody serves the food");
    assert_eq!(held.rejected_commands, 0, "no command arrived, none was rejected");
    // What it did, frame by frame (the same trial again, its arbiter read before `finish`):
    let mut silent = Trial::new(&s, autonomous(), 3, &cfg).unwrap();
    let mut modes = Vec::new();
    while let Some(frame) = silent.advance(None) {
        modes.push(frame.mode);
    }
    assert!(modes[..=50].iter().all(|&m| m == Mode::Autonomous(Method::Sm4ch).code()), "hold");
    assert!(modes[51..].iter().all(|&m| m == Mode::SafeStop.code()), "safe stop after 1 s");
    let c = silent.arbiter().unwrap().counters();
    assert_eq!((c.received, c.stale_holds, c.stale_safe_stops), (0, 0, 1));
    assert_eq!(silent.finish(None), held, "deterministic");
    // A teleoperated trial never asks; an answer without a question changes nothing.
    let mut teleop = Trial::new(&s, DriveSpec::Teleop(Mode::Teleop4ch), 3, &cfg).unwrap();
    teleop.answer(bilateral::CommandFrame {
        seq: 0,
        time_ns: 0,
        episode: 0,
        dims: 9,
        cmd: [f64::NAN; 9],
    });
    assert!(teleop.advance(None).is_none());
    let r = teleop.finish(None);
    let (demo, _) = demonstrate(&s, 3);
    assert_eq!(r.hash, demo.hash);
    assert_eq!(r.rejected_commands, 0);
}
