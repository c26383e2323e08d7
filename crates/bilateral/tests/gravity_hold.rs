//! With DOB compensation and a zero law a device released at rest holds its pose; the
//! uncompensated plant falls.

use dynamics::{
    DeviceParams, JointLimits, Observer, ObserverConfig, Plant, PlantOptions, PlantState,
};

mod common;
use common::{PERIOD_S, pose};

/// Runs `seconds` with `τref = τ̂dis` (zero law + DOB) or `τref = 0`, returns max drift.
fn drift(dob: bool, options: PlantOptions, seconds: f64) -> f64 {
    let params = DeviceParams::SLAVE;
    let plant = Plant::new(params, options, JointLimits::TOUCH);
    let theta0 = pose();
    let mut state = PlantState::at_rest(theta0);
    let mut obs = Observer::new(params, &ObserverConfig::default(), theta0).unwrap();
    // Released at rest: until now the device was held by its gravity compensation.
    let hold = params.gravity_friction(&theta0, &dynamics::Vector3::zeros());
    obs.warm_start(hold);
    let mut tau_ref = hold;
    let mut worst: f64 = 0.0;
    for _ in 0..(seconds / PERIOD_S) as usize {
        let est = obs.update(&plant.measure(&state), &tau_ref);
        tau_ref = if dob { est.tau_dis } else { dynamics::Vector3::zeros() };
        plant.step(&mut state, &tau_ref, PERIOD_S, |_| dynamics::Vector3::zeros());
        worst = worst.max((state.theta - theta0).amax());
    }
    worst
}

#[test]
fn dob_with_zero_law_holds_the_pose_while_the_bare_plant_falls() {
    let held = drift(true, PlantOptions::default(), 2.0);
    let fallen = drift(false, PlantOptions::default(), 2.0);
    // Stated bound: < 1e-9 rad over 2 s with exact parameters (pure round-off).
    assert!(held < 1e-9, "DOB-compensated drift {held} rad");
    assert!(fallen > 0.3, "uncompensated plant moved only {fallen} rad");
}

#[test]
fn dob_compensates_unmodelled_gravity_and_friction() {
    // True gravity 10 % above the identified value and Coulomb friction: the DOB sees both
    // as disturbance. The only drift is the velocity picked up while the observer converges
    // (≈ 1/g_d = 2.5 ms), which a zero law never brakes. Stated bound: 0.02 rad in 1 s.
    let options =
        PlantOptions { gravity_scale: 1.1, coulomb_n_m: [3e-3; 3], ..PlantOptions::default() };
    let held = drift(true, options, 1.0);
    let fallen = drift(false, options, 1.0);
    assert!(held < 0.02, "DOB-compensated drift {held} rad");
    assert!(fallen > 10.0 * held, "bare plant {fallen} vs DOB {held}");
}
