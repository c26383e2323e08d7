//! The per-device estimators of the paper: pseudo-derivative velocity, disturbance
//! observer (DOB) and reaction-force observer (RFOB), sampled at the control period.
//!
//! ```text
//! θ̇     = g_v s/(s+g_v) θ
//! τ̂dis  = g_d/(s+g_d) (τref + J g_d θ̇) − J g_d θ̇
//! τres  = g_r/(s+g_r) (τref + J g_r θ̇ − model(θ, θ̇)) − J g_r θ̇
//! ```
//! τref is the reference of the previous control step (the one that produced θ).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::{LowPass3, PseudoDerivative3, params::DeviceParams};

/// Cut-off frequencies and sample period of the observers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObserverConfig {
    /// Control / sample period T [s].
    pub period_s: f64,
    /// Pseudo-derivative cut-off g_v [rad/s].
    pub g_vel_rad_s: f64,
    /// DOB cut-off g_d [rad/s].
    pub g_dob_rad_s: f64,
    /// RFOB cut-off g_r [rad/s].
    pub g_rfob_rad_s: f64,
}

impl Default for ObserverConfig {
    fn default() -> Self {
        Self { period_s: 1e-3, g_vel_rad_s: 400.0, g_dob_rad_s: 400.0, g_rfob_rad_s: 400.0 }
    }
}

/// Why an observer configuration was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ObserverConfigError {
    /// The period is not a positive finite number.
    #[error("observer.period_s must be positive and finite, got {0}")]
    Period(f64),
    /// A cut-off is not positive, or breaks g·T ≤ 0.5.
    #[error("observer.{name} = {value} rad/s must be positive with g·T ≤ 0.5 (T = {period_s} s)")]
    CutOff {
        /// Field name.
        name: &'static str,
        /// Offending value [rad/s].
        value: f64,
        /// The period it was checked against [s].
        period_s: f64,
    },
}

impl ObserverConfig {
    /// Checks the period and each cut-off (positive, g·T ≤ 0.5).
    pub fn validate(&self) -> Result<(), ObserverConfigError> {
        if !(self.period_s.is_finite() && self.period_s > 0.0) {
            return Err(ObserverConfigError::Period(self.period_s));
        }
        for (name, value) in [
            ("g_vel_rad_s", self.g_vel_rad_s),
            ("g_dob_rad_s", self.g_dob_rad_s),
            ("g_rfob_rad_s", self.g_rfob_rad_s),
        ] {
            if !(value.is_finite() && value > 0.0 && value * self.period_s <= 0.5) {
                return Err(ObserverConfigError::CutOff { name, value, period_s: self.period_s });
            }
        }
        Ok(())
    }
}

/// What one device's observers report for one sample.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Estimates {
    /// Measured angles [rad].
    pub theta: Vector3<f64>,
    /// Pseudo-derivative velocity [rad/s].
    pub dtheta: Vector3<f64>,
    /// Estimated total disturbance τ̂dis (gravity, friction, external) [N m].
    pub tau_dis: Vector3<f64>,
    /// Estimated reaction (external load) torque τres [N m].
    pub tau_res: Vector3<f64>,
}

/// Pseudo-derivative + DOB + RFOB of one device, built on the identified parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Observer {
    params: DeviceParams,
    g_dob_rad_s: f64,
    g_rfob_rad_s: f64,
    velocity: PseudoDerivative3,
    dob: LowPass3,
    rfob: LowPass3,
    last: Estimates,
}

impl Observer {
    /// Observers at rest at `theta0` with zero torque history.
    pub fn new(
        params: DeviceParams,
        config: &ObserverConfig,
        theta0: Vector3<f64>,
    ) -> Result<Self, ObserverConfigError> {
        config.validate()?;
        let t = config.period_s;
        let mut obs = Self {
            params,
            g_dob_rad_s: config.g_dob_rad_s,
            g_rfob_rad_s: config.g_rfob_rad_s,
            velocity: PseudoDerivative3::new(config.g_vel_rad_s, t, theta0),
            dob: LowPass3::new(config.g_dob_rad_s, t, Vector3::zeros()),
            rfob: LowPass3::new(config.g_rfob_rad_s, t, Vector3::zeros()),
            last: Estimates { theta: theta0, ..Estimates::default() },
        };
        obs.warm_start(Vector3::zeros());
        Ok(obs)
    }

    /// Sets the filter states as if the device had rested at its current angle for a long
    /// time under motor torque `tau_hold` (so τ̂dis = τhold, τres = τhold − model(θ, 0)).
    pub fn warm_start(&mut self, tau_hold: Vector3<f64>) {
        let model = self.params.gravity_friction(&self.last.theta, &Vector3::zeros());
        self.dob.reset(tau_hold);
        self.rfob.reset(tau_hold - model);
        self.last.tau_dis = tau_hold;
        self.last.tau_res = tau_hold - model;
    }

    /// Processes one measured sample `theta` given the torque reference applied during
    /// the previous period.
    pub fn update(&mut self, theta: &Vector3<f64>, tau_ref_prev: &Vector3<f64>) -> Estimates {
        let j = self.params.inertia();
        let dtheta = self.velocity.update(theta);
        let jgd = j * self.g_dob_rad_s;
        let jgr = j * self.g_rfob_rad_s;
        let tau_dis = self.dob.update(&(tau_ref_prev + jgd.component_mul(&dtheta)))
            - jgd.component_mul(&dtheta);
        let model = self.params.gravity_friction(theta, &dtheta);
        let tau_res = self.rfob.update(&(tau_ref_prev + jgr.component_mul(&dtheta) - model))
            - jgr.component_mul(&dtheta);
        self.last = Estimates { theta: *theta, dtheta, tau_dis, tau_res };
        self.last
    }

    /// The last estimates.
    pub fn last(&self) -> &Estimates {
        &self.last
    }

    /// The identified parameters the observers use.
    pub fn params(&self) -> &DeviceParams {
        &self.params
    }
}
