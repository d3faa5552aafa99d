//! What a candidate is worth: the mean time per slice over its trials, plus a penalty that grows with
//! how far the trials were from the constraints (every slice cut, within the thickness tolerance,
//! below the force limit). Feasible candidates are compared on time alone; the penalty ranks the
//! infeasible ones by how close they came, so that the search is pulled back towards feasibility
//! instead of seeing a flat plateau of failures.

use serde::{Deserialize, Serialize};

/// What one trial (a simulated cutting run) gave.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    /// Whether the run ended in success (the tree succeeded, no safety stop, within its time).
    pub succeeded: bool,
    /// Slicing time of each slice (s, robot time), in cut order.
    pub slice_times: Vec<f64>,
    /// Measured thickness of each slice cut (m), in cut order.
    pub thicknesses_m: Vec<f64>,
    /// Largest force measured on the knife (N).
    pub peak_force_n: f64,
}

/// The constraints and the scale of the penalty.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Limits {
    /// Slices asked per trial.
    pub slices: u32,
    /// Thickness asked (m).
    pub thickness_m: f64,
    /// Largest error of a slice's thickness (m).
    pub tolerance_m: f64,
    /// The knife's force must stay below this (N): the setup's safety limit.
    pub max_force_n: f64,
    /// The time a slice that was not cut counts as (s), and the weight of one unit of violation:
    /// above any time a feasible slice takes, so that a trial that misses a slice is never worth
    /// more than one that cuts it.
    pub penalty_s: f64,
}

/// A candidate's value over its trials.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Score {
    /// What the optimiser minimises (s): the mean time per slice, with each missing slice counted
    /// as `penalty_s`, plus `penalty_s` times the mean violation.
    pub value: f64,
    /// The mean time per slice over the slices that were cut (s); `None` when none was.
    pub mean_s_per_slice: Option<f64>,
    /// The mean violation of the constraints over the trials: 0 when all were met.
    pub violation: f64,
    /// Whether every trial succeeded and met every constraint.
    pub feasible: bool,
    /// Trials.
    pub trials: u32,
    /// Trials that failed or missed a constraint.
    pub failures: u32,
}

impl Limits {
    /// How far one trial is from the constraints (0 when it met them all), and its time per slice
    /// with a missing slice counted as `penalty_s`. Each term is continuous in what it measures: a
    /// fraction of the slices missing, a thickness error beyond the tolerance in tolerances, a force
    /// beyond the limit as a fraction of it; a run that cut every slice and failed anyway (a final
    /// move, a safety stop after the last slice) adds 1.
    pub fn violation(&self, e: &Episode) -> (f64, f64) {
        let n = self.slices.max(1) as usize;
        let timed = e.slice_times.len().min(n);
        let missing = (n - timed) as f64;
        let time =
            (e.slice_times.iter().take(n).sum::<f64>() + missing * self.penalty_s) / n as f64;
        let cut = e.thicknesses_m.len().min(n);
        let thickness: f64 = e
            .thicknesses_m
            .iter()
            .take(n)
            .map(|t| ((t - self.thickness_m).abs() - self.tolerance_m).max(0.0) / self.tolerance_m)
            .sum();
        // The force must stay below the limit: reaching it exactly is a (tiny) violation too.
        let force = if e.peak_force_n >= self.max_force_n {
            (e.peak_force_n - self.max_force_n) / self.max_force_n + f64::EPSILON
        } else {
            0.0
        };
        let not_cut = (n - cut) as f64;
        let failed = if !e.succeeded && missing == 0.0 && not_cut == 0.0 {
            1.0
        } else {
            0.0
        };
        (
            (missing.max(not_cut) + thickness) / n as f64 + force + failed,
            time,
        )
    }

    /// The score of a candidate over its trials.
    pub fn score(&self, episodes: &[Episode]) -> Score {
        let mut value = 0.0;
        let mut violation = 0.0;
        let mut failures = 0;
        let (mut sum, mut count) = (0.0, 0usize);
        for e in episodes {
            let (v, time) = self.violation(e);
            value += time;
            violation += v;
            if v > 0.0 || !e.succeeded {
                failures += 1;
            }
            let n = (self.slices.max(1) as usize).min(e.slice_times.len());
            sum += e.slice_times.iter().take(n).sum::<f64>();
            count += n;
        }
        let trials = episodes.len().max(1) as f64;
        let violation = violation / trials;
        Score {
            value: value / trials + self.penalty_s * violation,
            mean_s_per_slice: (count > 0).then(|| sum / count as f64),
            violation,
            feasible: failures == 0 && !episodes.is_empty(),
            trials: episodes.len() as u32,
            failures,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> Limits {
        Limits {
            slices: 2,
            thickness_m: 0.01,
            tolerance_m: 0.001,
            max_force_n: 50.0,
            penalty_s: 30.0,
        }
    }

    fn good(t: f64) -> Episode {
        Episode {
            succeeded: true,
            slice_times: vec![t, t],
            thicknesses_m: vec![0.0101, 0.0098],
            peak_force_n: 20.0,
        }
    }

    #[test]
    fn feasible_trials_score_their_mean_time() {
        let s = limits().score(&[good(2.0), good(4.0)]);
        assert_eq!(s.value, 3.0);
        assert_eq!(s.mean_s_per_slice, Some(3.0));
        assert!(s.feasible && s.failures == 0 && s.violation == 0.0);
    }

    #[test]
    fn violations_grow_with_their_size_and_rank_below_feasible() {
        let l = limits();
        let thick = |t: f64| Episode {
            thicknesses_m: vec![0.01, t],
            ..good(2.0)
        };
        let a = l.score(&[thick(0.0112)]);
        let b = l.score(&[thick(0.0125)]);
        assert!(!a.feasible && a.failures == 1);
        assert!(a.value < b.value, "{a:?} {b:?}");
        // A slice 1.2 mm off is 0.2 tolerances over, on one of two slices.
        assert!((a.violation - 0.1).abs() < 1e-9, "{a:?}");
        let forceful = Episode {
            peak_force_n: 55.0,
            ..good(2.0)
        };
        let f = l.score(&[forceful]);
        // 5 N over a 50 N limit is a tenth of a unit: 3 s on top of the 2 s of the slices.
        assert!(
            (f.violation - 0.1).abs() < 1e-12 && (f.value - 5.0).abs() < 1e-9,
            "{f:?}"
        );
        assert!(!f.feasible && f.failures == 1);
        let missing = Episode {
            succeeded: false,
            slice_times: vec![2.0],
            thicknesses_m: vec![0.01],
            peak_force_n: 20.0,
        };
        let m = l.score(&[missing]);
        // One of two slices counts as 30 s, and as half a unit of violation.
        assert_eq!(m.value, (2.0 + 30.0) / 2.0 + 30.0 * 0.5);
        let failed_after = Episode {
            succeeded: false,
            ..good(2.0)
        };
        assert_eq!(l.score(&[failed_after]).violation, 1.0);
    }
}
