//! The human partner: holds the fork with a hand impedance and follows a plan of its own —
//! wait for the spoon on plate A, push the food onto it, press the food to hold it (or guard a
//! ball, which no fork holds by pressing), lead the transport at its own pace (with seeded
//! variation and optional push-backs), and drag the food off over plate B. It sees the scene with a visual delay and feels the fork's
//! contact force with a reflex delay; it never reads the robot's controller.

use dynamics::{Vector3, math};

use crate::{
    geometry::{FORK_RADIUS_M, SPOON_THICKNESS_M, WorldGeometry, horizontal_norm},
    observe::{SightBuffer, min_jerk},
    rng::Rng,
    scenario::PartnerSpec,
    world::ForkHand,
};

/// Reflex delay of the felt fork force [s].
const FEEL_DELAY_S: f64 = 0.04;
/// Admittance of the pressing force: target speed per newton of force error [m/s/N].
const PRESS_ADMITTANCE_M_S_N: f64 = 0.12;
/// Felt fork force above which a pushing hand stops advancing [N].
const PUSH_LIMIT_N: f64 = 2.5;
/// Push speed while shoving the food onto the spoon [m/s].
const PUSH_SPEED_M_S: f64 = 0.09;
/// How long the partner holds the fork over the food, pressing, before it starts leading,
/// whether or not the spoon has come up yet [s]. A person who holds food on someone's spoon
/// with a fork says "go" by moving, not by waiting to be asked.
const LEAD_AFTER_PRESS_S: f64 = 0.1;
/// How long the lead takes to blend from where the hand's plan is when it starts into the
/// transport arc [s] (the duration of the approach's reach). A hand's movement starts from
/// where the hand is and accelerates smoothly (minimum jerk); its plan never steps.
const LEAD_BLEND_S: f64 = 0.25;
/// Gap between a guarding fork and the ball it guards, beyond contact [m].
const GUARD_GAP_M: f64 = 0.002;
/// Height of a guarding fork above the ball's centre, in ball radii: a ball rolling into it
/// meets it above its equator and is held down into the bowl.
const GUARD_HEIGHT_RADII: f64 = 0.5;

/// How the partner holds the food on the spoon, chosen by sight (a person sees a ball).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hold {
    /// Press on it from above: the tines hold what they go into.
    Press,
    /// Guard a ball, which no fork can spear and which a press from above squeezes out
    /// sideways: the fork rests beside it on its outer side (the side a bowl tilted tip-down
    /// outwards lets it roll to), a little above its centre, and never presses on it.
    Guard,
}

impl Hold {
    /// The hold a person uses for a food that does (`rolls`) or does not roll.
    pub fn for_food(rolls: bool) -> Self {
        if rolls { Self::Guard } else { Self::Press }
    }
}

/// Phase of the partner's plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PartnerPhase {
    /// Fork above the food, waiting for the spoon.
    Wait,
    /// Fork lowered beside the food.
    Approach,
    /// Pushing the food onto the spoon.
    Push,
    /// Pressing on the food (guarding a ball), waiting for the lift.
    Press,
    /// Leading the transport.
    Transport,
    /// Dragging the food off the spoon onto plate B.
    Release,
    /// Fork lifted away.
    Retreat,
}

impl PartnerPhase {
    /// Name used in events.
    pub fn name(self) -> &'static str {
        match self {
            Self::Wait => "wait",
            Self::Approach => "approach",
            Self::Push => "push",
            Self::Press => "press",
            Self::Transport => "transport",
            Self::Release => "release",
            Self::Retreat => "retreat",
        }
    }
}

/// The partner model.
#[derive(Debug, Clone)]
pub struct Partner {
    spec: PartnerSpec,
    geo: WorldGeometry,
    food_radius_m: f64,
    hold: Hold,
    phase: PartnerPhase,
    phase_t0_s: f64,
    phase_p0: Vector3<f64>,
    target: Vector3<f64>,
    press_y: f64,
    transport_s: f64,
    hesitation_s: f64,
    pushback_at: Vec<f64>,
    transport_radius_m: f64,
    transport_from_rad: f64,
    /// Horizontal gap from the transport arc's start to the hand's target when the lead
    /// began; faded out over `LEAD_BLEND_S`.
    lead_offset: Vector3<f64>,
    felt: Vec<f64>,
    felt_norm: Vec<f64>,
    settled_s: f64,
    /// How long the food has been felt pressed in this phase [s].
    pressed_s: f64,
}

impl Partner {
    /// A partner for one trial holding the food with `hold`; `rng` draws its timing and speed.
    pub fn new(
        spec: PartnerSpec,
        geo: WorldGeometry,
        food_radius_m: f64,
        hold: Hold,
        fork0: Vector3<f64>,
        rng: &mut Rng,
    ) -> Self {
        let jitter = rng.uniform(-spec.speed_jitter, spec.speed_jitter);
        let transport_s = spec.transport_s * (1.0 + jitter) / spec.speed_scale;
        let hesitation_s = rng.uniform(0.0, spec.hesitation_s);
        let mut pushback_at: Vec<f64> =
            (0..spec.pushbacks).map(|_| rng.uniform(0.2, 0.75) * transport_s).collect();
        pushback_at.sort_by(f64::total_cmp);
        Self {
            spec,
            geo,
            food_radius_m,
            hold,
            phase: PartnerPhase::Wait,
            phase_t0_s: 0.0,
            phase_p0: fork0,
            target: fork0,
            press_y: fork0.y,
            transport_s,
            hesitation_s,
            pushback_at,
            transport_radius_m: 0.0,
            transport_from_rad: 0.0,
            lead_offset: Vector3::zeros(),
            felt: vec![0.0; (FEEL_DELAY_S / 1e-3) as usize + 1],
            felt_norm: vec![0.0; (FEEL_DELAY_S / 1e-3) as usize + 1],
            settled_s: 0.0,
            pressed_s: 0.0,
        }
    }

    /// Current phase.
    pub fn phase(&self) -> PartnerPhase {
        self.phase
    }

    /// The transport duration this partner drew [s].
    pub fn transport_s(&self) -> f64 {
        self.transport_s
    }

    fn enter(&mut self, phase: PartnerPhase, t_s: f64, fork: Vector3<f64>) {
        self.phase = phase;
        self.phase_t0_s = t_s;
        self.phase_p0 = fork;
    }

    fn arc_point(&self, angle: f64, radius: f64, y: f64) -> Vector3<f64> {
        let o = Vector3::new(0.0, 0.0, -self.geo.nominal.l1_m);
        o + Vector3::new(-radius * math::sin(angle), 0.0, radius * math::cos(angle))
            + Vector3::new(0.0, y, 0.0)
    }

    /// One control period: update the plan from what is seen and felt, return the hand.
    /// `fork_force` is the contact force on the fork now (felt after a reflex delay).
    pub fn update(
        &mut self,
        t_s: f64,
        period_s: f64,
        sight: &SightBuffer,
        fork: Vector3<f64>,
        fork_force: Vector3<f64>,
    ) -> ForkHand {
        self.felt.rotate_right(1);
        self.felt[0] = fork_force.y;
        let felt_up = *self.felt.last().unwrap_or(&0.0);
        self.felt_norm.rotate_right(1);
        self.felt_norm[0] = fork_force.norm();
        // Pushes gently: the hand stops advancing while it feels much resistance.
        let gentle = if *self.felt_norm.last().unwrap_or(&0.0) < PUSH_LIMIT_N { 1.0 } else { 0.0 };
        let seen = sight.at(self.spec.delay_s);
        let spoon_v = sight.velocity(self.spec.delay_s, |s| s.spoon);
        let r = self.food_radius_m;
        let beside = r + FORK_RADIUS_M + 0.002;
        let plate_a = self.geo.plate_a;
        let plate_b = self.geo.plate_b;
        let rest_y = |plate_y: f64| plate_y + SPOON_THICKNESS_M;
        let dt = t_s - self.phase_t0_s;
        let e_r = |p: &Vector3<f64>| {
            let a = self.geo.arc_angle(p);
            Vector3::new(-math::sin(a), 0.0, math::cos(a))
        };
        let prev = self.target;
        match self.phase {
            PartnerPhase::Wait => {
                self.target = seen.food + e_r(&seen.food) * beside + Vector3::new(0.0, 0.03, 0.0);
                let resting = (seen.spoon.y - rest_y(plate_a.center.y)).abs() < 0.008
                    && spoon_v.norm() < 0.02
                    && (seen.spoon - seen.food).norm() < 0.08;
                self.settled_s = if resting { self.settled_s + period_s } else { 0.0 };
                if self.settled_s > 0.05 + self.hesitation_s {
                    self.enter(PartnerPhase::Approach, t_s, fork);
                }
            }
            PartnerPhase::Approach => {
                let goal = seen.food + e_r(&seen.food) * beside;
                self.target = self.phase_p0 + (goal - self.phase_p0) * min_jerk(dt / 0.25);
                if dt > 0.28 {
                    self.enter(PartnerPhase::Push, t_s, fork);
                }
            }
            PartnerPhase::Push => {
                // Shove the food towards the seen spoon centre, at food-centre height.
                let to_spoon = seen.spoon - seen.food;
                let horiz = Vector3::new(to_spoon.x, 0.0, to_spoon.z);
                let dir = if horiz.norm() > 1e-6 { horiz / horiz.norm() } else { -e_r(&seen.food) };
                let step = dir * PUSH_SPEED_M_S * period_s * gentle;
                self.target += step;
                self.target.y = seen.food.y.max(seen.spoon.y + r);
                if horiz.norm() < 0.004 || dt > 1.5 {
                    self.press_y = seen.food.y + r + FORK_RADIUS_M + 0.006;
                    self.enter(PartnerPhase::Press, t_s, fork);
                }
            }
            PartnerPhase::Press | PartnerPhase::Transport => {
                // Press: keep a downward force on the food (admittance on the felt force),
                // horizontally over the food (Press, Release) or along the own plan. A guard
                // instead rests beside a ball, outwards of it, and presses nothing.
                let top = seen.food.y + r + FORK_RADIUS_M;
                let guard = self.hold == Hold::Guard;
                // A guard stays outwards of the ball (where the push came from); from anywhere
                // else it goes over the ball's top first, never through it. (Only a guard asks:
                // the radial direction costs an arc angle and its sine and cosine.)
                let out = if guard { e_r(&seen.food) } else { Vector3::zeros() };
                let outwards = guard && (fork - seen.food).dot(&out) > 0.5 * r;
                if guard {
                    self.press_y =
                        if outwards { seen.food.y + GUARD_HEIGHT_RADII * r } else { top + 0.01 };
                } else {
                    let err_n = self.spec.press_force_n - felt_up;
                    // Feedback on the felt force, feedforward on the food's seen motion.
                    let food_vy = sight.velocity(self.spec.delay_s, |s| s.food).y;
                    self.press_y += (food_vy - PRESS_ADMITTANCE_M_S_N * err_n) * period_s;
                    self.press_y = self.press_y.clamp(top - 0.01, top + 0.02);
                }
                let horizontal = match self.phase {
                    PartnerPhase::Press => {
                        // Up over the food first, then onto its top.
                        let food_h = Vector3::new(seen.food.x, 0.0, seen.food.z);
                        let cur = Vector3::new(self.target.x, 0.0, self.target.z);
                        if guard {
                            let side = food_h + out * (beside + GUARD_GAP_M);
                            if outwards || fork.y > top + 0.005 {
                                cur + (side - cur) * (8.0 * period_s).min(1.0)
                            } else {
                                cur
                            }
                        } else if fork.y > seen.food.y + 0.8 * r {
                            cur + (food_h - cur) * (8.0 * period_s).min(1.0)
                        } else {
                            cur
                        }
                    }
                    PartnerPhase::Transport => {
                        let angle = self.transport_from_rad
                            + (plate_b_angle(&self.geo) - self.transport_from_rad)
                                * min_jerk(dt / self.transport_s)
                            + self.spec.pushback_rad * self.pushback(dt);
                        let p = self.arc_point(angle, self.transport_radius_m, 0.0)
                            + self.lead_offset * (1.0 - min_jerk(dt / LEAD_BLEND_S));
                        Vector3::new(p.x, 0.0, p.z)
                    }
                    _ => unreachable!("press and transport only"),
                };
                // A push-back presses into the food; a guard has nothing to press into.
                let push_down = if self.phase == PartnerPhase::Transport && !guard {
                    self.spec.pushback_press_m * self.pushback(dt)
                } else {
                    0.0
                };
                self.target = Vector3::new(horizontal.x, self.press_y - push_down, horizontal.z);
                match self.phase {
                    PartnerPhase::Press => {
                        let lifted = seen.spoon.y - rest_y(plate_a.center.y) > 0.015;
                        self.settled_s = if lifted { self.settled_s + period_s } else { 0.0 };
                        // Time spent holding the food: the fork over it and the press felt
                        // (summed: a press that flickers on a stiff food still counts).
                        let over = horizontal_norm(&(fork - seen.food)) < r;
                        let pressing = felt_up > 0.2 * self.spec.press_force_n;
                        if over && pressing {
                            self.pressed_s += period_s;
                        }
                        let seen_lift = self.settled_s > 0.02 + 0.5 * self.hesitation_s;
                        let held = pressing
                            && self.pressed_s > LEAD_AFTER_PRESS_S + 0.5 * self.hesitation_s;
                        if (seen_lift || held) && dt > 0.2 {
                            let d = seen.food - Vector3::new(0.0, 0.0, -self.geo.nominal.l1_m);
                            // A guard leads along the ball's arc from outwards of it.
                            self.transport_radius_m = horizontal_norm(&d)
                                + if guard { beside + GUARD_GAP_M } else { 0.0 };
                            self.transport_from_rad = self.geo.arc_angle(&seen.food);
                            let start = self.arc_point(
                                self.transport_from_rad,
                                self.transport_radius_m,
                                0.0,
                            );
                            self.lead_offset =
                                Vector3::new(self.target.x - start.x, 0.0, self.target.z - start.z);
                            self.settled_s = 0.0;
                            self.enter(PartnerPhase::Transport, t_s, fork);
                        }
                    }
                    PartnerPhase::Transport => {
                        // Anticipates: starts as the spoon comes down onto plate B.
                        let coming = seen.spoon.y - rest_y(plate_b.center.y) < 0.012
                            && plate_b.is_over(&seen.spoon);
                        self.settled_s = if coming { self.settled_s + period_s } else { 0.0 };
                        if dt > self.transport_s && self.settled_s > 0.02 {
                            self.enter(PartnerPhase::Release, t_s, fork);
                        }
                    }
                    _ => {}
                }
            }
            PartnerPhase::Release => {
                // Tines out of the food first (straight up: a fork pressed into soft food
                // drags it along if it moves sideways), then behind the food (robot side),
                // then push it outwards off the spoon.
                let out = e_r(&seen.food);
                let behind = seen.food - out * beside;
                let clear = seen.food.y + r + 0.01;
                let up = Vector3::new(self.phase_p0.x, clear, self.phase_p0.z);
                let over = Vector3::new(behind.x, clear, behind.z);
                self.target = if dt < 0.1 {
                    self.phase_p0 + (up - self.phase_p0) * min_jerk(dt / 0.1)
                } else if dt < 0.25 {
                    up + (over - up) * min_jerk((dt - 0.1) / 0.15)
                } else if dt < 0.4 {
                    over + (behind - over) * min_jerk((dt - 0.25) / 0.15)
                } else {
                    let mut t = self.target + out * 1.3 * PUSH_SPEED_M_S * period_s * gentle;
                    t.y = seen.food.y;
                    t
                };
                let off = horizontal_norm(&(seen.food - seen.spoon)) > self.geo.bowl_lip_m + r;
                if off || dt > 1.2 {
                    self.enter(PartnerPhase::Retreat, t_s, fork);
                }
            }
            PartnerPhase::Retreat => {
                let away =
                    self.phase_p0 + e_r(&self.phase_p0) * 0.02 + Vector3::new(0.0, 0.07, 0.0);
                self.target = self.phase_p0 + (away - self.phase_p0) * min_jerk(dt / 0.4);
            }
        }
        ForkHand {
            target: self.target,
            target_v: (self.target - prev) / period_s,
            k_n_m: self.spec.stiffness_n_m,
            b_n_s_m: self.spec.damping_n_s_m,
        }
    }

    /// Push-back profile (0..1) at time `dt` into the transport.
    fn pushback(&self, dt: f64) -> f64 {
        self.pushback_at
            .iter()
            .map(|&t0| {
                let s = (dt - t0) / self.spec.pushback_s;
                if (0.0..=1.0).contains(&s) {
                    math::sin(std::f64::consts::PI * s).powi(2)
                } else {
                    0.0
                }
            })
            .sum()
    }
}

/// Angle of plate B about the θ1 axis [rad].
pub fn plate_b_angle(geo: &WorldGeometry) -> f64 {
    geo.arc_angle(&geo.plate_b.center)
}
