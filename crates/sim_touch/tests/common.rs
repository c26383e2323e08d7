//! Shared helpers of the sim_touch tests.
#![allow(dead_code)]

use bilateral::{ControllerConfig, Method, Mode};
use sim_touch::{
    Drive, MasterRecorder, PolicyTiming, ReplayPolicy, Scenario, TrialSummary, run_trial,
};

/// A scenario for `food` with extra TOML (top-level tables) appended.
pub fn scenario(food: &str, extra: &str) -> Scenario {
    let text = format!("name = \"{food}\"\n[food]\nname = \"{food}\"\n{extra}\n");
    Scenario::from_toml(&text, "test").expect("valid scenario")
}

/// A 4ch demonstration and the master frames recorded every 20 ms.
pub fn demonstrate(s: &Scenario, seed: u64) -> (TrialSummary, Vec<[f64; 9]>) {
    let mut rec = MasterRecorder::new(0.02);
    let summary = run_trial(
        s,
        Drive::Teleop(Mode::Teleop4ch),
        seed,
        &ControllerConfig::default(),
        Some(&mut rec),
    )
    .expect("trial runs");
    (summary, rec.frames)
}

/// Replays master frames as SM-4CH commands with the paper's 20 ms hold and latency.
pub fn replay(s: &Scenario, seed: u64, frames: Vec<[f64; 9]>, speed: f64) -> TrialSummary {
    let mut policy = ReplayPolicy::new(frames, speed, 9);
    let drive = Drive::Autonomous {
        method: Method::Sm4ch,
        policy: &mut policy,
        timing: PolicyTiming::default(),
    };
    run_trial(s, drive, seed, &ControllerConfig::default(), None).expect("trial runs")
}
