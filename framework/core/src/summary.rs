//! The machine-readable summary of a run (`sous run … --summary FILE.json`).

use crate::executor::{EventRecord, RunReport, RunStatus};
use crate::safety::SafetyStop;
use serde::Serialize;
use sous_api::BackendInfo;
use std::collections::BTreeMap;

/// One slice cut off during the run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SliceRecord {
    /// When the slice came off (s, backend clock).
    pub t: f64,
    /// Its measured thickness (m).
    pub thickness_m: f64,
}

/// The run summary, as written to JSON.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// The tree file.
    pub tree: String,
    /// The backend.
    pub backend: String,
    /// How the run ended.
    pub status: RunStatus,
    /// The process exit code that goes with it.
    pub exit_code: u8,
    /// Backend time the run took (s).
    pub sim_time_s: f64,
    /// Wall time the run took (s).
    pub wall_time_s: f64,
    /// Control cycles.
    pub cycles: u64,
    /// Every slice, in order.
    pub slices: Vec<SliceRecord>,
    /// Every detected event.
    pub events: Vec<EventRecord>,
    /// The food a monitor recognised (blackboard key `food`), if any.
    pub food_predicted: Option<String>,
    /// The true food, when the backend knows it.
    pub food_true: Option<String>,
    /// Largest measured force per arm (N).
    pub peak_force_n: BTreeMap<String, f64>,
    /// Safety stops.
    pub safety_stops: Vec<SafetyStop>,
    /// Skills halted during the run.
    pub halts: u64,
    /// How many commands the safety envelope reshaped, per kind of limit.
    pub envelope: crate::safety::Adjustments,
    /// Leaves that failed with an error.
    pub errors: Vec<(String, String)>,
    /// The backend's own figures (a real robot's control-loop timing, its
    /// `control_command_success_rate`), by name; absent when it has none.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub backend_figures: BTreeMap<String, f64>,
}

impl RunStatus {
    /// sous's exit code for this end: 0 success, 1 the task ran and failed.
    pub fn exit_code(&self) -> u8 {
        match self {
            RunStatus::Success => 0,
            _ => 1,
        }
    }
}

/// Builds the summary of a finished run.
pub fn summarize(
    tree: &str,
    info: &BackendInfo,
    report: &RunReport,
    wall_time_s: f64,
    food_predicted: Option<String>,
) -> RunSummary {
    let peak_force_n = info
        .arms
        .iter()
        .zip(report.peak_force.iter())
        .map(|(a, f)| (a.name.clone(), *f))
        .collect();
    RunSummary {
        tree: tree.to_string(),
        backend: info.name.clone(),
        status: report.status.clone(),
        exit_code: report.status.exit_code(),
        sim_time_s: report.t_end,
        wall_time_s,
        cycles: report.cycles,
        slices: report.slices.clone(),
        events: report.events.clone(),
        food_predicted,
        food_true: report.ground_truth.as_ref().and_then(|g| g.food.clone()),
        peak_force_n,
        safety_stops: report.safety_stops.clone(),
        halts: report.halts,
        envelope: report.envelope,
        errors: report.errors.clone(),
        backend_figures: BTreeMap::new(),
    }
}
