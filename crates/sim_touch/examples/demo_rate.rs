//! Demonstration success rate of the simulated operator over seeded trials.
//! `cargo run --release -p sim_touch --example demo_rate -- [4ch|possym] [TRIALS_PER_FOOD]`
//! `FOODS=a,b` picks catalogue foods (`SCN_EXTRA` adds TOML lines to each); `SCENARIOS=f,g`
//! runs scenario files instead (`SCENARIOS=scenarios/pingpong.toml,...`); `SEED0=100` starts
//! the seeds there instead of at 0.

use std::collections::BTreeMap;

use bilateral::{ControllerConfig, Mode};
use sim_touch::{Drive, Scenario, run_trial};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = match args.get(1).map_or("4ch", String::as_str) {
        "possym" => Mode::TeleopPossym,
        _ => Mode::Teleop4ch,
    };
    let n: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(20);
    let seed0: u64 = std::env::var("SEED0").ok().and_then(|s| s.parse().ok()).unwrap_or(0);
    let extra = std::env::var("SCN_EXTRA").unwrap_or_default().replace("\\n", "\n");
    let mut total = 0;
    let start = std::time::Instant::now();
    let foods: Vec<String> = std::env::var("FOODS")
        .map(|f| f.split(',').map(String::from).collect())
        .unwrap_or_else(|_| ["salad1", "salad2", "pasta", "orange"].map(String::from).to_vec());
    let scenarios: Vec<(String, Scenario)> = match std::env::var("SCENARIOS") {
        Ok(files) => files
            .split(',')
            .map(|f| {
                let text = std::fs::read_to_string(f).expect("scenario file reads");
                let name = std::path::Path::new(f)
                    .file_stem()
                    .map_or(f.into(), |s| s.to_string_lossy().into());
                (name, Scenario::from_toml(&text, f).expect("valid scenario"))
            })
            .collect(),
        Err(_) => foods
            .iter()
            .map(|food| {
                let text = format!("name = \"{food}\"\n{extra}\n[food]\nname = \"{food}\"\n");
                (food.clone(), Scenario::from_toml(&text, "inline").expect("valid scenario"))
            })
            .collect(),
    };
    for (food, scenario) in &scenarios {
        let mut reasons: BTreeMap<String, Vec<u64>> = BTreeMap::new();
        let mut ok = 0;
        for seed in seed0..seed0 + n {
            let s =
                run_trial(scenario, Drive::Teleop(mode), seed, &ControllerConfig::default(), None)
                    .expect("trial runs");
            if s.verdict.success {
                ok += 1;
            } else {
                let r = s.verdict.reason.map_or("?", |r| r.name()).to_owned();
                reasons.entry(r).or_default().push(seed);
            }
        }
        total += ok;
        println!("{food:8} {ok}/{n}  failures: {reasons:?}");
    }
    println!(
        "total {total}/{}  ({:.1} ms per trial)",
        scenarios.len() as u64 * n,
        start.elapsed().as_secs_f64() * 1000.0 / (scenarios.len() as u64 * n) as f64
    );
}
