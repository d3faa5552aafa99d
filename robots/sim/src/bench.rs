//! The real-time factor of a full cutting episode: both arms, the cutting physics, the wrench estimate
//! and every microphone, on the calling thread.

use crate::scripted::{CutPlan, run_plan};
use crate::{SimBackend, SimError, SimOptions};
use std::path::Path;
use std::time::Instant;

/// What one benchmark episode measured.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchReport {
    /// Food cut.
    pub food: String,
    /// Simulated seconds.
    pub sim_seconds: f64,
    /// Wall-clock seconds spent stepping and observing.
    pub wall_seconds: f64,
    /// Simulated seconds per wall second.
    pub real_time_factor: f64,
    /// Slices cut.
    pub slices: usize,
    /// Microphone channels synthesised.
    pub channels: usize,
    /// Audio frames produced per channel.
    pub audio_frames: u64,
}

/// Runs one episode of `plan` on the setup at `setup` and times it.
pub fn real_time_factor(
    setup: &Path,
    options: &SimOptions,
    plan: CutPlan,
    max_seconds: f64,
) -> Result<BenchReport, SimError> {
    let mut sim = SimBackend::from_setup_file_with(setup, options)?;
    let channels = sous_api::Backend::info(&sim).mics.len();
    let mut frames = 0u64;
    let start = Instant::now();
    let sim_seconds = run_plan(&mut sim, plan, max_seconds, |_, obs| {
        frames += obs.audio.frames() as u64
    })
    .map_err(|e| SimError::Invalid {
        path: setup.to_path_buf(),
        message: e.to_string(),
    })?;
    let wall_seconds = start.elapsed().as_secs_f64();
    let gt = sous_api::Backend::ground_truth(&sim);
    Ok(BenchReport {
        food: gt
            .as_ref()
            .and_then(|g| g.food.clone())
            .unwrap_or_else(|| "none".into()),
        sim_seconds,
        wall_seconds,
        real_time_factor: sim_seconds / wall_seconds.max(1e-12),
        slices: gt.map_or(0, |g| g.slices.len()),
        channels,
        audio_frames: frames,
    })
}
