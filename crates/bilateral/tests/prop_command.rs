//! Property test of the command-frame validator (issue 8, bad input): frames with random
//! entries — ordinary values, NaN, ±Inf, huge (±1e300), subnormal, values just inside and just
//! outside each bound — and random `dims`. `Command::validate` never panics; what it accepts
//! is finite, within every bound, inside the joint range; what it refuses it refuses for a
//! reason the frame really has. Accepted commands, fed to the controller for a few periods,
//! never produce a torque beyond the saturation limit or a non-finite one.
//!
//! Fixed seed and case count (`BILATE_FUZZ_CASES` overrides the count), no persistence files.

mod common;

use std::cell::Cell;

use bilateral::{Command, CommandError, CommandFrame, Method, Mode, SafetyLimits};
use common::{Rig, free, pose};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestRunner};

/// Case count in CI; `BILATE_FUZZ_CASES` overrides it.
const CASES: u32 = 2000;

fn config(cases: u32) -> Config {
    let env = std::env::var("BILATE_FUZZ_CASES").ok().and_then(|v| v.parse().ok());
    let cases = env.unwrap_or(cases);
    Config { cases, rng_seed: RngSeed::Fixed(11), failure_persistence: None, ..Config::default() }
}

/// One entry of a frame: mostly plausible, often hostile.
fn entry() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -2.0..2.0f64,
        2 => -25.0..25.0f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => prop_oneof![Just(1e300), Just(-1e300), Just(f64::MAX), Just(f64::MIN)],
        1 => prop_oneof![Just(f64::MIN_POSITIVE / 2.0), Just(-0.0), Just(0.0)],
        1 => prop_oneof![Just(0.98), Just(0.980_000_1), Just(1.25), Just(1.250_001), Just(20.0),
                         Just(20.000_01), Just(1.0), Just(1.000_001), Just(1.75), Just(-0.2)],
    ]
}

/// A frame that is mostly plausible (angles within the joint range plus a margin, velocities
/// and torques near their bounds), with up to three entries replaced by hostile ones.
fn frame() -> impl Strategy<Value = CommandFrame> {
    let dims = prop_oneof![4 => Just(9u32), 2 => Just(6u32), 1 => any::<u32>()];
    let base = (
        (-1.3..1.3f64, -0.3..2.0f64, -0.8..3.0f64),
        proptest::array::uniform3(-22.0..22.0f64),
        proptest::array::uniform3(-1.2..1.2f64),
    );
    let hostile = proptest::collection::vec((0usize..9, entry()), 0..4);
    (base, hostile, dims, any::<u64>(), any::<u64>(), any::<u32>()).prop_map(
        |(((t1, t2, t3), dtheta, tau), hostile, dims, seq, time_ns, episode)| {
            let mut cmd = [t1, t2, t3, dtheta[0], dtheta[1], dtheta[2], tau[0], tau[1], tau[2]];
            for (i, v) in hostile {
                cmd[i] = v;
            }
            CommandFrame { seq, time_ns, episode, dims, cmd }
        },
    )
}

/// Whether `frame` truly has the defect `err` names.
fn defect_is_real(frame: &CommandFrame, err: &CommandError, limits: &SafetyLimits) -> bool {
    match *err {
        CommandError::WrongDims(d) => d == frame.dims && d != 6 && d != 9,
        CommandError::NonFinite { index, .. } => !frame.cmd[index].is_finite(),
        CommandError::OutOfRange { index, value, .. } => {
            let v = frame.cmd[index];
            v == value
                && match index {
                    3..=5 => v.abs() > limits.command_max_velocity_rad_s,
                    6..=8 => v.abs() > limits.command_max_torque_n_m,
                    _ => {
                        let raw = Command::from_frame(frame).theta;
                        let clamped = limits.joint_limits.clamp(&raw);
                        (clamped[index] - raw[index]).abs() > limits.command_theta_margin_rad
                    }
                }
        }
    }
}

#[test]
fn the_validator_accepts_only_safe_commands_and_refuses_for_real_reasons() {
    let limits = SafetyLimits::default();
    let config = config(CASES);
    let cases = config.cases;
    let mut runner = TestRunner::new(config);
    let (accepted, refused) = (Cell::new(0u32), Cell::new(0u32));
    let result = runner.run(&frame(), |f| {
        match Command::from_frame(&f).validate(&limits) {
            Ok(c) => {
                accepted.set(accepted.get() + 1);
                prop_assert!(f.dims == 6 || f.dims == 9);
                let all = c.theta().iter().chain(c.dtheta().iter()).chain(c.tau().iter());
                prop_assert!(all.clone().all(|v| v.is_finite()), "{c:?}");
                // Within one rounding error: `clamp` puts θ3 − θ2 on its bound as θ3 = bound + θ2,
                // which `contains` may see as 2e-16 rad beyond it.
                let violation = limits.joint_limits.violation(c.theta()).amax();
                prop_assert!(violation <= 1e-12, "{violation} rad outside: {c:?}");
                prop_assert!(c.dtheta().amax() <= limits.command_max_velocity_rad_s);
                prop_assert!(c.tau().amax() <= limits.command_max_torque_n_m);
                if f.dims == 6 {
                    prop_assert!(c.tau().iter().all(|t| *t == 0.0));
                }
                let raw = Command::from_frame(&f).theta;
                prop_assert_eq!(c.was_clamped(), *c.theta() != raw);
            }
            Err(e) => {
                refused.set(refused.get() + 1);
                prop_assert!(defect_is_real(&f, &e, &limits), "{e:?} for {f:?}");
            }
        }
        Ok(())
    });
    let (accepted, refused) = (accepted.get(), refused.get());
    eprintln!("prop_command: {accepted} frames accepted, {refused} refused");
    if let Err(e) = result {
        panic!("{e}");
    }
    let enough = cases / 20;
    assert!(accepted > enough && refused > enough, "both sides exercised: {accepted} / {refused}");
}

#[test]
fn accepted_commands_never_drive_a_torque_beyond_saturation() {
    let limits = SafetyLimits::default();
    let mut runner = TestRunner::new(config(CASES / 10));
    let steps = proptest::collection::vec(frame(), 1..40);
    let periods = Cell::new(0u64);
    let result = runner.run(&steps, |frames| {
        let mut rig = Rig::new(Mode::Autonomous(Method::Sm4ch), pose(), pose());
        for f in &frames {
            // What the daemon does: only a validated command reaches the law; each is held
            // for 20 periods (one policy period).
            let cmd = Command::from_frame(f).validate(&limits).ok();
            for _ in 0..20 {
                let out = rig.step(cmd.as_ref(), free, free);
                periods.set(periods.get() + 1);
                for tau in [out.tau_ref_m, out.tau_ref_s] {
                    prop_assert!(tau.iter().all(|t| t.is_finite()), "{tau:?}");
                    prop_assert!(tau.amax() <= limits.tau_max_n_m, "{tau:?}");
                }
            }
        }
        Ok(())
    });
    eprintln!("prop_command: {} controller periods under random commands", periods.get());
    if let Err(e) = result {
        panic!("{e}");
    }
}
