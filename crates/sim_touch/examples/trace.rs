//! Print one teleoperated trial as text: every phase event, and every `EVERY_MS` the spoon,
//! food and fork positions, the contact forces and the slave's load torque.
//! `cargo run --release -p sim_touch --example trace -- FOOD SEED [4ch|possym] [EVERY_MS]`
//! (`SCN_EXTRA` adds scenario lines, as in `demo_rate`).

use bilateral::{ControllerConfig, Mode};
use sim_touch::{Drive, Sample, Scenario, TrialSink, run_trial};

struct Print {
    every_ms: u64,
    n: u64,
}

impl TrialSink for Print {
    fn sample(&mut self, s: &Sample<'_>) {
        self.n += 1;
        if self.n == 1 {
            let (a, b) = (s.world.geo.plate_a.center, s.world.geo.plate_b.center);
            println!(
                "plate A centre {:7.4} {:7.4} {:7.4}, plate B centre {:7.4} {:7.4} {:7.4}",
                a.x, a.y, a.z, b.x, b.y, b.z
            );
        }
        if self.n % self.every_ms != 0 {
            return;
        }
        let (spoon, _) = s.world.spoon();
        let f = s.world.food.p;
        let k = s.world.fork.p;
        let c = &s.report.contacts;
        let tau = s.report.slave_load_n_m;
        println!(
            "{:6.3} spoon {:7.4} {:7.4} {:7.4} food {:7.4} {:7.4} {:7.4} fork {:7.4} {:7.4} {:7.4} \
             F food-spoon {:5.2} fork {:5.2} spoon-plate {:5.2} tau {:6.3} {:6.3} {:6.3}",
            s.t_s,
            spoon.x,
            spoon.y,
            spoon.z,
            f.x,
            f.y,
            f.z,
            k.x,
            k.y,
            k.z,
            c.food_spoon_n,
            c.food_fork_n,
            c.spoon_plate_n,
            tau.x,
            tau.y,
            tau.z
        );
    }
    fn event(&mut self, t_s: f64, kind: &str, detail: &str) {
        println!("{t_s:6.3} EVENT {kind} {detail}");
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let food = args.get(1).map_or("salad1", String::as_str);
    let seed: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0);
    let mode = match args.get(3).map_or("4ch", String::as_str) {
        "possym" => Mode::TeleopPossym,
        _ => Mode::Teleop4ch,
    };
    let every_ms: u64 = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(100);
    let extra = std::env::var("SCN_EXTRA").unwrap_or_default().replace("\\n", "\n");
    let text = format!("name = \"{food}\"\n{extra}\n[food]\nname = \"{food}\"\n");
    let scenario = Scenario::from_toml(&text, "inline").expect("valid scenario");
    let mut sink = Print { every_ms, n: 0 };
    let s = run_trial(
        &scenario,
        Drive::Teleop(mode),
        seed,
        &ControllerConfig::default(),
        Some(&mut sink),
    )
    .expect("trial runs");
    println!("{:?}", s.verdict);
}
