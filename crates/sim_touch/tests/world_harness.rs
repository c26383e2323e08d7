//! A world-level test rig: the real world and controller, with the fork moved by a scripted
//! hand target (a test fixture standing in for the partner's plan).
#![allow(dead_code)]

use bilateral::{
    BilateralController, Command, ControllerConfig, Method, Mode, SafetyLimits, StepInput,
};
use dynamics::{PlantOptions, Vector3};
use sim_touch::{
    FoodParams, World,
    geometry::{FORK_RADIUS_M, WorldGeometry, horizontal_norm},
    scenario::WorldSpec,
    world::{ForkHand, PeriodReport},
};

pub const PERIOD_S: f64 = 1e-3;

pub struct Rig {
    pub world: World,
    pub ctl: BilateralController,
    pub hold_cmd: Option<bilateral::ValidCommand>,
    pub fork0: Vector3<f64>,
    pub axis_radius_m: f64,
}

/// The spoon level over the middle of the table (θ1 = 0), `food` resting in the bowl, the
/// fork resting on the food, the slave under `mode` holding this pose.
pub fn rig(food: &str, mode: Mode) -> Rig {
    let geo = WorldGeometry::new(&WorldSpec::default());
    let params = FoodParams::named(food).expect("catalogue food");
    let plate_y = geo.plate_a.center.y;
    let spoon = Vector3::new(0.0, plate_y + 0.035, 0.215 - geo.nominal.l1_m);
    let theta = geo.nominal.inverse(&spoon).expect("reachable");
    let mut world =
        World::new(geo, params.clone(), PlantOptions::default(), theta, theta, spoon, spoon, 0.12);
    let (c, up) = world.spoon();
    world.food.p = c + up * params.radius_m;
    world.fork.p = world.food.p + up * (params.radius_m + FORK_RADIUS_M);
    let fork0 = world.fork.p;
    world.fork_hand =
        ForkHand { target: fork0, k_n_m: 400.0, b_n_s_m: 12.0, ..ForkHand::default() };
    let (tm, ts) = world.measure();
    let mut ctl = BilateralController::new(ControllerConfig::default(), mode, tm, ts).unwrap();
    ctl.warm_start_gravity();
    let hold_cmd = match mode {
        Mode::Autonomous(method) => {
            let mut cmd = Command::new(ts, Vector3::zeros(), Vector3::zeros());
            cmd.dims = method.dims();
            Some(cmd.validate(&SafetyLimits::default()).unwrap())
        }
        _ => None,
    };
    let d = fork0 - Vector3::new(0.0, 0.0, -geo.nominal.l1_m);
    Rig { world, ctl, hold_cmd, fork0, axis_radius_m: horizontal_norm(&d) }
}

impl Rig {
    /// One period with the fork hand aimed at `target`.
    pub fn step(&mut self, target: Vector3<f64>) -> PeriodReport {
        let prev = self.world.fork_hand.target;
        self.world.fork_hand.target = target;
        self.world.fork_hand.target_v = (target - prev) / PERIOD_S;
        let (theta_m, theta_s) = self.world.measure();
        let out = self.ctl.step(StepInput { theta_m, theta_s, command: self.hold_cmd.as_ref() });
        self.world.step(&out.tau_ref_m, &out.tau_ref_s, PERIOD_S)
    }

    /// The fork's start point rotated by `angle` about the θ1 axis and lowered by
    /// `press_m` (pressing on the food).
    pub fn fork_at(&self, angle: f64, press_m: f64) -> Vector3<f64> {
        let o = Vector3::new(0.0, 0.0, -self.world.geo.nominal.l1_m);
        let r = self.axis_radius_m;
        o + Vector3::new(
            -r * dynamics::math::sin(angle),
            self.fork0.y - press_m,
            r * dynamics::math::cos(angle),
        )
    }
}

impl Rig {
    /// Like `fork_at`, but pressing `press_m` into the food where it is now (the partner
    /// keeps its fork on the food, as the partner model does by feel).
    pub fn fork_on_food(&self, angle: f64, press_m: f64) -> Vector3<f64> {
        let mut p = self.fork_at(angle, 0.0);
        p.y = self.world.food.p.y + self.world.food_params.radius_m + FORK_RADIUS_M - press_m;
        p
    }
}

/// The mode that yields to external force (the 4ch slave law with zero force command).
pub fn yielding() -> Mode {
    Mode::Autonomous(Method::Sm4ch)
}
