//! Device backends behind one trait (DESIGN §6). The loop only sees [`DeviceBackend`]: it
//! measures both devices' angles, applies both torque references for one period, and may
//! ask for a world sample to record. [`SimBackend`] is the embedded default: two
//! `dynamics::Plant`s integrated in sub-steps with an [`Environment`] that supplies the load
//! torques at every sub-step. A hardware backend implements [`DeviceBackend`] and is added to
//! [`build`]; a richer simulated world (crate `sim_touch`) implements [`Environment`] (or
//! [`DeviceBackend`] itself) and is added to `config::EnvironmentKind` / `BackendKind`.

use bilateral::Mode;
use dynamics::{DeviceParams, JointLimits, Plant, PlantOptions, PlantState, Vector3, math};
use recorder::WorldSample;

use crate::config::{BackendConfig, BackendKind, EnvironmentKind, OperatorConfig, SimConfig};

/// What the loop drives. Every method is called on the loop thread once per period and must
/// not block, sleep or allocate.
pub trait DeviceBackend: Send {
    /// Measured angles (θm, θs) [rad], as the encoders report them.
    fn measure(&mut self) -> (Vector3<f64>, Vector3<f64>);
    /// Applies the torque references for one period `period_s` [N m, s].
    fn apply(&mut self, tau_m: &Vector3<f64>, tau_s: &Vector3<f64>, period_s: f64);
    /// Writes the world to record at `t_ns` into `out` (an emptied buffer with room, recycled
    /// by the recorder) and returns `true`, if this backend has one (bodies, contacts); called
    /// only when recording the world.
    fn world(&mut self, t_ns: u64, out: &mut WorldSample) -> bool;
    /// The controller's mode changed (a simulated operator lets go outside teleoperation).
    fn set_mode(&mut self, _mode: Mode) {}
    /// Short name for logs and metadata (`sim/free-space`).
    fn name(&self) -> &'static str;
    /// Text describing the backend's scenario (the MCAP `scenario.toml` attachment).
    fn scenario_toml(&self) -> String {
        String::new()
    }
}

/// The world around the simulated devices: load torques on both devices (plant convention
/// `J θ̈ = τ − model − τext`), evaluated at every integration sub-step.
pub trait Environment: Send {
    /// Load torques (τext_m, τext_s) at simulated time `t_s` [N m].
    fn load_torques(
        &mut self,
        t_s: f64,
        master: &PlantState,
        slave: &PlantState,
    ) -> (Vector3<f64>, Vector3<f64>);
    /// Called once per control period after the sub-steps (world bookkeeping).
    fn end_period(&mut self, _t_s: f64, _master: &PlantState, _slave: &PlantState) {}
    /// Writes the world state to record into `out` and returns `true`, if there is one.
    fn world(&self, _t_ns: u64, _out: &mut WorldSample) -> bool {
        false
    }
    /// The controller's mode changed, at simulated time `t_s`, devices as given.
    fn set_mode(&mut self, _mode: Mode, _t_s: f64, _master: &PlantState) {}
    /// Short name (`free-space`).
    fn name(&self) -> &'static str;
}

/// Two simulated Touch devices (master, slave) in an [`Environment`].
pub struct SimBackend<E: Environment> {
    plant_m: Plant,
    plant_s: Plant,
    m: PlantState,
    s: PlantState,
    env: E,
    t_s: f64,
    name: &'static str,
    scenario: String,
}

impl<E: Environment> SimBackend<E> {
    /// Both devices at rest at the given angles; plants = identified parameters altered by
    /// `options`.
    pub fn new(
        env: E,
        options: PlantOptions,
        theta_m0: Vector3<f64>,
        theta_s0: Vector3<f64>,
        name: &'static str,
    ) -> Self {
        Self {
            plant_m: Plant::new(DeviceParams::MASTER, options, JointLimits::TOUCH),
            plant_s: Plant::new(DeviceParams::SLAVE, options, JointLimits::TOUCH),
            m: PlantState::at_rest(theta_m0),
            s: PlantState::at_rest(theta_s0),
            env,
            t_s: 0.0,
            name,
            scenario: String::new(),
        }
    }

    /// Sets the text of the `scenario.toml` attachment.
    pub fn with_scenario(mut self, toml: String) -> Self {
        self.scenario = toml;
        self
    }

    /// True master state.
    pub fn master(&self) -> &PlantState {
        &self.m
    }

    /// True slave state.
    pub fn slave(&self) -> &PlantState {
        &self.s
    }

    /// Simulated time [s].
    pub fn time_s(&self) -> f64 {
        self.t_s
    }
}

impl<E: Environment> DeviceBackend for SimBackend<E> {
    fn measure(&mut self) -> (Vector3<f64>, Vector3<f64>) {
        (self.plant_m.measure(&self.m), self.plant_s.measure(&self.s))
    }

    fn apply(&mut self, tau_m: &Vector3<f64>, tau_s: &Vector3<f64>, period_s: f64) {
        let out_m = self.plant_m.motor_torque(tau_m);
        let out_s = self.plant_s.motor_torque(tau_s);
        let n = self.plant_m.options().substeps.max(1);
        let h = period_s / f64::from(n);
        let ctx_m = self.plant_m.begin_period(&self.m);
        let ctx_s = self.plant_s.begin_period(&self.s);
        for i in 0..n {
            let t = self.t_s + f64::from(i) * h;
            let (ext_m, ext_s) = self.env.load_torques(t, &self.m, &self.s);
            self.plant_m.substep(&ctx_m, &mut self.m, &out_m.tau_motor, &ext_m, h);
            self.plant_s.substep(&ctx_s, &mut self.s, &out_s.tau_motor, &ext_s, h);
        }
        self.t_s += period_s;
        self.env.end_period(self.t_s, &self.m, &self.s);
    }

    fn world(&mut self, t_ns: u64, out: &mut WorldSample) -> bool {
        self.env.world(t_ns, out)
    }

    fn set_mode(&mut self, mode: Mode) {
        self.env.set_mode(mode, self.t_s, &self.m);
    }

    fn name(&self) -> &'static str {
        self.name
    }

    fn scenario_toml(&self) -> String {
        self.scenario.clone()
    }
}

/// No contact anywhere. In the teleoperation modes a simulated operator's hand holds the
/// master handle: an impedance (stiffness, damping per joint) pulling it along
/// `θ0 + A (1 − cos 2π(t − t0)/T)/2`, θ0 and t0 taken when teleoperation began, so
/// teleoperation visibly moves both devices. Outside teleoperation the hand lets go.
#[derive(Debug, Clone)]
pub struct FreeSpace {
    operator: OperatorConfig,
    hand: Option<(f64, Vector3<f64>)>,
}

impl FreeSpace {
    /// A free-space world with this operator; the hand starts released.
    pub fn new(operator: OperatorConfig) -> Self {
        Self { operator, hand: None }
    }

    /// The hand's target (θ, θ̇) at `t_s`, if it holds the master.
    pub fn hand_target(&self, t_s: f64) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let (t0, theta0) = self.hand?;
        let w = std::f64::consts::TAU / self.operator.path_period_s;
        let a = Vector3::from(self.operator.amplitude_rad);
        let phase = w * (t_s - t0);
        Some((theta0 + a * (0.5 * (1.0 - math::cos(phase))), a * (0.5 * w * math::sin(phase))))
    }
}

impl Environment for FreeSpace {
    fn load_torques(
        &mut self,
        t_s: f64,
        master: &PlantState,
        _slave: &PlantState,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let Some((theta, dtheta)) = self.hand_target(t_s) else {
            return (Vector3::zeros(), Vector3::zeros());
        };
        let k = Vector3::from(self.operator.stiffness_n_m_rad);
        let b = Vector3::from(self.operator.damping_n_m_s);
        // τext is the load the hand puts on the joint: pulling towards the target is
        // τext = k (θ − θref) + b (θ̇ − θ̇ref).
        let load =
            k.component_mul(&(master.theta - theta)) + b.component_mul(&(master.dtheta - dtheta));
        (load, Vector3::zeros())
    }

    fn set_mode(&mut self, mode: Mode, t_s: f64, master: &PlantState) {
        let teleop = matches!(mode, Mode::Teleop4ch | Mode::TeleopPossym);
        self.hand = match (teleop, self.hand) {
            (true, Some(h)) => Some(h),
            (true, None) => Some((t_s, master.theta)),
            (false, _) => None,
        };
    }

    fn name(&self) -> &'static str {
        "free-space"
    }
}

/// The backend a configuration asks for.
pub fn build(config: &BackendConfig) -> Box<dyn DeviceBackend> {
    match config.kind {
        BackendKind::Sim => build_sim(&config.sim),
        BackendKind::SimTouch => Box::new(
            crate::backend_touch::SimTouchBackend::load(&config.sim_touch)
                .expect("backend.sim_touch.scenario was validated"),
        ),
    }
}

fn build_sim(sim: &SimConfig) -> Box<dyn DeviceBackend> {
    let scenario = toml::to_string(sim).unwrap_or_default();
    match sim.environment {
        EnvironmentKind::FreeSpace => Box::new(
            SimBackend::new(
                FreeSpace::new(sim.operator),
                sim.plant,
                sim.theta_m0(),
                sim.theta_s0(),
                "sim/free-space",
            )
            .with_scenario(scenario),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_device_without_torque_falls_and_one_with_gravity_torque_rests() {
        let theta0 = Vector3::new(0.1, 0.6, 0.3);
        let mut b = SimBackend::new(
            FreeSpace::new(OperatorConfig::default()),
            PlantOptions::default(),
            theta0,
            theta0,
            "sim/free-space",
        );
        let g_m = DeviceParams::MASTER.gravity_friction(&theta0, &Vector3::zeros());
        for _ in 0..100 {
            b.apply(&g_m, &Vector3::zeros(), 1e-3);
        }
        let (m, s) = b.measure();
        assert!((m - theta0).amax() < 1e-6, "gravity-compensated master moved: {m}");
        assert!((s - theta0).amax() > 1e-3, "uncompensated slave did not fall: {s}");
        assert!((b.time_s() - 0.1).abs() < 1e-12);
    }

    #[test]
    fn the_operator_hand_pulls_the_master_along_its_path_only_in_teleoperation() {
        let mut env = FreeSpace::new(OperatorConfig::default());
        let m = PlantState::at_rest(Vector3::new(0.1, 0.6, 0.3));
        let s = m;
        assert_eq!(env.load_torques(1.0, &m, &s), (Vector3::zeros(), Vector3::zeros()));
        env.set_mode(Mode::Teleop4ch, 1.0, &m);
        // At the start the target equals θ0 with zero velocity: no load.
        assert_eq!(env.load_torques(1.0, &m, &s).0, Vector3::zeros());
        // Later the target has moved by +A/2 (quarter period): the load pulls θ up (τext < 0).
        let (load, _) = env.load_torques(2.0, &m, &s);
        assert!(load.iter().all(|t| *t < 0.0), "{load}");
        env.set_mode(Mode::Hold, 2.0, &m);
        assert_eq!(env.load_torques(2.5, &m, &s).0, Vector3::zeros());
    }
}
