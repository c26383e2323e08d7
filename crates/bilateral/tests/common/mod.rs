//! A two-device rig for the integration tests: the pure controller driving two simulated
//! plants, one control period at a time.
#![allow(dead_code)]

use bilateral::{BilateralController, ControllerConfig, Mode, StepInput, StepOutput, ValidCommand};
use dynamics::{DeviceParams, JointLimits, Plant, PlantOptions, PlantState, Vector3};

pub const PERIOD_S: f64 = 1e-3;

pub struct Rig {
    pub ctl: BilateralController,
    pub plant_m: Plant,
    pub plant_s: Plant,
    pub m: PlantState,
    pub s: PlantState,
    pub t_s: f64,
}

impl Rig {
    /// Ideal plants (identified = true parameters), both at rest, observers warm.
    pub fn new(mode: Mode, theta_m0: Vector3<f64>, theta_s0: Vector3<f64>) -> Self {
        Self::with_options(mode, theta_m0, theta_s0, PlantOptions::default())
    }

    pub fn with_options(
        mode: Mode,
        theta_m0: Vector3<f64>,
        theta_s0: Vector3<f64>,
        options: PlantOptions,
    ) -> Self {
        let mut ctl =
            BilateralController::new(ControllerConfig::default(), mode, theta_m0, theta_s0)
                .expect("default config is valid");
        ctl.warm_start_gravity();
        Self {
            ctl,
            plant_m: Plant::new(DeviceParams::MASTER, options, JointLimits::TOUCH),
            plant_s: Plant::new(DeviceParams::SLAVE, options, JointLimits::TOUCH),
            m: PlantState::at_rest(theta_m0),
            s: PlantState::at_rest(theta_s0),
            t_s: 0.0,
        }
    }

    /// One control period: measure, control, integrate both plants under the load torques
    /// `ext_m(t, state)` and `ext_s(t, state)` (plant convention: `J θ̈ = τ − model − τext`).
    pub fn step(
        &mut self,
        command: Option<&ValidCommand>,
        mut ext_m: impl FnMut(f64, &PlantState) -> Vector3<f64>,
        mut ext_s: impl FnMut(f64, &PlantState) -> Vector3<f64>,
    ) -> StepOutput {
        let input = StepInput {
            theta_m: self.plant_m.measure(&self.m),
            theta_s: self.plant_s.measure(&self.s),
            command,
        };
        let out = self.ctl.step(input);
        let t = self.t_s;
        self.plant_m.step(&mut self.m, &out.tau_ref_m, PERIOD_S, |st| ext_m(t, st));
        self.plant_s.step(&mut self.s, &out.tau_ref_s, PERIOD_S, |st| ext_s(t, st));
        self.t_s += PERIOD_S;
        out
    }
}

pub fn free(_: f64, _: &PlantState) -> Vector3<f64> {
    Vector3::zeros()
}

/// A resting pose well inside the joint range.
pub fn pose() -> Vector3<f64> {
    Vector3::new(0.1, 0.6, 0.3)
}
