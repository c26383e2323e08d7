//! `BilateralController`: the observers of both devices, the active law, compensation and
//! safety limits, advanced one control period at a time (the `cu_pid` pattern: a pure
//! struct; the caller owns the clock and the devices).

use dynamics::{DeviceParams, Estimates, Observer, ObserverConfig, ObserverConfigError, Vector3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::{
    command::{CommandSource, ValidCommand},
    frames::Flags,
    gains::Gains,
    laws,
    mode::{Method, Mode},
    safety::SafetyLimits,
};

/// Everything the controller needs, fixed for its lifetime.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// Kp, Kd, Kf.
    pub gains: Gains,
    /// Observer cut-offs and the control period.
    pub observer: ObserverConfig,
    /// Torque, joint and command bounds.
    pub safety: SafetyLimits,
    /// Joint damping in safe stop [N m s/rad].
    pub safe_stop_damping_n_m_s: f64,
    /// Identified master parameters (the model the observers and compensation use).
    pub master: DeviceParams,
    /// Identified slave parameters.
    pub slave: DeviceParams,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            gains: Gains::default(),
            observer: ObserverConfig::default(),
            safety: SafetyLimits::default(),
            safe_stop_damping_n_m_s: 0.03,
            master: DeviceParams::MASTER,
            slave: DeviceParams::SLAVE,
        }
    }
}

/// Why a controller configuration was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ControllerConfigError {
    /// Bad observer settings.
    #[error(transparent)]
    Observer(#[from] ObserverConfigError),
    /// A gain is negative or not finite.
    #[error("controller.gains must be finite and non-negative")]
    Gains,
    /// A device parameter set is invalid.
    #[error("controller.{0} parameters must be finite with positive inertia")]
    Params(&'static str),
    /// A safety bound is not positive.
    #[error("controller.safety.{0} must be positive")]
    Safety(&'static str),
    /// Safe-stop damping is negative or not finite.
    #[error("controller.safe_stop_damping_n_m_s must be finite and non-negative")]
    Damping,
}

impl ControllerConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ControllerConfigError> {
        self.observer.validate()?;
        if !self.gains.is_valid() {
            return Err(ControllerConfigError::Gains);
        }
        if !self.master.is_valid() {
            return Err(ControllerConfigError::Params("master"));
        }
        if !self.slave.is_valid() {
            return Err(ControllerConfigError::Params("slave"));
        }
        let s = &self.safety;
        for (name, v) in [
            ("tau_max_n_m", s.tau_max_n_m),
            ("command_theta_margin_rad", s.command_theta_margin_rad),
            ("command_max_velocity_rad_s", s.command_max_velocity_rad_s),
            ("command_max_torque_n_m", s.command_max_torque_n_m),
        ] {
            if v.is_nan() || v <= 0.0 {
                return Err(ControllerConfigError::Safety(name));
            }
        }
        if !(self.safe_stop_damping_n_m_s.is_finite() && self.safe_stop_damping_n_m_s >= 0.0) {
            return Err(ControllerConfigError::Damping);
        }
        Ok(())
    }
}

/// The slave command the law actually used (after the method's mapping).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AppliedCommand {
    /// Where it came from.
    pub source: CommandSource,
    /// θcmd [rad].
    pub theta: Vector3<f64>,
    /// θ̇cmd [rad/s].
    pub dtheta: Vector3<f64>,
    /// τcmd [N m].
    pub tau: Vector3<f64>,
}

/// Inputs of one control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInput<'a> {
    /// Measured master angles [rad].
    pub theta_m: Vector3<f64>,
    /// Measured slave angles [rad].
    pub theta_s: Vector3<f64>,
    /// The validated policy command for autonomous mode (`None`: stale or absent → hold).
    pub command: Option<&'a ValidCommand>,
}

/// Outputs of one control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutput {
    /// Master torque reference, after saturation [N m].
    pub tau_ref_m: Vector3<f64>,
    /// Slave torque reference, after saturation [N m].
    pub tau_ref_s: Vector3<f64>,
    /// Master estimates.
    pub est_m: Estimates,
    /// Slave estimates.
    pub est_s: Estimates,
    /// The slave command used.
    pub applied: AppliedCommand,
    /// `Flags` bits raised this period.
    pub flags: u32,
}

#[derive(Debug, Clone, PartialEq)]
struct DeviceCtl {
    params: DeviceParams,
    observer: Observer,
    tau_ref: Vector3<f64>,
    hold_target: Vector3<f64>,
}

impl DeviceCtl {
    fn new(
        params: DeviceParams,
        cfg: &ObserverConfig,
        theta0: Vector3<f64>,
    ) -> Result<Self, ObserverConfigError> {
        Ok(Self {
            params,
            observer: Observer::new(params, cfg, theta0)?,
            tau_ref: Vector3::zeros(),
            hold_target: theta0,
        })
    }

    fn model(&self, est: &Estimates) -> Vector3<f64> {
        self.params.gravity_friction(&est.theta, &est.dtheta)
    }
}

/// Both devices' observers and the active law.
#[derive(Debug, Clone, PartialEq)]
pub struct BilateralController {
    config: ControllerConfig,
    mode: Mode,
    master: DeviceCtl,
    slave: DeviceCtl,
    had_command: bool,
    shared_beta: Option<f64>,
}

impl BilateralController {
    /// A controller in `mode` with both devices at rest at the given angles.
    pub fn new(
        config: ControllerConfig,
        mode: Mode,
        theta_m0: Vector3<f64>,
        theta_s0: Vector3<f64>,
    ) -> Result<Self, ControllerConfigError> {
        config.validate()?;
        Ok(Self {
            master: DeviceCtl::new(config.master, &config.observer, theta_m0)?,
            slave: DeviceCtl::new(config.slave, &config.observer, theta_s0)?,
            config,
            mode,
            had_command: false,
            shared_beta: None,
        })
    }

    /// Shared control under `Mode::Teleop4ch` (beyond the paper: data collection for
    /// DAgger-style relabelling). With `Some(β)`, β ∈ [0, 1], a step given a command drives
    /// the slave's 4ch law with the virtual master β·master + (1 − β)·command (the command
    /// read as SM-4CH's); the master's law is unchanged, so the operator feels the slave
    /// the policy partly moves. Without a command, or with `None`, plain 4ch.
    pub fn set_shared(&mut self, beta: Option<f64>) {
        self.shared_beta = beta.map(|b| if b.is_finite() { b.clamp(0.0, 1.0) } else { 1.0 });
    }

    /// The configuration.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// The active mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Switches mode; hold targets become the devices' last measured angles.
    pub fn set_mode(&mut self, mode: Mode) {
        self.master.hold_target = self.master.observer.last().theta;
        self.slave.hold_target = self.slave.observer.last().theta;
        self.had_command = false;
        self.mode = mode;
    }

    /// Initialises both observers as if each device had rested under its identified
    /// gravity torque (what a device held by its controller looks like).
    pub fn warm_start_gravity(&mut self) {
        for d in [&mut self.master, &mut self.slave] {
            let theta = d.observer.last().theta;
            let g = d.params.gravity_friction(&theta, &Vector3::zeros());
            d.observer.warm_start(g);
            d.tau_ref = g;
        }
    }

    /// Advances one control period.
    pub fn step(&mut self, input: StepInput<'_>) -> StepOutput {
        let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
        if !finite(&input.theta_m) || !finite(&input.theta_s) {
            return self.sensor_fault();
        }
        let est_m = self.master.observer.update(&input.theta_m, &self.master.tau_ref);
        let est_s = self.slave.observer.update(&input.theta_s, &self.slave.tau_ref);
        let gains = self.config.gains;
        let (j_m, j_s) = (self.master.params.inertia(), self.slave.params.inertia());
        let mut flags = 0;
        let hold_cmd = |target: Vector3<f64>| AppliedCommand {
            source: CommandSource::Hold,
            theta: target,
            dtheta: Vector3::zeros(),
            tau: Vector3::zeros(),
        };

        let (ref_m, ref_s, applied) = match self.mode {
            Mode::Teleop4ch => {
                let (lm, mut ls) = laws::four_channel(&j_m, &j_s, &gains, &est_m, &est_s);
                if let (Some(b), Some(cmd)) = (self.shared_beta, input.command) {
                    let (theta, dtheta, tau) = laws::command_targets(Method::Sm4ch, cmd);
                    let virt = Estimates {
                        theta: b * est_m.theta + (1.0 - b) * theta,
                        dtheta: b * est_m.dtheta + (1.0 - b) * dtheta,
                        tau_res: b * est_m.tau_res + (1.0 - b) * tau,
                        ..est_m
                    };
                    ls = laws::four_channel(&j_m, &j_s, &gains, &virt, &est_s).1;
                }
                let applied = AppliedCommand {
                    source: CommandSource::Master,
                    theta: est_m.theta,
                    dtheta: est_m.dtheta,
                    tau: est_m.tau_res,
                };
                (lm + est_m.tau_dis, ls + est_s.tau_dis, applied)
            }
            Mode::TeleopPossym => {
                let (lm, ls) = laws::position_symmetric(&j_m, &j_s, &gains, &est_m, &est_s);
                let applied = AppliedCommand {
                    source: CommandSource::Master,
                    theta: est_m.theta,
                    dtheta: est_m.dtheta,
                    tau: Vector3::zeros(),
                };
                (lm + self.master.model(&est_m), ls + self.slave.model(&est_s), applied)
            }
            Mode::Autonomous(method) => {
                let m = laws::hold(&j_m, &gains, &self.master.hold_target, &est_m);
                let comp_s = match method {
                    Method::SmWoForce => self.slave.model(&est_s),
                    Method::Sm4ch | Method::Ss4ch => est_s.tau_dis,
                };
                let (law_s, applied) = match input.command {
                    Some(cmd) => {
                        self.had_command = true;
                        if cmd.was_clamped() {
                            flags |= Flags::JOINT_LIMIT;
                        }
                        let (theta, dtheta, tau) = laws::command_targets(method, cmd);
                        let applied =
                            AppliedCommand { source: CommandSource::Policy, theta, dtheta, tau };
                        (laws::autonomous(method, &j_s, &gains, cmd, &est_s), applied)
                    }
                    None => {
                        if self.had_command {
                            // The command just went stale: hold where the slave is now.
                            self.slave.hold_target = est_s.theta;
                            self.had_command = false;
                        }
                        flags |= Flags::STALE_COMMAND;
                        let target = self.slave.hold_target;
                        (laws::hold(&j_s, &gains, &target, &est_s), hold_cmd(target))
                    }
                };
                (m + est_m.tau_dis, law_s + comp_s, applied)
            }
            Mode::Hold => {
                let m = laws::hold(&j_m, &gains, &self.master.hold_target, &est_m);
                let s = laws::hold(&j_s, &gains, &self.slave.hold_target, &est_s);
                (m + est_m.tau_dis, s + est_s.tau_dis, hold_cmd(self.slave.hold_target))
            }
            Mode::SafeStop => {
                let b = self.config.safe_stop_damping_n_m_s;
                let g = |d: &DeviceCtl, e: &Estimates| {
                    d.params.gravity_friction(&e.theta, &Vector3::zeros()) - b * e.dtheta
                };
                let applied = AppliedCommand {
                    source: CommandSource::SafeStop,
                    theta: est_s.theta,
                    dtheta: Vector3::zeros(),
                    tau: Vector3::zeros(),
                };
                (g(&self.master, &est_m), g(&self.slave, &est_s), applied)
            }
        };

        let (tau_ref_m, sat_m) = self.config.safety.saturate(&ref_m);
        let (tau_ref_s, sat_s) = self.config.safety.saturate(&ref_s);
        if sat_m || sat_s {
            flags |= Flags::SATURATED;
        }
        let limits = &self.config.safety.joint_limits;
        if !limits.contains(&est_m.theta) || !limits.contains(&est_s.theta) {
            flags |= Flags::JOINT_LIMIT;
        }
        self.master.tau_ref = tau_ref_m;
        self.slave.tau_ref = tau_ref_s;
        StepOutput { tau_ref_m, tau_ref_s, est_m, est_s, applied, flags }
    }

    /// A non-finite sensor reading: zero torque, observers untouched.
    fn sensor_fault(&mut self) -> StepOutput {
        self.master.tau_ref = Vector3::zeros();
        self.slave.tau_ref = Vector3::zeros();
        StepOutput {
            tau_ref_m: Vector3::zeros(),
            tau_ref_s: Vector3::zeros(),
            est_m: *self.master.observer.last(),
            est_s: *self.slave.observer.last(),
            applied: AppliedCommand {
                source: CommandSource::None,
                theta: Vector3::zeros(),
                dtheta: Vector3::zeros(),
                tau: Vector3::zeros(),
            },
            flags: Flags::SENSOR_FAULT,
        }
    }
}
