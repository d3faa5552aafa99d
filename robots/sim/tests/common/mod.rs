//! Shared set-up of the simulator's tests: the repository's own setup and food files.
#![allow(dead_code, reason = "each test file uses a different part")]

use sous_sim::scripted::{CutPlan, run_plan};
use sous_sim::{SimBackend, SimOptions};
use std::path::PathBuf;

pub fn setup_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../sim.ron")
}

pub fn sim(food: &str, seed: u64, audio: bool) -> SimBackend {
    SimBackend::from_setup_file_with(
        setup_path(),
        &SimOptions {
            seed,
            food: Some(food.into()),
            no_audio: !audio,
            ..Default::default()
        },
    )
    .expect("the repository's setup builds")
}

/// What a straight push cut (no sawing) did.
#[derive(Debug, Clone)]
pub struct PushCut {
    pub slices: Vec<f64>,
    pub peak_force: f64,
    /// Largest downward force the food put on the knife (N).
    pub peak_down: f64,
    pub min_knife_z: f64,
    pub board_top: f64,
}

pub fn push_cut(
    food: &str,
    seed: u64,
    stiffness: f64,
    lead: f64,
    saw: f64,
    timeout: f64,
) -> PushCut {
    push_cut_at(food, seed, stiffness, lead, saw, timeout, None)
}

/// A push cut `thickness` from the cut end (a quarter of the food, at most 2 cm, when `None`).
pub fn push_cut_at(
    food: &str,
    seed: u64,
    stiffness: f64,
    lead: f64,
    saw: f64,
    timeout: f64,
    thickness: Option<f64>,
) -> PushCut {
    let mut s = sim(food, seed, false);
    let st = s.food_state().expect("food");
    let thickness = thickness.unwrap_or((0.25 * st.food.length).min(0.02));
    let plan = CutPlan {
        thickness,
        slices: 1,
        saw_amplitude: saw,
        stiffness,
        max_lead: lead,
        slice_timeout: timeout,
        ..CutPlan::default()
    };
    let mut min_z = f64::INFINITY;
    let mut peak: f64 = 0.0;
    let mut down: f64 = 0.0;
    let ki = s.knife_arm();
    run_plan(&mut s, plan, 40.0, |sim, obs| {
        min_z = min_z.min(obs.arms[ki].pose.translation.z);
        if sim.knife_report().board_normal == 0.0 {
            let f = sim.true_contact_force(ki).unwrap_or_default();
            peak = peak.max(f.norm());
            down = down.max(f.z);
        }
    })
    .expect("steps");
    let gt = sous_api::Backend::ground_truth(&s).expect("ground truth");
    PushCut {
        slices: gt.slices,
        peak_force: peak,
        peak_down: down,
        min_knife_z: min_z,
        board_top: st.board_top,
    }
}
