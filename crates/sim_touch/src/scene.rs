//! A `Scene`: the world of one scenario with its two humans, advanced one control period at
//! a time. The lock-step trial runner and the daemon's simulated backend both drive one, so
//! the world a policy meets in real time is the world of the experiments.

use dynamics::{Vector3, math};

use crate::{
    geometry::{FORK_RADIUS_M, SPOON_THICKNESS_M, WorldGeometry},
    observe::{Seen, SightBuffer},
    operator::{Operator, OperatorPhase},
    partner::{Hold, Partner, PartnerPhase},
    rng::Rng,
    scenario::Scenario,
    world::{MasterHand, PeriodReport, World},
};

/// Why a scene could not be built.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("the start pose of scenario '{0}' is out of reach")]
pub struct Unreachable(pub String);

/// The world, the partner, and the operator (present only while teleoperating).
#[derive(Debug, Clone)]
pub struct Scene {
    /// The physical world.
    pub world: World,
    partner: Partner,
    operator: Operator,
    operator_on: bool,
    sight: SightBuffer,
    hand: MasterHand,
    on_fork: Vector3<f64>,
    theta0: Vector3<f64>,
}

/// The initial layout of a scene: the devices' pose, the food and the fork.
struct Layout {
    theta0: Vector3<f64>,
    food: Vector3<f64>,
    fork: Vector3<f64>,
}

fn layout(s: &Scenario, geo: &WorldGeometry, rng: &mut Rng) -> Option<Layout> {
    let w = &s.world;
    let a = geo.arc_angle(&geo.plate_a.center);
    let e_r = Vector3::new(-math::sin(a), 0.0, math::cos(a));
    let e_l = Vector3::new(-math::cos(a), 0.0, -math::sin(a));
    let r = s.food_params().radius_m;
    let jitter = e_r * rng.uniform(-w.food_jitter_m, w.food_jitter_m)
        + e_l * rng.uniform(-w.food_jitter_m, w.food_jitter_m);
    let food =
        geo.plate_a.center + e_r * (w.food_edge_offset_m + r) + jitter + Vector3::new(0.0, r, 0.0);
    // Both devices start with the spoon above plate A on the robot's side, level.
    let start = geo.plate_a.center - e_r * 0.035
        + Vector3::new(0.0, SPOON_THICKNESS_M + 0.05 - w.plate_raise_m, 0.0);
    let theta0 = geo.nominal.inverse(&start)?;
    let fork = food + e_r * (r + FORK_RADIUS_M + 0.01) + Vector3::new(0.0, 0.05, 0.0);
    Some(Layout { theta0, food, fork })
}

impl Scene {
    /// The scene of `scenario` for `seed`; the operator holds the master when
    /// `operator_on`.
    pub fn new(scenario: &Scenario, seed: u64, operator_on: bool) -> Result<Self, Unreachable> {
        let geo = WorldGeometry::new(&scenario.world);
        let food = scenario.food_params();
        let mut rng_world = Rng::new(seed, 1);
        let mut rng_partner = Rng::new(seed, 2);
        let mut rng_operator = Rng::new(seed, 3);
        let lay = layout(scenario, &geo, &mut rng_world)
            .ok_or_else(|| Unreachable(scenario.name.clone()))?;
        let world = World::new(
            geo,
            food.clone(),
            scenario.plant,
            lay.theta0,
            lay.theta0,
            lay.food,
            lay.fork,
            scenario.partner.mass_kg,
        );
        let partner = Partner::new(
            scenario.partner,
            geo,
            food.radius_m,
            Hold::for_food(food.rolls),
            lay.fork,
            &mut rng_partner,
        );
        let operator =
            Operator::new(scenario.operator, geo, food.radius_m, lay.theta0, &mut rng_operator);
        let hand = MasterHand {
            target: lay.theta0,
            k: Vector3::from(scenario.operator.stiffness_n_m_rad),
            b: Vector3::from(scenario.operator.damping_n_m_s_rad),
            ..MasterHand::default()
        };
        Ok(Self {
            world,
            partner,
            operator,
            operator_on,
            sight: SightBuffer::new(0.5, crate::trial::PERIOD_S),
            hand,
            on_fork: Vector3::zeros(),
            theta0: lay.theta0,
        })
    }

    /// Tells the operator whether the master feeds the slave's forces back (see
    /// `Operator::set_feels_force`).
    pub fn set_operator_feels_force(&mut self, feels_force: bool) {
        self.operator.set_feels_force(feels_force);
    }

    /// The devices' start pose [rad].
    pub fn theta0(&self) -> Vector3<f64> {
        self.theta0
    }

    /// Lets the operator take (`true`) or let go of (`false`) the master handle.
    pub fn set_operator(&mut self, on: bool) {
        self.operator_on = on;
        if !on {
            self.world.master_hand = None;
        }
    }

    /// The humans' current phases (the operator's only while it holds the master).
    pub fn phases(&self) -> (Option<OperatorPhase>, PartnerPhase) {
        (self.operator_on.then(|| self.operator.phase()), self.partner.phase())
    }

    /// The partner's transport duration in this scene [s].
    pub fn partner_transport_s(&self) -> f64 {
        self.partner.transport_s()
    }

    /// The humans perceive the scene as it is now and set their hands for the next period.
    pub fn humans_act(&mut self, period_s: f64) {
        let w = &mut self.world;
        let t_s = w.t_s;
        let (spoon, _) = w.spoon();
        self.sight.push(Seen { t_s, spoon, food: w.food.p, fork: w.fork.p });
        w.fork_hand = self.partner.update(t_s, period_s, &self.sight, w.fork.p, self.on_fork);
        if self.operator_on {
            self.hand = self.operator.update(
                t_s,
                period_s,
                &self.sight,
                &self.hand,
                &w.master.theta,
                &w.master.dtheta,
            );
            w.master_hand = Some(self.hand);
        }
    }

    /// Physics for one period under the motor torque references.
    pub fn step(
        &mut self,
        tau_m: &Vector3<f64>,
        tau_s: &Vector3<f64>,
        period_s: f64,
    ) -> PeriodReport {
        let report = self.world.step(tau_m, tau_s, period_s);
        self.on_fork = report.contacts.on_fork;
        report
    }
}
