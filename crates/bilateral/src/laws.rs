//! The control laws as pure functions of the estimates. Each returns τlaw; the controller
//! adds the compensation (DOB: τ̂dis; position-symmetric: the identified gravity and
//! friction model) and applies the safety limits.
//!
//! ```text
//! Cp = J/2 (Kp + Kd s),  Cf = Kf/2
//! 4ch            τlaw_m = −Cp(θm − θs) − Cf(τm + τs)
//!                τlaw_s =  Cp(θm − θs) − Cf(τm + τs)
//! pos.-symmetric τlaw_m = −Cp(θm − θs),  τlaw_s = Cp(θm − θs)
//! autonomous     τlaw_s =  Cp(θcmd − θs) − Cf(τcmd + τs)    (SM-w/o-Force: no Cf term)
//! ```
//! Each device's Cp uses its own identified inertia, so the position mode of both is
//! `ë + Kd ė + Kp e = 0` (critically damped at 11 rad/s with the paper's gains).

use dynamics::{Estimates, Vector3};

use crate::{command::ValidCommand, gains::Gains, mode::Method};

/// `Cp e = J/2 (Kp e + Kd ė)` per joint [N m].
pub fn position_control(
    inertia: &Vector3<f64>,
    gains: &Gains,
    e: &Vector3<f64>,
    de: &Vector3<f64>,
) -> Vector3<f64> {
    0.5 * inertia.component_mul(&(gains.kp_1_s2 * e + gains.kd_1_s * de))
}

/// `Cf f = Kf/2 f` per joint [N m].
pub fn force_control(gains: &Gains, f: &Vector3<f64>) -> Vector3<f64> {
    0.5 * gains.kf * f
}

/// 4ch bilateral law: (τlaw_m, τlaw_s).
pub fn four_channel(
    j_m: &Vector3<f64>,
    j_s: &Vector3<f64>,
    gains: &Gains,
    m: &Estimates,
    s: &Estimates,
) -> (Vector3<f64>, Vector3<f64>) {
    let e = m.theta - s.theta;
    let de = m.dtheta - s.dtheta;
    let f = force_control(gains, &(m.tau_res + s.tau_res));
    (-position_control(j_m, gains, &e, &de) - f, position_control(j_s, gains, &e, &de) - f)
}

/// Position-symmetric law: (τlaw_m, τlaw_s), no force terms.
pub fn position_symmetric(
    j_m: &Vector3<f64>,
    j_s: &Vector3<f64>,
    gains: &Gains,
    m: &Estimates,
    s: &Estimates,
) -> (Vector3<f64>, Vector3<f64>) {
    let e = m.theta - s.theta;
    let de = m.dtheta - s.dtheta;
    (-position_control(j_m, gains, &e, &de), position_control(j_s, gains, &e, &de))
}

/// The (θcmd, θ̇cmd, τcmd) a method's command stands for. SS-4CH predicts the slave's
/// own torque τ̂s; under 4ch τm ≈ −τs, so its force command is τcmd = −τ̂s.
pub fn command_targets(
    method: Method,
    cmd: &ValidCommand,
) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    match method {
        Method::Sm4ch => (*cmd.theta(), *cmd.dtheta(), *cmd.tau()),
        Method::Ss4ch => (*cmd.theta(), *cmd.dtheta(), -cmd.tau()),
        Method::SmWoForce => (*cmd.theta(), *cmd.dtheta(), Vector3::zeros()),
    }
}

/// Autonomous slave law: the slave's 4ch law with the master replaced by the command.
pub fn autonomous(
    method: Method,
    j_s: &Vector3<f64>,
    gains: &Gains,
    cmd: &ValidCommand,
    s: &Estimates,
) -> Vector3<f64> {
    let (theta, dtheta, tau) = command_targets(method, cmd);
    let p = position_control(j_s, gains, &(theta - s.theta), &(dtheta - s.dtheta));
    match method {
        Method::SmWoForce => p,
        Method::Sm4ch | Method::Ss4ch => p - force_control(gains, &(tau + s.tau_res)),
    }
}

/// Position hold at `target` (zero velocity, no force term).
pub fn hold(
    inertia: &Vector3<f64>,
    gains: &Gains,
    target: &Vector3<f64>,
    est: &Estimates,
) -> Vector3<f64> {
    position_control(inertia, gains, &(target - est.theta), &(-est.dtheta))
}
