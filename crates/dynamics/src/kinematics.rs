//! Forward kinematics of the Touch with a tool (spoon) and a base pose.
//!
//! Device frame (the device's own convention): y up, z towards the user, x to the side.
//! With θ3 absolute and `r = L1 cos θ2 + L2 sin θ3`:
//! `x = −r sin θ1, y = L1 sin θ2 − L2 cos θ3, z = r cos θ1 − L1`.
//! A tool extends the lower arm by `along_m` and sits `normal_m` off its axis in the arm
//! plane. The base is a translation plus a yaw about the vertical (y) axis.

use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

/// Tool mounted at the end of the lower arm.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ToolOffset {
    /// Extension along the lower-arm axis [m].
    pub along_m: f64,
    /// Offset perpendicular to the lower arm, in the arm plane (positive = up when the arm
    /// hangs) [m].
    pub normal_m: f64,
}

/// Link lengths, tool and base pose of one device.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Geometry {
    /// Upper-arm length L1 [m].
    pub l1_m: f64,
    /// Lower-arm length L2 [m].
    pub l2_m: f64,
    /// The tool at the tip.
    pub tool: ToolOffset,
    /// Base position in the world [m].
    pub base_m: [f64; 3],
    /// Base yaw about the vertical axis [rad].
    pub base_yaw_rad: f64,
}

impl Default for Geometry {
    fn default() -> Self {
        Self {
            l1_m: 0.135,
            l2_m: 0.135,
            tool: ToolOffset::default(),
            base_m: [0.0; 3],
            base_yaw_rad: 0.0,
        }
    }
}

/// Position and axes of the tool in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolFrame {
    /// Tool point [m].
    pub origin: Vector3<f64>,
    /// Unit vector along the lower arm, towards the tool tip.
    pub along: Vector3<f64>,
    /// Unit normal to the lower arm in the arm plane.
    pub normal: Vector3<f64>,
    /// Unit lateral axis (direction of increasing θ1 motion).
    pub lateral: Vector3<f64>,
}

impl Geometry {
    fn base_rotation(&self) -> Rotation3<f64> {
        Rotation3::from_axis_angle(&Vector3::y_axis(), self.base_yaw_rad)
    }

    /// Radial and vertical coordinates of the tool point in the arm plane, and their
    /// derivatives with respect to θ2 and θ3.
    fn planar(&self, theta: &Vector3<f64>) -> ([f64; 2], [f64; 2], [f64; 2]) {
        let (s2, c2) = theta[1].sin_cos();
        let (s3, c3) = theta[2].sin_cos();
        let l2 = self.l2_m + self.tool.along_m;
        let n = self.tool.normal_m;
        let r = self.l1_m * c2 + l2 * s3 + n * c3;
        let y = self.l1_m * s2 - l2 * c3 + n * s3;
        let d2 = [-self.l1_m * s2, self.l1_m * c2];
        let d3 = [l2 * c3 - n * s3, l2 * s3 + n * c3];
        ([r, y], d2, d3)
    }

    /// Tool point in the device frame [m].
    pub fn fk_device(&self, theta: &Vector3<f64>) -> Vector3<f64> {
        let ([r, y], _, _) = self.planar(theta);
        let (s1, c1) = theta[0].sin_cos();
        Vector3::new(-r * s1, y, r * c1 - self.l1_m)
    }

    /// Tool point in the world [m].
    pub fn fk(&self, theta: &Vector3<f64>) -> Vector3<f64> {
        Vector3::from(self.base_m) + self.base_rotation() * self.fk_device(theta)
    }

    /// World-frame Jacobian ∂p/∂θ of the tool point (columns = joints) [m/rad].
    pub fn jacobian(&self, theta: &Vector3<f64>) -> Matrix3<f64> {
        let ([r, _], d2, d3) = self.planar(theta);
        let (s1, c1) = theta[0].sin_cos();
        let col1 = Vector3::new(-r * c1, 0.0, -r * s1);
        let col = |d: [f64; 2]| Vector3::new(-s1 * d[0], d[1], c1 * d[0]);
        let j = Matrix3::from_columns(&[col1, col(d2), col(d3)]);
        self.base_rotation().matrix() * j
    }

    /// Joint load torque produced by a force `force_n` acting on the tool point, in the
    /// plant's sign convention (`J θ̈ = τ − model − τext`): `τext = −Jᵀ F`.
    pub fn load_torque(&self, theta: &Vector3<f64>, force_n: &Vector3<f64>) -> Vector3<f64> {
        -(self.jacobian(theta).transpose() * force_n)
    }

    /// Tool frame in the world.
    pub fn tool_frame(&self, theta: &Vector3<f64>) -> ToolFrame {
        let rot = self.base_rotation();
        let (s1, c1) = theta[0].sin_cos();
        let (s3, c3) = theta[2].sin_cos();
        let e_r = Vector3::new(-s1, 0.0, c1);
        let e_y = Vector3::y();
        ToolFrame {
            origin: self.fk(theta),
            along: rot * (s3 * e_r - c3 * e_y),
            normal: rot * (c3 * e_r + s3 * e_y),
            lateral: rot * Vector3::new(-c1, 0.0, -s1),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobian_matches_finite_differences() {
        let g = Geometry {
            tool: ToolOffset { along_m: 0.04, normal_m: 0.01 },
            base_m: [0.1, 0.2, -0.3],
            base_yaw_rad: 0.4,
            ..Geometry::default()
        };
        let theta = Vector3::new(0.3, 0.7, 0.4);
        let j = g.jacobian(&theta);
        let h = 1e-7;
        for k in 0..3 {
            let mut tp = theta;
            let mut tm = theta;
            tp[k] += h;
            tm[k] -= h;
            let fd = (g.fk(&tp) - g.fk(&tm)) / (2.0 * h);
            assert!((fd - j.column(k)).norm() < 1e-7, "column {k}: {fd} vs {}", j.column(k));
        }
    }

    #[test]
    fn home_pose_matches_the_touch_formula() {
        // θ = 0: upper arm horizontal, lower arm hanging: tip at (0, −L2, 0).
        let g = Geometry::default();
        let p = g.fk(&Vector3::zeros());
        assert!((p - Vector3::new(0.0, -0.135, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn a_longer_tool_moves_the_tip_along_the_lower_arm() {
        let theta = Vector3::new(0.2, 0.5, 0.9);
        let short = Geometry::default();
        let long = Geometry { tool: ToolOffset { along_m: 0.02, normal_m: 0.0 }, ..short };
        let d = long.fk(&theta) - short.fk(&theta);
        let frame = short.tool_frame(&theta);
        assert!((d - 0.02 * frame.along).norm() < 1e-12);
    }
}
