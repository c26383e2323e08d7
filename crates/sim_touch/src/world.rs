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
}

/// Per-period spoon kinematics: the bowl frame linearised about the period's start.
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
        Self {
            geo,
            master_plant: Plant::new(dynamics::DeviceParams::MASTER, plant, JointLimits::TOUCH),
            slave_plant: Plant::new(dynamics::DeviceParams::SLAVE, plant, JointLimits::TOUCH),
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
        }
    }

    /// The encoder readings (θm, θs).
    pub fn measure(&self) -> (Vector3<f64>, Vector3<f64>) {
        (self.master_plant.measure(&self.master), self.slave_plant.measure(&self.slave))
    }

    /// The spoon bowl centre (inner bottom) and its up axis, now.
    pub fn spoon(&self) -> (Vector3<f64>, Vector3<f64>) {
        let frame = self.geo.slave.arm_frame(&self.slave.theta);
        let (c, _) = frame.point(&self.geo.slave.tool);
        let (along, normal, _) = frame.axes();
        (c, self.geo.bowl_axes(&along, &normal).0)
    }

    fn spoon_frame(&self) -> SpoonFrame {
        let frame = self.geo.slave.arm_frame(&self.slave.theta);
        let (c0, jc) = frame.point(&self.geo.slave.tool);
        let (along, normal, lateral) = frame.axes();
        let (up, out) = self.geo.bowl_axes(&along, &normal);
        SpoonFrame {
            theta0: self.slave.theta,
            c0,
            jc,
            up,
            out,
            lateral,
            w1: -Vector3::y(),
            w3: along.cross(&normal),
            spoon_mass_kg: self.spoon_effective_mass_kg(),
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
        PeriodReport { master: out_m, slave: out_s, contacts, slave_load_n_m: load }
    }

    /// All contact forces of one sub-step: (slave load torque, force on food, on fork).
    fn contact_forces(
        &self,
        f: &SpoonFrame,
        h: f64,
        contacts: &mut Contacts,
    ) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let s = &self.slave;
        let c = f.c0 + f.jc * (s.theta - f.theta0);
        let vc = f.jc * s.dtheta;
        let omega = s.dtheta[0] * f.w1 + s.dtheta[2] * f.w3;
        let spoon_v = |q: &Vector3<f64>| vc + omega.cross(&(q - c));
        let fp = &self.food_params;
        let r = fp.radius_m;
        let m = fp.mass_kg;
        let mu_s = fp.surface_friction();
        let mut load = SpoonLoad::default();
        let mut on_food = Vector3::zeros();
        let mut on_fork = Vector3::zeros();
        let mut food_total: f64 = 0.0;

        // Food in the spoon bowl.
        if let Some((n, depth, q)) = bowl_contact(&self.geo.bowl, f, &c, &self.food.p, r) {
            let rel = self.food.v - spoon_v(&q);
            let fnorm = self.food_law.force(depth, -rel.dot(&n));
            let vt = rel - rel.dot(&n) * n;
            let force = fnorm * n + friction(mu_s, fnorm, &vt, m * vt.norm() / h);
            on_food += force;
            load.add(&(q - c), -force);
            contacts.food_spoon_n = contacts.food_spoon_n.max(fnorm);
            food_total += fnorm;
        }
        // Food on the fork (sphere–sphere).
        let d = self.food.p - self.fork.p;
        let dist = d.norm();
        if dist < r + FORK_RADIUS_M && dist > 1e-9 {
            let n = d / dist;
            let rel = self.food.v - self.fork.v;
            let fnorm = self.food_law.force(r + FORK_RADIUS_M - dist, -rel.dot(&n));
            let vt = rel - rel.dot(&n) * n;
            let mu = reduced(m, self.fork_mass_kg);
            let cap = mu * vt.norm() / h;
            let force =
                fnorm * n + friction_with_hold(fp.fork_friction, fnorm, fp.pierce_hold_n, &vt, cap);
            on_food += force;
            on_fork -= force;
            contacts.food_fork_n = contacts.food_fork_n.max(fnorm);
            food_total += fnorm;
        }
        // Food on the plates and the table.
        for (plate, slot) in [
            (&self.geo.plate_a, &mut contacts.food_plate_a_n),
            (&self.geo.plate_b, &mut contacts.food_plate_b_n),
        ] {
            if let Some((n, depth)) = plate_contact(plate, &self.food.p, r) {
                let fnorm = self.food_law.force(depth, -self.food.v.dot(&n));
                let vt = self.food.v - self.food.v.dot(&n) * n;
                on_food += fnorm * n + friction(mu_s, fnorm, &vt, m * vt.norm() / h);
                *slot = slot.max(fnorm);
                food_total += fnorm;
            }
        }
        let depth = r - (self.food.p.y - self.geo.table_y_m);
        if depth > 0.0 {
            let n = Vector3::y();
            let fnorm = self.food_law.force(depth, -self.food.v.y);
            let vt = Vector3::new(self.food.v.x, 0.0, self.food.v.z);
            on_food += fnorm * n + friction(mu_s, fnorm, &vt, m * vt.norm() / h);
            contacts.food_table_n = contacts.food_table_n.max(fnorm);
            food_total += fnorm;
        }
        contacts.food_total_n = contacts.food_total_n.max(food_total);

        // The fork on the spoon, the plates and the table (hard contacts).
        let hard = NormalLaw { k: HARD_K_N_M, c: HARD_C_N_S_M };
        let fm = self.fork_mass_kg;
        if let Some((n, depth, q)) =
            bowl_contact(&self.geo.bowl, f, &c, &self.fork.p, FORK_RADIUS_M)
        {
            let rel = self.fork.v - spoon_v(&q);
            let fnorm = hard.force(depth, -rel.dot(&n));
            let vt = rel - rel.dot(&n) * n;
            let force = fnorm * n + friction(HARD_MU, fnorm, &vt, fm * vt.norm() / h);
            on_fork += force;
            load.add(&(q - c), -force);
            contacts.fork_spoon_n = contacts.fork_spoon_n.max(fnorm);
        }
        let fork_fixed = self.fixed_contacts(&self.fork.p, &self.fork.v, FORK_RADIUS_M, fm, h);
        on_fork += fork_fixed.0;
        contacts.fork_plate_n = contacts.fork_plate_n.max(fork_fixed.1);

        // The spoon's underside (centre and four lip points) on the plates and the table.
        let lip = self.geo.bowl_lip_m;
        let (_, lip_h) = self.geo.bowl.last();
        let under = -SPOON_THICKNESS_M * f.up;
        let points = [
            under,
            lip * f.out + lip_h * f.up + under,
            -lip * f.out + lip_h * f.up + under,
            lip * f.lateral + lip_h * f.up + under,
            -lip * f.lateral + lip_h * f.up + under,
        ];
        let spoon_mass = f.spoon_mass_kg;
        let near_plates = c.y - self.geo.highest_surface_y() < 0.03;
        for rel in points.into_iter().filter(|_| near_plates) {
            let q = c + rel;
            let (force, fnorm) = self.fixed_contacts(&q, &spoon_v(&q), 0.0, spoon_mass, h);
            if fnorm > 0.0 {
                load.add(&rel, force);
                contacts.spoon_plate_n = contacts.spoon_plate_n.max(fnorm);
            }
        }

        // Spoon load → joint load torque: τext = −(J_cᵀ F + [ŵ1·M, 0, ŵ3·M]).
        let tau = -(f.jc.transpose() * load.force
            + Vector3::new(f.w1.dot(&load.moment), 0.0, f.w3.dot(&load.moment)));
        (tau, on_food, on_fork)
    }

    /// A rigid point/sphere against the plates and table: (force, largest normal force).
    fn fixed_contacts(
        &self,
        p: &Vector3<f64>,
        v: &Vector3<f64>,
        radius_m: f64,
        mass_kg: f64,
        h: f64,
    ) -> (Vector3<f64>, f64) {
        let hard = NormalLaw { k: HARD_K_N_M, c: HARD_C_N_S_M };
        let mut total = Vector3::zeros();
        let mut largest: f64 = 0.0;
        let mut add = |n: Vector3<f64>, depth: f64| {
            let fnorm = hard.force(depth, -v.dot(&n));
            let vt = v - v.dot(&n) * n;
            total += fnorm * n + friction(HARD_MU, fnorm, &vt, mass_kg * vt.norm() / h);
            largest = largest.max(fnorm);
        };
        for plate in [&self.geo.plate_a, &self.geo.plate_b] {
            if let Some((n, depth)) = plate_contact(plate, p, radius_m) {
                add(n, depth);
            }
        }
        let depth = radius_m - (p.y - self.geo.table_y_m);
        if depth > 0.0 {
            add(Vector3::y(), depth);
        }
        (total, largest)
    }

    /// The slave's inertia seen at the spoon (for friction caps) [kg].
    fn spoon_effective_mass_kg(&self) -> f64 {
        let j = self.slave_plant.truth().inertia_kg_m2[0];
        let r = self.geo.slave.with_tool(ToolOffset::default()).fk_device(&self.slave.theta);
        j / (r.x * r.x + (r.z + self.geo.slave.l1_m).powi(2)).max(1e-3)
    }
}

fn reduced(a: f64, b: f64) -> f64 {
    a * b / (a + b)
}

/// Sphere (centre `p`, radius `r`) against the spoon bowl: (normal on the body, depth,
/// contact point).
fn bowl_contact(
    bowl: &Profile,
    f: &SpoonFrame,
    c: &Vector3<f64>,
    p: &Vector3<f64>,
    r: f64,
) -> Option<(Vector3<f64>, f64, Vector3<f64>)> {
    let d = p - c;
    let h = d.dot(&f.up);
    if h > bowl.last().1 + r + 1e-3 || h < -0.01 {
        return None;
    }
    let radial = d - h * f.up;
    let rho = radial.norm();
    if rho > 0.06 {
        return None;
    }
    let e_rho = if rho > 1e-12 { radial / rho } else { f.out };
    let hit = bowl.contact(rho, h, r)?;
    let n = hit.n_rho * e_rho + hit.n_h * f.up;
    let q = c + hit.at.0 * e_rho + hit.at.1 * f.up;
    Some((n, hit.depth_m, q))
}

/// Sphere against a plate: (normal, depth).
fn plate_contact(plate: &Plate, p: &Vector3<f64>, r: f64) -> Option<(Vector3<f64>, f64)> {
    // Cheap rejection first: well above the rim, or beyond the plate's edge.
    let d = p - plate.center;
    if d.y > plate.rim_m + r + 1e-3 {
        return None;
    }
    let reach = plate.radius_m + 0.02 + r;
    if d.x * d.x + d.z * d.z > reach * reach {
        return None;
    }
    let (rho, h, e_rho) = plate.local(p);
    let hit = plate.profile.contact(rho, h, r)?;
    Some((hit.n_rho * e_rho + hit.n_h * Vector3::y(), hit.depth_m))
}
