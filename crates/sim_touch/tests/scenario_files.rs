//! Every scenario file shipped under `scenarios/` is valid and means what its name says.

use std::path::Path;

use sim_touch::Scenario;

fn load(name: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios").join(name);
    Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn every_shipped_scenario_is_valid() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let s = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(format!("{}.toml", s.name), path.file_name().unwrap().to_string_lossy());
            n += 1;
        }
    }
    assert!(n >= 12, "the paper's 12 conditions at least, found {n}");
}

#[test]
fn the_paper_perturbations_change_what_they_name() {
    assert_eq!(load("spoon-long-pingpong.toml").world.spoon_extension_m, 0.02);
    assert_eq!(load("plate-high-rubberball.toml").world.plate_raise_m, 0.02);
    assert_eq!(load("pushback-salad1.toml").partner.pushbacks, 2);
    let trained: Vec<bool> = ["salad1", "salad2", "pasta", "orange", "pingpong", "towel"]
        .iter()
        .map(|f| load(&format!("{f}.toml")).food_params().trained)
        .collect();
    assert_eq!(trained, [true, true, true, true, false, false]);
}
