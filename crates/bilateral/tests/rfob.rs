//! The RFOB estimates a known external torque step to within 2 % and excludes gravity
//! and friction, which the DOB includes.

use bilateral::Mode;
use dynamics::Vector3;

mod common;
use common::{Rig, free, pose};

#[test]
fn rfob_estimates_an_external_step_on_each_joint() {
    let step_n_m = 0.05;
    for joint in 0..3 {
        let mut rig = Rig::new(Mode::Hold, pose(), pose());
        let ext = |t: f64, _: &dynamics::PlantState| {
            let mut v = Vector3::zeros();
            if t >= 0.3 {
                v[joint] = step_n_m;
            }
            v
        };
        let mut out = rig.step(None, free, ext);
        for _ in 0..1000 {
            out = rig.step(None, free, ext);
        }
        let est = out.est_s;
        for k in 0..3 {
            let expected = if k == joint { step_n_m } else { 0.0 };
            let err = (est.tau_res[k] - expected).abs();
            assert!(
                err <= 0.02 * step_n_m,
                "joint {joint} step: τres[{k}] = {} expected {expected}",
                est.tau_res[k]
            );
        }
        // The DOB's estimate includes the gravity torque that the RFOB removed.
        let gravity = dynamics::DeviceParams::SLAVE.gravity_friction(&est.theta, &Vector3::zeros());
        let dis_minus_res = est.tau_dis - est.tau_res;
        assert!((dis_minus_res - gravity).amax() < 1e-3, "τ̂dis − τres = {dis_minus_res}");
        assert!(gravity[1] > 0.1, "the pose loads joint 2 with gravity");
    }
}
