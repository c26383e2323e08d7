//! The differential (position) mode of 4ch is a critically damped 11 rad/s system.

use bilateral::Mode;
use dynamics::Vector3;

mod common;
use common::{PERIOD_S, Rig, free, pose};

#[test]
fn position_mode_is_critically_damped_at_11_rad_s() {
    let e0 = 0.1;
    let theta_s = pose();
    let theta_m = theta_s + Vector3::new(e0, 0.0, 0.0);
    let mut rig = Rig::new(Mode::Teleop4ch, theta_m, theta_s);
    let omega = 11.0;
    let (mut min_e, mut settle_s, mut worst_dev): (f64, f64, f64) = (e0, 0.0, 0.0);
    for k in 1..=1500 {
        rig.step(None, free, free);
        let t = k as f64 * PERIOD_S;
        let e = rig.m.theta[0] - rig.s.theta[0];
        let analytic = e0 * (1.0 + omega * t) * dynamics::math::exp(-omega * t);
        worst_dev = worst_dev.max((e - analytic).abs());
        min_e = min_e.min(e);
        if e.abs() > 0.02 * e0 {
            settle_s = t;
        }
    }
    // No overshoot beyond 1 %.
    assert!(min_e > -0.01 * e0, "overshoot to {min_e} rad");
    // 2 % settling of (1 + ωt) e^{−ωt}: ωt = 5.834 → 0.530 s.
    let predicted_s = 5.834 / omega;
    assert!((settle_s - predicted_s).abs() < 0.05 * predicted_s, "settled at {settle_s} s");
    // The whole response follows the analytic one to 2 % of the initial error.
    assert!(worst_dev < 0.02 * e0, "deviation {worst_dev} rad from (1 + ωt)e^(−ωt)");
}
