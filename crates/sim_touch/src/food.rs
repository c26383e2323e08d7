//! Food objects: physical parameters of the eight foods of the paper and the body state.
//!
//! Each food is one compliant sphere (a lump for loose food such as salad or pasta). The
//! values are order-of-magnitude physical estimates chosen to make the foods physically
//! distinct; `docs/sim.md` gives the reasoning for each.

use dynamics::math;
use serde::{Deserialize, Serialize};

/// Physical parameters of one food.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FoodParams {
    /// Name (catalogue key).
    pub name: String,
    /// Mass [kg].
    pub mass_kg: f64,
    /// Contact radius [m].
    pub radius_m: f64,
    /// Contact stiffness [N/m] (spring-damper normal law).
    pub stiffness_n_m: f64,
    /// Coefficient of restitution in a normal impact [-] (sets the contact damping).
    pub restitution: f64,
    /// Coulomb friction coefficient against spoon, plates and table [-].
    pub friction: f64,
    /// Coulomb friction coefficient against the fork tines [-] (high where the tines pierce).
    pub fork_friction: f64,
    /// Lateral hold of the fork's tines once they are in the food [N] (0: they cannot
    /// pierce it — balls, hard fruit skin). Added to the Coulomb limit at the fork.
    pub pierce_hold_n: f64,
    /// Total contact force that crushes it [N] (`inf` = not fragile).
    pub crush_force_n: f64,
    /// A ball rolls: its tangential resistance is rolling resistance, not sliding friction.
    pub rolls: bool,
    /// True for the four foods the demonstrations use.
    pub trained: bool,
}

/// Rolling-resistance coefficient used for foods that roll [-].
pub const ROLLING_RESISTANCE: f64 = 0.03;

impl FoodParams {
    fn new(
        name: &str,
        [mass_kg, radius_m, stiffness_n_m, restitution]: [f64; 4],
        [friction, fork_friction, pierce_hold_n, crush_force_n]: [f64; 4],
        rolls: bool,
        trained: bool,
    ) -> Self {
        Self {
            name: name.to_owned(),
            mass_kg,
            radius_m,
            stiffness_n_m,
            restitution,
            friction,
            fork_friction,
            pierce_hold_n,
            crush_force_n,
            rolls,
            trained,
        }
    }

    /// The catalogue: the paper's trained and untrained objects.
    pub fn catalogue() -> Vec<Self> {
        let inf = f64::INFINITY;
        vec![
            // Trained: lettuce lump — light, soft, leafy, pierced by the tines.
            Self::new("salad1", [0.006, 0.014, 150.0, 0.10], [0.60, 1.20, 0.40, 6.0], false, true),
            // Trained: chopped mixed salad — denser, a little stiffer, bruises at 4 N.
            Self::new("salad2", [0.010, 0.012, 300.0, 0.15], [0.50, 1.00, 0.40, 4.0], false, true),
            // Trained: pasta — soft, slippery with oil.
            Self::new("pasta", [0.012, 0.011, 200.0, 0.05], [0.35, 0.90, 0.30, 8.0], false, true),
            // Trained: mandarin orange — the heaviest, firm, some bounce.
            Self::new("orange", [0.070, 0.022, 3000.0, 0.30], [0.50, 0.70, 0.10, inf], false, true),
            // Untrained: ping-pong ball — 2.7 g, hard shell, very bouncy, rolls.
            Self::new(
                "pingpong",
                [0.0027, 0.020, 2000.0, 0.85],
                [0.30, 0.30, 0.0, inf],
                true,
                false,
            ),
            // Untrained: rubber ball — heavy for its size, bouncy, grippy, rolls.
            Self::new(
                "rubberball",
                [0.025, 0.015, 3000.0, 0.80],
                [0.90, 0.50, 0.0, inf],
                true,
                false,
            ),
            // Untrained: folded towel handkerchief — very soft, heavily damped.
            Self::new("towel", [0.015, 0.016, 80.0, 0.00], [0.80, 1.30, 0.50, inf], false, false),
            // Untrained: sponge cake — light, soft, fragile (crushes at 2.5 N).
            Self::new(
                "spongecake",
                [0.008, 0.018, 100.0, 0.05],
                [0.70, 1.20, 0.50, 2.5],
                false,
                false,
            ),
        ]
    }

    /// A catalogue entry by name.
    pub fn named(name: &str) -> Option<Self> {
        Self::catalogue().into_iter().find(|f| f.name == name)
    }

    /// Names in the catalogue.
    pub fn names() -> Vec<String> {
        Self::catalogue().into_iter().map(|f| f.name).collect()
    }

    /// The first invalid field, as `(field, reason)`.
    pub fn invalid_field(&self) -> Option<(&'static str, &'static str)> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        if !pos(self.mass_kg) {
            return Some(("mass_kg", "must be positive"));
        }
        if !pos(self.radius_m) {
            return Some(("radius_m", "must be positive"));
        }
        if !pos(self.stiffness_n_m) {
            return Some(("stiffness_n_m", "must be positive"));
        }
        if !(0.0..=1.0).contains(&self.restitution) {
            return Some(("restitution", "must be within 0..=1"));
        }
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return Some(("friction", "must be non-negative"));
        }
        if !(self.fork_friction.is_finite() && self.fork_friction >= 0.0) {
            return Some(("fork_friction", "must be non-negative"));
        }
        if !(self.pierce_hold_n.is_finite() && self.pierce_hold_n >= 0.0) {
            return Some(("pierce_hold_n", "must be non-negative"));
        }
        if self.crush_force_n.is_nan() || self.crush_force_n <= 0.0 {
            return Some(("crush_force_n", "must be positive (inf = not fragile)"));
        }
        None
    }

    /// Contact damping [N s/m] giving this restitution for the food's own mass:
    /// ζ = −ln e / √(π² + ln² e), c = 2 ζ √(k m).
    pub fn damping_n_s_m(&self) -> f64 {
        let e = self.restitution.clamp(1e-3, 1.0);
        let ln = math::ln(e);
        let zeta = -ln / (std::f64::consts::PI.powi(2) + ln * ln).sqrt();
        2.0 * zeta * (self.stiffness_n_m * self.mass_kg).sqrt()
    }

    /// Tangential coefficient against surfaces (rolling resistance for balls).
    pub fn surface_friction(&self) -> f64 {
        if self.rolls { ROLLING_RESISTANCE } else { self.friction }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_catalogue_has_the_eight_foods_of_the_paper_and_they_differ() {
        let c = FoodParams::catalogue();
        assert_eq!(c.len(), 8);
        assert_eq!(c.iter().filter(|f| f.trained).count(), 4);
        for f in &c {
            assert_eq!(f.invalid_field(), None, "{}", f.name);
        }
        let ping = FoodParams::named("pingpong").unwrap();
        let orange = FoodParams::named("orange").unwrap();
        let towel = FoodParams::named("towel").unwrap();
        assert!((ping.mass_kg - 0.0027).abs() < 1e-9 && ping.restitution > 0.8);
        assert!(orange.mass_kg > 20.0 * ping.mass_kg);
        assert!(towel.stiffness_n_m < 100.0 && towel.restitution < 0.05);
    }
}
