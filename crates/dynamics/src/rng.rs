//! SplitMix64 (Steele, Lea, Flood 2014), the workspace's one seeded generator: 64-bit state,
//! full period, plain integer arithmetic, so a seed gives the same sequence on every CPU.
//! The simulated world draws all human variation and object placement from it
//! (`sim_touch::rng`, through a per-stream seed), the synthetic models of `policy` and the
//! synthetic recordings of `recorder` their weights and samples. It lives here, beside
//! [`crate::math`], because every one of those crates already depends on `dynamics`; it is
//! test-data and trial-seed randomness, not a model of the device.

/// SplitMix64: `next_u64` adds the golden-ratio increment and mixes the state.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator whose state starts at `seed` (the first `next_u64` adds the increment).
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1): the top 53 bits over 2⁵³.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi): `lo + (hi − lo) · next_f64()`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }

    /// Uniform in [−1, 1): the top 53 bits over 2⁵², minus 1.
    pub fn symmetric(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    /// Uniform integer in [0, n) (modulo; `n` = 0 counts as 1).
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n.max(1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reference sequence of SplitMix64 for seed 0 (Vigna's `splitmix64.c`), so every
    /// user of this generator keeps the sequence it had.
    #[test]
    fn seed_zero_gives_the_reference_sequence() {
        let mut r = SplitMix64::new(0);
        let first: Vec<u64> = (0..3).map(|_| r.next_u64()).collect();
        assert_eq!(first, [0xE220_A839_7B1D_CDAF, 0x6E78_9E6A_A1B9_65F4, 0x06C4_5D18_8009_454F]);
    }

    /// The floating-point draws lie in their documented half-open ranges.
    #[test]
    fn draws_stay_in_their_ranges() {
        let mut r = SplitMix64::new(42);
        for _ in 0..10_000 {
            let (u, s, x, k) = (r.next_f64(), r.symmetric(), r.range(2.0, 3.0), r.below(7));
            assert!((0.0..1.0).contains(&u) && (-1.0..1.0).contains(&s));
            assert!((2.0..3.0).contains(&x) && k < 7);
        }
    }
}
