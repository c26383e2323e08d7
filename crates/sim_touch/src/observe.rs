//! What the humans can perceive: positions they see (through a reaction delay) and
//! forces they feel at their own hand. Neither human reads the controller's internals.

use dynamics::Vector3;

/// One visual snapshot of the scene.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Seen {
    /// Time of the snapshot [s].
    pub t_s: f64,
    /// Spoon bowl centre [m].
    pub spoon: Vector3<f64>,
    /// Food centre [m].
    pub food: Vector3<f64>,
    /// Fork tip [m].
    pub fork: Vector3<f64>,
}

/// A ring of past snapshots: `at(delay)` gives what a person sees now with that delay.
#[derive(Debug, Clone)]
pub struct SightBuffer {
    ring: Vec<Seen>,
    head: usize,
    len: usize,
    period_s: f64,
}

impl SightBuffer {
    /// Room for `horizon_s` of history at `period_s`.
    pub fn new(horizon_s: f64, period_s: f64) -> Self {
        let n = (horizon_s / period_s).ceil() as usize + 2;
        Self { ring: vec![Seen::default(); n], head: 0, len: 0, period_s }
    }

    /// Adds the current snapshot.
    pub fn push(&mut self, s: Seen) {
        self.head = (self.head + 1) % self.ring.len();
        self.ring[self.head] = s;
        self.len = (self.len + 1).min(self.ring.len());
    }

    /// The snapshot `delay_s` ago (the oldest kept, if the history is shorter).
    pub fn at(&self, delay_s: f64) -> Seen {
        let back = ((delay_s / self.period_s).round() as usize).min(self.len.saturating_sub(1));
        let n = self.ring.len();
        self.ring[(self.head + n - back) % n]
    }

    /// Velocity estimate of what is seen `delay_s` ago, over a 40 ms baseline.
    pub fn velocity(&self, delay_s: f64, pick: impl Fn(&Seen) -> Vector3<f64>) -> Vector3<f64> {
        let a = self.at(delay_s + 0.04);
        let b = self.at(delay_s);
        if b.t_s > a.t_s { (pick(&b) - pick(&a)) / (b.t_s - a.t_s) } else { Vector3::zeros() }
    }
}

/// Minimum-jerk interpolation s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ for τ ∈ [0, 1].
pub fn min_jerk(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
}
