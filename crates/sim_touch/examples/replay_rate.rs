//! Recorded masters replayed as the slave's SM-4CH command on their own partner (issue 14,
//! rung 2): each seed's 4ch teleoperated trial is recorded, and its master replayed with the
//! policy's timing (20 ms frames, 20 ms latency) and as 1 ms frames.
//! `cargo run --release -p sim_touch --example replay_rate -- [TRIALS_PER_FOOD] [point|mean]`
//! (`FOODS=a,b` picks catalogue foods). `point`: each 20 ms frame is the master sampled at
//! the frame's time (what a model trained on the paper's target predicts); `mean`: the
//! master's mean over the 20 ms the frame is held.

use std::collections::BTreeMap;

use bilateral::{ControllerConfig, Method, Mode};
use sim_touch::replay::{MasterRecorder, ReplayPolicy, hold_means};
use sim_touch::{Drive, PolicyTiming, Scenario, run_trial};

fn main() {
    let n: u64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(20);
    let foods: Vec<String> = std::env::var("FOODS")
        .map(|f| f.split(',').map(String::from).collect())
        .unwrap_or_else(|_| ["salad1", "salad2", "pasta", "orange"].map(String::from).to_vec());
    let mean = std::env::args().nth(2).as_deref() == Some("mean");
    let cfg = ControllerConfig::default();
    let mut totals = [0u64; 3];
    for food in &foods {
        let text = format!("name = \"{food}\"\n[food]\nname = \"{food}\"\n");
        let scenario = Scenario::from_toml(&text, "inline").expect("valid scenario");
        let mut counts = [0u64; 3];
        let mut reasons: BTreeMap<String, Vec<u64>> = BTreeMap::new();
        for seed in 0..n {
            let mut rec20 = MasterRecorder::new(0.02);
            let demo =
                run_trial(&scenario, Drive::Teleop(Mode::Teleop4ch), seed, &cfg, Some(&mut rec20))
                    .expect("trial runs");
            if !demo.verdict.success {
                continue;
            }
            counts[0] += 1;
            let mut rec1 = MasterRecorder::new(0.001);
            run_trial(&scenario, Drive::Teleop(Mode::Teleop4ch), seed, &cfg, Some(&mut rec1))
                .expect("trial runs");
            let frames20 = if mean { hold_means(&rec1.frames, 20) } else { rec20.frames };
            for (slot, frames, period_s) in [(1, frames20, 0.02), (2, rec1.frames, 0.001)] {
                let mut policy = ReplayPolicy::new(frames, 1.0, 9);
                let timing = PolicyTiming { period_s, latency_s: period_s };
                let drive =
                    Drive::Autonomous { method: Method::Sm4ch, policy: &mut policy, timing };
                let s = run_trial(&scenario, drive, seed, &cfg, None).expect("trial runs");
                if s.verdict.success {
                    counts[slot] += 1;
                } else if slot == 1 {
                    let r = s.verdict.reason.map_or("?", |r| r.name()).to_owned();
                    reasons.entry(r).or_default().push(seed);
                }
            }
        }
        println!(
            "{food:8} demos {}  replay 20 ms {}  1 ms {}  20 ms failures: {reasons:?}",
            counts[0], counts[1], counts[2]
        );
        for (t, c) in totals.iter_mut().zip(counts) {
            *t += c;
        }
    }
    println!("total demos {}  replay 20 ms {}  1 ms {}", totals[0], totals[1], totals[2]);
}
