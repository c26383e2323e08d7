//! Phenomena the world produces by physics (DESIGN §4), shown through replayed
//! demonstrations: the recorded master replayed as the command succeeds with the same
//! partner; a slower spoon than the partner sheds the food; a 2 cm higher plate is met early.

mod common;
use bilateral::{ControllerConfig, Mode};
use common::{demonstrate, replay, scenario};
use sim_touch::{Drive, MasterRecorder, replay::hold_means, run_trial};

#[test]
fn a_replayed_demonstration_succeeds_with_the_same_partner() {
    let s = scenario("salad1", "");
    let (demo, frames) = demonstrate(&s, 3);
    assert!(demo.verdict.success, "the demonstration itself must succeed: {:?}", demo.verdict);
    let r = replay(&s, 3, frames, 1.0);
    assert!(r.verdict.success, "replay failed: {:?}", r.verdict);
}

#[test]
fn a_spoon_slower_than_the_partner_loses_the_food() {
    let s = scenario("salad1", "");
    let (_, frames) = demonstrate(&s, 3);
    let slow = replay(&s, 3, frames, 0.6);
    eprintln!("slow replay: {:?}", slow.verdict);
    assert!(!slow.verdict.success);
}

#[test]
fn a_20ms_replay_needs_the_masters_mean_over_each_hold_not_its_sample() {
    // Seeds whose point-sampled 20 ms replay loses the food (`replay_rate -- 20`: orange
    // 2 and salad 1 10 are dropped); the same masters as hold means serve both.
    for (food, seed) in [("orange", 2), ("salad1", 10)] {
        let s = scenario(food, "");
        let (demo, points) = demonstrate(&s, seed);
        assert!(demo.verdict.success, "{food} {seed}: the demonstration must succeed");
        let mut rec = MasterRecorder::new(0.001);
        let cfg = ControllerConfig::default();
        run_trial(&s, Drive::Teleop(Mode::Teleop4ch), seed, &cfg, Some(&mut rec)).unwrap();
        let means = hold_means(&rec.frames, 20);
        assert_eq!(means.len(), points.len(), "one mean per 20 ms frame");
        let sampled = replay(&s, seed, points, 1.0);
        assert!(!sampled.verdict.success, "{food} {seed}: point replay {:?}", sampled.verdict);
        let held = replay(&s, seed, means, 1.0);
        assert!(held.verdict.success, "{food} {seed}: hold-mean replay {:?}", held.verdict);
    }
}

#[test]
fn hold_means_average_each_window_of_1ms_frames() {
    let frames: Vec<[f64; 9]> = (0..45).map(|k| [k as f64; 9]).collect();
    let m = hold_means(&frames, 20);
    assert_eq!(m.len(), 3);
    assert_eq!(m[0][0], 9.5); // mean of 0..=19
    assert_eq!(m[1][4], 29.5); // mean of 20..=39
    assert_eq!(m[2][8], 42.0); // what is left: 40..=44
}
