//! Non-finite, out-of-range or wrongly sized commands never reach the motor torque.

use bilateral::{Command, CommandError, CommandFrame, Flags, Method, Mode, SafetyLimits};
use dynamics::Vector3;

mod common;
use common::{Rig, free, pose};

#[test]
fn non_finite_and_out_of_range_commands_are_rejected_with_their_index() {
    let limits = SafetyLimits::default();
    let ok = Command::new(pose(), Vector3::zeros(), Vector3::zeros());
    assert!(ok.validate(&limits).is_ok());

    let mut nan = ok;
    nan.dtheta[1] = f64::NAN;
    assert!(matches!(nan.validate(&limits), Err(CommandError::NonFinite { index: 4, .. })));

    let mut inf = ok;
    inf.tau[2] = f64::INFINITY;
    assert!(matches!(inf.validate(&limits), Err(CommandError::NonFinite { index: 8, .. })));

    let mut far = ok;
    far.theta[0] = 3.0; // 2 rad beyond the θ1 limit
    assert!(matches!(far.validate(&limits), Err(CommandError::OutOfRange { index: 0, .. })));

    let mut huge = ok;
    huge.tau[0] = 1e6;
    assert!(matches!(huge.validate(&limits), Err(CommandError::OutOfRange { index: 6, .. })));

    let frame = CommandFrame { dims: 7, ..CommandFrame::default() };
    assert_eq!(Command::from_frame(&frame).validate(&limits), Err(CommandError::WrongDims(7)));

    // A 6-dim command ignores (even non-finite) torque entries and zeroes them.
    let mut six = ok;
    six.dims = 6;
    six.tau = Vector3::repeat(f64::NAN);
    assert_eq!(*six.validate(&limits).unwrap().tau(), Vector3::zeros());
}

#[test]
fn a_rejected_command_leaves_the_slave_holding_with_finite_torque() {
    let limits = SafetyLimits::default();
    let mut rig = Rig::new(Mode::Autonomous(Method::Sm4ch), pose(), pose());
    let mut bad = Command::new(pose(), Vector3::zeros(), Vector3::zeros());
    bad.theta[2] = f64::NAN;
    for _ in 0..500 {
        // What the daemon does with a frame that fails validation: nothing reaches the law.
        let cmd = bad.validate(&limits).ok();
        let out = rig.step(cmd.as_ref(), free, free);
        assert!(out.tau_ref_s.iter().all(|t| t.is_finite()));
        assert_ne!(out.flags & Flags::STALE_COMMAND, 0);
    }
    assert!((rig.s.theta - pose()).amax() < 1e-6, "the slave held its pose");
}

#[test]
fn torque_saturation_and_sensor_faults_are_flagged() {
    let limits = SafetyLimits::default();
    let mut rig = Rig::new(Mode::Autonomous(Method::Sm4ch), pose(), pose());
    // A legal but violent command (18 rad/s velocity step) demands more than 0.45 N m.
    let far = Command::new(pose(), Vector3::new(18.0, 0.0, 0.0), Vector3::zeros())
        .validate(&limits)
        .unwrap();
    let out = rig.step(Some(&far), free, free);
    assert_ne!(out.flags & Flags::SATURATED, 0);
    assert!(out.tau_ref_s.amax() <= limits.tau_max_n_m);

    let input = bilateral::StepInput {
        theta_m: pose(),
        theta_s: Vector3::new(f64::NAN, 0.0, 0.0),
        command: Some(&far),
    };
    let out = rig.ctl.step(input);
    assert_eq!(out.flags, Flags::SENSOR_FAULT);
    assert_eq!(out.tau_ref_s, Vector3::zeros());
}
