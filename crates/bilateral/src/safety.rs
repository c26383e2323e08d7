//! Safety limits: torque saturation, joint range, command bounds, staleness rule.

use dynamics::{JointLimits, Vector3};
use serde::{Deserialize, Serialize};

/// Bounds enforced on every torque and command.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SafetyLimits {
    /// Largest torque reference sent to a motor, per joint [N m].
    pub tau_max_n_m: f64,
    /// Joint range; command angles are clamped into it.
    pub joint_limits: JointLimits,
    /// Commands further than this outside the joint range are rejected [rad].
    pub command_theta_margin_rad: f64,
    /// Largest commanded velocity [rad/s].
    pub command_max_velocity_rad_s: f64,
    /// Largest commanded torque [N m].
    pub command_max_torque_n_m: f64,
}

impl Default for SafetyLimits {
    fn default() -> Self {
        Self {
            tau_max_n_m: 0.45,
            joint_limits: JointLimits::TOUCH,
            command_theta_margin_rad: 0.2,
            command_max_velocity_rad_s: 20.0,
            command_max_torque_n_m: 1.0,
        }
    }
}

impl SafetyLimits {
    /// Clips each joint torque to ±`tau_max_n_m`; non-finite torques become zero.
    /// Returns the clipped torque and whether anything was changed.
    pub fn saturate(&self, tau: &Vector3<f64>) -> (Vector3<f64>, bool) {
        let max = self.tau_max_n_m;
        let out = tau.map(|t| if t.is_finite() { t.clamp(-max, max) } else { 0.0 });
        (out, out != *tau)
    }
}

/// What to do given the age of the last valid command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StalenessAction {
    /// Use the command.
    Fresh,
    /// Hold position, no force command.
    Hold,
    /// Damping only.
    SafeStop,
}

/// The staleness rule of DESIGN §6: hold after `hold_after_s`, safe stop after
/// `safe_stop_after_s` of silence.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Staleness {
    /// Command age that triggers hold [s] (default 3 policy periods of 20 ms).
    pub hold_after_s: f64,
    /// Command age that triggers safe stop [s].
    pub safe_stop_after_s: f64,
}

impl Default for Staleness {
    fn default() -> Self {
        Self { hold_after_s: 0.060, safe_stop_after_s: 1.0 }
    }
}

impl Staleness {
    /// The action for a command `age_s` old (a non-finite age means a broken clock:
    /// safe stop).
    pub fn action(&self, age_s: f64) -> StalenessAction {
        if age_s.is_finite() && age_s <= self.hold_after_s {
            StalenessAction::Fresh
        } else if age_s.is_finite() && age_s <= self.safe_stop_after_s {
            StalenessAction::Hold
        } else {
            StalenessAction::SafeStop
        }
    }
}
