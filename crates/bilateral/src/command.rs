//! Slave commands and their validation: nothing that is non-finite, out of range or of the
//! wrong dimension can become a `ValidCommand`, and only a `ValidCommand` reaches a law.

use dynamics::Vector3;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::{frames::CommandFrame, safety::SafetyLimits};

/// Where the slave's command came from this period (`AppliedCommand::source`; recorded on
/// `/slave/command` under [`CommandSource::name`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandSource {
    /// The master's response (teleoperation).
    Master,
    /// A policy command frame.
    Policy,
    /// The hold target (also: position hold after a stale command).
    Hold,
    /// Safe stop: no position command (damping only).
    SafeStop,
    /// No command (sensor fault, or before the loop is armed).
    None,
}

impl CommandSource {
    /// Every source, in declaration order.
    pub const ALL: [CommandSource; 5] =
        [Self::Master, Self::Policy, Self::Hold, Self::SafeStop, Self::None];

    /// The name in recordings and on the wire (`master`, `policy`, `hold`, `safe_stop`,
    /// `none`; the serde spelling too).
    pub fn name(self) -> &'static str {
        match self {
            Self::Master => "master",
            Self::Policy => "policy",
            Self::Hold => "hold",
            Self::SafeStop => "safe_stop",
            Self::None => "none",
        }
    }

    /// Parses [`name`](Self::name).
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == s)
    }
}

/// A raw command: θcmd, θ̇cmd, τcmd (τ ignored when `dims` = 6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Angle command [rad].
    pub theta: Vector3<f64>,
    /// Velocity command [rad/s].
    pub dtheta: Vector3<f64>,
    /// Torque command [N m].
    pub tau: Vector3<f64>,
    /// 9 or 6.
    pub dims: u32,
}

/// Why a command was refused.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum CommandError {
    /// `dims` is neither 6 nor 9.
    #[error("command has {0} dims, expected 6 or 9")]
    WrongDims(u32),
    /// An entry is NaN or infinite.
    #[error("command entry {index} is not finite ({value})")]
    NonFinite {
        /// Index in the 9-vector (θ1..3, θ̇1..3, τ1..3).
        index: usize,
        /// The value.
        value: f64,
    },
    /// An entry exceeds its safety bound.
    #[error("command entry {index} = {value} is outside ±{bound} (or the joint range)")]
    OutOfRange {
        /// Index in the 9-vector.
        index: usize,
        /// The value.
        value: f64,
        /// The bound it broke.
        bound: f64,
    },
}

/// A command that passed validation. Angles are clamped into the joint range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValidCommand {
    theta: Vector3<f64>,
    dtheta: Vector3<f64>,
    tau: Vector3<f64>,
    dims: u32,
    clamped: bool,
}

impl ValidCommand {
    /// Angle command inside the joint range [rad].
    pub fn theta(&self) -> &Vector3<f64> {
        &self.theta
    }
    /// Velocity command [rad/s].
    pub fn dtheta(&self) -> &Vector3<f64> {
        &self.dtheta
    }
    /// Torque command [N m] (zero for 6-dim commands).
    pub fn tau(&self) -> &Vector3<f64> {
        &self.tau
    }
    /// 6 or 9.
    pub fn dims(&self) -> u32 {
        self.dims
    }
    /// True when the angles had to be clamped into the joint range.
    pub fn was_clamped(&self) -> bool {
        self.clamped
    }
}

impl Command {
    /// A 9-dim command.
    pub fn new(theta: Vector3<f64>, dtheta: Vector3<f64>, tau: Vector3<f64>) -> Self {
        Self { theta, dtheta, tau, dims: 9 }
    }

    /// The command carried by a frame.
    pub fn from_frame(frame: &CommandFrame) -> Self {
        let c = &frame.cmd;
        Self {
            theta: Vector3::new(c[0], c[1], c[2]),
            dtheta: Vector3::new(c[3], c[4], c[5]),
            tau: Vector3::new(c[6], c[7], c[8]),
            dims: frame.dims,
        }
    }

    /// Checks dims, finiteness and ranges; clamps angles that are within
    /// `command_theta_margin_rad` of the joint range into it.
    pub fn validate(&self, limits: &SafetyLimits) -> Result<ValidCommand, CommandError> {
        if self.dims != 6 && self.dims != 9 {
            return Err(CommandError::WrongDims(self.dims));
        }
        let used = self.dims as usize;
        let entries = [self.theta, self.dtheta, self.tau];
        for index in 0..used {
            let value = entries[index / 3][index % 3];
            if !value.is_finite() {
                return Err(CommandError::NonFinite { index, value });
            }
        }
        for i in 0..3 {
            let v = self.dtheta[i];
            if v.abs() > limits.command_max_velocity_rad_s {
                let bound = limits.command_max_velocity_rad_s;
                return Err(CommandError::OutOfRange { index: 3 + i, value: v, bound });
            }
            if used == 9 && self.tau[i].abs() > limits.command_max_torque_n_m {
                let bound = limits.command_max_torque_n_m;
                return Err(CommandError::OutOfRange { index: 6 + i, value: self.tau[i], bound });
            }
        }
        let clamped = limits.joint_limits.clamp(&self.theta);
        for i in 0..3 {
            if (clamped[i] - self.theta[i]).abs() > limits.command_theta_margin_rad {
                let bound = limits.command_theta_margin_rad;
                return Err(CommandError::OutOfRange { index: i, value: self.theta[i], bound });
            }
        }
        Ok(ValidCommand {
            theta: clamped,
            dtheta: self.dtheta,
            tau: if used == 9 { self.tau } else { Vector3::zeros() },
            dims: self.dims,
            clamped: clamped != self.theta,
        })
    }
}
