//! Forward kinematics of the Touch with a tool (spoon) and a base pose.
//!
//! Device frame (the device's own convention): y up, z towards the user, x to the side.
//! With θ3 absolute and `r = L1 cos θ2 + L2 sin θ3`:
//! `x = −r sin θ1, y = L1 sin θ2 − L2 cos θ3, z = r cos θ1 − L1`.
//! A tool extends the lower arm by `along_m` and sits `normal_m` off its axis in the arm
//! plane. The base is a translation plus a yaw about the vertical (y) axis.

use crate::math;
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
    /// Offset along the lateral axis (direction of increasing θ1 motion) [m].
    pub lateral_m: f64,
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

/// The trigonometry of one configuration, shared by every point on the lower arm (tool,
/// spoon contact points): compute once, then `point()` is arithmetic only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmFrame {
    geometry: Geometry,
    rot: Rotation3<f64>,
    s1: f64,
    c1: f64,
    s2: f64,
    c2: f64,
    s3: f64,
    c3: f64,
}

impl ArmFrame {
    /// World position and world Jacobian ∂p/∂θ of the lower-arm point at `offset`.
    pub fn point(&self, offset: &ToolOffset) -> (Vector3<f64>, Matrix3<f64>) {
        let g = &self.geometry;
        let (s1, c1, s2, c2, s3, c3) = (self.s1, self.c1, self.s2, self.c2, self.s3, self.c3);
        let l2 = g.l2_m + offset.along_m;
        let (n, w) = (offset.normal_m, offset.lateral_m);
        let r = g.l1_m * c2 + l2 * s3 + n * c3;
        let y = g.l1_m * s2 - l2 * c3 + n * s3;
        let p = Vector3::new(-r * s1 - w * c1, y, r * c1 - g.l1_m - w * s1);
        let col1 = Vector3::new(-r * c1 + w * s1, 0.0, -r * s1 - w * c1);
        let col = |d0: f64, d1: f64| Vector3::new(-s1 * d0, d1, c1 * d0);
        let j = Matrix3::from_columns(&[
            col1,
            col(-g.l1_m * s2, g.l1_m * c2),
            col(l2 * c3 - n * s3, l2 * s3 + n * c3),
        ]);
        (Vector3::from(g.base_m) + self.rot * p, self.rot.matrix() * j)
    }

    /// Unit axes of the lower arm in the world: along the arm, its in-plane normal, and the
    /// lateral axis (direction of increasing θ1 motion).
    pub fn axes(&self) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let e_r = Vector3::new(-self.s1, 0.0, self.c1);
        let e_y = Vector3::y();
        (
            self.rot * (self.s3 * e_r - self.c3 * e_y),
            self.rot * (self.c3 * e_r + self.s3 * e_y),
            self.rot * Vector3::new(-self.c1, 0.0, -self.s1),
        )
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
        let (s2, c2) = math::sin_cos(theta[1]);
        let (s3, c3) = math::sin_cos(theta[2]);
        let l2 = self.l2_m + self.tool.along_m;
        let n = self.tool.normal_m;
        let r = self.l1_m * c2 + l2 * s3 + n * c3;
        let y = self.l1_m * s2 - l2 * c3 + n * s3;
        let d2 = [-self.l1_m * s2, self.l1_m * c2];
        let d3 = [l2 * c3 - n * s3, l2 * s3 + n * c3];
        ([r, y], d2, d3)
    }

    /// The shared trigonometry of configuration `theta`.
    pub fn arm_frame(&self, theta: &Vector3<f64>) -> ArmFrame {
        let (s1, c1) = math::sin_cos(theta[0]);
        let (s2, c2) = math::sin_cos(theta[1]);
        let (s3, c3) = math::sin_cos(theta[2]);
        ArmFrame { geometry: *self, rot: self.base_rotation(), s1, c1, s2, c2, s3, c3 }
    }

    /// Tool point in the device frame [m].
    pub fn fk_device(&self, theta: &Vector3<f64>) -> Vector3<f64> {
        let ([r, y], _, _) = self.planar(theta);
        let (s1, c1) = math::sin_cos(theta[0]);
        let w = self.tool.lateral_m;
        Vector3::new(-r * s1 - w * c1, y, r * c1 - self.l1_m - w * s1)
    }

    /// The same geometry with another tool point (e.g. a contact point on the spoon).
    pub fn with_tool(&self, tool: ToolOffset) -> Self {
        Self { tool, ..*self }
    }

    /// Joint angles that put the tool point at `target` (world frame), elbow up, or `None`
    /// when the target is out of reach. Assumes `tool.normal_m = tool.lateral_m = 0`.
    pub fn inverse(&self, target: &Vector3<f64>) -> Option<Vector3<f64>> {
        let p = self.base_rotation().inverse() * (target - Vector3::from(self.base_m));
        let theta1 = math::atan2(-p.x, p.z + self.l1_m);
        let r = (p.x * p.x + (p.z + self.l1_m).powi(2)).sqrt();
        let y = p.y;
        let (l1, l2) = (self.l1_m, self.l2_m + self.tool.along_m);
        let d = (r * r + y * y).sqrt();
        let c = (d * d + l1 * l1 - l2 * l2) / (2.0 * l1 * d);
        if !(-1.0..=1.0).contains(&c) {
            return None;
        }
        let theta2 = math::atan2(y, r) + math::acos(c);
        let alpha = math::atan2(y - l1 * math::sin(theta2), r - l1 * math::cos(theta2));
        Some(Vector3::new(theta1, theta2, alpha + std::f64::consts::FRAC_PI_2))
    }

    /// Tool point in the world [m].
    pub fn fk(&self, theta: &Vector3<f64>) -> Vector3<f64> {
        Vector3::from(self.base_m) + self.base_rotation() * self.fk_device(theta)
    }

    /// World-frame Jacobian ∂p/∂θ of the tool point (columns = joints) [m/rad].
    pub fn jacobian(&self, theta: &Vector3<f64>) -> Matrix3<f64> {
        let ([r, _], d2, d3) = self.planar(theta);
        let (s1, c1) = math::sin_cos(theta[0]);
        let w = self.tool.lateral_m;
        let col1 = Vector3::new(-r * c1 + w * s1, 0.0, -r * s1 - w * c1);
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
        let (s1, c1) = math::sin_cos(theta[0]);
        let (s3, c3) = math::sin_cos(theta[2]);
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
            tool: ToolOffset { along_m: 0.04, normal_m: 0.01, lateral_m: 0.015 },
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
    fn arm_frame_points_match_fk_and_jacobian() {
        let g = Geometry { base_m: [0.1, 0.0, 0.2], base_yaw_rad: -0.3, ..Geometry::default() };
        let theta = Vector3::new(0.4, 0.3, 0.8);
        let off = ToolOffset { along_m: 0.03, normal_m: -0.01, lateral_m: 0.02 };
        let (p, j) = g.arm_frame(&theta).point(&off);
        let gt = g.with_tool(off);
        assert!((p - gt.fk(&theta)).norm() < 1e-14);
        assert!((j - gt.jacobian(&theta)).norm() < 1e-14);
    }

    #[test]
    fn inverse_kinematics_inverts_forward_kinematics() {
        let g = Geometry {
            tool: ToolOffset { along_m: 0.05, ..ToolOffset::default() },
            base_m: [0.01, -0.02, 0.03],
            base_yaw_rad: 0.1,
            ..Geometry::default()
        };
        let theta = Vector3::new(-0.3, 0.25, 0.55);
        let back = g.inverse(&g.fk(&theta)).expect("reachable");
        assert!((back - theta).amax() < 1e-10, "{back} vs {theta}");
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
        let long =
            Geometry { tool: ToolOffset { along_m: 0.02, ..ToolOffset::default() }, ..short };
        let d = long.fk(&theta) - short.fk(&theta);
        let frame = short.tool_frame(&theta);
        assert!((d - 0.02 * frame.along).norm() < 1e-12);
    }
}
