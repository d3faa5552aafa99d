//! Bayesian online changepoint detection and force-gradient onsets: the tools that turn recorded
//! runs into labels for the learned contact monitors.
//!
//! The paper labels its training windows by the skill that was executing when they were recorded,
//! then refines each boundary with two detectors, because a skill switches a little after the
//! event it reacts to: online Bayesian changepoint detection (Adams & MacKay 2007, "Bayesian Online
//! Changepoint Detection", arXiv:0710.3742) on a feature stream, and force-gradient thresholding on
//! the knife's force. This crate provides both, and [`gradient::refine_boundary`] to move a coarse
//! boundary onto the nearest detected event.
//!
//! # The model
//!
//! The signal is a sequence of segments; within one, samples are i.i.d. N(μ, 1/τ) with unknown μ
//! and τ under a Normal-Gamma prior ([`NormalGamma`]: μ0, κ0, α0, β0). A new segment begins before
//! each sample with probability H = 1/λ ([`ConstantHazard`]). The run length r_t is the number of
//! samples x₁..x_t that belong to the current segment; [`Bocpd`] keeps its posterior
//! R[r, t] = P(r_t = r | x₁..x_t) and updates it with Algorithm 1:
//!
//! ```text
//! predictive  π_t^(r) = StudentT(x_t; df = 2α_r, loc = μ_r, scale = √(β_r (κ_r + 1) / (α_r κ_r)))
//! growth      R[r+1, t] = R[r, t−1] · π^(r) · (1 − H)
//! changepoint R[0, t]   = Σ_r R[r, t−1] · π^(r) · H
//! normalise   R[:, t] /= Σ R[:, t]
//! update      μ' = (κμ + x)/(κ + 1),  κ' = κ + 1,  α' = α + ½,  β' = β + κ(x − μ)² / (2(κ + 1));
//!             the prior (μ0, κ0, α0, β0) prepended for r = 0
//! ```
//!
//! Column 0 is the prior (r = 0 with probability 1), so after t observations the column has t + 1
//! entries. Two consequences of the constant hazard worth knowing: P(r_t = 0) equals H on every step
//! after the first ([`Bocpd::p_changepoint`]), and a change shows instead as the MAP run length
//! ([`Bocpd::map_run_length`]) falling back to a small value. [`changepoints`] and [`Detector`]
//! report those drops, with a minimum drop and a minimum probability to ignore small fluctuations
//! ([`ChangepointOptions`]).
//!
//! Numerics: the posterior is normalised each step in linear space (so it compares directly with
//! the reference); the Student-t is evaluated in log space with its Gamma ratio from
//! `ln Γ(α + ½) − ln Γ(α)` taken without cancellation for large α, scaled by its largest value
//! before exponentiating, with a log-space fallback when even that underflows. Non-finite
//! observations, and finite ones so extreme that the statistics would overflow, are refused with
//! an [`Error`] and leave the state untouched. For streams of 10⁵ samples and more,
//! [`Bocpd::with_max_run_length`] bounds each step to O(n): runs longer than n are folded into one
//! "n or more" run that predicts from the last n samples, so a long segment keeps a hypothesis
//! that explains it and the MAP run length settles at n instead of wandering.
//!
//! # Provenance and tests
//!
//! `tests/golden.rs` holds this crate to `golden/bocpd_golden.json`, written by
//! `golden/bocpd_crosscheck.py`: an independent numpy/scipy transcription of Algorithm 1 that matches
//! PyPI `bayesian-changepoint-detection` 0.2.dev1 exactly (max |ΔR| = 0.0) on a 300-sample signal
//! (N(0, 1)×100, N(4, 1)×100, N(−1, 0.5²)×100; λ = 100, μ0 = 0, κ0 = α0 = β0 = 1). The MAP run
//! lengths of all 301 columns are reproduced exactly, P(r_t = 0) and columns 100 and 101 to 1e-12,
//! and the changepoints at t = 101 and 201. (Other packages differ: `bocd` 0.1.2 updates β with κ,
//! and the Rust `changepoint` 0.15 is one step behind and truncates, so neither is the reference.)
//!
//! # Labelling
//!
//! ```
//! use sous_changepoint::{
//!     Bocpd, ChangepointOptions, ConstantHazard, NormalGamma, changepoints,
//!     gradient::{self, GradientParams},
//! };
//!
//! # fn main() -> Result<(), sous_changepoint::Error> {
//! // A knife's z force at 100 Hz: free motion, then contact with the board at sample 120.
//! let force: Vec<f64> = (0..200)
//!     .map(|i| if i < 120 { 0.02 * ((i % 5) as f64 - 2.0) } else { 8.0 })
//!     .collect();
//! let prior = NormalGamma { mu0: 0.0, kappa0: 1.0, alpha0: 1.0, beta0: 1.0 };
//! let mut model = Bocpd::new(prior, ConstantHazard { lambda: 200.0 })?.with_max_run_length(500)?;
//! let starts = changepoints(&mut model, &force, &ChangepointOptions::default())?
//!     .into_iter()
//!     .map(|cp| cp.start);
//! let params = GradientParams { sample_rate: 100.0, slope: 50.0, window: 0.05, min_level: 1.0 };
//! let onsets = gradient::onsets(&force, &params)?;
//! // The skill switched (the robot noticed the board) at sample 126; look 10 samples either side.
//! let boundary = gradient::refine_boundary(126, 10, starts.chain(onsets));
//! assert_eq!(boundary, Some(120));
//! # Ok(())
//! # }
//! ```
//!
//! # Limitations
//!
//! One-dimensional observations and a constant hazard only. With a bounded window the posterior of
//! runs longer than n is approximate (one sliding-window run stands for all of them) and MAP run
//! lengths saturate at n; changepoints agree with the exact posterior on the tests' signals, and
//! the posterior itself is exact to the bounds the golden test states once n exceeds the
//! segments. Every step is O(run lengths kept) with two logarithms and one exponential each.

mod bocpd;
mod detect;
mod error;
pub mod gradient;
mod special;

pub use bocpd::{Bocpd, ConstantHazard, NormalGamma};
pub use detect::{Changepoint, ChangepointOptions, Detector, changepoints};
pub use error::Error;
