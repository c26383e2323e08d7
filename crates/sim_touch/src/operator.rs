//! The human operator on the master handle (demonstrations): a joint-space hand impedance
//! whose target comes from a task plan in the spoon's space (through the operator's mental
//! model of the arm: inverse kinematics of the nominal slave). The operator sees the spoon,
//! the food and the partner's fork with a visual delay, and feels the handle through the
//! effort of its own hand with a haptic delay:
//! - phases switch on felt contact (descending until the plate pushes back);
//! - in transport it follows the partner by sight (delayed, extrapolated as a smooth
//!   motion) and by feel (it yields along the lateral torque it feels: an admittance);
//! - it corrects height errors it sees (slow integral action, as posture control).
//!
//! Under 4ch the handle transmits the slave's reaction; under position-symmetric control
//! only the position coupling — the same operator then produces different data.

use dynamics::{Geometry, Matrix3, Vector3, math};

mod by_sight;

use crate::{
    geometry::{SPOON_THICKNESS_M, WorldGeometry, horizontal_norm},
    observe::{SightBuffer, min_jerk},
    partner::plate_b_angle,
    rng::Rng,
    scenario::OperatorSpec,
    world::MasterHand,
};

/// Height of the transport above the plate surface [m].
const LIFT_M: f64 = 0.03;
/// Descent speed when looking for contact [m/s].
const DESCENT_M_S: f64 = 0.04;
/// Felt downward effort that means "touching" [N].
const CONTACT_N: f64 = 0.12;
/// Leak of the felt-force yield offset [1/s].
const YIELD_LEAK_1_S: f64 = 1.5;
/// Gain of the visual position correction [1/s].
const VISUAL_GAIN_1_S: f64 = 4.0;
/// Felt lateral effort (joint 1, towards plate B) that means "the partner leads" [N m].
const LEAD_FELT_N_M: f64 = 0.006;
/// How long the lead must be felt before the operator lifts [s].
const LEAD_FELT_S: f64 = 0.03;
/// With the spoon cradled and nothing felt, how long the operator waits before it lifts
/// anyway [s].
const PATIENCE_S: f64 = 0.8;
/// How far the operator raises the spoon off plate A once it sees the food on it [m].
const CRADLE_M: f64 = 0.006;
/// Duration of that raise [s].
const CRADLE_S: f64 = 0.2;
/// Rise of the load the hand holds up that means "the partner presses" [N].
const PRESS_FELT_N: f64 = 0.2;

/// Phase of the operator's plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OperatorPhase {
    /// Moving above the scoop point.
    ToScoop,
    /// Lowering the spoon onto plate A until contact is felt.
    Descend,
    /// Holding the spoon on the plate while the partner pushes the food on.
    Scoop,
    /// Lifting the food.
    Lift,
    /// Following the partner to plate B.
    Transport,
    /// Lowering onto plate B until contact is felt.
    Lower,
    /// Holding while the partner takes the food off.
    Unload,
    /// Lifting the empty spoon away.
    Retreat,
}

impl OperatorPhase {
    /// Name used in events.
    pub fn name(self) -> &'static str {
        match self {
            Self::ToScoop => "to_scoop",
            Self::Descend => "descend",
            Self::Scoop => "scoop",
            Self::Lift => "lift",
            Self::Transport => "transport",
            Self::Lower => "lower",
            Self::Unload => "unload",
            Self::Retreat => "retreat",
        }
    }
}

/// The operator model.
#[derive(Debug, Clone)]
pub struct Operator {
    spec: OperatorSpec,
    geo: WorldGeometry,
    /// The food's size, as the operator sees it [m].
    food_radius_m: f64,
    model: Geometry,
    phase: OperatorPhase,
    phase_t0_s: f64,
    phase_p0: Vector3<f64>,
    /// Planned spoon position (the operator's intention) [m].
    plan: Vector3<f64>,
    /// Visual height correction (posture control) [m].
    height_fix_m: f64,
    /// Visual position correction without force feedback (`by_sight`) [m].
    sight_fix_m: Vector3<f64>,
    /// Recent plans, to compare with what is seen (which is as old as the visual delay).
    plan_history: Vec<Vector3<f64>>,
    /// Felt-force yield along the arc [rad].
    yield_rad: f64,
    felt_lateral: Vec<f64>,
    felt_down: Vec<f64>,
    reaction_s: f64,
    timer_s: f64,
    /// How long the partner's press or lead has been felt (Scoop) [s].
    lead_s: f64,
    /// When the spoon was raised into the cradle (Scoop) [s].
    cradle_t0_s: Option<f64>,
    /// The load held up just before the cradle was raised [N].
    load_ref_n: f64,
    /// Whether the master transmits the slave's forces (4ch). Without them (position-
    /// symmetric control) the operator knows it cannot feel the partner lead and lifts by
    /// sight, as a person on such a device learns to.
    feels_force: bool,
    last_target: Vector3<f64>,
}

impl Operator {
    /// An operator for one trial, holding the handle at the master's pose `theta_m0`.
    pub fn new(
        spec: OperatorSpec,
        geo: WorldGeometry,
        food_radius_m: f64,
        theta_m0: Vector3<f64>,
        rng: &mut Rng,
    ) -> Self {
        let model = geo.nominal;
        let p0 = model.fk(&theta_m0);
        let n = (spec.haptic_delay_s / 1e-3).round() as usize + 1;
        Self {
            reaction_s: rng.uniform(0.0, spec.timing_jitter_s),
            spec,
            geo,
            food_radius_m,
            model,
            phase: OperatorPhase::ToScoop,
            phase_t0_s: 0.0,
            phase_p0: p0,
            plan: p0,
            height_fix_m: 0.0,
            sight_fix_m: Vector3::zeros(),
            plan_history: vec![p0; (spec.visual_delay_s / 1e-3).round() as usize + 1],
            yield_rad: 0.0,
            felt_lateral: vec![0.0; n],
            felt_down: vec![0.0; n],
            timer_s: 0.0,
            lead_s: 0.0,
            cradle_t0_s: None,
            load_ref_n: 0.0,
            feels_force: true,
            last_target: theta_m0,
        }
    }

    /// Current phase.
    pub fn phase(&self) -> OperatorPhase {
        self.phase
    }

    /// Tells the operator whether the device feeds the slave's forces back (4ch: `true`,
    /// the default) or not (position-symmetric control).
    pub fn set_feels_force(&mut self, feels_force: bool) {
        self.feels_force = feels_force;
    }

    fn enter(&mut self, phase: OperatorPhase, t_s: f64) {
        self.phase = phase;
        self.phase_t0_s = t_s;
        self.phase_p0 = self.plan;
        self.timer_s = 0.0;
        self.lead_s = 0.0;
    }

    fn arc_point(&self, angle: f64, radius: f64, y: f64) -> Vector3<f64> {
        Vector3::new(-radius * math::sin(angle), y, radius * math::cos(angle) - self.model.l1_m)
    }

    /// One control period. `hand` is the hand as it acted last period, `theta_m`/`dtheta_m`
    /// the master handle's state (proprioception).
    pub fn update(
        &mut self,
        t_s: f64,
        period_s: f64,
        sight: &SightBuffer,
        hand: &MasterHand,
        theta_m: &Vector3<f64>,
        dtheta_m: &Vector3<f64>,
    ) -> MasterHand {
        // What the hand feels: its own effort, mapped to the spoon's space through the
        // operator's model of the arm (F = J⁻ᵀ τ), delayed by the haptic reaction time.
        let effort = hand.k.component_mul(&(hand.target - theta_m))
            + hand.b.component_mul(&(hand.target_v - dtheta_m));
        let j: Matrix3<f64> = self.model.jacobian(theta_m);
        let force = j.transpose().try_inverse().map_or(Vector3::zeros(), |jt| jt * effort);
        self.felt_lateral.rotate_right(1);
        self.felt_lateral[0] = effort[0];
        // Proprioception: how fast the hand (handle) moves, in the spoon's space.
        let hand_v = j * dtheta_m;
        self.felt_down.rotate_right(1);
        self.felt_down[0] = if hand_v.y > -0.01 { -force.y } else { 0.0 };
        let felt_lateral = *self.felt_lateral.last().unwrap_or(&0.0);
        let felt_down = *self.felt_down.last().unwrap_or(&0.0);

        let seen = sight.at(self.spec.visual_delay_s);
        let dt = t_s - self.phase_t0_s;
        let plate_a = self.geo.plate_a.center;
        let plate_b = self.geo.plate_b.center;
        let rest_a = plate_a.y + SPOON_THICKNESS_M;
        let rest_b = plate_b.y + SPOON_THICKNESS_M;
        let lip = self.geo.bowl_lip_m;
        let mut correct_height = true;
        match self.phase {
            OperatorPhase::Descend if !self.feels_force => {
                self.settle_by_sight(t_s, period_s, sight, &seen, rest_a);
            }
            OperatorPhase::Lower if !self.feels_force => {
                self.settle_by_sight(t_s, period_s, sight, &seen, rest_b);
            }
            OperatorPhase::ToScoop => {
                // Beside the food, on the robot's side, so the partner can push it on.
                let a = self.geo.arc_angle(&seen.food);
                let e_r = Vector3::new(-math::sin(a), 0.0, math::cos(a));
                let goal = seen.food - e_r * (lip + self.food_radius_m + 0.005);
                let goal = Vector3::new(goal.x, rest_a + 0.015, goal.z);
                self.plan = self.phase_p0 + (goal - self.phase_p0) * min_jerk(dt / 0.7);
                if dt > 0.72 + self.reaction_s {
                    self.enter(OperatorPhase::Descend, t_s);
                }
            }
            OperatorPhase::Descend | OperatorPhase::Lower => {
                // Quickly down to just above the plate it sees, then slowly until it touches.
                let floor = if self.phase == OperatorPhase::Descend { rest_a } else { rest_b };
                let speed =
                    if self.plan.y > floor + 0.012 { 2.0 * DESCENT_M_S } else { DESCENT_M_S };
                self.plan.y -= speed * period_s;
                self.plan.y = self.plan.y.max(floor - 0.012);
                // Pushing down, and the handle no longer goes down: the plate.
                let pushing = felt_down > CONTACT_N && dt > 0.15;
                self.timer_s = if pushing { self.timer_s + period_s } else { 0.0 };
                if self.timer_s > 0.04 {
                    // Felt the plate: stop pushing, keep a light touch.
                    self.plan.y = seen.spoon.y - 0.002;
                    self.height_fix_m = 0.0;
                    let next = if self.phase == OperatorPhase::Descend {
                        OperatorPhase::Scoop
                    } else {
                        OperatorPhase::Unload
                    };
                    self.enter(next, t_s);
                }
            }
            OperatorPhase::Scoop => {
                // Holds the spoon on the plate while the food is pushed on; when it sees the
                // food on the spoon and the fork on it, it raises the spoon a little off the
                // plate (a cradle: the food and the fork's press now rest on the arm, not on
                // the plate) and lifts when it feels the partner press or lead, or after
                // waiting `PATIENCE_S` with nothing felt. Without force feedback it lifts at
                // once by sight.
                correct_height = false;
                let on_spoon = horizontal_norm(&(seen.food - seen.spoon)) < 0.5 * lip;
                let pressed = seen.fork.y > seen.food.y;
                self.timer_s = if on_spoon && pressed { self.timer_s + period_s } else { 0.0 };
                let seen_on = self.cradle_t0_s.is_none() && self.timer_s > 0.1 + self.reaction_s;
                if seen_on && !self.feels_force {
                    self.yield_rad = 0.0;
                    self.enter(OperatorPhase::Lift, t_s);
                } else if seen_on {
                    self.cradle_t0_s = Some(t_s);
                    self.load_ref_n = -felt_down;
                }
                if let (OperatorPhase::Scoop, Some(t0)) = (self.phase, self.cradle_t0_s) {
                    let s = (t_s - t0) / CRADLE_S;
                    self.plan.y = self.phase_p0.y + 0.002 + CRADLE_M * min_jerk(s);
                    // The load it holds up, against what it held just before the raise (the
                    // spoon on the plate): the food's weight and the fork's press.
                    let pressed_felt = s >= 1.0 && -felt_down - self.load_ref_n > PRESS_FELT_N;
                    let led = felt_lateral > LEAD_FELT_N_M;
                    self.lead_s = if pressed_felt || led { self.lead_s + period_s } else { 0.0 };
                    if self.lead_s > LEAD_FELT_S || t_s - t0 > PATIENCE_S {
                        self.yield_rad = 0.0;
                        self.enter(OperatorPhase::Lift, t_s);
                    }
                }
            }
            OperatorPhase::Lift => {
                // Up, and along the arc as far as the felt lead says (the same yield as in
                // transport).
                self.yield_rad += (-self.spec.yield_rad_s_per_n_m * felt_lateral
                    - YIELD_LEAK_1_S * self.yield_rad)
                    * period_s;
                let d = self.phase_p0 - Vector3::new(0.0, 0.0, -self.model.l1_m);
                let radius = horizontal_norm(&d);
                let angle0 = self.geo.arc_angle(&self.phase_p0);
                let lift_s = if self.feels_force { 0.45 } else { by_sight::LIFT_S };
                let y =
                    self.phase_p0.y + (rest_a + LIFT_M - self.phase_p0.y) * min_jerk(dt / lift_s);
                self.plan = self.arc_point(angle0 + self.yield_rad, radius, y);
                if dt > lift_s {
                    self.yield_rad = 0.0;
                    self.enter(OperatorPhase::Transport, t_s);
                }
            }
            OperatorPhase::Transport => {
                // By sight: where the partner's fork is now (seen late, extrapolated as a
                // smooth motion). By feel: yield along the felt lateral torque.
                let fork_v = sight.velocity(self.spec.visual_delay_s, |s| s.fork);
                let fork_now = seen.fork + fork_v * self.spec.visual_delay_s;
                let fork_angle = self.geo.arc_angle(&fork_now);
                self.yield_rad += (-self.spec.yield_rad_s_per_n_m * felt_lateral
                    - YIELD_LEAK_1_S * self.yield_rad)
                    * period_s;
                let angle = fork_angle + self.yield_rad;
                let d = self.phase_p0 - Vector3::new(0.0, 0.0, -self.model.l1_m);
                let radius = horizontal_norm(&d);
                self.plan = self.arc_point(angle, radius, rest_a + LIFT_M);
                let near_b =
                    (self.geo.arc_angle(&seen.spoon) - plate_b_angle(&self.geo)).abs() < 0.07;
                self.timer_s = if near_b && horizontal_norm(&fork_v) < 0.03 {
                    self.timer_s + period_s
                } else {
                    0.0
                };
                if self.timer_s > 0.05 + self.reaction_s {
                    self.enter(OperatorPhase::Lower, t_s);
                }
            }
            OperatorPhase::Unload => {
                correct_height = false;
                // Done when the partner has taken the food off the spoon.
                let gone = horizontal_norm(&(seen.food - seen.spoon)) > lip + self.food_radius_m
                    || seen.fork.y > seen.spoon.y + 0.06;
                self.timer_s = if gone { self.timer_s + period_s } else { 0.0 };
                if self.timer_s > 0.05 + self.reaction_s {
                    self.enter(OperatorPhase::Retreat, t_s);
                }
            }
            OperatorPhase::Retreat => {
                let goal = self.phase_p0 + Vector3::new(0.0, 0.03, 0.0);
                self.plan = self.phase_p0 + (goal - self.phase_p0) * min_jerk(dt / 0.5);
            }
        }
        // Posture control: correct the height error it sees (comparing what is seen with
        // what was planned when it happened), slowly.
        self.plan_history.rotate_right(1);
        self.plan_history[0] = self.plan;
        let planned_then = *self.plan_history.last().unwrap_or(&self.plan);
        let steady = (planned_then.y - self.plan.y).abs() < 0.002;
        if !self.feels_force {
            self.correct_by_sight(&planned_then, &seen, period_s);
        } else if correct_height && steady {
            self.height_fix_m += VISUAL_GAIN_1_S * (planned_then.y - seen.spoon.y) * period_s;
            self.height_fix_m = self.height_fix_m.clamp(-0.03, 0.06);
        }
        let aim = if self.feels_force {
            self.plan + Vector3::new(0.0, self.height_fix_m, 0.0)
        } else {
            self.plan + self.sight_fix_m
        };
        let target = self.model.inverse(&aim).unwrap_or(self.last_target);
        let target = self.geo.limits.clamp(&target);
        let target_v = (target - self.last_target) / period_s;
        self.last_target = target;
        MasterHand {
            target,
            target_v,
            k: Vector3::from(self.spec.stiffness_n_m_rad),
            b: Vector3::from(self.spec.damping_n_m_s_rad),
        }
    }
}
