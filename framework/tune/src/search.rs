//! The search: per food, `restarts` independent CMA-ES runs over the searched parameters, each
//! candidate tried on every seed, the answer the best feasible candidate of all (or the food's
//! current parameters when nothing beat them). A (food, restart) pair is a [`Unit`]: the unit of
//! parallel work and of sharding, because a CMA-ES run is sequential across its generations while
//! restarts share nothing.

use crate::cmaes::Cmaes;
use crate::error::TuneError;
use crate::objective::{Episode, Limits, Score};
use crate::space::{Dim, halton, values};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A food to tune and where its search starts: its current parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FoodStart {
    /// The food's name.
    pub name: String,
    /// The file its parameters are read from and written to, relative to the project.
    pub file: String,
    /// Its current parameters, one per dimension.
    pub start: Vec<f64>,
}

/// A file the trials read, with a hash of its content: shards that ran on other inputs are refused
/// at the merge.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Input {
    /// The path, as the command named it.
    pub path: String,
    /// FNV-1a (64 bit) of its bytes, in hex.
    pub fnv1a64: String,
}

impl Input {
    /// The input `path` with `bytes` as its content.
    pub fn new(path: &str, bytes: &[u8]) -> Input {
        Input {
            path: path.to_string(),
            fnv1a64: format!("{:016x}", fnv1a64(bytes)),
        }
    }
}

/// Everything that fixes the answer of a search. Two runs of one spec give the same answer, bit
/// for bit, on any number of threads or shards.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SearchSpec {
    /// The command, without its sharding and output flags.
    pub command: String,
    /// The version of the program that evaluates the trials.
    pub version: String,
    /// The files the trials read.
    pub inputs: Vec<Input>,
    /// The foods, in order.
    pub foods: Vec<FoodStart>,
    /// The searched parameters.
    pub dims: Vec<Dim>,
    /// Start points of restarts 1, 2, … (restart 0 starts at the food's current parameters); restarts
    /// beyond these start at points of the Halton sequence.
    pub starts: Vec<Vec<f64>>,
    /// CMA-ES runs per food.
    pub restarts: u32,
    /// Generations per run.
    pub generations: u32,
    /// Candidates per generation (λ).
    pub population: u32,
    /// Initial step size, in units of each parameter's range.
    pub sigma: f64,
    /// The simulator seeds every candidate is tried on.
    pub seeds: Vec<u64>,
    /// The constraints and the penalty.
    pub limits: Limits,
}

/// One CMA-ES run: restart `restart` of food `food`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unit {
    /// Its place in [`SearchSpec::units`].
    pub index: usize,
    /// The food.
    pub food: String,
    /// Its place in the spec's foods.
    pub food_index: usize,
    /// The restart.
    pub restart: u32,
}

/// A candidate that was tried, with its score.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluated {
    /// Its parameters, one per dimension.
    pub x: Vec<f64>,
    /// What its trials gave.
    pub score: Score,
}

/// What one unit found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UnitResult {
    /// The food.
    pub food: String,
    /// The restart.
    pub restart: u32,
    /// The food's current parameters and their score (restart 0 only).
    pub baseline: Option<Evaluated>,
    /// The best feasible candidate (lowest value; the first of equals).
    pub best: Option<Evaluated>,
    /// The candidate with the lowest value, feasible or not.
    pub lowest: Option<Evaluated>,
    /// Trials run.
    pub episodes: u64,
    /// Trials that failed or missed a constraint.
    pub failed_episodes: u64,
    /// Generations run (fewer than asked when the distribution shrank below the resolution).
    pub generations: u32,
    /// The lowest value found so far, after each generation.
    pub history: Vec<f64>,
}

/// Where a food's answer came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Origin {
    /// The food's parameters before the search: nothing beat them.
    Before,
    /// The best candidate of this restart.
    Restart(u32),
}

/// The answer for one food.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FoodAnswer {
    /// The food.
    pub food: String,
    /// Its parameters before the search.
    pub before: Vec<f64>,
    /// Their score on the search's seeds.
    pub before_score: Option<Score>,
    /// The best feasible parameters, with their score; `None` when no candidate (nor the food's
    /// current parameters) met the constraints on every seed.
    pub after: Option<Evaluated>,
    /// Where `after` came from.
    pub origin: Option<Origin>,
    /// Trials run for this food.
    pub episodes: u64,
    /// Of which failed or missed a constraint.
    pub failed_episodes: u64,
}

impl SearchSpec {
    /// The units, foods in order and each food's restarts in order.
    pub fn units(&self) -> Vec<Unit> {
        let mut out = Vec::new();
        for (food_index, f) in self.foods.iter().enumerate() {
            for restart in 0..self.restarts {
                out.push(Unit {
                    index: out.len(),
                    food: f.name.clone(),
                    food_index,
                    restart,
                });
            }
        }
        out
    }

    /// The most trials one food may take: the current parameters, then every candidate of every
    /// generation of every restart, each on every seed (fewer run when candidates repeat or a run
    /// converges early).
    pub fn max_episodes_per_food(&self) -> u64 {
        let seeds = self.seeds.len() as u64;
        seeds
            * (1 + u64::from(self.restarts)
                * u64::from(self.generations)
                * u64::from(self.population))
    }

    /// Where restart `restart` of `food` starts, in unit coordinates.
    fn start(&self, food: &FoodStart, restart: u32) -> Vec<f64> {
        let unit =
            |x: &[f64]| -> Vec<f64> { self.dims.iter().zip(x).map(|(d, &v)| d.unit(v)).collect() };
        match restart as usize {
            0 => unit(&food.start),
            r if r <= self.starts.len() => unit(&self.starts[r - 1]),
            r => halton((r - self.starts.len()) as u64, self.dims.len()),
        }
    }
}

/// The seed of a unit's CMA-ES stream: from the food's name and the restart, so that a unit draws
/// the same candidates wherever it runs.
pub fn unit_seed(food: &str, restart: u32) -> u64 {
    splitmix64(fnv1a64(food.as_bytes()) ^ splitmix64(u64::from(restart)))
}

/// Runs one unit: `evaluate(food, x, seed)` runs one trial of `food` with parameters `x` on
/// simulator seed `seed`.
/// Trials of a generation (its new candidates × the seeds) run in parallel on the current rayon
/// pool and are reduced in their listed order, so the result does not depend on the number of
/// threads. `on_episode` is called after each trial (for progress).
pub fn run_unit<E>(
    spec: &SearchSpec,
    unit: &Unit,
    evaluate: &E,
    on_episode: &(dyn Fn() + Sync),
) -> Result<UnitResult, TuneError>
where
    E: Fn(&str, &[f64], u64) -> Result<Episode, String> + Sync,
{
    let food = spec
        .foods
        .get(unit.food_index)
        .filter(|f| f.name == unit.food)
        .ok_or_else(|| TuneError::Unit {
            food: unit.food.clone(),
            index: unit.index,
        })?;
    let try_all = |xs: &[Vec<f64>]| score_batch(spec, food, xs, evaluate, on_episode);
    let mut episodes = 0u64;
    let mut failed_episodes = 0u64;
    let mut baseline = None;
    if unit.restart == 0 {
        let score = try_all(std::slice::from_ref(&food.start))?.remove(0);
        episodes += spec.seeds.len() as u64;
        failed_episodes += u64::from(score.failures);
        baseline = Some(Evaluated {
            x: food.start.clone(),
            score,
        });
    }
    let mut es = Cmaes::new(
        &spec.start(food, unit.restart),
        spec.sigma,
        spec.population as usize,
        unit_seed(&food.name, unit.restart),
    );
    // Candidates round to the parameters' resolution, so late generations repeat points: each is
    // tried once.
    let mut tried: BTreeMap<Vec<i64>, Score> = BTreeMap::new();
    let key =
        |x: &[f64]| -> Vec<i64> { spec.dims.iter().zip(x).map(|(d, &v)| d.steps(v)).collect() };
    let resolution = spec
        .dims
        .iter()
        .map(|d| 10f64.powi(-(d.decimals as i32)) / (d.hi - d.lo).max(f64::MIN_POSITIVE))
        .fold(f64::INFINITY, f64::min);
    let boundary_weight = 10.0 * spec.limits.penalty_s;
    let (mut best, mut lowest): (Option<Evaluated>, Option<Evaluated>) = (None, None);
    let mut history = Vec::new();
    let mut generations = 0;
    for _ in 0..spec.generations {
        let asked = es.ask();
        let mapped: Vec<(Vec<f64>, f64)> = asked.iter().map(|y| values(&spec.dims, y)).collect();
        let mut new: Vec<Vec<f64>> = Vec::new();
        for (x, _) in &mapped {
            let k = key(x);
            if !tried.contains_key(&k) && !new.iter().any(|n| key(n) == k) {
                new.push(x.clone());
            }
        }
        let scores = try_all(&new)?;
        episodes += (new.len() * spec.seeds.len()) as u64;
        for (x, s) in new.into_iter().zip(scores) {
            failed_episodes += u64::from(s.failures);
            let candidate = Evaluated { x, score: s };
            let better = |held: &Option<Evaluated>| {
                held.as_ref()
                    .is_none_or(|h| candidate.score.value < h.score.value)
            };
            if candidate.score.feasible && better(&best) {
                best = Some(candidate.clone());
            }
            if better(&lowest) {
                lowest = Some(candidate.clone());
            }
            tried.insert(key(&candidate.x), candidate.score);
        }
        let fitness: Vec<f64> = mapped
            .iter()
            .map(|(x, outside)| tried[&key(x)].value + boundary_weight * outside)
            .collect();
        es.tell(&fitness);
        generations += 1;
        if let Some(l) = &lowest {
            history.push(l.score.value);
        }
        if es.spread() < 0.5 * resolution {
            break;
        }
    }
    Ok(UnitResult {
        food: food.name.clone(),
        restart: unit.restart,
        baseline,
        best,
        lowest,
        episodes,
        failed_episodes,
        generations,
        history,
    })
}

/// The scores of candidates `xs` of `food`, each tried on every seed of the spec. The trials
/// (candidates × seeds) run in parallel on the current rayon pool and are collected in that order
/// before anything is scored, so the scores do not depend on the number of threads.
fn score_batch<E>(
    spec: &SearchSpec,
    food: &FoodStart,
    xs: &[Vec<f64>],
    evaluate: &E,
    on_episode: &(dyn Fn() + Sync),
) -> Result<Vec<Score>, TuneError>
where
    E: Fn(&str, &[f64], u64) -> Result<Episode, String> + Sync,
{
    if spec.seeds.is_empty() {
        // No trial: every candidate scores as infeasible, one score per candidate all the same.
        return Ok(xs.iter().map(|_| spec.limits.score(&[])).collect());
    }
    let pairs: Vec<(usize, u64)> = (0..xs.len())
        .flat_map(|i| spec.seeds.iter().map(move |&s| (i, s)))
        .collect();
    let episodes: Vec<Episode> = pairs
        .par_iter()
        .map(|&(i, seed)| {
            let e = evaluate(&food.name, &xs[i], seed).map_err(|message| TuneError::Trial {
                food: food.name.clone(),
                seed,
                x: xs[i].clone(),
                message,
            });
            on_episode();
            e
        })
        .collect::<Result<_, _>>()?;
    Ok(episodes
        .chunks(spec.seeds.len().max(1))
        .map(|trials| spec.limits.score(trials))
        .collect())
}

/// Runs `units` (all of a spec's, or a shard's), in parallel with each other and within each, on the
/// current rayon pool; the results are in the order of `units`.
pub fn run_units<E>(
    spec: &SearchSpec,
    units: &[Unit],
    evaluate: &E,
    on_episode: &(dyn Fn() + Sync),
) -> Result<Vec<UnitResult>, TuneError>
where
    E: Fn(&str, &[f64], u64) -> Result<Episode, String> + Sync,
{
    units
        .par_iter()
        .map(|u| run_unit(spec, u, evaluate, on_episode))
        .collect()
}

/// The answer per food, from the results of all units (in any order): the lowest value among the
/// food's current parameters and each restart's best, when feasible; the first of equals, the current
/// parameters first, then by restart.
pub fn answer(spec: &SearchSpec, results: &[UnitResult]) -> Vec<FoodAnswer> {
    spec.foods
        .iter()
        .map(|f| {
            let mut mine: Vec<&UnitResult> = results.iter().filter(|r| r.food == f.name).collect();
            mine.sort_by_key(|r| r.restart);
            let before = mine.iter().find_map(|r| r.baseline.as_ref());
            let mut after: Option<(Evaluated, Origin)> = None;
            let candidates = before
                .filter(|b| b.score.feasible)
                .map(|b| (b, Origin::Before))
                .into_iter()
                .chain(
                    mine.iter()
                        .filter_map(|r| r.best.as_ref().map(|b| (b, Origin::Restart(r.restart)))),
                );
            for (c, origin) in candidates {
                if after
                    .as_ref()
                    .is_none_or(|(a, _)| c.score.value < a.score.value)
                {
                    after = Some((c.clone(), origin));
                }
            }
            FoodAnswer {
                food: f.name.clone(),
                before: f.start.clone(),
                before_score: before.map(|b| b.score.clone()),
                origin: after.as_ref().map(|(_, o)| *o),
                after: after.map(|(a, _)| a),
                episodes: mine.iter().map(|r| r.episodes).sum(),
                failed_episodes: mine.iter().map(|r| r.failed_episodes).sum(),
            }
        })
        .collect()
}

/// FNV-1a, 64 bit: a stable hash of a file's bytes or a name (not for security).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// SplitMix64's finaliser: spreads nearby integers over the whole range.
fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A spec over a made-up two-parameter problem.
    pub(crate) fn spec(restarts: u32) -> SearchSpec {
        SearchSpec {
            command: "test".into(),
            version: "0".into(),
            inputs: vec![Input::new("foods/carrot.ron", b"carrot")],
            foods: vec![
                FoodStart {
                    name: "carrot".into(),
                    file: "foods/carrot.ron".into(),
                    start: vec![1.0, 2.5],
                },
                FoodStart {
                    name: "kiwi".into(),
                    file: "foods/kiwi.ron".into(),
                    start: vec![1.5, 1.0],
                },
            ],
            dims: vec![
                Dim {
                    name: "phi_x".into(),
                    lo: 0.0,
                    hi: 6.0,
                    decimals: 3,
                },
                Dim {
                    name: "phi_z".into(),
                    lo: 0.2,
                    hi: 6.0,
                    decimals: 3,
                },
            ],
            starts: vec![vec![3.0, 1.4]],
            restarts,
            generations: 6,
            population: 6,
            sigma: 0.25,
            seeds: vec![1, 2],
            limits: Limits {
                slices: 1,
                thickness_m: 0.01,
                tolerance_m: 0.001,
                max_force_n: 50.0,
                penalty_s: 30.0,
            },
        }
    }

    /// A stand-in for the simulator: faster with deeper strokes, over the force limit beyond
    /// φz = 4 + seed/10, a little noise from the seed.
    pub(crate) fn fake(_food: &str, x: &[f64], seed: u64) -> Result<Episode, String> {
        let force = 10.0 * x[1] + x[0] - seed as f64;
        Ok(Episode {
            succeeded: force < 50.0,
            slice_times: vec![10.0 / (x[1] + 0.2 * x[0]) + 0.01 * seed as f64],
            thicknesses_m: vec![0.01],
            peak_force_n: force,
        })
    }

    #[test]
    fn the_answer_is_feasible_and_better_than_the_start() {
        let s = spec(2);
        let results = run_units(&s, &s.units(), &fake, &|| ()).unwrap();
        let answers = answer(&s, &results);
        assert_eq!(answers.len(), 2);
        for a in &answers {
            let after = a.after.as_ref().unwrap();
            let before = a.before_score.as_ref().unwrap();
            assert!(after.score.feasible);
            assert!(after.score.value < before.value, "{a:?}");
            // The force constraint binds: the answer sits just below it.
            let (x, z) = (after.x[0], after.x[1]);
            assert!(10.0 * z + x - 2.0 < 50.0 && 10.0 * z + x > 44.0, "{a:?}");
            assert!(a.episodes <= s.max_episodes_per_food());
        }
    }

    #[test]
    fn the_number_of_threads_does_not_change_the_result() {
        let s = spec(2);
        let on = |n| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .unwrap()
                .install(|| run_units(&s, &s.units(), &fake, &|| ()).unwrap())
        };
        assert_eq!(on(1), on(4));
    }

    #[test]
    fn a_foreign_unit_is_refused_and_no_seeds_means_nothing_feasible() {
        let s = spec(1);
        let mut u = s.units().remove(0);
        u.food = "kiwi".into();
        let e = run_unit(&s, &u, &fake, &|| ()).unwrap_err();
        assert!(matches!(e, TuneError::Unit { index: 0, .. }), "{e}");
        let none = SearchSpec {
            seeds: vec![],
            ..s.clone()
        };
        let results = run_units(&none, &none.units(), &fake, &|| ()).unwrap();
        assert!(answer(&none, &results).iter().all(|a| a.after.is_none()));
    }

    #[test]
    fn unit_seeds_differ_by_food_and_restart() {
        assert_ne!(unit_seed("carrot", 0), unit_seed("carrot", 1));
        assert_ne!(unit_seed("carrot", 0), unit_seed("kiwi", 0));
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
    }
}
