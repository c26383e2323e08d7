//! The plant: rigid joints with identified gravity and friction, integrated in sub-steps
//! under a zero-order-hold motor torque, with optional non-idealities.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::{
    JointLimits,
    params::{DeviceParams, GravityExpansion},
};

/// Angles and velocities of one device.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PlantState {
    /// Joint angles [rad] (θ3 absolute).
    pub theta: Vector3<f64>,
    /// Joint velocities [rad/s].
    pub dtheta: Vector3<f64>,
}

impl PlantState {
    /// At rest at the given angles.
    pub fn at_rest(theta: Vector3<f64>) -> Self {
        Self { theta, dtheta: Vector3::zeros() }
    }
}

/// What the identification ignored, each off by default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantOptions {
    /// Coulomb friction per joint [N m] (0 = none). Stick-slip is resolved per sub-step.
    pub coulomb_n_m: [f64; 3],
    /// True inertia = identified × this factor.
    pub inertia_scale: f64,
    /// True gravity coefficients = identified × this factor.
    pub gravity_scale: f64,
    /// True viscous friction = identified × this factor.
    pub viscous_scale: f64,
    /// Encoder counts per revolution (0 = ideal, continuous angle). The Touch has ≈ 15000.
    pub encoder_counts_per_rev: u32,
    /// Amplifier torque limit per joint [N m] (infinite = none). The Touch: ≈ 0.45.
    pub tau_max_n_m: f64,
    /// Mechanical end stops at the joint limits (stiff spring-damper).
    pub end_stops: bool,
    /// End-stop stiffness [N m/rad].
    pub end_stop_stiffness_n_m_rad: f64,
    /// End-stop damping [N m s/rad].
    pub end_stop_damping_n_m_s: f64,
    /// Integration sub-steps per control period (semi-implicit Euler).
    pub substeps: u32,
}

impl Default for PlantOptions {
    fn default() -> Self {
        Self {
            coulomb_n_m: [0.0; 3],
            inertia_scale: 1.0,
            gravity_scale: 1.0,
            viscous_scale: 1.0,
            encoder_counts_per_rev: 0,
            tau_max_n_m: f64::INFINITY,
            end_stops: false,
            end_stop_stiffness_n_m_rad: 20.0,
            end_stop_damping_n_m_s: 0.2,
            substeps: 10,
        }
    }
}

impl PlantOptions {
    /// The non-idealities the experiment switches on: Coulomb friction, 3 % parameter
    /// error, 15000-count encoders, 0.45 N m saturation and end stops.
    pub fn realistic() -> Self {
        Self {
            coulomb_n_m: [4e-3, 4e-3, 3e-3],
            inertia_scale: 1.03,
            gravity_scale: 0.97,
            viscous_scale: 1.05,
            encoder_counts_per_rev: 15_000,
            tau_max_n_m: 0.45,
            end_stops: true,
            ..Self::default()
        }
    }
}

/// Result of one control period of the plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantStep {
    /// Torque the motors produced (τref after saturation) [N m].
    pub tau_motor: Vector3<f64>,
    /// True when any joint's torque was clipped by the amplifier limit.
    pub saturated: bool,
}

/// Shared by the sub-steps of one control period (see `Plant::begin_period`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodContext {
    gravity: GravityExpansion,
    near_stop: bool,
}

/// Distance from a limit beyond which the end stops cannot engage within one control
/// period (it would take > 50 rad/s) [rad].
const END_STOP_REACH_RAD: f64 = 0.05;

trait Margin {
    fn map_margin(self, m: f64) -> Self;
}

impl Margin for [f64; 2] {
    fn map_margin(self, m: f64) -> Self {
        [self[0] + m, self[1] - m]
    }
}

/// One simulated device: the true physics, which may differ from the identified model.
#[derive(Debug, Clone, PartialEq)]
pub struct Plant {
    truth: DeviceParams,
    inv_inertia: Vector3<f64>,
    options: PlantOptions,
    limits: JointLimits,
}

impl Plant {
    /// A plant whose true parameters are `identified` altered by `options`.
    pub fn new(identified: DeviceParams, options: PlantOptions, limits: JointLimits) -> Self {
        let truth =
            identified.scaled(options.inertia_scale, options.gravity_scale, options.viscous_scale);
        let inv_inertia = truth.inertia().map(|j| 1.0 / j);
        Self { truth, inv_inertia, options, limits }
    }

    /// The true parameters of this plant.
    pub fn truth(&self) -> &DeviceParams {
        &self.truth
    }

    /// The plant options.
    pub fn options(&self) -> &PlantOptions {
        &self.options
    }

    /// The amplifier: τref clipped to the torque limit.
    pub fn motor_torque(&self, tau_ref: &Vector3<f64>) -> PlantStep {
        let max = self.options.tau_max_n_m;
        let tau_motor = tau_ref.map(|t| t.clamp(-max, max));
        PlantStep { tau_motor, saturated: tau_motor != *tau_ref }
    }

    /// Advances the state by one control period `period_s` under zero-order-hold `tau_ref`,
    /// with the load torque `tau_ext(state)` re-evaluated at every sub-step
    /// (`J θ̈ = τ − model − τext`).
    pub fn step(
        &self,
        state: &mut PlantState,
        tau_ref: &Vector3<f64>,
        period_s: f64,
        mut tau_ext: impl FnMut(&PlantState) -> Vector3<f64>,
    ) -> PlantStep {
        let out = self.motor_torque(tau_ref);
        let n = self.options.substeps.max(1);
        let h = period_s / f64::from(n);
        let period = self.begin_period(state);
        for _ in 0..n {
            let ext = tau_ext(state);
            self.substep(&period, state, &out.tau_motor, &ext, h);
        }
        out
    }

    /// What the sub-steps of one control period share: the gravity model expanded about
    /// the state at the start of the period.
    pub fn begin_period(&self, state: &PlantState) -> PeriodContext {
        // End stops can only engage this period if a joint starts within reach of one.
        let reach = JointLimits {
            theta1_rad: self.limits.theta1_rad.map_margin(END_STOP_REACH_RAD),
            theta2_rad: self.limits.theta2_rad.map_margin(END_STOP_REACH_RAD),
            theta32_rad: self.limits.theta32_rad.map_margin(END_STOP_REACH_RAD),
        };
        PeriodContext {
            gravity: self.truth.gravity_expansion(&state.theta),
            near_stop: self.options.end_stops && !reach.contains(&state.theta),
        }
    }

    /// One semi-implicit Euler sub-step of length `h_s` with motor torque `tau_motor`
    /// (already saturated) and load torque `tau_ext`. Exposed so a world that integrates
    /// other bodies in the same sub-steps can interleave them.
    pub fn substep(
        &self,
        period: &PeriodContext,
        state: &mut PlantState,
        tau_motor: &Vector3<f64>,
        tau_ext: &Vector3<f64>,
        h_s: f64,
    ) {
        let model = period.gravity.eval(&state.theta, &state.dtheta);
        let stops = if period.near_stop { self.end_stop_torque(state) } else { Vector3::zeros() };
        let net = tau_motor - model - tau_ext + stops;
        let mut v = [0.0; 3];
        for (i, vi) in v.iter_mut().enumerate() {
            let h_inv_j = h_s * self.inv_inertia[i];
            let mut vel = state.dtheta[i] + h_inv_j * net[i];
            let c = self.options.coulomb_n_m[i];
            if c > 0.0 {
                // Coulomb friction as an impulse that can stop, but never reverse, the joint.
                let dv = c * h_inv_j;
                vel -= vel.signum() * dv.min(vel.abs());
            }
            *vi = vel;
        }
        let v = Vector3::from(v);
        state.dtheta = v;
        state.theta += h_s * v;
    }

    /// Torque of the mechanical end stops (zero inside the range or when disabled).
    pub fn end_stop_torque(&self, state: &PlantState) -> Vector3<f64> {
        if !self.options.end_stops {
            return Vector3::zeros();
        }
        let k = self.options.end_stop_stiffness_n_m_rad;
        let b = self.options.end_stop_damping_n_m_s;
        let viol = self.limits.violation(&state.theta);
        let v = &state.dtheta;
        let stop = |x: f64, vel: f64| if x == 0.0 { 0.0 } else { -k * x - b * vel };
        let t1 = stop(viol[0], v[0]);
        let t2 = stop(viol[1], v[1]);
        let t32 = stop(viol[2], v[2] - v[1]);
        // The third stop acts on θ3 − θ2: +λ on joint 3, −λ on joint 2.
        Vector3::new(t1, t2 - t32, t32)
    }

    /// The angles the encoders report (quantised when `encoder_counts_per_rev` > 0).
    pub fn measure(&self, state: &PlantState) -> Vector3<f64> {
        match self.options.encoder_counts_per_rev {
            0 => state.theta,
            n => {
                let q = std::f64::consts::TAU / f64::from(n);
                state.theta.map(|t| (t / q).round() * q)
            }
        }
    }
}
