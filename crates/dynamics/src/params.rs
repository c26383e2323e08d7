//! Identified device parameters (paper Table I), in SI units.

use crate::math;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Diagonal rigid-body model of one Touch device:
/// `J1 θ̈1 = τ1 − D θ̇1`, `J2 θ̈2 = τ2 − gc1 cos θ2 − gc2 sin θ3`, `J3 θ̈3 = τ3 − gc3 sin θ3`
/// (plus the external load torque), θ3 being the absolute lower-arm angle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeviceParams {
    /// Joint inertias J1..J3 [kg m²].
    pub inertia_kg_m2: [f64; 3],
    /// Gravity coefficients gc1..gc3 [N m].
    pub gravity_n_m: [f64; 3],
    /// Viscous friction of joint 1, D [N m s/rad] (= kg m²/s).
    pub viscous_n_m_s: f64,
}

impl DeviceParams {
    /// The master device of Table I.
    pub const MASTER: Self = Self {
        inertia_kg_m2: [2.92e-3, 3.44e-3, 1.05e-3],
        gravity_n_m: [0.124, 0.0816, 0.0816],
        viscous_n_m_s: 6.87e-3,
    };

    /// The slave device of Table I.
    pub const SLAVE: Self = Self {
        inertia_kg_m2: [2.71e-3, 3.08e-3, 1.07e-3],
        gravity_n_m: [0.106, 0.0963, 0.0851],
        viscous_n_m_s: 12.0e-3,
    };

    /// Joint inertias as a vector [kg m²].
    pub fn inertia(&self) -> Vector3<f64> {
        Vector3::from(self.inertia_kg_m2)
    }

    /// The identified gravity and friction torque `model(θ, θ̇)` that the RFOB removes and
    /// the position-symmetric law compensates [N m]:
    /// `D θ̇1 | gc1 cos θ2 + gc2 sin θ3 | gc3 sin θ3`.
    pub fn gravity_friction(&self, theta: &Vector3<f64>, dtheta: &Vector3<f64>) -> Vector3<f64> {
        let [gc1, gc2, gc3] = self.gravity_n_m;
        Vector3::new(
            self.viscous_n_m_s * dtheta[0],
            gc1 * math::cos(theta[1]) + gc2 * math::sin(theta[2]),
            gc3 * math::sin(theta[2]),
        )
    }

    /// A second-order Taylor expansion of the gravity torque about `theta0`, for sub-steps
    /// within one control period (saves the trigonometry of every sub-step).
    pub fn gravity_expansion(&self, theta0: &Vector3<f64>) -> GravityExpansion {
        let (s2, c2) = math::sin_cos(theta0[1]);
        let (s3, c3) = math::sin_cos(theta0[2]);
        GravityExpansion { params: *self, theta0: *theta0, s2, c2, s3, c3 }
    }

    /// Every parameter scaled by the given factors (true plant vs identified model).
    pub fn scaled(&self, inertia: f64, gravity: f64, viscous: f64) -> Self {
        Self {
            inertia_kg_m2: self.inertia_kg_m2.map(|j| j * inertia),
            gravity_n_m: self.gravity_n_m.map(|g| g * gravity),
            viscous_n_m_s: self.viscous_n_m_s * viscous,
        }
    }

    /// True when every parameter is finite and the inertias positive.
    pub fn is_valid(&self) -> bool {
        self.inertia_kg_m2.iter().all(|j| j.is_finite() && *j > 0.0)
            && self.gravity_n_m.iter().all(|g| g.is_finite())
            && self.viscous_n_m_s.is_finite()
            && self.viscous_n_m_s >= 0.0
    }
}

/// Gravity + friction model expanded to second order about `theta0` (see
/// `DeviceParams::gravity_expansion`). Exact evaluation is used beyond `MAX_DELTA_RAD`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GravityExpansion {
    params: DeviceParams,
    theta0: Vector3<f64>,
    s2: f64,
    c2: f64,
    s3: f64,
    c3: f64,
}

impl GravityExpansion {
    /// Largest angle change the expansion is trusted for; its error is below δ³/6
    /// (2e-8 relative at 5 mrad, i.e. 5 rad/s over 1 ms).
    pub const MAX_DELTA_RAD: f64 = 5e-3;

    /// `model(θ, θ̇)` near `theta0`.
    pub fn eval(&self, theta: &Vector3<f64>, dtheta: &Vector3<f64>) -> Vector3<f64> {
        let d2 = theta[1] - self.theta0[1];
        let d3 = theta[2] - self.theta0[2];
        if d2.abs() > Self::MAX_DELTA_RAD || d3.abs() > Self::MAX_DELTA_RAD {
            return self.params.gravity_friction(theta, dtheta);
        }
        // cos(a+d) ≈ c − s d − c d²/2 ;  sin(a+d) ≈ s + c d − s d²/2
        let cos2 = self.c2 - self.s2 * d2 - 0.5 * self.c2 * d2 * d2;
        let sin3 = self.s3 + self.c3 * d3 - 0.5 * self.s3 * d3 * d3;
        let [gc1, gc2, gc3] = self.params.gravity_n_m;
        Vector3::new(self.params.viscous_n_m_s * dtheta[0], gc1 * cos2 + gc2 * sin3, gc3 * sin3)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_expansion_matches_the_exact_model_within_its_range() {
        let p = DeviceParams::SLAVE;
        let theta0 = Vector3::new(0.2, 0.7, -0.4);
        let dtheta = Vector3::new(1.5, 0.0, 0.0);
        let ex = p.gravity_expansion(&theta0);
        for d in [-5e-3, -1e-3, 0.0, 2e-3, 4.9e-3, 0.3] {
            let theta = theta0 + Vector3::new(d, d, -d);
            let err = (ex.eval(&theta, &dtheta) - p.gravity_friction(&theta, &dtheta)).amax();
            assert!(err < 5e-9, "δ = {d}: error {err} N m");
        }
    }
}
