//! Teleoperated demonstrations with the simulated operator and partner: the success rate
//! over 80 seeded trials, determinism, and the paper's two perturbations.

use bilateral::{ControllerConfig, Mode};
use sim_touch::{Drive, run_trial};

mod common;
use common::{demonstrate, replay, scenario};

const TRAINED: [&str; 4] = ["salad1", "salad2", "pasta", "orange"];

fn success_rate(mode: Mode) -> usize {
    TRAINED
        .iter()
        .map(|food| {
            let s = scenario(food, "");
            (0..20)
                .filter(|&seed| {
                    run_trial(&s, Drive::Teleop(mode), seed, &ControllerConfig::default(), None)
                        .unwrap()
                        .verdict
                        .success
                })
                .count()
        })
        .sum()
}

#[test]
fn four_channel_demonstrations_succeed_at_least_95_percent_and_possym_less() {
    let four = success_rate(Mode::Teleop4ch);
    let possym = success_rate(Mode::TeleopPossym);
    eprintln!("demonstrations: 4ch {four}/80, position-symmetric {possym}/80");
    assert!(four >= 76, "4ch demonstrations: {four}/80 succeeded");
    // Position-symmetric control feeds the partner's pushes back only through the soft
    // position coupling (J Kp / 2): the same operator does markedly worse.
    assert!(possym < four, "possym {possym}/80 vs 4ch {four}/80");
}

#[test]
fn a_scenario_and_a_seed_give_the_same_trajectory() {
    let s = scenario("pasta", "[partner]\npushbacks = 1");
    let run = |seed| {
        run_trial(&s, Drive::Teleop(Mode::Teleop4ch), seed, &ControllerConfig::default(), None)
            .unwrap()
    };
    let (a, b, c) = (run(7), run(7), run(8));
    assert_eq!(a.hash, b.hash);
    assert_eq!(a, b);
    assert_ne!(a.hash, c.hash, "another seed must give another trajectory");
}

#[test]
fn an_open_loop_replay_meets_a_raised_plate_early_and_presses_harder() {
    let nominal = scenario("salad1", "");
    let raised = scenario("salad1", "[world]\nplate_raise_m = 0.02");
    let (_, frames) = demonstrate(&nominal, 3);
    let same = replay(&nominal, 3, frames.clone(), 1.0);
    let high = replay(&raised, 3, frames, 1.0);
    assert!(same.verdict.success, "replay on the nominal plate: {:?}", same.verdict);
    // Whether it then counts as a collision depends on how long it presses (judge.rs): the
    // physical fact is the harder contact (2.0x here before the partner's lead began from its
    // hand, 1.997x since: the ratio follows the demonstration, the fact is "clearly harder").
    assert!(
        high.peak_spoon_plate_n > 1.5 * same.peak_spoon_plate_n,
        "raised plate peak {} N vs nominal {} N",
        high.peak_spoon_plate_n,
        same.peak_spoon_plate_n
    );
}

#[test]
fn a_longer_spoon_shifts_the_tip_path_of_the_same_joint_path_by_millimetres() {
    use sim_touch::{geometry::WorldGeometry, scenario::WorldSpec};
    let short = WorldGeometry::new(&WorldSpec::default());
    let long = WorldGeometry::new(&WorldSpec { spoon_extension_m: 0.02, ..WorldSpec::default() });
    let (_, frames) = demonstrate(&scenario("salad1", ""), 3);
    let shifts: Vec<f64> = frames
        .iter()
        .map(|f| {
            let theta = dynamics::Vector3::new(f[0], f[1], f[2]);
            (long.slave.fk(&theta) - short.slave.fk(&theta)).norm()
        })
        .collect();
    let max = shifts.iter().cloned().fold(0.0, f64::max);
    let min = shifts.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(max > 1e-3 && max < 0.015, "largest tip shift {max} m");
    // It varies along the path (θ1 and θ3 change the lower arm's direction).
    assert!(max - min > 1e-3, "the shift varies along the path ({min}..{max} m)");
}

#[test]
fn a_position_symmetric_operator_serves_pasta_by_sight() {
    // Without force feedback the operator stops by sight just above the plate and leans
    // the handle until it sees the spoon where it meant it (operator/by_sight.rs); this
    // seeded pasta trial then succeeds: served, not crushed, not dropped (before that
    // change it timed out).
    let s = scenario("pasta", "");
    let r = run_trial(&s, Drive::Teleop(Mode::TeleopPossym), 5, &ControllerConfig::default(), None)
        .unwrap();
    assert!(r.verdict.success, "pasta, position-symmetric, seed 5: {:?}", r.verdict);
}
