//! The slicing dynamic movement primitive: formulation, fitting from demonstrations, rollout, and its skill.
//!
//! The knife arm slices with the parameterised DMP of Kroemer and Sukhatme as used by Zhang et al.
//! ("Leveraging Multimodal Haptic Sensory Data for Robust Cutting", Humanoids 2019): one linear system
//! per axis, X (back and forth) and Z (down); Y is held. The forcing term is a minimum-jerk basis ψ0 plus
//! K Gaussians in the phase, weighted per object feature: φ0 = 1 and φ1, which per axis sets the lateral
//! amplitude (φ1ˣ) or the height displacement (φ1ᶻ). The attractor is the stroke's start, so strokes chain
//! from wherever the previous one ended.
//!
//! * [`SliceDmp`] is the model and the content of a `*.dmp.ron` file ([`SliceDmp::load`], [`SliceDmp::save`]).
//! * [`fit_slice_dmp`] learns it from demonstrations ([`Trajectory::read_csv`]) by ridge regression.
//! * [`rollout()`] reproduces it at any step; [`StrokeChain`] drives it stroke after stroke at the control
//!   rate without allocating.
//! * [`generate_demos`] makes demonstrations that imitate kinesthetic teaching.
//! * [`skill`] is the `dmp.slice_dmp` skill node ([`DmpPackage`] registers it as package `sous.dmp`).
//! * [`standard`] is the standard DMP of movement_primitives, kept to cross-check the machinery.
//!
//! ```
//! use sous_slice_dmp::{FitOptions, Phi, StrokeChain, TeachingStyle, fit_slice_dmp, generate_demos};
//!
//! let demos = generate_demos(&TeachingStyle::default(), 7, 10);
//! let fitted = fit_slice_dmp(&demos, &FitOptions::default())?;
//! let mut chain = StrokeChain::new(fitted.dmp, Phi { x: 3.0, z: 1.5 }, 0.001)?;
//! let first = chain.step();
//! assert_eq!(first.stroke, 0);
//! # Ok::<(), sous_slice_dmp::Error>(())
//! ```
//!
//! Conventions (τ as a rate, the ψ0 argument, the derivative schemes) are documented in the crate README.

pub mod basis;
pub mod csv;
pub mod dmp;
mod error;
mod file;
pub mod fit;
pub mod rollout;
pub mod skill;
pub mod standard;
pub mod teach;

pub use basis::{Basis, min_jerk};
pub use csv::Trajectory;
pub use dmp::{AxisDmp, AxisState, Dynamics, FitInfo, Phi, SliceDmp};
pub use error::Error;
pub use fit::{DemoFit, FitOptions, Fitted, Scheme, fit_slice_dmp, measure_phi};
pub use rollout::{StrokeChain, StrokeSample, rollout};
pub use skill::{DmpPackage, SliceDmpSkill};
pub use teach::{TeachingStyle, generate_demos};
