//! Where things are: the slave with its spoon, the master, the table and the two plates,
//! derived from a scenario's `WorldSpec`. World frame = the nominal slave base frame
//! (y up); the slave's θ1 axis is the vertical line through (0, ·, −L1).

use dynamics::{Geometry, JointLimits, ToolOffset, Vector3, math};

use crate::{contact::Profile, scenario::WorldSpec};

/// Spoon bowl thickness below its inner bottom [m].
pub const SPOON_THICKNESS_M: f64 = 0.003;
/// Fork tine contact radius [m].
pub const FORK_RADIUS_M: f64 = 0.004;

/// Length of `v`'s horizontal part (x, z; y is up) [m].
pub fn horizontal_norm(v: &Vector3<f64>) -> f64 {
    (v.x * v.x + v.z * v.z).sqrt()
}

/// A plate on the table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plate {
    /// Centre of the top surface [m].
    pub center: Vector3<f64>,
    /// Surface profile (revolved about the vertical through `center`).
    pub profile: Profile,
    /// Flat radius [m].
    pub radius_m: f64,
    /// Rim height above the surface [m].
    pub rim_m: f64,
}

impl Plate {
    /// Radial distance and height of `p` in the plate's frame.
    pub fn local(&self, p: &Vector3<f64>) -> (f64, f64, Vector3<f64>) {
        let d = p - self.center;
        let horizontal = Vector3::new(d.x, 0.0, d.z);
        let rho = horizontal.norm();
        let e_rho = if rho > 1e-12 { horizontal / rho } else { Vector3::x() };
        (rho, d.y, e_rho)
    }

    /// True when `p` (a body centre) is over the plate's flat part.
    pub fn is_over(&self, p: &Vector3<f64>) -> bool {
        self.local(p).0 < self.radius_m
    }
}

/// Everything fixed about the world of one scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorldGeometry {
    /// Slave geometry; its tool point is the centre of the spoon bowl's inner bottom.
    pub slave: Geometry,
    /// The nominal slave geometry (training spoon, nominal base): what the humans' plans use.
    pub nominal: Geometry,
    /// Master geometry (its handle point).
    pub master: Geometry,
    /// θ3 at which the bowl is level [rad].
    pub theta3_level_rad: f64,
    /// The bowl's inner surface.
    pub bowl: Profile,
    /// Lip radius [m].
    pub bowl_lip_m: f64,
    /// Pick-up plate.
    pub plate_a: Plate,
    /// Destination plate.
    pub plate_b: Plate,
    /// Table height [m].
    pub table_y_m: f64,
    /// The slave's θ1 axis (a point on it) [m].
    pub axis: Vector3<f64>,
    /// Joint limits of both devices.
    pub limits: JointLimits,
}

impl WorldGeometry {
    /// Builds the world of `spec`.
    pub fn new(spec: &WorldSpec) -> Self {
        let nominal = Geometry {
            tool: ToolOffset { along_m: spec.spoon_length_m, ..ToolOffset::default() },
            ..Geometry::default()
        };
        let axis0 = Vector3::new(0.0, 0.0, -nominal.l1_m);
        let plate_y = spec.table_y_m + spec.plate_height_m;
        let plate_at = |theta1: f64, y: f64| {
            axis0
                + Vector3::new(
                    -spec.plate_distance_m * math::sin(theta1),
                    y,
                    spec.plate_distance_m * math::cos(theta1),
                )
        };
        // The bowl is level (by construction of the mount) when resting on a nominal plate.
        let rest = plate_at(spec.plate_a_theta1_rad, plate_y + SPOON_THICKNESS_M);
        let theta3_level_rad = nominal.inverse(&rest).map_or(0.6, |t| t[2]);
        // A longer spoon: the base moves back along the arm so the tip meets the plates as
        // before (exactly at θ1 = 0, within millimetres elsewhere).
        let ext = spec.spoon_extension_m;
        let (s3, c3) = math::sin_cos(theta3_level_rad);
        let slave = Geometry {
            tool: ToolOffset { along_m: spec.spoon_length_m + ext, ..ToolOffset::default() },
            base_m: [0.0, ext * c3, -ext * s3],
            ..nominal
        };
        let y = plate_y + spec.plate_raise_m;
        let plate = |theta1| Plate {
            center: plate_at(theta1, y),
            profile: Profile::plate(
                spec.plate_radius_m,
                spec.plate_rim_width_m,
                spec.plate_rim_height_m,
                spec.plate_height_m + spec.plate_raise_m,
            ),
            radius_m: spec.plate_radius_m,
            rim_m: spec.plate_rim_height_m,
        };
        Self {
            slave,
            nominal,
            master: Geometry::default(),
            theta3_level_rad,
            bowl: Profile::bowl(
                spec.spoon_flat_radius_m,
                spec.spoon_lip_radius_m,
                spec.spoon_lip_slope_rad,
                spec.spoon_bottom_curvature_m,
            ),
            bowl_lip_m: spec.spoon_lip_radius_m,
            plate_a: plate(spec.plate_a_theta1_rad),
            plate_b: plate(spec.plate_b_theta1_rad),
            table_y_m: spec.table_y_m,
            axis: Vector3::from(slave.base_m) + axis0,
            limits: JointLimits::TOUCH,
        }
    }

    /// Bowl axes (up, radial-out, lateral) for lower-arm axes (along, normal, lateral).
    pub fn bowl_axes(
        &self,
        along: &Vector3<f64>,
        normal: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let (s, c) = math::sin_cos(self.theta3_level_rad);
        (s * normal - c * along, c * normal + s * along)
    }

    /// Height of the highest fixed surface (a plate's rim) [m].
    pub fn highest_surface_y(&self) -> f64 {
        (self.plate_a.center.y + self.plate_a.rim_m).max(self.plate_b.center.y + self.plate_b.rim_m)
    }

    /// Angle of a point about the nominal θ1 axis [rad] (what a person sees as "where
    /// along the arc").
    pub fn arc_angle(&self, p: &Vector3<f64>) -> f64 {
        let d = p - Vector3::new(0.0, 0.0, -self.nominal.l1_m);
        math::atan2(-d.x, d.z)
    }
}
