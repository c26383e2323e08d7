//! The operator on a device that does not feed the slave's forces back (position-symmetric
//! control, `Operator::set_feels_force(false)`). Such a slave is a soft spring around the
//! master (`J Kp/2`: about 7 N/m vertically and 2 N/m radially at the plates), so loads
//! displace the spoon by centimetres and contacts cannot be felt. A person compensates by
//! sight: they watch the spoon and lean the handle until the spoon they see is where they
//! want it, they stop by sight just above a surface instead of pressing until they feel it,
//! and they move more slowly (docs/sim.md, "The operator").

use dynamics::Vector3;

use super::{Operator, OperatorPhase};
use crate::observe::{Seen, SightBuffer};

/// Height above the plate at which the operator stops by sight [m] (a light touch: the
/// spoon's weight is compensated, so it rests there with next to no force).
const HOVER_M: f64 = 0.001;
/// How close to the aimed height the seen spoon must be to count as arrived [m].
const ARRIVED_M: f64 = 0.008;
/// Gain of the visual position correction in all three directions [1/s] (4/s for height
/// alone with force feedback; results depend on it chaotically, docs/sim.md "Measured").
const SIGHT_GAIN_1_S: f64 = 5.0;
/// Largest lean of the handle away from the plan [m].
const SIGHT_FIX_MAX_M: f64 = 0.15;
/// Duration of the lift by sight [s] (0.45 s with force feedback).
pub(super) const LIFT_S: f64 = 0.8;

impl Operator {
    /// Descend or Lower without force feedback: down to just above the plate it sees,
    /// slowly near it, and stop there by sight.
    pub(super) fn settle_by_sight(
        &mut self,
        t_s: f64,
        period_s: f64,
        sight: &SightBuffer,
        seen: &Seen,
        rest_y_m: f64,
    ) {
        let floor = rest_y_m + HOVER_M;
        let slow = super::DESCENT_M_S;
        let speed = if self.plan.y > floor + 0.012 { 2.0 * slow } else { slow };
        self.plan.y = (self.plan.y - speed * period_s).max(floor);
        let v = sight.velocity(self.spec.visual_delay_s, |s| s.spoon);
        let arrived =
            self.plan.y <= floor && (seen.spoon.y - floor).abs() < ARRIVED_M && v.norm() < 0.01;
        self.timer_s = if arrived { self.timer_s + period_s } else { 0.0 };
        if self.timer_s > 0.1 + self.reaction_s {
            let next = if self.phase == OperatorPhase::Descend {
                OperatorPhase::Scoop
            } else {
                OperatorPhase::Unload
            };
            self.enter(next, t_s);
        }
    }

    /// Corrects what it sees of the spoon against what it planned (both as old as the
    /// visual delay), in all three directions: it leans the handle until the seen spoon
    /// is where it meant it to be.
    pub(super) fn correct_by_sight(
        &mut self,
        planned_then: &Vector3<f64>,
        seen: &Seen,
        period_s: f64,
    ) {
        self.sight_fix_m += SIGHT_GAIN_1_S * (planned_then - seen.spoon) * period_s;
        self.sight_fix_m = self.sight_fix_m.map(|v| v.clamp(-SIGHT_FIX_MAX_M, SIGHT_FIX_MAX_M));
    }
}
