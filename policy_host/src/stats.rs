//! Step-time statistics: exact percentiles over stored samples (bench, replay) and a fixed
//! histogram for an unbounded serve run (no allocation per step).

use serde::Serialize;

/// p50 / p99 / max of step times [µs].
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Summary {
    /// Median [µs].
    pub p50_us: f64,
    /// 99th percentile [µs].
    pub p99_us: f64,
    /// Largest [µs].
    pub max_us: f64,
    /// Mean [µs].
    pub mean_us: f64,
}

/// Exact summary of `samples_ns` (sorted in place); all zero when empty.
pub fn summarize(samples_ns: &mut [u64]) -> Summary {
    if samples_ns.is_empty() {
        return Summary::default();
    }
    samples_ns.sort_unstable();
    let at = |q: f64| samples_ns[((samples_ns.len() - 1) as f64 * q).round() as usize] as f64 / 1e3;
    let mean = samples_ns.iter().sum::<u64>() as f64 / samples_ns.len() as f64 / 1e3;
    Summary { p50_us: at(0.5), p99_us: at(0.99), max_us: at(1.0), mean_us: mean }
}

const BIN_NS: u64 = 250;
const BINS: usize = 80_000; // 20 ms; longer steps go in the last bin (the max stays exact)

/// Step times in 0.25 µs bins up to 20 ms, plus the exact maximum.
#[derive(Debug, Clone)]
pub struct Histogram {
    counts: Vec<u64>,
    n: u64,
    sum_ns: u64,
    max_ns: u64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self { counts: vec![0; BINS], n: 0, sum_ns: 0, max_ns: 0 }
    }
}

impl Histogram {
    /// Adds one step time.
    pub fn add(&mut self, ns: u64) {
        self.counts[((ns / BIN_NS) as usize).min(BINS - 1)] += 1;
        self.n += 1;
        self.sum_ns += ns;
        self.max_ns = self.max_ns.max(ns);
    }

    /// Percentiles at bin resolution (each bin's upper edge), max and mean exact.
    pub fn summary(&self) -> Summary {
        if self.n == 0 {
            return Summary::default();
        }
        let at = |q: f64| {
            let rank = ((self.n - 1) as f64 * q).round() as u64;
            let mut seen = 0;
            for (i, c) in self.counts.iter().enumerate() {
                seen += c;
                if seen > rank {
                    return (((i as u64 + 1) * BIN_NS).min(self.max_ns)) as f64 / 1e3;
                }
            }
            self.max_ns as f64 / 1e3
        };
        Summary {
            p50_us: at(0.5),
            p99_us: at(0.99),
            max_us: self.max_ns as f64 / 1e3,
            mean_us: self.sum_ns as f64 / self.n as f64 / 1e3,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_and_binned_percentiles_agree_at_bin_resolution() {
        let mut samples: Vec<u64> = (1..=1000).map(|i| i * 1000).collect();
        let mut h = Histogram::default();
        samples.iter().for_each(|&s| h.add(s));
        let exact = summarize(&mut samples);
        let binned = h.summary();
        assert_eq!(exact.max_us, 1000.0);
        assert_eq!(binned.max_us, 1000.0);
        assert!((exact.p50_us - binned.p50_us).abs() <= 0.25);
        assert!((exact.p99_us - binned.p99_us).abs() <= 0.25);
        assert_eq!(exact.mean_us, binned.mean_us);
    }
}
