//! The `sim-touch` backend: the simulated serving world of `sim_touch` (spoon, fork, plates,
//! food, the partner, and in teleoperation the operator) in real time, the same world the
//! lock-step experiments use.

use bilateral::Mode;
use dynamics::Vector3;
use recorder::WorldSample;
use sim_touch::{Scenario, ScenarioError, Scene, world::Contacts};

use crate::{backend::DeviceBackend, config::SimTouchConfig};

/// The serving world as a device backend.
pub struct SimTouchBackend {
    scene: Scene,
    scenario_toml: String,
    contacts: Contacts,
}

/// Why the backend could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SimTouchError {
    /// The scenario file is bad.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The scenario's start pose is out of reach.
    #[error(transparent)]
    Unreachable(#[from] sim_touch::scene::Unreachable),
}

impl SimTouchBackend {
    /// Loads the scenario and builds its scene (operator off until teleoperation).
    pub fn load(config: &SimTouchConfig) -> Result<Self, SimTouchError> {
        let scenario = Scenario::load(&config.scenario)?;
        let mut scene = Scene::new(&scenario, config.seed, false)?;
        scene.humans_act(sim_touch::trial::PERIOD_S);
        Ok(Self { scene, scenario_toml: scenario.to_toml(), contacts: Contacts::default() })
    }
}

impl DeviceBackend for SimTouchBackend {
    fn measure(&mut self) -> (Vector3<f64>, Vector3<f64>) {
        self.scene.world.measure()
    }

    fn apply(&mut self, tau_m: &Vector3<f64>, tau_s: &Vector3<f64>, period_s: f64) {
        self.contacts = self.scene.step(tau_m, tau_s, period_s).contacts;
        // The humans see the result and set their hands for the next period.
        self.scene.humans_act(period_s);
    }

    fn world(&mut self, t_ns: u64, out: &mut WorldSample) -> bool {
        sim_touch::record::fill_world_sample(out, &self.scene.world, &self.contacts, t_ns);
        true
    }

    fn set_mode(&mut self, mode: Mode) {
        self.scene.set_operator(matches!(mode, Mode::Teleop4ch | Mode::TeleopPossym));
    }

    fn name(&self) -> &'static str {
        "sim/touch"
    }

    fn scenario_toml(&self) -> String {
        self.scenario_toml.clone()
    }
}
