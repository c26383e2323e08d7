//! The physical world of one trial: both devices, the spoon on the slave, the fork in the
//! partner's hand, the food, the plates and the table, integrated together in sub-steps
//! under zero-order-hold motor torques. Humans act on it only through forces: the partner's
//! hand impedance on the fork, the operator's hand impedance on the master handle.

use dynamics::{JointLimits, Plant, PlantOptions, PlantState, PlantStep, ToolOffset, Vector3};

use crate::{
    contact::{NormalLaw, Profile, friction, friction_with_hold},
    food::FoodParams,
    geometry::{FORK_RADIUS_M, Plate, SPOON_THICKNESS_M, WorldGeometry},
};

mod contacts;

/// Gravity [m/s²].
pub const G_M_S2: f64 = 9.81;
/// Plate / table / spoon surfaces are much stiffer than food: contact stiffness [N/m].
const HARD_K_N_M: f64 = 3000.0;
/// Damping of hard contacts (spoon or fork on plate/table) [N s/m].
const HARD_C_N_S_M: f64 = 15.0;
/// Friction of the spoon or fork sliding on a plate or the table [-].
const HARD_MU: f64 = 0.3;
/// Force above which a fragile food must stay for this long to crush [s].
const CRUSH_DWELL_S: f64 = 0.005;

/// A point body.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Body {
    /// Position [m].
    pub p: Vector3<f64>,
    /// Velocity [m/s].
    pub v: Vector3<f64>,
}

/// The partner's hand on the fork: a Cartesian impedance towards a moving target.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ForkHand {
    /// Target position [m].
    pub target: Vector3<f64>,
    /// Target velocity [m/s].
    pub target_v: Vector3<f64>,
    /// Stiffness [N/m].
    pub k_n_m: f64,
    /// Damping [N s/m].
    pub b_n_s_m: f64,
}

/// The operator's hand on the master handle: a joint-space impedance.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MasterHand {
    /// Target angles [rad].
    pub target: Vector3<f64>,
    /// Target velocities [rad/s].
    pub target_v: Vector3<f64>,
    /// Stiffness per joint [N m/rad].
    pub k: Vector3<f64>,
    /// Damping per joint [N m s/rad].
    pub b: Vector3<f64>,
}

impl MasterHand {
    /// Torque the hand applies to the master [N m].
    pub fn torque(&self, st: &PlantState) -> Vector3<f64> {
        self.k.component_mul(&(self.target - st.theta))
            + self.b.component_mul(&(self.target_v - st.dtheta))
    }
}

/// Contact forces of one control period (largest over its sub-steps) [N].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Contacts {
    /// Food on the spoon bowl.
    pub food_spoon_n: f64,
    /// Food on the fork.
    pub food_fork_n: f64,
    /// Food on plate A.
    pub food_plate_a_n: f64,
    /// Food on plate B.
    pub food_plate_b_n: f64,
    /// Food on the table.
    pub food_table_n: f64,
    /// Spoon on a plate or the table.
    pub spoon_plate_n: f64,
    /// Fork on the spoon.
    pub fork_spoon_n: f64,
    /// Fork on a plate or the table.
    pub fork_plate_n: f64,
    /// Sum of all normal forces on the food (what crushes it).
    pub food_total_n: f64,
    /// Force the fork's contacts exert on the fork at the end of the period (what the
    /// partner feels) [N, vector].
    pub on_fork: Vector3<f64>,
}

/// What the world reports after one period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodReport {
    /// Master amplifier output.
    pub master: PlantStep,
    /// Slave amplifier output.
    pub slave: PlantStep,
    /// Contact forces.
    pub contacts: Contacts,
    /// True load torque on the slave from its contacts, averaged over the period [N m]
    /// (what an ideal RFOB would estimate).
    pub slave_load_n_m: Vector3<f64>,
}

/// The whole physical world.
#[derive(Debug, Clone)]
pub struct World {
    /// Fixed geometry.
    pub geo: WorldGeometry,
    /// The food's parameters.
    pub food_params: FoodParams,
    /// Master plant.
    pub master_plant: Plant,
    /// Slave plant.
    pub slave_plant: Plant,
    /// Master state.
    pub master: PlantState,
    /// Slave state.
    pub slave: PlantState,
    /// Food body.
    pub food: Body,
    /// Fork tip body (hand + fork).
    pub fork: Body,
    /// Effective mass of hand + fork [kg].
    pub fork_mass_kg: f64,
    /// The partner's hand.
    pub fork_hand: ForkHand,
    /// The operator's hand (`None`: nobody holds the master).
    pub master_hand: Option<MasterHand>,
    /// Simulated time [s].
    pub t_s: f64,
    /// The food was crushed (and when) [s].
    pub crushed_at_s: Option<f64>,
    crush_dwell_s: f64,
    food_law: NormalLaw,
    /// The spoon's frame at the slave's angles after the last period (`theta0` = those
    /// angles). The humans, the judge and a recording ask for the spoon at these angles, and
    /// the next period starts from them, so it is computed once per period (sines and cosines,
    /// forward kinematics, a Jacobian) instead of three or four times (BENCHMARKS.md,
    /// Simulated trial). Used only while `slave.theta` has exactly these bits; the geometry
    /// and plants are fixed from [`World::new`] on.
    spoon_now: SpoonFrame,
}

/// Per-period spoon kinematics: the bowl frame linearised about the period's start.
#[derive(Debug, Clone, Copy)]
struct SpoonFrame {
    theta0: Vector3<f64>,
    c0: Vector3<f64>,
    jc: nalgebra::Matrix3<f64>,
    up: Vector3<f64>,
    out: Vector3<f64>,
    lateral: Vector3<f64>,
    w1: Vector3<f64>,
    w3: Vector3<f64>,
    spoon_mass_kg: f64,
}

/// Forces and moments on the spoon accumulated over one sub-step.
#[derive(Default)]
struct SpoonLoad {
    force: Vector3<f64>,
    moment: Vector3<f64>,
}

impl SpoonLoad {
    fn add(&mut self, at_rel: &Vector3<f64>, force: Vector3<f64>) {
        self.force += force;
        self.moment += at_rel.cross(&force);
    }
}

impl World {
    /// A world at rest: devices at `theta_m0`/`theta_s0`, food at `food_p`, fork at `fork_p`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        geo: WorldGeometry,
        food_params: FoodParams,
        plant: PlantOptions,
        theta_m0: Vector3<f64>,
        theta_s0: Vector3<f64>,
        food_p: Vector3<f64>,
        fork_p: Vector3<f64>,
        fork_mass_kg: f64,
    ) -> Self {
        let food_law = NormalLaw { k: food_params.stiffness_n_m, c: food_params.damping_n_s_m() };
        let slave_plant = Plant::new(dynamics::DeviceParams::SLAVE, plant, JointLimits::TOUCH);
        let spoon_now = spoon_frame_at(&geo, &slave_plant, &theta_s0);
        Self {
            geo,
            master_plant: Plant::new(dynamics::DeviceParams::MASTER, plant, JointLimits::TOUCH),
            slave_plant,
            master: PlantState::at_rest(theta_m0),
            slave: PlantState::at_rest(theta_s0),
            food: Body { p: food_p, v: Vector3::zeros() },
            fork: Body { p: fork_p, v: Vector3::zeros() },
            fork_mass_kg,
            fork_hand: ForkHand {
                target: fork_p,
                k_n_m: 400.0,
                b_n_s_m: 12.0,
                ..ForkHand::default()
            },
            master_hand: None,
            t_s: 0.0,
            crushed_at_s: None,
            crush_dwell_s: 0.0,
            food_law,
            food_params,
            spoon_now,
        }
    }

    /// The encoder readings (θm, θs).
    pub fn measure(&self) -> (Vector3<f64>, Vector3<f64>) {
        (self.master_plant.measure(&self.master), self.slave_plant.measure(&self.slave))
    }

    /// The spoon bowl centre (inner bottom) and its up axis, now.
    pub fn spoon(&self) -> (Vector3<f64>, Vector3<f64>) {
        if self.spoon_now_is_current() {
            return (self.spoon_now.c0, self.spoon_now.up);
        }
        let f = spoon_frame_at(&self.geo, &self.slave_plant, &self.slave.theta);
        (f.c0, f.up)
    }

    /// Whether `spoon_now` is the frame at the slave's current angles, bit for bit.
    fn spoon_now_is_current(&self) -> bool {
        let (a, b) = (&self.spoon_now.theta0, &self.slave.theta);
        (0..3).all(|i| a[i].to_bits() == b[i].to_bits())
    }

    fn spoon_frame(&self) -> SpoonFrame {
        if self.spoon_now_is_current() {
            self.spoon_now
        } else {
            spoon_frame_at(&self.geo, &self.slave_plant, &self.slave.theta)
        }
    }

    /// Advances one control period `period_s` under motor torque references.
    pub fn step(
        &mut self,
        tau_ref_m: &Vector3<f64>,
        tau_ref_s: &Vector3<f64>,
        period_s: f64,
    ) -> PeriodReport {
        let out_m = self.master_plant.motor_torque(tau_ref_m);
        let out_s = self.slave_plant.motor_torque(tau_ref_s);
        let n = self.slave_plant.options().substeps.max(1);
        let h = period_s / f64::from(n);
        let frame = self.spoon_frame();
        let per_m = self.master_plant.begin_period(&self.master);
        let per_s = self.slave_plant.begin_period(&self.slave);
        let mut contacts = Contacts::default();
        let mut load = Vector3::zeros();
        for _ in 0..n {
            let (tau_ext_s, on_food, on_fork) = self.contact_forces(&frame, h, &mut contacts);
            load += tau_ext_s / f64::from(n);
            let tau_ext_m = match &self.master_hand {
                Some(hand) => -hand.torque(&self.master),
                None => Vector3::zeros(),
            };
            self.master_plant.substep(&per_m, &mut self.master, &out_m.tau_motor, &tau_ext_m, h);
            self.slave_plant.substep(&per_s, &mut self.slave, &out_s.tau_motor, &tau_ext_s, h);
            // Food: gravity + contacts. Fork: hand impedance + contacts (the hand carries
            // the fork's weight).
            let m = self.food_params.mass_kg;
            let a_food = on_food / m - Vector3::new(0.0, G_M_S2, 0.0);
            self.food.v += h * a_food;
            self.food.p += h * self.food.v;
            let hand = &self.fork_hand;
            let f_hand = hand.k_n_m * (hand.target - self.fork.p)
                + hand.b_n_s_m * (hand.target_v - self.fork.v);
            self.fork.v += h * (f_hand + on_fork) / self.fork_mass_kg;
            self.fork.p += h * self.fork.v;
            contacts.on_fork = on_fork;
            if contacts.food_total_n > self.food_params.crush_force_n {
                self.crush_dwell_s += h;
                if self.crush_dwell_s >= CRUSH_DWELL_S && self.crushed_at_s.is_none() {
                    self.crushed_at_s = Some(self.t_s);
                }
            } else {
                self.crush_dwell_s = 0.0;
            }
        }
        self.t_s += period_s;
        self.spoon_now = spoon_frame_at(&self.geo, &self.slave_plant, &self.slave.theta);
        PeriodReport { master: out_m, slave: out_s, contacts, slave_load_n_m: load }
    }
}

/// The spoon's frame at slave angles `theta`, linearised there.
fn spoon_frame_at(geo: &WorldGeometry, slave_plant: &Plant, theta: &Vector3<f64>) -> SpoonFrame {
    let frame = geo.slave.arm_frame(theta);
    let (c0, jc) = frame.point(&geo.slave.tool);
    let (along, normal, lateral) = frame.axes();
    let (up, out) = geo.bowl_axes(&along, &normal);
    SpoonFrame {
        theta0: *theta,
        c0,
        jc,
        up,
        out,
        lateral,
        w1: -Vector3::y(),
        w3: along.cross(&normal),
        spoon_mass_kg: spoon_effective_mass_kg(geo, slave_plant, theta),
    }
}

/// The slave's inertia seen at the spoon (for friction caps) [kg].
fn spoon_effective_mass_kg(geo: &WorldGeometry, slave_plant: &Plant, theta: &Vector3<f64>) -> f64 {
    let j = slave_plant.truth().inertia_kg_m2[0];
    let r = geo.slave.with_tool(ToolOffset::default()).fk_device(theta);
    j / (r.x * r.x + (r.z + geo.slave.l1_m).powi(2)).max(1e-3)
}
