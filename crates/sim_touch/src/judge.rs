//! The success judge: success = the food ends at rest on plate B, was never dropped onto
//! the table, and was not crushed. A failure names its reason and when it happened. The
//! judge only reads the world's state; it never changes it.

use serde::{Deserialize, Serialize};

use crate::{geometry::WorldGeometry, world::PeriodReport};

/// Spoon–plate force above which a contact can count as a collision [N] (resting with food
/// on the spoon is below 2 N).
pub const COLLISION_N: f64 = 4.0;
/// A spoon pressed into a plate above `COLLISION_N` for this long collides [s]: a sustained
/// push, not an impact transient.
pub const COLLISION_PERSIST_S: f64 = 0.010;
/// Impulse above `COLLISION_N` within one contiguous episode that collides [N s]: the
/// momentum of the spoon tip's effective mass (~0.08 kg) striking at ~0.4 m/s, a knock a
/// real spoon and plate would register. A 1 ms spike of 12 N carries 0.008 N s.
pub const COLLISION_IMPULSE_N_S: f64 = 0.03;
/// Spoon movement beyond plate A, away from plate B, that counts as going the wrong way [rad].
pub const WRONG_WAY_RAD: f64 = 0.2;
/// Food speed below which it is at rest [m/s].
pub const AT_REST_M_S: f64 = 0.02;

/// Why a trial failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Failure {
    /// The food fell onto the table.
    Dropped,
    /// A fragile food was squeezed past its crush force.
    Crushed,
    /// The spoon hit a plate hard.
    Collided,
    /// The spoon stopped with the food before reaching plate B.
    Stalled,
    /// The spoon went away from plate B.
    WrongDirection,
    /// The trial ended with the food not delivered (nothing else went wrong).
    Timeout,
}

impl Failure {
    /// Name used in reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Dropped => "dropped",
            Self::Crushed => "crushed",
            Self::Collided => "collided",
            Self::Stalled => "stalled",
            Self::WrongDirection => "wrong_direction",
            Self::Timeout => "timeout",
        }
    }
}

/// The verdict of one trial.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    /// True on success.
    pub success: bool,
    /// The failure, if any.
    pub reason: Option<Failure>,
    /// When it happened (success: the end of the trial) [s].
    pub time_s: f64,
}

/// Follows a trial period by period.
#[derive(Debug, Clone)]
pub struct Judge {
    geo: WorldGeometry,
    first: Option<(Failure, f64)>,
    still_since_s: Option<f64>,
    lifted: bool,
    hard: HardContact,
    /// Arc angles of the plates' centres [rad] (fixed; computed once).
    plate_a_rad: f64,
    plate_b_rad: f64,
}

/// The collision rule on one contact's force history: an episode of force above
/// `COLLISION_N` collides once it has lasted `COLLISION_PERSIST_S` or carried more than
/// `COLLISION_IMPULSE_N_S` above the limit.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct HardContact {
    /// How long the force has been above the limit in this episode [s].
    pub duration_s: f64,
    /// Impulse above the limit in this episode [N s].
    pub impulse_n_s: f64,
}

impl HardContact {
    /// Adds one period of force `force_n`; whether the episode is now a collision.
    pub fn observe(&mut self, force_n: f64, period_s: f64) -> bool {
        if force_n > COLLISION_N {
            self.duration_s += period_s;
            self.impulse_n_s += (force_n - COLLISION_N) * period_s;
        } else {
            *self = Self::default();
        }
        self.duration_s >= COLLISION_PERSIST_S - 1e-9 || self.impulse_n_s > COLLISION_IMPULSE_N_S
    }
}

/// What the judge looks at each period.
#[derive(Debug, Clone, Copy)]
pub struct JudgeInput<'a> {
    /// Time [s].
    pub t_s: f64,
    /// Period report of the world.
    pub report: &'a PeriodReport,
    /// Food position and velocity [m, m/s].
    pub food_p: nalgebra::Vector3<f64>,
    /// Food velocity [m/s].
    pub food_v: nalgebra::Vector3<f64>,
    /// Spoon bowl centre [m].
    pub spoon: nalgebra::Vector3<f64>,
    /// Slave joint-1 velocity [rad/s].
    pub slave_dtheta1: f64,
    /// When the food was crushed, if it was [s].
    pub crushed_at_s: Option<f64>,
}

impl Judge {
    /// A judge for the world `geo`.
    pub fn new(geo: WorldGeometry) -> Self {
        Self {
            plate_a_rad: geo.arc_angle(&geo.plate_a.center),
            plate_b_rad: geo.arc_angle(&geo.plate_b.center),
            geo,
            first: None,
            still_since_s: None,
            lifted: false,
            hard: HardContact::default(),
        }
    }

    /// The first failure so far, if any.
    pub fn failure(&self) -> Option<(Failure, f64)> {
        self.first
    }

    /// Observes one period.
    pub fn observe(&mut self, x: &JudgeInput<'_>, period_s: f64) {
        let c = &x.report.contacts;
        let mut found: Option<(Failure, f64)> = None;
        if c.food_table_n > 0.0 {
            found = found.or(Some((Failure::Dropped, x.t_s)));
        }
        if let Some(t) = x.crushed_at_s {
            found = found.or(Some((Failure::Crushed, t)));
        }
        if self.hard.observe(c.spoon_plate_n, period_s) {
            found = found.or(Some((Failure::Collided, x.t_s)));
        }
        let on_spoon = c.food_spoon_n > 0.0;
        if on_spoon && !self.geo.plate_a.is_over(&x.food_p) {
            self.lifted = true;
        }
        let angle = self.geo.arc_angle(&x.spoon);
        let (a, b) = (self.plate_a_rad, self.plate_b_rad);
        let away = (angle - a) * (a - b).signum();
        if away > WRONG_WAY_RAD {
            found = found.or(Some((Failure::WrongDirection, x.t_s)));
        }
        if self.first.is_none() {
            self.first = found;
        }
        if x.slave_dtheta1.abs() < 0.05 {
            self.still_since_s.get_or_insert(x.t_s);
        } else {
            self.still_since_s = None;
        }
    }

    /// The verdict at the end of the trial (time `t_s`), from the final state.
    pub fn verdict(&self, x: &JudgeInput<'_>) -> Verdict {
        if let Some((reason, time_s)) = self.first {
            return Verdict { success: false, reason: Some(reason), time_s };
        }
        let c = &x.report.contacts;
        let delivered = self.geo.plate_b.is_over(&x.food_p)
            && c.food_plate_b_n > 0.0
            && c.food_spoon_n == 0.0
            && x.food_v.norm() < AT_REST_M_S;
        if delivered {
            return Verdict { success: true, reason: None, time_s: x.t_s };
        }
        let short_of_b = (self.geo.arc_angle(&x.spoon) - self.plate_b_rad).abs() > 0.1;
        if c.food_spoon_n > 0.0 && short_of_b {
            if let Some(since) = self.still_since_s {
                if x.t_s - since > 1.0 {
                    return Verdict {
                        success: false,
                        reason: Some(Failure::Stalled),
                        time_s: since,
                    };
                }
            }
        }
        Verdict { success: false, reason: Some(Failure::Timeout), time_s: x.t_s }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn collides(forces_n: &[f64]) -> bool {
        let mut h = HardContact::default();
        forces_n.iter().fold(false, |hit, &f| hit | h.observe(f, 1e-3))
    }

    #[test]
    fn an_impact_transient_is_not_a_collision() {
        // 1 ms of 12 N (0.008 N s above the limit), and 5 ms of 6 N, each between rests.
        assert!(!collides(&[1.0, 12.0, 1.0]));
        assert!(!collides(&[1.0, 6.0, 6.0, 6.0, 6.0, 6.0, 1.0, 6.0, 6.0, 6.0, 6.0, 6.0]));
    }

    #[test]
    fn a_sustained_press_or_a_hard_knock_is_a_collision() {
        assert!(collides(&[4.5; 10]), "10 ms above 4 N");
        assert!(!collides(&[4.5; 9]), "9 ms above 4 N");
        // 3 ms of 16 N: 0.036 N s above the limit.
        assert!(collides(&[16.0, 16.0, 16.0]));
    }
}
