//! Food on the spoon and plates obeys friction and restitution; the fork's press shows up
//! in the slave's reaction-force observer.

use bilateral::{BilateralController, ControllerConfig, Mode, StepInput};
use dynamics::{PlantOptions, Vector3};
use sim_touch::{FoodParams, World, geometry::WorldGeometry, scenario::WorldSpec};

mod world_harness;
use world_harness::rig;

/// A slave holding the bowl tilted by `tilt_rad` from level (about its θ3 axis) with `food`
/// resting in it; returns how far the food moved in 1.5 s and whether it left the spoon.
fn tilted(food: &str, tilt_rad: f64, flat: bool) -> (f64, bool) {
    let spec = WorldSpec {
        // A flat spoon (no lip) isolates sliding friction from the bowl's shape.
        spoon_lip_slope_rad: if flat { 1e-3 } else { WorldSpec::default().spoon_lip_slope_rad },
        spoon_bottom_curvature_m: if flat {
            0.0
        } else {
            WorldSpec::default().spoon_bottom_curvature_m
        },
        ..WorldSpec::default()
    };
    let geo = WorldGeometry::new(&spec);
    let params = FoodParams::named(food).unwrap();
    let p = Vector3::new(0.0, geo.plate_a.center.y + 0.04, 0.215 - geo.nominal.l1_m);
    let mut theta = geo.nominal.inverse(&p).unwrap();
    theta[2] = geo.theta3_level_rad + tilt_rad;
    let mut world =
        World::new(geo, params.clone(), PlantOptions::default(), theta, theta, p, p, 0.12);
    let (c, up) = world.spoon();
    world.food.p = c + up * params.radius_m;
    world.fork.p = c + Vector3::new(0.0, 0.2, 0.0); // out of the way
    world.fork_hand.target = world.fork.p;
    let start = world.food.p;
    let (tm, ts) = world.measure();
    let mut ctl =
        BilateralController::new(ControllerConfig::default(), Mode::Hold, tm, ts).unwrap();
    ctl.warm_start_gravity();
    let mut off = false;
    for _ in 0..1500 {
        let (tm, ts) = world.measure();
        let out = ctl.step(StepInput { theta_m: tm, theta_s: ts, command: None });
        let r = world.step(&out.tau_ref_m, &out.tau_ref_s, 1e-3);
        off |= r.contacts.food_spoon_n == 0.0 && (world.food.p - start).norm() > 0.02;
    }
    ((world.food.p - start).norm(), off)
}

#[test]
fn food_rests_on_a_level_spoon_and_slides_off_past_its_friction_angle() {
    let mu = FoodParams::named("salad2").unwrap().friction; // 0.5 → 26.6°
    let angle = dynamics::math::atan(mu);
    let (still, off_level) = tilted("salad2", 0.0, true);
    assert!(still < 1e-3 && !off_level, "moved {still} m on a level spoon");
    let (below, off_below) = tilted("salad2", -(angle - 0.12), true);
    assert!(!off_below, "slid off below the friction angle (moved {below} m)");
    let (_, off_above) = tilted("salad2", -(angle + 0.12), true);
    assert!(off_above, "stayed on past the friction angle");
}

/// Drops `food` from `h_m` above the flat of plate B; returns the first rebound height.
fn rebound(food: &str, h_m: f64) -> f64 {
    let geo = WorldGeometry::new(&WorldSpec::default());
    let params = FoodParams::named(food).unwrap();
    let r = params.radius_m;
    let theta = geo.nominal.inverse(&(geo.plate_a.center + Vector3::new(0.0, 0.05, 0.0))).unwrap();
    let top = geo.plate_b.center + Vector3::new(0.0, r, 0.0);
    let mut world = World::new(geo, params, PlantOptions::default(), theta, theta, top, top, 0.12);
    world.food.p = top + Vector3::new(0.0, h_m, 0.0);
    world.fork.p = top + Vector3::new(0.0, 0.3, 0.0);
    world.fork_hand.target = world.fork.p;
    let (mut touched, mut apex) = (false, f64::NEG_INFINITY);
    for _ in 0..1500 {
        let rep = world.step(&Vector3::zeros(), &Vector3::zeros(), 1e-3);
        if rep.contacts.food_plate_b_n > 0.0 {
            if touched && apex > 0.0 {
                break; // second impact
            }
            touched = true;
        } else if touched {
            apex = apex.max(world.food.p.y - top.y);
        }
    }
    apex
}

#[test]
fn dropped_food_bounces_by_its_restitution() {
    let h = 0.05;
    let mut last = f64::INFINITY;
    for (food, e) in [("pingpong", 0.85), ("rubberball", 0.80), ("orange", 0.30)] {
        let ratio = rebound(food, h) / h;
        // Rebound height ratio ≈ e² for a linear spring-damper impact: within 10 % for
        // bouncy balls; the no-tension clamp of the damper raises low restitutions (35 %).
        let tol = if e > 0.5 { 0.1 } else { 0.35 };
        assert!((ratio - e * e).abs() < tol * e * e, "{food}: rebound {ratio}, e² = {}", e * e);
        assert!(ratio < last, "rebounds must order by restitution");
        last = ratio;
    }
    assert!(rebound("towel", h) < 0.002, "a towel does not bounce");
}

#[test]
fn the_fork_pressing_the_food_shows_in_the_slave_rfob_torque() {
    let mut r = rig("salad1", Mode::Hold);
    let mut est = Vector3::zeros();
    let mut truth = Vector3::zeros();
    let mut free = Vector3::zeros();
    for k in 0..1500 {
        // Rest, then press 6 mm into the food from 0.5 s on.
        let press = if k < 500 { 0.0 } else { 0.006 };
        let target = r.fork_on_food(0.0, press);
        let rep = {
            let prev = r.world.fork_hand.target;
            r.world.fork_hand.target = target;
            r.world.fork_hand.target_v = (target - prev) / 1e-3;
            let (tm, ts) = r.world.measure();
            let out = r.ctl.step(StepInput { theta_m: tm, theta_s: ts, command: None });
            est = out.est_s.tau_res;
            r.world.step(&out.tau_ref_m, &out.tau_ref_s, 1e-3)
        };
        if k == 499 {
            free = est;
        }
        truth = rep.slave_load_n_m;
    }
    let pressed = est - free;
    // Pressing down loads joint 2 (the one that lifts the arm) positively: it resists.
    assert!(pressed[1] > 0.01, "joint-2 reaction rose by {} N m", pressed[1]);
    let err = (est - truth).amax();
    assert!(err < 0.1 * truth.amax() + 2e-3, "RFOB {est} vs true contact torque {truth}");
}
