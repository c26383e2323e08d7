//! Each autonomous law with a constant command settles on it; the SS-4CH torque sign.

use bilateral::{Command, Method, Mode, SafetyLimits};
use dynamics::Vector3;

mod common;
use common::{Rig, free, pose};

fn run(method: Method, cmd: Command, seconds: f64) -> Rig {
    let valid = cmd.validate(&SafetyLimits::default()).expect("command in range");
    let mut rig = Rig::new(Mode::Autonomous(method), pose(), pose());
    for _ in 0..(seconds * 1000.0) as usize {
        rig.step(Some(&valid), free, free);
    }
    rig
}

#[test]
fn each_method_settles_on_a_constant_position_command() {
    let target = pose() + Vector3::new(0.1, -0.05, 0.08);
    for method in [Method::Sm4ch, Method::Ss4ch, Method::SmWoForce] {
        let mut cmd = Command::new(target, Vector3::zeros(), Vector3::zeros());
        cmd.dims = method.dims();
        let rig = run(method, cmd, 3.0);
        let err = (rig.s.theta - target).amax();
        assert!(err < 1e-4, "{method:?}: |θs − θcmd| = {err} rad");
        assert!(rig.s.dtheta.amax() < 1e-4, "{method:?} still moving");
    }
}

#[test]
fn a_force_command_in_free_space_offsets_the_slave_by_kf_tau_over_j_kp() {
    // Free space (τs = 0): J/2 (Kp e) = Kf/2 τcmd → e = Kf τcmd / (J Kp), slave behind θcmd.
    let target = pose();
    let tau = Vector3::new(0.02, 0.0, 0.0);
    let rig = run(Method::Sm4ch, Command::new(target, Vector3::zeros(), tau), 3.0);
    let e = target[0] - rig.s.theta[0];
    let predicted = 0.02 / (dynamics::DeviceParams::SLAVE.inertia_kg_m2[0] * 121.0);
    assert!((e - predicted).abs() < 0.01 * predicted, "offset {e} rad, predicted {predicted}");
}

#[test]
fn ss_4ch_uses_the_negated_predicted_slave_torque() {
    // SS-4CH's command carries the predicted slave torque τ̂s; its force command is −τ̂s.
    let target = pose() + Vector3::new(0.05, 0.0, 0.0);
    let tau = Vector3::new(0.02, -0.01, 0.005);
    let ss = run(Method::Ss4ch, Command::new(target, Vector3::zeros(), tau), 1.0);
    let sm = run(Method::Sm4ch, Command::new(target, Vector3::zeros(), -tau), 1.0);
    assert_eq!(ss.s, sm.s, "SS-4CH(τ̂s) must equal SM-4CH(−τ̂s) bit for bit");
    let opposite = run(Method::Sm4ch, Command::new(target, Vector3::zeros(), tau), 1.0);
    assert!((opposite.s.theta - ss.s.theta).amax() > 1e-3, "the sign must matter");
}
