//! Joint limits of the Touch: θ1 ±0.98 rad, θ2 0…1.75 rad, θ3−θ2 −0.81…1.25 rad.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Joint range of one device. The third limit is on the relative angle θ3 − θ2.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointLimits {
    /// θ1 range [rad].
    pub theta1_rad: [f64; 2],
    /// θ2 range [rad].
    pub theta2_rad: [f64; 2],
    /// θ3 − θ2 range [rad].
    pub theta32_rad: [f64; 2],
}

impl Default for JointLimits {
    fn default() -> Self {
        Self::TOUCH
    }
}

impl JointLimits {
    /// The Touch device's mechanical range.
    pub const TOUCH: Self =
        Self { theta1_rad: [-0.98, 0.98], theta2_rad: [0.0, 1.75], theta32_rad: [-0.81, 1.25] };

    /// Signed violation of each limit (0 inside the range): joint 1, joint 2, and the
    /// relative angle θ3 − θ2 [rad]. Positive above the upper bound, negative below.
    pub fn violation(&self, theta: &Vector3<f64>) -> Vector3<f64> {
        let excess = |v: f64, [lo, hi]: [f64; 2]| {
            if v > hi {
                v - hi
            } else if v < lo {
                v - lo
            } else {
                0.0
            }
        };
        Vector3::new(
            excess(theta[0], self.theta1_rad),
            excess(theta[1], self.theta2_rad),
            excess(theta[2] - theta[1], self.theta32_rad),
        )
    }

    /// True when the angles lie inside every limit.
    pub fn contains(&self, theta: &Vector3<f64>) -> bool {
        self.violation(theta) == Vector3::zeros()
    }

    /// The nearest angles inside the limits (θ1, θ2 clamped; then θ3 so that θ3 − θ2 is
    /// in range).
    pub fn clamp(&self, theta: &Vector3<f64>) -> Vector3<f64> {
        let t1 = theta[0].clamp(self.theta1_rad[0], self.theta1_rad[1]);
        let t2 = theta[1].clamp(self.theta2_rad[0], self.theta2_rad[1]);
        let t3 = (theta[2] - t2).clamp(self.theta32_rad[0], self.theta32_rad[1]) + t2;
        Vector3::new(t1, t2, t3)
    }
}
