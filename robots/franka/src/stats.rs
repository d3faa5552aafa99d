//! Timing figures of a control thread, kept in lock-free histograms that the callback fills and
//! the backend reads at any time: the callback's compute time, the jitter of its period on the
//! host's clock, missed cycles and the robot's `control_command_success_rate`.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

/// A histogram of durations with fixed, linear bins and an overflow bin; every operation is one
/// or two relaxed atomic adds.
#[derive(Debug)]
pub struct Histogram {
    bin_ns: u64,
    bins: Box<[AtomicU64]>,
    max_ns: AtomicU64,
    count: AtomicU64,
}

impl Histogram {
    /// `bins` bins of `bin_ns` nanoseconds each; longer durations land in the last bin.
    pub fn new(bin_ns: u64, bins: usize) -> Self {
        Histogram {
            bin_ns: bin_ns.max(1),
            bins: (0..bins.max(1)).map(|_| AtomicU64::new(0)).collect(),
            max_ns: AtomicU64::new(0),
            count: AtomicU64::new(0),
        }
    }

    /// Counts one duration.
    pub fn record(&self, d: Duration) {
        let ns = u64::try_from(d.as_nanos()).unwrap_or(u64::MAX);
        let i = usize::try_from(ns / self.bin_ns)
            .unwrap_or(usize::MAX)
            .min(self.bins.len() - 1);
        self.bins[i].fetch_add(1, Ordering::Relaxed);
        self.max_ns.fetch_max(ns, Ordering::Relaxed);
        self.count.fetch_add(1, Ordering::Relaxed);
    }

    /// How many durations were counted.
    pub fn count(&self) -> u64 {
        self.count.load(Ordering::Relaxed)
    }

    /// The longest duration counted (µs).
    pub fn max_us(&self) -> f64 {
        self.max_ns.load(Ordering::Relaxed) as f64 / 1000.0
    }

    /// The `q` quantile (0..=1) in µs: the upper edge of the bin it falls in (the longest
    /// duration when it falls in the overflow bin); 0 when nothing was counted.
    pub fn quantile_us(&self, q: f64) -> f64 {
        let total = self.count();
        if total == 0 {
            return 0.0;
        }
        let rank = ((q.clamp(0.0, 1.0) * total as f64).ceil() as u64).max(1);
        let mut seen = 0;
        for (i, b) in self.bins.iter().enumerate() {
            seen += b.load(Ordering::Relaxed);
            if seen >= rank {
                if i + 1 == self.bins.len() {
                    return self.max_us();
                }
                return ((i as u64 + 1) * self.bin_ns) as f64 / 1000.0;
            }
        }
        self.max_us()
    }
}

/// The figures of one arm's control thread.
#[derive(Debug)]
pub struct ArmStats {
    /// The callback's compute time, 100 ns bins up to 1 ms.
    pub compute: Histogram,
    /// |host period − 1 ms| between callbacks, 1 µs bins up to 5 ms.
    pub jitter: Histogram,
    /// Cycles the robot's clock says were skipped (a period of n ms skips n − 1).
    pub missed: AtomicU64,
    /// The lowest `control_command_success_rate` seen, as f64 bits.
    min_success: AtomicU64,
}

impl Default for ArmStats {
    fn default() -> Self {
        ArmStats {
            compute: Histogram::new(100, 10_000),
            jitter: Histogram::new(1000, 5000),
            missed: AtomicU64::new(0),
            min_success: AtomicU64::new(1.0f64.to_bits()),
        }
    }
}

impl ArmStats {
    /// Counts the host's period between two callbacks.
    pub fn record_period(&self, period: Duration) {
        let nominal = Duration::from_millis(1);
        let jitter = period.abs_diff(nominal);
        self.jitter.record(jitter);
    }

    /// Counts one cycle: its compute time, the robot's period (s) and success rate.
    pub fn record_cycle(&self, compute: Duration, period: f64, success_rate: f64) {
        self.compute.record(compute);
        let skipped = (period * 1000.0).round() as i64 - 1;
        if skipped > 0 {
            self.missed.fetch_add(skipped as u64, Ordering::Relaxed);
        }
        // The robot's rate is over its last 100 cycles: before the loop has run that long it
        // counts the cycles before the first command too.
        if success_rate.is_finite() && self.compute.count() > 100 {
            let _ = self
                .min_success
                .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |bits| {
                    (success_rate < f64::from_bits(bits)).then_some(success_rate.to_bits())
                });
        }
    }

    /// The lowest `control_command_success_rate` the robot reported (1 before any cycle).
    pub fn min_success_rate(&self) -> f64 {
        f64::from_bits(self.min_success.load(Ordering::Relaxed))
    }

    /// The figures for a run summary, each name prefixed with `prefix`.
    pub fn figures(&self, prefix: &str) -> Vec<(String, f64)> {
        vec![
            (format!("{prefix}.cycles"), self.compute.count() as f64),
            (
                format!("{prefix}.missed_cycles"),
                self.missed.load(Ordering::Relaxed) as f64,
            ),
            (
                format!("{prefix}.control_command_success_rate_min"),
                self.min_success_rate(),
            ),
            (
                format!("{prefix}.callback_us_p50"),
                self.compute.quantile_us(0.5),
            ),
            (
                format!("{prefix}.callback_us_p99_9"),
                self.compute.quantile_us(0.999),
            ),
            (format!("{prefix}.callback_us_max"), self.compute.max_us()),
            (
                format!("{prefix}.jitter_us_p99"),
                self.jitter.quantile_us(0.99),
            ),
            (format!("{prefix}.jitter_us_max"), self.jitter.max_us()),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_are_the_upper_edges_of_their_bins() {
        let h = Histogram::new(1000, 10);
        for us in [1, 1, 2, 3, 50] {
            h.record(Duration::from_micros(us));
        }
        assert_eq!(h.count(), 5);
        // Two of five in bin 1 (1–2 µs): the median is in bin 2 (2–3 µs).
        assert_eq!(h.quantile_us(0.2), 2.0);
        assert_eq!(h.quantile_us(0.5), 3.0);
        // 50 µs is past the last bin: the overflow answers with the longest duration.
        assert_eq!(h.quantile_us(1.0), 50.0);
        assert_eq!(h.max_us(), 50.0);
    }

    #[test]
    fn a_late_period_counts_its_skipped_cycles_and_the_lowest_success_rate_stays() {
        let s = ArmStats::default();
        for _ in 0..100 {
            s.record_cycle(Duration::from_micros(5), 0.001, 0.0);
        }
        s.record_cycle(Duration::from_micros(5), 0.001, 1.0);
        s.record_cycle(Duration::from_micros(5), 0.004, 0.93);
        s.record_cycle(Duration::from_micros(5), 0.001, 0.97);
        assert_eq!(s.missed.load(Ordering::Relaxed), 3);
        assert_eq!(s.min_success_rate(), 0.93);
    }
}
