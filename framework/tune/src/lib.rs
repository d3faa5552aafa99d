//! Search of a food's slicing parameters (φ₁ˣ, φ₁ᶻ of the slicing DMP) for the fastest reliable cut,
//! as `sous tune` runs it: the machinery without the simulator, which the caller passes in as a
//! function from (parameters, seed) to an [`Episode`].
//!
//! - [`objective`]: a candidate's [`Score`] over its trials: the mean time per slice, subject to
//!   every trial cutting every slice within tolerance below the force limit; violations are
//!   penalised in proportion to their size, so that the search sees a slope, not a cliff.
//! - [`cmaes`]: CMA-ES (Hansen's defaults), seeded, in unit coordinates.
//! - [`search`]: per food, `restarts` independent CMA-ES runs ([`Unit`]s); the trials of a
//!   generation run in parallel with rayon and are reduced in index order, so one command gives the
//!   same answer on 1 or 64 threads.
//! - [`shard`]: the units split round-robin into N shards, each written to a JSON file;
//!   [`merge`] checks that files are the N shards of one search and gives exactly the answer of one
//!   machine.
//! - [`food_file`]: the answer written into the food file's `DmpParams(…)` entry with its
//!   [`sous_food::Tuning`] provenance, the rest of the file kept byte for byte.
//!
//! ```
//! use sous_tune::{Dim, Episode, FoodStart, Limits, SearchSpec, answer, run_units};
//!
//! let spec = SearchSpec {
//!     command: "example".into(),
//!     version: "0".into(),
//!     inputs: vec![],
//!     foods: vec![FoodStart {
//!         name: "carrot".into(),
//!         file: "foods/carrot.ron".into(),
//!         start: vec![1.0, 1.0],
//!     }],
//!     dims: vec![
//!         Dim { name: "phi_x".into(), lo: 0.0, hi: 6.0, decimals: 3 },
//!         Dim { name: "phi_z".into(), lo: 0.2, hi: 6.0, decimals: 3 },
//!     ],
//!     starts: vec![],
//!     restarts: 1,
//!     generations: 10,
//!     population: 6,
//!     sigma: 0.25,
//!     seeds: vec![1, 2],
//!     limits: Limits {
//!         slices: 1, thickness_m: 0.01, tolerance_m: 0.001, max_force_n: 50.0, penalty_s: 30.0,
//!     },
//! };
//! // Deeper strokes cut faster but push harder: the force limit binds.
//! let trial = |_food: &str, x: &[f64], _seed: u64| -> Result<Episode, String> {
//!     Ok(Episode {
//!         succeeded: true,
//!         slice_times: vec![10.0 / x[1]],
//!         thicknesses_m: vec![0.01],
//!         peak_force_n: 12.0 * x[1],
//!     })
//! };
//! let results = run_units(&spec, &spec.units(), &trial, &|| ())?;
//! let best = answer(&spec, &results).remove(0).after.expect("a feasible φ");
//! assert!(best.x[1] > 3.5 && 12.0 * best.x[1] < 50.0);
//! # Ok::<(), sous_tune::TuneError>(())
//! ```
//!
//! Why restarts are the unit of sharding: CMA-ES needs generation g's values before it can ask for
//! generation g + 1, so a single run cannot be split across machines without a coordinator; whole
//! runs can, and several restarts from different start points are what one wants anyway on a
//! landscape with a feasibility edge. A unit's result depends only on the spec and the unit, and the
//! answer only on the results, so N shards merged equal one machine, bit for bit, when they run the
//! same build on the same kind of machine (floating point is then reproducible).
//!
//! Limitations: the search is as good as the simulator that scores it; candidates are rounded to
//! each parameter's decimals before they are tried, so the distribution stops shrinking there; a
//! trial that cannot run at all (not one that fails) stops the search.

pub mod cmaes;
pub mod error;
pub mod food_file;
pub mod objective;
pub mod search;
pub mod shard;
pub mod space;

pub use error::{EditError, MergeError, ShardError, TuneError};
pub use objective::{Episode, Limits, Score};
pub use search::{
    Evaluated, FoodAnswer, FoodStart, Input, Origin, SearchSpec, Unit, UnitResult, answer,
    run_unit, run_units,
};
pub use shard::{Shard, ShardFile, merge};
pub use space::Dim;

/// The simulator seeds `sous tune` may use: candidates are scored on seeds 1, 2, … of this range.
pub const TUNE_SEEDS: (u64, u64) = (1, 1000);

/// The first seed of `sous bench cutting`: benchmarks measure on seeds from here on, which no tuning
/// ever saw (the ranges are disjoint by construction).
pub const BENCH_FIRST_SEED: u64 = 1001;
