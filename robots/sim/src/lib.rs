//! The simulated backend of sous: two Panda arms (a knife arm and a tong arm) under Cartesian
//! impedance control at 1 kHz, a phase-based cutting model, a cutting board, a Franka-like wrench
//! estimate at 100 Hz and four contact microphones synthesised at 44.1 kHz.
//!
//! It is sous's embedded default backend: everything a tree does on the real robot runs here with no
//! hardware, deterministically for a seed, much faster than real time. It also labels its own data: it
//! knows the true contact state and food ([`sous_api::Backend::ground_truth`]), which only the recorder
//! and evaluation read; monitors see the [`sous_api::Observation`] only.
//!
//! Build one from a setup file:
//!
//! ```no_run
//! use sous_api::Backend;
//! use sous_sim::{SimBackend, SimOptions};
//! let mut sim = SimBackend::from_setup_file_with(
//!     "robots/sim.ron",
//!     &SimOptions { seed: 7, food: Some("carrot".into()), ..Default::default() },
//! )?;
//! let mut obs = sous_api::Observation::default();
//! sim.observe(&mut obs)?;
//! let hold: Vec<_> = obs.arms.iter().map(|a| sous_api::ArmCommand::hold(a.pose)).collect();
//! sim.step(&hold)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Modules: [`setup`] (the `sim.ron` schema and its located errors), [`food`] (food files and drawn
//! instances), [`arm`] (impedance dynamics on the URDF chain), [`cutting`] (contact and fracture),
//! [`wrench`] (the force sensor), [`audio`] (microphone synthesis), [`scripted`] (a plain cutting
//! controller for tests and benchmarks), [`bench`] (the real-time factor).

pub mod arm;
pub mod audio;
mod backend;
pub mod bench;
pub mod cutting;
pub mod food;
pub mod package;
pub mod rng;
pub mod scripted;
pub mod setup;
pub mod wrench;

pub use backend::{FoodState, Nuisances, SimBackend, SimOptions};
pub use food::{FoodInstance, FoodLibrary, FoodSpec};
pub use package::SimPackage;
pub use setup::{Fault, FaultStream, SimError, SimSetup};
