//! The trial's random streams: all human variation and object placement come from the trial
//! seed through them, so a seed fixes a trial bit for bit. The generator is the workspace's
//! one SplitMix64 (`dynamics::rng`); this module adds the per-stream seeding and the normal
//! draw.

use dynamics::{SplitMix64, math};

/// One stream of the trial seed: SplitMix64 seeded with `seed ^ stream · 0xD1B5_4A32_D192_ED03`,
/// one draw discarded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rng {
    inner: SplitMix64,
}

impl Rng {
    /// A generator for `seed`, decorrelated per `stream` (e.g. partner vs operator).
    pub fn new(seed: u64, stream: u64) -> Self {
        let mut inner = SplitMix64::new(seed ^ stream.wrapping_mul(0xD1B5_4A32_D192_ED03));
        inner.next_u64();
        Self { inner }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.inner.next_u64()
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        self.inner.next_f64()
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.inner.range(lo, hi)
    }

    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.unit().max(1e-300);
        let u2 = self.unit();
        (-2.0 * math::ln(u1)).sqrt() * math::cos(std::f64::consts::TAU * u2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_stream_different_seed_different_stream() {
        let a: Vec<u64> =
            (0..4).map(|_| 0).scan(Rng::new(7, 1), |r, _| Some(r.next_u64())).collect();
        let b: Vec<u64> =
            (0..4).map(|_| 0).scan(Rng::new(7, 1), |r, _| Some(r.next_u64())).collect();
        let c: Vec<u64> =
            (0..4).map(|_| 0).scan(Rng::new(8, 1), |r, _| Some(r.next_u64())).collect();
        assert_eq!(a, b);
        assert_ne!(a, c);
        let mut r = Rng::new(1, 2);
        let mean = (0..10_000).map(|_| r.unit()).sum::<f64>() / 10_000.0;
        assert!((mean - 0.5).abs() < 0.02);
    }
}
