//! The value parsers of every numeric (and food-name) flag of sous: each value is finite and within
//! a documented physical range (`docs/inputs.md`), or clap refuses it with a message that names the
//! flag and the range, and sous exits with code 2 before anything is read or moves.

use std::fmt::Display;
use std::str::FromStr;

/// Slices of one run (`--slices`): a 0.5 m food cut into 1 mm slices is 500.
pub const SLICES: (u32, u32) = (1, 500);
/// Slice thickness (`--thickness`, m): 1 mm to the longest food (0.5 m).
pub const THICKNESS: (f64, f64) = (0.001, 0.5);
/// Slicing DMP features φ1ˣ, φ1ᶻ (`--phi-x`, `--phi-z`, cm): half a 20 cm knife edge each way.
pub const PHI_CM: (f64, f64) = (-10.0, 10.0);
/// Rollout step (`--dt`, s): 100 kHz to 10 Hz.
pub const DT: (f64, f64) = (1e-5, 0.1);
/// Chained strokes of a rollout (`--strokes`).
pub const STROKES: (u32, u32) = (1, 1000);
/// Gaussian basis functions of a fit (`--gaussians`).
pub const GAUSSIANS: (usize, usize) = (2, 100);
/// Ridge regularisation of a fit (`--lambda`).
pub const LAMBDA: (f64, f64) = (0.0, 1e6);
/// Demonstrations written by `dmp demo` (`--count`).
pub const DEMOS: (usize, usize) = (1, 100);
/// A joint value of `sous fk --q` (rad or m): two turns of a revolute joint, 12.6 m of a prismatic one.
pub const JOINT: (f64, f64) = (-4.0 * std::f64::consts::PI, 4.0 * std::f64::consts::PI);
/// Feature window and hop (`--window`, `--hop`, s): from two samples (one for a hop) at 44.1 kHz
/// to a minute.
pub const WINDOW_S: (f64, f64) = (2.0 / 44_100.0, 60.0);
/// Hop between feature windows (`--hop`, s).
pub const HOP_S: (f64, f64) = (1.0 / 44_100.0, 60.0);
/// Leaves of a benchmark tree (`bench tree --nodes`).
pub const BENCH_NODES: (usize, usize) = (1, 10_000);
/// Ticks per benchmark repeat (`--ticks`).
pub const BENCH_TICKS: (usize, usize) = (1, 10_000_000);
/// Benchmark repeats (`--repeats`).
pub const BENCH_REPEATS: (usize, usize) = (1, 100);
/// Episodes of `bench sim` (`--runs`) and trials per food of `bench cutting` (`--trials`).
pub const BENCH_RUNS: (u64, u64) = (1, 1000);
/// A run's time limit (`sous run --max-time`, s of robot time): above 0, at most a day.
pub const MAX_TIME: (f64, f64) = (1e-3, sous_framework::executor::MAX_RUN_TIME);
/// Rotation size of a recording (`sous run --record-max-mb`, 10⁶ bytes): a file must hold a chunk of
/// a few cycles; at most 1 TB.
pub const RECORD_MAX_MB: (u64, u64) = (1, 1_000_000);
/// Slices per benchmark episode (`bench sim --slices`, `bench cutting --slices`).
pub const BENCH_SLICES: (u32, u32) = (1, 100);
/// Seeds each candidate of `sous tune` is tried on (`--seeds`): seeds 1 to N, far below the
/// benchmark's first seed.
pub const TUNE_SEEDS: (u64, u64) = (1, 100);
/// CMA-ES runs per food (`tune --restarts`).
pub const RESTARTS: (u32, u32) = (1, 64);
/// Generations per CMA-ES run (`tune --generations`).
pub const GENERATIONS: (u32, u32) = (1, 500);
/// Candidates per generation (`tune --population`): CMA-ES needs two to rank.
pub const POPULATION: (u32, u32) = (2, 256);
/// Worker threads (`tune --threads`, `bench cutting --threads`).
pub const THREADS: (usize, usize) = (1, 1024);

/// Seeds of `sous collect --seeds` (`A-B` or `N` for 1..=N): at most this many in one collection.
pub const COLLECT_SEEDS: u64 = 100_000;
/// Window of `sous collect --window` (s): a few STFT frames to a second.
pub const COLLECT_WINDOW_S: (f64, f64) = (0.02, 1.0);
/// Hop of `sous collect --hop` (s): one cycle of a 1 kHz robot to a second.
pub const COLLECT_HOP_S: (f64, f64) = (0.001, 1.0);

/// A finite number within `[min, max]`.
fn float(s: &str, (min, max): (f64, f64), unit: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number"))?;
    if v.is_finite() && v >= min && v <= max {
        Ok(v)
    } else {
        Err(format!(
            "must be a finite number within {min}..={max}{unit}, got {s}"
        ))
    }
}

/// A whole number within `[min, max]`.
fn whole<T: FromStr + PartialOrd + Display + Copy>(
    s: &str,
    (min, max): (T, T),
) -> Result<T, String> {
    let v: T = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a whole number within {min}..={max}"))?;
    if v >= min && v <= max {
        Ok(v)
    } else {
        Err(format!(
            "must be a whole number within {min}..={max}, got {s}"
        ))
    }
}

/// `--slices`.
pub fn slices(s: &str) -> Result<u32, String> {
    whole(s, SLICES)
}

/// `--thickness` (m).
pub fn thickness(s: &str) -> Result<f64, String> {
    float(s, THICKNESS, " m")
}

/// `--phi-x`, `--phi-z` (cm).
pub fn phi_cm(s: &str) -> Result<f64, String> {
    float(s, PHI_CM, " cm")
}

/// `--dt` (s).
pub fn dt(s: &str) -> Result<f64, String> {
    float(s, DT, " s")
}

/// `--strokes`.
pub fn strokes(s: &str) -> Result<u32, String> {
    whole(s, STROKES)
}

/// `--gaussians`.
pub fn gaussians(s: &str) -> Result<usize, String> {
    whole(s, GAUSSIANS)
}

/// `--lambda`.
pub fn lambda(s: &str) -> Result<f64, String> {
    float(s, LAMBDA, "")
}

/// `dmp demo --count`.
pub fn demos(s: &str) -> Result<usize, String> {
    whole(s, DEMOS)
}

/// One joint value of `fk --q` (rad or m).
pub fn joint(s: &str) -> Result<f64, String> {
    float(s, JOINT, " (rad or m)")
}

/// `features --window` (s).
pub fn window(s: &str) -> Result<f64, String> {
    float(s, WINDOW_S, " s")
}

/// `features --hop` (s).
pub fn hop(s: &str) -> Result<f64, String> {
    float(s, HOP_S, " s")
}

/// `bench tree --nodes`.
pub fn bench_nodes(s: &str) -> Result<usize, String> {
    whole(s, BENCH_NODES)
}

/// `bench tree --ticks`.
pub fn bench_ticks(s: &str) -> Result<usize, String> {
    whole(s, BENCH_TICKS)
}

/// `bench tree --repeats`.
pub fn bench_repeats(s: &str) -> Result<usize, String> {
    whole(s, BENCH_REPEATS)
}

/// `run --max-time`.
pub fn max_time(s: &str) -> Result<f64, String> {
    float(s, MAX_TIME, " s")
}

/// `run --record-max-mb`.
pub fn record_max_mb(s: &str) -> Result<u64, String> {
    whole(s, RECORD_MAX_MB)
}

/// `bench sim --runs`, `bench cutting --trials`.
pub fn bench_runs(s: &str) -> Result<u64, String> {
    whole(s, BENCH_RUNS)
}

/// `bench sim --slices`, `bench cutting --slices`.
pub fn bench_slices(s: &str) -> Result<u32, String> {
    whole(s, BENCH_SLICES)
}

/// `tune --seeds`.
pub fn tune_seeds(s: &str) -> Result<u64, String> {
    whole(s, TUNE_SEEDS)
}

/// `tune --restarts`.
pub fn restarts(s: &str) -> Result<u32, String> {
    whole(s, RESTARTS)
}

/// `tune --generations`.
pub fn generations(s: &str) -> Result<u32, String> {
    whole(s, GENERATIONS)
}

/// `tune --population`.
pub fn population(s: &str) -> Result<u32, String> {
    whole(s, POPULATION)
}

/// `tune --threads`, `bench cutting --threads`.
pub fn threads(s: &str) -> Result<usize, String> {
    whole(s, THREADS)
}

/// `collect --seeds A-B` (inclusive) or `N` (1..=N).
pub fn seed_range(s: &str) -> Result<std::ops::RangeInclusive<u64>, String> {
    let t = s.trim();
    let (a, b) = match t.split_once('-') {
        Some((a, b)) => (a.trim(), b.trim()),
        None => ("1", t),
    };
    let parse = |x: &str| -> Result<u64, String> {
        x.parse()
            .map_err(|_| format!("`{s}` is not a seed range: expected A-B or N (whole numbers)"))
    };
    let (a, b) = (parse(a)?, parse(b)?);
    if a > b || b == 0 {
        return Err(format!("`{s}`: the range is empty"));
    }
    if b - a >= COLLECT_SEEDS {
        return Err(format!(
            "`{s}`: at most {COLLECT_SEEDS} seeds in one collection"
        ));
    }
    Ok(a..=b)
}

/// `train --validation-seeds A-B` (inclusive) or `S` (that seed alone).
pub fn held_out_seeds(s: &str) -> Result<std::ops::RangeInclusive<u64>, String> {
    match s.trim().parse::<u64>() {
        Ok(one) => Ok(one..=one),
        Err(_) => seed_range(s),
    }
}

/// `train --validation`: a fraction of the rows in [0, 1) (0 for no validation).
pub fn validation_fraction(s: &str) -> Result<f32, String> {
    let v = float(s, (0.0, 0.95), "")?;
    Ok(v as f32)
}

/// `collect --window` (s).
pub fn collect_window(s: &str) -> Result<f64, String> {
    float(s, COLLECT_WINDOW_S, " s")
}

/// `collect --hop` (s).
pub fn collect_hop(s: &str) -> Result<f64, String> {
    float(s, COLLECT_HOP_S, " s")
}

/// `tune --shard K/N`.
pub fn shard(s: &str) -> Result<sous_tune::Shard, String> {
    s.parse().map_err(|e: sous_tune::ShardError| e.to_string())
}

/// A food name (`--food`, `bench cutting --foods`): it names the file `foods/<name>.ron`, so it is
/// a plain class name of 1 to 64 lowercase letters, digits and `_`, never a path.
pub fn food(s: &str) -> Result<String, String> {
    sous_sim::setup::food_name("it", s)?;
    Ok(s.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seed_ranges_are_inclusive_and_refuse_empty_or_huge_ones() {
        assert_eq!(seed_range("3-5"), Ok(3..=5));
        assert_eq!(seed_range("4"), Ok(1..=4));
        assert_eq!(seed_range(" 7 - 7 "), Ok(7..=7));
        assert_eq!(held_out_seeds("3"), Ok(3..=3));
        assert_eq!(held_out_seeds("3-4"), Ok(3..=4));
        for bad in ["5-3", "0", "x", "1-", "-3", "1-200000"] {
            assert!(seed_range(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn values_outside_their_range_are_refused_naming_it() {
        assert_eq!(thickness("0.01"), Ok(0.01));
        for bad in ["-0.01", "1e300", "NaN", "inf", "0", "x"] {
            assert!(thickness(bad).is_err(), "{bad}");
        }
        assert_eq!(
            thickness("1e300"),
            Err("must be a finite number within 0.001..=0.5 m, got 1e300".into())
        );
        assert!(dt("1e-300").is_err() && strokes("0").is_err() && strokes("4294967295").is_err());
        assert!(bench_nodes("0").is_err() && gaussians("1000000").is_err());
        assert!(slices("-1").is_err() && slices("501").is_err() && slices("3") == Ok(3));
        assert!(food("cucumber").is_ok() && food("../etc/passwd").is_err() && food("").is_err());
    }
}
