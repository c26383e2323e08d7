//! Controller gains of the paper (Table I): Kp = 121, Kd = 22, Kf = 1.

use serde::{Deserialize, Serialize};

/// Position and force gains shared by master and slave.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Gains {
    /// Position gain Kp [1/s²]; the position mode's natural frequency is √Kp.
    pub kp_1_s2: f64,
    /// Velocity gain Kd [1/s]; Kd = 2√Kp makes the position mode critically damped.
    pub kd_1_s: f64,
    /// Force gain Kf [-] (torque in, torque out).
    pub kf: f64,
}

impl Default for Gains {
    fn default() -> Self {
        Self { kp_1_s2: 121.0, kd_1_s: 22.0, kf: 1.0 }
    }
}

impl Gains {
    /// True when every gain is finite and non-negative.
    pub fn is_valid(&self) -> bool {
        [self.kp_1_s2, self.kd_1_s, self.kf].iter().all(|g| g.is_finite() && *g >= 0.0)
    }
}
