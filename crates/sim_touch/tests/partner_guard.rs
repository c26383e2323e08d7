//! The partner guards a ball and presses everything else (docs/sim.md, the partner, "A ball
//! is guarded, not pressed"): a fork pressed on a hard sphere from above squeezes it out
//! sideways, so a person rests the fork beside it instead. Over the phases in which the
//! partner holds the food on the spoon (press and transport), the fork then bears on a ball
//! only when the ball rolls into it, and on a food its tines hold with the press it aims for.

use bilateral::{ControllerConfig, Mode};
use sim_touch::{Drive, Sample, TrialSink, run_trial};

mod common;
use common::scenario;

/// The mean food–fork contact force over the samples of the partner's press and transport
/// phases [N], and how many such samples there were.
#[derive(Default)]
struct HoldForce {
    holding: bool,
    sum_n: f64,
    samples: u32,
}

impl TrialSink for HoldForce {
    fn sample(&mut self, s: &Sample<'_>) {
        if self.holding {
            self.sum_n += s.report.contacts.food_fork_n;
            self.samples += 1;
        }
    }
    fn event(&mut self, _t_s: f64, kind: &str, detail: &str) {
        if kind == "phase" && detail.starts_with("partner:") {
            self.holding = matches!(detail, "partner:press" | "partner:transport");
        }
    }
}

fn mean_hold_force_n(food: &str, seed: u64) -> f64 {
    let mut sink = HoldForce::default();
    let drive = Drive::Teleop(Mode::Teleop4ch);
    run_trial(&scenario(food, ""), drive, seed, &ControllerConfig::default(), Some(&mut sink))
        .expect("trial runs");
    assert!(
        sink.samples > 500,
        "{food} {seed}: the partner held the food only {} ms",
        sink.samples
    );
    sink.sum_n / f64::from(sink.samples)
}

#[test]
fn a_ball_is_guarded_and_a_food_the_tines_hold_is_pressed() {
    // The press aims at 0.3 N (the scenario default); a guard aims at nothing, and bears only
    // what a ball rolling or leaning into it pushes (a 25 g rubber ball in a bowl tilted 9°:
    // about 0.04 N). Half the press target separates the two.
    let half_press_n = 0.15;
    for seed in 0..4 {
        for food in ["pingpong", "rubberball"] {
            let f = mean_hold_force_n(food, seed);
            assert!(
                f < half_press_n,
                "{food} seed {seed}: the fork bears on the ball with {f:.3} N"
            );
        }
        for food in ["salad1", "pasta"] {
            let f = mean_hold_force_n(food, seed);
            assert!(f > half_press_n, "{food} seed {seed}: the fork presses with only {f:.3} N");
        }
    }
}
