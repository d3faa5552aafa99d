//! The robot a setup file describes, found through the backend registry.

/// The default setup file: the simulator.
pub const DEFAULT_SETUP: &str = "robots/sim.ron";
