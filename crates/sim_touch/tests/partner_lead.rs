//! The partner's lead starts where its hand is: a hand's plan never steps (docs/sim.md, the
//! partner, "The lead starts where the hand is"). Its velocity at the lead's start is that of a
//! minimum-jerk movement beginning at rest, not the millimetres-per-millisecond of a jump onto
//! the transport arc that kicked the fork through the hand's damping.

use bilateral::{ControllerConfig, Mode};
use sim_touch::{Drive, Sample, TrialSink, geometry::horizontal_norm, run_trial};

mod common;
use common::scenario;

/// The partner's horizontal plan speed [m/s] per sample (the lead's blend onto the arc is
/// horizontal; the press moves the plan vertically, after the food it sees), and when its
/// lead began [s].
#[derive(Default)]
struct PlanSpeed {
    t_s: Vec<f64>,
    speed_m_s: Vec<f64>,
    lead_at_s: Option<f64>,
    /// Whether the food touched the spoon in the first sample of the lead.
    food_on_spoon_at_lead: Option<bool>,
}

impl TrialSink for PlanSpeed {
    fn sample(&mut self, s: &Sample<'_>) {
        self.t_s.push(s.t_s);
        let v = s.world.fork_hand.target_v;
        self.speed_m_s.push(horizontal_norm(&v));
        if self.lead_at_s.is_some() && self.food_on_spoon_at_lead.is_none() {
            self.food_on_spoon_at_lead = Some(s.report.contacts.food_spoon_n > 0.0);
        }
    }
    fn event(&mut self, t_s: f64, kind: &str, detail: &str) {
        if kind == "phase" && detail == "partner:transport" && self.lead_at_s.is_none() {
            self.lead_at_s = Some(t_s);
        }
    }
}

#[test]
fn the_lead_starts_from_the_hand_without_a_step() {
    // A food the tines hold (salad 1) and a ball they cannot (the fork guards it).
    // Trials where the food has already left the spoon (a ball rolling off the plate, chased
    // by the partner's press) are no lead onto a held food; at least three per food are checked.
    for food in ["salad1", "pingpong"] {
        let mut checked = 0;
        for seed in 0..8 {
            let mut sink = PlanSpeed::default();
            let drive = Drive::Teleop(Mode::Teleop4ch);
            let s = scenario(food, "");
            run_trial(&s, drive, seed, &ControllerConfig::default(), Some(&mut sink))
                .expect("trial runs");
            let t0 = sink.lead_at_s.unwrap_or_else(|| panic!("{food} {seed}: no lead"));
            if sink.food_on_spoon_at_lead != Some(true) {
                continue;
            }
            checked += 1;
            // The first 50 ms of the lead: a minimum-jerk blend of a gap of at most a few
            // centimetres over 0.25 s moves at well under 0.1 m/s there (peak 1.875 d / T).
            let peak = sink
                .t_s
                .iter()
                .zip(&sink.speed_m_s)
                .filter(|(t, _)| **t >= t0 && **t < t0 + 0.05)
                .map(|(_, v)| *v)
                .fold(0.0f64, f64::max);
            assert!(
                peak < 0.1,
                "{food} seed {seed}: the plan moves at {peak:.3} m/s as the lead starts"
            );
        }
        assert!(checked >= 3, "{food}: only {checked} of 8 leads start with the food on the spoon");
    }
}
