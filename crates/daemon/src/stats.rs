//! Loop timing statistics: wake-up latency (actual − scheduled wake time) and loop work
//! (wake → end of the iteration's work) in preallocated log-linear histograms (64 bins per
//! octave, ≤ 1.6 % relative bin width, exact below 128 ns), overruns, p50/p99/max. Nothing
//! here allocates after construction.

use recorder::{LoopStatsRecord, Percentiles};

const SUB_BITS: u32 = 6;
const SUB: u64 = 1 << SUB_BITS;
/// Largest value kept in its own bin: 2^40 ns ≈ 18 min; larger values share the last bin.
const MAX_MAGNITUDE: u32 = 40;
const BINS: usize = ((MAX_MAGNITUDE - SUB_BITS + 2) as usize) * SUB as usize;

/// A fixed-size histogram of durations [ns].
#[derive(Clone)]
pub struct Histogram {
    counts: Box<[u64; BINS]>,
    total: u64,
    max_ns: u64,
}

impl std::fmt::Debug for Histogram {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Histogram")
            .field("total", &self.total)
            .field("max_ns", &self.max_ns)
            .finish()
    }
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

fn bin_of(v: u64) -> usize {
    if v < 2 * SUB {
        return v as usize;
    }
    let m = (63 - v.leading_zeros()).min(MAX_MAGNITUDE);
    let shift = m - SUB_BITS;
    let sub = ((v >> shift).min(2 * SUB - 1)) - SUB;
    ((shift + 1) as u64 * SUB + sub) as usize
}

/// Largest value that falls in `bin` [ns].
fn bin_upper(bin: usize) -> u64 {
    let bin = bin as u64;
    if bin < 2 * SUB {
        return bin;
    }
    let shift = bin / SUB - 1;
    let sub = bin % SUB + SUB;
    ((sub + 1) << shift) - 1
}

/// p50/p99/max of a histogram [ns].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Summary {
    /// Median (upper edge of its bin) [ns].
    pub p50_ns: u64,
    /// 99th percentile (upper edge of its bin) [ns].
    pub p99_ns: u64,
    /// Exact maximum [ns].
    pub max_ns: u64,
    /// Values counted.
    pub count: u64,
}

impl Summary {
    /// In microseconds, as the recorder's `Percentiles`.
    pub fn to_percentiles_us(self) -> Percentiles {
        Percentiles {
            p50: self.p50_ns as f64 / 1e3,
            p99: self.p99_ns as f64 / 1e3,
            max: self.max_ns as f64 / 1e3,
        }
    }
}

impl Histogram {
    /// An empty histogram (allocates its bins once, here).
    pub fn new() -> Self {
        Self { counts: Box::new([0; BINS]), total: 0, max_ns: 0 }
    }

    /// Counts one value [ns].
    #[inline]
    pub fn record(&mut self, v_ns: u64) {
        self.counts[bin_of(v_ns)] += 1;
        self.total += 1;
        self.max_ns = self.max_ns.max(v_ns);
    }

    /// Values counted.
    pub fn count(&self) -> u64 {
        self.total
    }

    /// The value below which a fraction `q` of the counts lie (bin upper edge, capped by the
    /// exact maximum) [ns]; 0 when empty.
    pub fn quantile_ns(&self, q: f64) -> u64 {
        if self.total == 0 {
            return 0;
        }
        let rank = ((q * self.total as f64).ceil() as u64).clamp(1, self.total);
        let mut seen = 0;
        for (bin, &c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return bin_upper(bin).min(self.max_ns);
            }
        }
        self.max_ns
    }

    /// p50, p99, max.
    pub fn summary(&self) -> Summary {
        Summary {
            p50_ns: self.quantile_ns(0.50),
            p99_ns: self.quantile_ns(0.99),
            max_ns: self.max_ns,
            count: self.total,
        }
    }

    /// Empties the histogram (no allocation).
    pub fn clear(&mut self) {
        self.counts.fill(0);
        self.total = 0;
        self.max_ns = 0;
    }
}

/// Wake-up latency and loop work over one span (a window or the whole run).
#[derive(Debug, Clone, Default)]
pub struct TimingStats {
    /// Wake-up latency [ns].
    pub wakeup: Histogram,
    /// Loop work [ns].
    pub work: Histogram,
    /// Iterations whose work ended after the next deadline.
    pub overruns: u64,
}

impl TimingStats {
    /// Counts one iteration.
    #[inline]
    pub fn record(&mut self, wakeup_ns: u64, work_ns: u64, overrun: bool) {
        self.wakeup.record(wakeup_ns);
        self.work.record(work_ns);
        self.overruns += u64::from(overrun);
    }

    /// Empties both histograms and the overrun count.
    pub fn clear(&mut self) {
        self.wakeup.clear();
        self.work.clear();
        self.overruns = 0;
    }

    /// As a `/loop_stats` record ending at `t_ns`.
    pub fn to_record(&self, t_ns: u64) -> LoopStatsRecord {
        LoopStatsRecord {
            t_ns,
            wakeup_latency_us: self.wakeup.summary().to_percentiles_us(),
            loop_duration_us: self.work.summary().to_percentiles_us(),
            overruns: self.overruns,
            samples: self.wakeup.count(),
        }
    }

    /// p50/p99/max of both, and the overruns (no allocation).
    pub fn summary(&self) -> TimingSummary {
        TimingSummary {
            wakeup: self.wakeup.summary(),
            work: self.work.summary(),
            overruns: self.overruns,
        }
    }

    /// One line for a person (printed on exit).
    pub fn describe(&self) -> String {
        self.summary().describe()
    }
}

/// [`TimingStats`] reduced to its percentiles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TimingSummary {
    /// Wake-up latency.
    pub wakeup: Summary,
    /// Loop work.
    pub work: Summary,
    /// Overruns.
    pub overruns: u64,
}

impl TimingSummary {
    /// One line for a person (printed on exit).
    pub fn describe(&self) -> String {
        let (w, d) = (self.wakeup, self.work);
        let us = |ns: u64| ns as f64 / 1e3;
        format!(
            "iterations={} overruns={} wakeup_us p50={:.1} p99={:.1} max={:.1} work_us p50={:.1} p99={:.1} max={:.1}",
            w.count,
            self.overruns,
            us(w.p50_ns),
            us(w.p99_ns),
            us(w.max_ns),
            us(d.p50_ns),
            us(d.p99_ns),
            us(d.max_ns)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_are_contiguous_and_each_value_lies_within_its_bin() {
        let mut prev = 0;
        for bin in 1..BINS {
            let up = bin_upper(bin);
            assert!(up > prev, "bin {bin}");
            assert_eq!(bin_of(up), bin, "upper edge of bin {bin}");
            assert_eq!(bin_of(prev + 1), bin, "lower edge of bin {bin}");
            prev = up;
        }
        for v in [0u64, 1, 127, 128, 129, 1000, 12_345, 999_999, 1 << 39] {
            let b = bin_of(v);
            assert!(bin_upper(b) >= v && (b == 0 || bin_upper(b - 1) < v), "{v}");
            // Relative width ≤ 1/64.
            assert!((bin_upper(b) - v) as f64 <= v as f64 / 64.0 + 1.0, "{v}");
        }
        assert_eq!(bin_of(u64::MAX), BINS - 1);
    }

    #[test]
    fn quantiles_of_a_known_distribution() {
        let mut h = Histogram::new();
        for v in 1..=1000u64 {
            h.record(v * 1000); // 1 µs … 1 ms
        }
        let s = h.summary();
        let close = |got: u64, want: u64| (got as f64 - want as f64).abs() <= want as f64 / 64.0;
        assert!(close(s.p50_ns, 500_000), "{s:?}");
        assert!(close(s.p99_ns, 990_000), "{s:?}");
        assert_eq!(s.max_ns, 1_000_000);
        assert_eq!(s.count, 1000);
        h.clear();
        assert_eq!(h.summary(), Summary::default());
    }

    #[test]
    fn timing_stats_count_overruns_and_convert_to_microseconds() {
        let mut t = TimingStats::default();
        t.record(10_000, 20_000, false);
        t.record(10_000, 1_500_000, true);
        let r = t.to_record(42);
        assert_eq!((r.t_ns, r.overruns, r.samples), (42, 1, 2));
        assert_eq!(r.wakeup_latency_us.max, 10.0);
        assert_eq!(r.loop_duration_us.max, 1500.0);
        assert!(t.describe().contains("overruns=1"));
    }
}
