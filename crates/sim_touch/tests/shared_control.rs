//! Shared control (DAgger-style collection, beyond the paper): the operator's share β of the
//! slave's command. β = 1 is plain 4ch teleoperation bit for bit; β < 1 lets the policy move
//! the slave, and the operator's master answers the states it leads into.

mod common;
use bilateral::{ControllerConfig, Method, Mode};
use common::{demonstrate, scenario};
use sim_touch::{Drive, PolicyTiming, ReplayPolicy, TrialSummary, run_trial};

fn shared(food: &str, seed: u64, frames: Vec<[f64; 9]>, speed: f64, beta: f64) -> TrialSummary {
    let s = scenario(food, "");
    let mut policy = ReplayPolicy::new(frames, speed, 9);
    let drive = Drive::Shared { policy: &mut policy, timing: PolicyTiming::default(), beta };
    run_trial(&s, drive, seed, &ControllerConfig::default(), None).expect("trial runs")
}

#[test]
fn with_the_whole_share_to_the_operator_it_is_4ch_teleoperation() {
    let s = scenario("salad1", "");
    let (demo, frames) = demonstrate(&s, 5);
    let teleop =
        run_trial(&s, Drive::Teleop(Mode::Teleop4ch), 5, &ControllerConfig::default(), None)
            .expect("trial runs");
    assert_eq!(demo.hash, teleop.hash);
    // A policy that would play the demonstration at half speed changes nothing at β = 1.
    let r = shared("salad1", 5, frames, 0.5, 1.0);
    assert_eq!(r.hash, teleop.hash);
    assert_eq!(r.verdict, teleop.verdict);
}

#[test]
fn a_share_to_the_policy_moves_the_slave_and_the_operator_still_completes_the_task() {
    let s = scenario("salad1", "");
    let (demo, frames) = demonstrate(&s, 5);
    assert!(demo.verdict.success);
    // A policy lagging the operator (the demonstration played at 0.8 speed) with half the
    // share: a different trajectory, which the operator (feeling and seeing the slave)
    // still brings to a success.
    let r = shared("salad1", 5, frames.clone(), 0.8, 0.5);
    assert_ne!(r.hash, demo.hash);
    assert!(r.verdict.success, "{:?}", r.verdict);
    // All the share to the same lagging policy: the operator's master no longer reaches
    // the slave's command, and the lagging command loses the food as an autonomous replay.
    let alone = shared("salad1", 5, frames, 0.6, 0.0);
    let mut policy = ReplayPolicy::new(demonstrate(&s, 5).1, 0.6, 9);
    let auto = run_trial(
        &s,
        Drive::Autonomous {
            method: Method::Sm4ch,
            policy: &mut policy,
            timing: PolicyTiming::default(),
        },
        5,
        &ControllerConfig::default(),
        None,
    )
    .expect("trial runs");
    assert!(!alone.verdict.success && !auto.verdict.success, "{alone:?} {auto:?}");
}
