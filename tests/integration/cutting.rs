//! The cutting trees on the simulator: `trees/cut.ron` cuts slices of the requested thickness, an
//! uncuttable food stops with a clear failure below the safety limit, and the failure branches run
//! when the simulator produces their fault.

use sous_api::Backend;
use sous_framework::build::build_tree;
use sous_framework::engine::TransitionKind;
use sous_framework::executor::{Executor, Progress, RunOptions, RunReport, RunStatus};
use sous_framework::{LoadOptions, load_tree};
use sous_sim::{SimBackend, SimOptions};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Runs `tree` (relative to the repository) on the simulator with `food` and `seed`; `each` sees every
/// cycle's simulator, time and blackboard. Returns the report, the simulator and the paths of the
/// leaves that started, in order.
pub fn run_tree(
    tree: &str,
    food: &str,
    seed: u64,
    overrides: &[(&str, &str)],
    each: impl FnMut(&SimBackend, f64, &sous_api::Blackboard),
) -> (RunReport, SimBackend, Vec<String>) {
    run_tree_until(tree, food, seed, overrides, None, each)
}

/// [`run_tree`], with a flag that halts the run once `each` sets it (as a signal does).
fn run_tree_until(
    tree: &str,
    food: &str,
    seed: u64,
    overrides: &[(&str, &str)],
    interrupt: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    mut each: impl FnMut(&SimBackend, f64, &sous_api::Blackboard),
) -> (RunReport, SimBackend, Vec<String>) {
    let sim = SimBackend::from_setup_file_with(
        root().join("robots/sim.ron"),
        &SimOptions {
            seed,
            food: Some(food.into()),
            no_audio: true,
            ..Default::default()
        },
    )
    .unwrap();
    let info = sim.info().clone();
    // The limits the robot's setup file states, as `sous run` uses them.
    let safety = sim.setup().safety.clone();
    let reg = crate::support::builtin_registry();
    let mut ov: Vec<(String, String)> = overrides
        .iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
    ov.push(("food".into(), food.into()));
    let options = LoadOptions {
        overrides: ov,
        backend: Some(info.clone()),
        ..Default::default()
    };
    let loaded = load_tree(&root().join(tree), &reg, &options).unwrap_or_else(|d| panic!("{d}"));
    let built = build_tree(&loaded, &reg, &info, &root()).unwrap_or_else(|d| panic!("{d}"));
    let paths = loaded.leaves.iter().map(|l| l.path.clone()).collect();
    let started = std::cell::RefCell::new(Vec::new());
    let mut options = RunOptions::new(240.0, safety);
    options.interrupt = interrupt;
    let mut ex = Executor::new(sim, built, paths, options)
        .unwrap()
        .with_observer(|p| {
            if let Progress::Leaf {
                transition, path, ..
            } = p
                && transition.kind == TransitionKind::Started
            {
                started.borrow_mut().push(path.to_string());
            }
        });
    while ex.step().is_none() {
        each(ex.backend(), ex.backend().now(), ex.blackboard());
    }
    let (report, sim) = ex.into_report();
    (report, sim, started.into_inner())
}

fn sous(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_sous"))
        .current_dir(root())
        .args(args)
        .output()
        .expect("sous runs")
}

fn summary(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn cut_ron_cuts_three_cucumber_slices_of_the_requested_thickness() {
    let out = crate::support::scratch().join("s.json");
    let o = sous(&[
        "run",
        "trees/cut.ron",
        "--robot",
        "robots/sim.ron",
        "--food",
        "cucumber",
        "--slices",
        "3",
        "--seed",
        "1",
        "--summary",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let s = summary(&out);
    let slices: Vec<f64> = s["slices"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["thickness_m"].as_f64().unwrap())
        .collect();
    assert_eq!(slices.len(), 3, "{slices:?}");
    for t in &slices {
        assert!(
            (t - 0.01).abs() <= 0.002,
            "slice of {:.2} mm: {slices:?}",
            t * 1e3
        );
    }
    assert!(s["safety_stops"].as_array().unwrap().is_empty());
}

#[test]
fn an_uncuttable_food_stops_with_a_clear_failure_below_the_safety_limit() {
    let out = crate::support::scratch().join("s.json");
    let o = sous(&[
        "run",
        "trees/cut.ron",
        "--robot",
        "robots/sim.ron",
        "--food",
        "corn",
        "--slices",
        "3",
        "--seed",
        "1",
        "--summary",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("the food does not give, it cannot be cut with this knife"),
        "{err}"
    );
    let s = summary(&out);
    assert_eq!(s["status"], "failure");
    assert!(
        s["safety_stops"].as_array().unwrap().is_empty(),
        "{:?}",
        s["safety_stops"]
    );
    assert!(s["slices"].as_array().unwrap().is_empty());
    let peak = s["peak_force_n"]["knife"].as_f64().unwrap();
    assert!(peak < 40.0, "peak {peak} N, the safety limit is 50 N");
    // Nothing hangs: the run ends long before its time limit.
    assert!(s["sim_time_s"].as_f64().unwrap() < 120.0);
}

#[test]
fn a_knife_that_comes_down_on_the_board_finds_the_food_again_and_retries() {
    // With a 5 N contact threshold and no soft-contact search tofu (about 0.2 N/mm) is too soft to
    // feel: the knife sinks through it onto the board. The tree takes its board-hit branch
    // (relocate, retry) until it gives up with the reason.
    let (report, _, started) = run_tree(
        "trees/cut.ron",
        "tofu",
        1,
        &[
            ("slices", "1"),
            ("contact_force", "5.0"),
            ("soft_rise", "0.0"),
        ],
        |_, _, _| {},
    );
    let relocations = started
        .iter()
        .filter(|p| p.contains("relocate/Sequence[0]"))
        .count();
    assert_eq!(relocations, 3, "{started:#?}");
    assert_eq!(report.status, RunStatus::Failure);
    assert!(
        report
            .errors
            .last()
            .unwrap()
            .1
            .contains("came down to the height of `board`"),
        "{:?}",
        report.errors
    );
    assert!(report.safety_stops.is_empty());
}

#[test]
fn a_food_that_gives_way_under_the_contact_threshold_is_found_by_its_sustained_rise() {
    // The same tofu and 5 N threshold, with the tree's soft-contact search: the rise of the knife's
    // force on the way down says the edge entered the food, and the slice is cut.
    let (report, sim, _) = run_tree(
        "trees/cut.ron",
        "tofu",
        1,
        &[("slices", "1"), ("contact_force", "5.0")],
        |_, _, _| {},
    );
    assert_eq!(report.status, RunStatus::Success, "{:?}", report.errors);
    let slices = sim.ground_truth().unwrap().slices;
    assert_eq!(slices.len(), 1, "{slices:?}");
    assert!((slices[0] - 0.01).abs() < 0.001, "{slices:?}");
}

#[test]
fn a_stalled_knife_is_pressed_in_again_before_the_tree_gives_up() {
    // The stone of a peach stops the third cut: the DMP stalls, the tree re-embeds the knife with the
    // press, and the press's verdict ends the run, below the safety limit.
    // Seed 1: seed 2's stone already stops the second cut.
    let (report, sim, started) = run_tree("trees/cut.ron", "peach", 1, &[], |_, _, _| {});
    let first_press = started
        .iter()
        .position(|p| p.ends_with("press"))
        .expect("the press branch ran");
    assert!(
        started[..first_press]
            .iter()
            .filter(|p| p.ends_with("slice_dmp"))
            .count()
            >= 3,
        "{started:#?}"
    );
    assert_eq!(report.status, RunStatus::Failure);
    assert!(report.safety_stops.is_empty());
    assert!(report.peak_force[0] < 40.0);
    assert_eq!(sim.ground_truth().unwrap().slices.len(), 2);
}

#[test]
fn chop_ron_chops_tofu_straight_down_with_the_same_skills() {
    // Seed 2: a tofu of average length. Three 15 mm chops do not fit beside the tongs on the
    // shortest ones (under about 68 mm, seeds 1 and 3), where the envelope keeps the knife off the
    // tongs and the chop stops short; chop.ron has no room check before each chop.
    let (report, sim, started) = run_tree("trees/chop.ron", "tofu", 2, &[], |_, _, _| {});
    assert_eq!(report.status, RunStatus::Success, "{:?}", report.errors);
    assert!(
        !started.iter().any(|p| p.ends_with("slice_dmp")),
        "no DMP in this style"
    );
    let slices = sim.ground_truth().unwrap().slices;
    assert_eq!(slices.len(), 3, "{slices:?}");
    for t in &slices {
        assert!(
            (t - 0.015).abs() <= 0.003,
            "slice of {:.2} mm: {slices:?}",
            t * 1e3
        );
    }
    assert!(report.peak_force[0] < 35.0);
}

#[test]
fn a_run_halted_while_slicing_ends_with_every_arm_holding_without_push() {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};
    let flag = Arc::new(AtomicBool::new(false));
    let set = Arc::clone(&flag);
    let mut slicing_since = None;
    let (report, sim, started) = run_tree_until(
        "trees/cut.ron",
        "cucumber",
        2,
        &[],
        Some(Arc::clone(&flag)),
        |sim, t, _| {
            // Halt one second into the first slice, with the knife pushed into the food.
            let knife = sim.tool_pose(0).unwrap().translation.z;
            let pushing = sim.last_commands()[0].target.translation.z < knife - 0.01;
            if pushing && slicing_since.is_none() {
                slicing_since = Some(t);
            }
            if slicing_since.is_some_and(|t0| t > t0 + 1.0) {
                set.store(true, Ordering::Relaxed);
            }
        },
    );
    assert_eq!(report.status, RunStatus::Interrupted);
    assert!(started.iter().any(|p| p.ends_with("slice_dmp")));
    assert!(slicing_since.is_some());
    // The last commands, through the envelope: the knife holds where it is, with no push and its
    // spring released (it was stretched into the food); the tongs hold where they are and keep
    // their grip on the food.
    let last = sim.last_commands();
    for (arm, cmd) in last.iter().enumerate() {
        let pose = sim.tool_pose(arm).unwrap();
        let off = (cmd.target.translation.vector - pose.translation.vector).norm();
        assert!(off < 1e-3, "arm {arm} holds {off} m off its tool: {cmd:?}");
        assert_eq!(cmd.feedforward.force.norm(), 0.0);
    }
    assert!(
        last[1].gripper.is_some_and(|g| g.force > 0.0),
        "{:?}",
        last[1]
    );
    assert!(report.peak_force[0] < 50.0);
}

#[test]
fn cut_ron_feels_tofu_and_cuts_it() {
    // Tofu gives about 0.2 N/mm: the knife must feel it before its edge cuts into it, or it comes
    // down on the board instead (the test above).
    let (report, sim, _) = run_tree("trees/cut.ron", "tofu", 2, &[("slices", "1")], |_, _, _| {});
    assert_eq!(report.status, RunStatus::Success, "{:?}", report.errors);
    let slices = sim.ground_truth().unwrap().slices;
    assert_eq!(slices.len(), 1, "{slices:?}");
    assert!((slices[0] - 0.01).abs() <= 0.001, "{slices:?}");
}

#[test]
fn the_tongs_find_the_top_of_a_tall_food_and_an_uncuttable_one_does_not_give() {
    // A spaghetti squash stands 11–13 cm tall: the tongs start above the tallest food and feel their
    // way down; the knife then presses on the rind, which does not open within the arm's budget.
    let (report, sim, started) = run_tree(
        "trees/cut.ron",
        "spaghetti_squash",
        1,
        &[("slices", "1")],
        |_, _, _| {},
    );
    assert_eq!(report.status, RunStatus::Failure);
    let last = &report.errors.last().unwrap().1;
    assert!(
        last.contains("the food does not give"),
        "{:?}",
        report.errors
    );
    assert!(
        started.iter().any(|p| p.ends_with("/press")),
        "the knife never pressed: {started:#?}"
    );
    assert!(sim.ground_truth().unwrap().slices.is_empty());
    assert!(report.safety_stops.is_empty());
}
