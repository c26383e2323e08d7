//! 4ch and position-symmetric teleoperation: free motion, contact with a stiff wall.

use std::f64::consts::TAU;

use bilateral::Mode;
use dynamics::{PlantState, Vector3};

mod common;
use common::{Rig, free, pose};

/// Operator's hand on the master handle, a joint-space impedance pulling towards `target`
/// [N m/rad, N m s/rad]. Returned as the plant's load torque (−hand torque).
fn hand(target: Vector3<f64>, k: f64, b: f64, st: &PlantState) -> Vector3<f64> {
    -(k * (target - st.theta) - b * st.dtheta)
}

#[test]
fn four_channel_free_motion_tracks_the_master() {
    let theta0 = pose();
    let mut rig = Rig::new(Mode::Teleop4ch, theta0, theta0);
    let path =
        |t: f64| theta0 + Vector3::new(0.4, 0.15, -0.15) * dynamics::math::sin(TAU * 0.5 * t);
    let (mut worst, mut reach): (f64, f64) = (0.0, 0.0);
    for k in 0..4000 {
        rig.step(None, |t, st| hand(path(t), 0.5, 0.05, st), free);
        if k >= 500 {
            worst = worst.max((rig.m.theta - rig.s.theta).amax());
            reach = reach.max((rig.m.theta[0] - theta0[0]).abs());
        }
    }
    // Stated bound: |θm − θs| < 4e-3 rad (≈ 0.5 mm at the tip) along a 0.4 rad, 0.5 Hz path;
    // measured 2.6e-3 rad, from the master/slave inertia mismatch under the shared force term.
    assert!(worst < 4e-3, "|θm − θs| reached {worst} rad");
    assert!(reach > 0.3, "the hand moved the master only {reach} rad");
}

/// A stiff wall on slave joint 1 at `wall_rad` [N m/rad, N m s/rad].
fn wall(wall_rad: f64, st: &PlantState) -> Vector3<f64> {
    let pen = st.theta[0] - wall_rad;
    if pen > 0.0 {
        Vector3::new((10.0 * pen + 0.05 * st.dtheta[0]).max(0.0), 0.0, 0.0)
    } else {
        Vector3::zeros()
    }
}

/// Pushes the master towards +θ1 while the slave meets the wall; returns the rig after 3 s
/// and the last estimates.
fn push_into_wall(mode: Mode) -> (Rig, bilateral::StepOutput) {
    let theta0 = pose();
    let wall_rad = theta0[0] + 0.1;
    let target = theta0 + Vector3::new(0.4, 0.0, 0.0);
    let mut rig = Rig::new(mode, theta0, theta0);
    let mut out = rig.step(None, free, free);
    for _ in 0..3000 {
        out = rig.step(None, |_, st| hand(target, 0.5, 0.05, st), |_, st| wall(wall_rad, st));
    }
    (rig, out)
}

#[test]
fn four_channel_contact_gives_action_equals_reaction() {
    let (rig, out) = push_into_wall(Mode::Teleop4ch);
    let wall_rad = pose()[0] + 0.1;
    let tau_wall = 10.0 * (rig.s.theta[0] - wall_rad);
    assert!(tau_wall > 0.05, "the slave presses the wall with {tau_wall} N m");
    // τm + τs → 0 (the hand's torque balances the wall's) and θm − θs → 0.
    let sum = out.est_m.tau_res[0] + out.est_s.tau_res[0];
    assert!(sum.abs() < 0.01 * tau_wall, "τm + τs = {sum} N m for a {tau_wall} N m wall");
    let err = rig.m.theta[0] - rig.s.theta[0];
    assert!(err.abs() < 1e-4, "θm − θs = {err} rad");
    // The hand is held back: the master stops at the wall, not at the hand's target.
    assert!(rig.m.theta[0] < wall_rad + 0.03, "master at {} rad", rig.m.theta[0]);
    assert!(rig.m.dtheta.amax() < 1e-3);
}

#[test]
fn position_symmetric_contact_feeds_force_back_through_a_position_error() {
    let (rig, _) = push_into_wall(Mode::TeleopPossym);
    let wall_rad = pose()[0] + 0.1;
    let tau_wall = 10.0 * (rig.s.theta[0] - wall_rad);
    let err = rig.m.theta[0] - rig.s.theta[0];
    let j_s = dynamics::DeviceParams::SLAVE.inertia_kg_m2[0];
    let predicted = tau_wall / (j_s * 121.0 / 2.0);
    // The master sinks into the wall: θm − θs ≈ τwall / (J Kp / 2) ≠ 0.
    assert!(err > 0.1, "θm − θs = {err} rad");
    assert!((err - predicted).abs() < 0.05 * predicted, "θm − θs = {err}, predicted {predicted}");
}
