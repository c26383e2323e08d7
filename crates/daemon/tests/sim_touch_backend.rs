//! The daemon on the simulated serving world: in teleop-4ch the simulated operator and
//! partner (not a script) scoop the food off plate A and carry it, in real time.

mod common;
use common::{Daemon, repo_root};

#[test]
fn teleop_4ch_on_the_serving_world_lifts_the_food() {
    let scenario = repo_root().join("scenarios/salad1.toml");
    let extra = format!(
        "[backend]\nkind = \"sim-touch\"\n\n[backend.sim_touch]\nscenario = \"{}\"\nseed = 3\n",
        scenario.display()
    );
    let mut d = Daemon::start("touch", "teleop-4ch", &extra, Some(4.5));
    let exit = d.wait_exit(std::time::Duration::from_secs(60));
    assert!(exit.status.success(), "{}", exit.stderr);
    let files = d.recordings();
    let rec = recorder::read_files(&files).unwrap();
    assert!(rec.world.len() > 4000, "world samples: {}", rec.world.len());
    let food_y: Vec<f64> = rec
        .world
        .iter()
        .map(|w| w.bodies.iter().find(|b| b.name == "food").expect("food body").p[1])
        .collect();
    let rest = food_y[0];
    let top = food_y.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    // The partner pushed it onto the spoon and the operator lifted it (≈ 3 cm) in 4.5 s.
    assert!(top - rest > 0.015, "food rose only {} m", top - rest);
    let run = rec.run.expect("run metadata");
    assert!(run.scenario_toml.contains("salad1"), "the scenario is in the file");
}
