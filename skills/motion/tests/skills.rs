//! The motion skills on the scripted backend: each skill's termination (contact per axis, travel
//! limit, arrival, pressing), the minimum-jerk profile's endpoints and smoothness, and halting.

#![allow(
    clippy::unwrap_used,
    reason = "a test fails loudly, with its location, on an unexpected error"
)]

use sous_api::nalgebra::Vector3;
use sous_api::{ArmCommand, Backend, BackendError, BackendInfo, Observation};
use sous_framework::build::build_tree;
use sous_framework::executor::{Executor, RunOptions, RunReport, RunStatus};
use sous_framework::scripted::{ScriptedBackend, Wall};
use sous_framework::{LoadOptions, Origin, Registry, load_tree};
use sous_skills_motion::MotionPackage;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// The scripted backend, optionally claiming the robot's own contact flags.
struct Rig {
    inner: ScriptedBackend,
    info: BackendInfo,
    /// Amplitude (N) of white noise on the knife's x force, as on a wrench estimate.
    noise: f64,
    /// A block too soft to push back more than a constant force: below `top` (m) the knife's z
    /// force rises by `force` (N), as a knife's edge cutting into tofu feels it.
    soft: Option<SoftBlock>,
    /// White noise (N) on the knife's z force, and a drift (N per metre of descent from z = 0.3 m)
    /// as the pose-dependent bias of a wrench estimate gives a long move.
    noise_z: f64,
    drift_z: f64,
}

#[derive(Clone, Copy)]
struct SoftBlock {
    top: f64,
    force: f64,
}

impl Rig {
    fn new(flags: bool) -> Self {
        let inner = ScriptedBackend::bimanual();
        let mut info = inner.info().clone();
        info.capabilities.contact_flags = flags;
        Rig {
            inner,
            info,
            noise: 0.0,
            soft: None,
            noise_z: 0.0,
            drift_z: 0.0,
        }
    }
}

impl Backend for Rig {
    fn info(&self) -> &BackendInfo {
        &self.info
    }
    fn now(&self) -> f64 {
        self.inner.now()
    }
    fn observe(&mut self, out: &mut Observation) -> Result<(), BackendError> {
        self.inner.observe(out)?;
        // Uniform in ±noise, a hash of the sample's time, so that each sample has its own.
        let knife = &mut out.arms[0];
        let u = ((knife.wrench_t * 1e3).sin() * 43758.5453).fract().abs();
        knife.wrench.force.x += self.noise * (2.0 * u - 1.0);
        let v = ((knife.wrench_t * 1e3 + 0.5).sin() * 24634.6345)
            .fract()
            .abs();
        let z = knife.pose.translation.vector.z;
        knife.wrench.force.z += self.noise_z * (2.0 * v - 1.0) + self.drift_z * (0.3 - z);
        if let Some(b) = self.soft
            && z < b.top
        {
            knife.wrench.force.z += b.force;
        }
        Ok(())
    }
    fn step(&mut self, commands: &[ArmCommand]) -> Result<(), BackendError> {
        self.inner.step(commands)
    }
}

/// One cycle as the test sees it: time, knife command, knife position, tong command.
struct Cycle {
    t: f64,
    knife: ArmCommand,
    knife_at: Vector3<f64>,
    tong: ArmCommand,
}

struct Run {
    status: RunStatus,
    report: RunReport,
    cycles: Vec<Cycle>,
    food_held: Option<bool>,
    /// The pose stored at `cut`, if any.
    cut: Option<Vector3<f64>>,
}

fn run(root: &str, walls: &[Wall], flags: bool, max_time: f64) -> Run {
    run_noisy(root, walls, flags, max_time, 0.0)
}

fn run_noisy(root: &str, walls: &[Wall], flags: bool, max_time: f64, noise: f64) -> Run {
    let mut rig = Rig::new(flags);
    rig.noise = noise;
    rig.inner.walls.extend_from_slice(walls);
    run_rig(root, rig, max_time)
}

fn run_rig(root: &str, rig: Rig, max_time: f64) -> Run {
    let mut registry = Registry::with_core();
    registry
        .add_package(
            &MotionPackage,
            Origin::Builtin {
                package: "sous.motion".into(),
            },
        )
        .unwrap();
    let dir = std::env::temp_dir().join(format!(
        "sous-motion-{}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::SeqCst)
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let path: PathBuf = dir.join("t.ron");
    std::fs::write(
        &path,
        format!("Tree(requires: [\"sous.motion\"], root: {root})"),
    )
    .unwrap();
    let info = rig.info().clone();
    let tree = load_tree(
        &path,
        &registry,
        &LoadOptions {
            backend: Some(info.clone()),
            ..Default::default()
        },
    )
    .unwrap_or_else(|d| panic!("{d}"));
    let built = build_tree(&tree, &registry, &info, &dir).unwrap_or_else(|d| panic!("{d}"));
    let paths = tree.leaves.iter().map(|l| l.path.clone()).collect();
    let mut ex = Executor::new(
        rig,
        built,
        paths,
        RunOptions::new(max_time, sous_api::SafetyLimits::reference()),
    )
    .unwrap();
    let mut cycles = Vec::new();
    let status = loop {
        let end = ex.step();
        cycles.push(Cycle {
            t: ex.observation().t,
            knife: ex.commands()[0],
            knife_at: ex.observation().arms[0].pose.translation.vector,
            tong: ex.commands()[1],
        });
        if let Some(s) = end {
            break s;
        }
    };
    let food_held = ex
        .blackboard()
        .key("food_held")
        .and_then(|k| match ex.blackboard().get(k) {
            Some(sous_api::Value::Bool(b)) => Some(*b),
            _ => None,
        });
    let cut = ex
        .blackboard()
        .key("cut")
        .and_then(|k| match ex.blackboard().get(k) {
            Some(sous_api::Value::Pose(p)) => Some(p.translation.vector),
            _ => None,
        });
    let (report, _) = ex.into_report();
    Run {
        status,
        report,
        cycles,
        food_held,
        cut,
    }
}

fn floor(z: f64) -> Wall {
    Wall {
        arm: 0,
        axis: 2,
        position: z,
        sign: -1.0,
        stiffness: 20000.0,
    }
}

fn last_error(r: &Run) -> String {
    r.report
        .errors
        .last()
        .map(|e| e.1.clone())
        .unwrap_or_default()
}

#[test]
fn move_until_contact_stops_on_a_z_contact_and_holds_where_it_touched() {
    let r = run(
        r#"Skill("move_until_contact", (direction: (0.0, 0.0, -1.0), speed: 0.05, thresholds: (0.0, 0.0, 3.0), max_travel: 0.2))"#,
        &[floor(0.25)],
        false,
        10.0,
    );
    assert_eq!(r.status, RunStatus::Success, "{:?}", r.report.errors);
    let end = r.cycles.last().unwrap();
    assert!(
        (end.knife_at.z - 0.25).abs() < 0.002,
        "stopped at z = {}",
        end.knife_at.z
    );
    // It holds where it was measured instead of pushing on.
    assert_eq!(end.knife.target.translation.vector, end.knife_at);
    // 50 mm at 50 mm/s, plus detection: well under the 4 s that 200 mm would take.
    assert!(end.t < 1.5, "took {} s", end.t);
}

#[test]
fn move_until_contact_watches_only_the_axes_it_is_given() {
    let wall_x = Wall {
        arm: 0,
        axis: 0,
        position: 0.47,
        sign: -1.0,
        stiffness: 20000.0,
    };
    let left = |thresholds: &str| {
        format!(
            r#"Skill("move_until_contact", (direction: (-1.0, 0.0, 0.0), speed: 0.05, thresholds: {thresholds}, max_travel: 0.06))"#
        )
    };
    let x = run(&left("(3.0, 0.0, 0.0)"), &[wall_x], false, 10.0);
    assert_eq!(x.status, RunStatus::Success, "{:?}", x.report.errors);
    assert!((x.cycles.last().unwrap().knife_at.x - 0.47).abs() < 0.002);
    // The same wall is not a contact for a move that watches z only: it runs to its travel limit.
    let z = run(&left("(0.0, 0.0, 3.0)"), &[wall_x], false, 10.0);
    assert_eq!(z.status, RunStatus::Failure);
    assert!(
        last_error(&z).contains("no contact within 60.0 mm of travel"),
        "{}",
        last_error(&z)
    );
}

#[test]
fn move_until_contact_fails_after_its_maximum_travel_and_holds_still() {
    let r = run(
        r#"Skill("move_until_contact", (direction: (0.0, 0.0, -1.0), speed: 0.05, max_travel: 0.03))"#,
        &[],
        false,
        10.0,
    );
    assert_eq!(r.status, RunStatus::Failure);
    assert_eq!(
        last_error(&r),
        "the knife arm found no contact within 30.0 mm of travel"
    );
    let end = r.cycles.last().unwrap();
    assert_eq!(
        end.knife.target.translation.vector, end.knife_at,
        "held at its measured pose"
    );
    assert!(
        0.3 - end.knife_at.z < 0.031,
        "went {} m",
        0.3 - end.knife_at.z
    );
}

#[test]
fn move_until_contact_uses_the_robots_contact_flags_where_the_backend_has_them() {
    // Thresholds far above what the wall pushes: only the robot's flags (|f| > 1 N here) can stop it.
    let tree = r#"Skill("move_until_contact", (direction: (0.0, 0.0, -1.0), speed: 0.02, thresholds: (0.0, 0.0, 500.0), max_travel: 0.08))"#;
    let with = run(tree, &[floor(0.27)], true, 10.0);
    assert_eq!(with.status, RunStatus::Success, "{:?}", with.report.errors);
    let without = run(tree, &[floor(0.27)], false, 10.0);
    assert_eq!(without.status, RunStatus::Failure);
}

#[test]
fn the_onset_of_a_soft_contact_is_its_surface_through_a_noisy_force() {
    // A soft food's end (0.15 N/mm, an old tomato's) met from the side at 10 mm/s through ±0.25 N
    // of noise: the force wanders in and out of the 0.3 N noise band for millimetres, and the
    // baseline follows it there, before the force clearly rises.
    for (stiffness, noise) in [(150.0, 0.25), (150.0, 0.05), (2000.0, 0.1)] {
        let wall = Wall {
            arm: 0,
            axis: 0,
            position: 0.45,
            sign: -1.0,
            stiffness,
        };
        let r = run_noisy(
            r#"Skill("move_until_contact", (direction: (-1.0, 0.0, 0.0), speed: 0.01, thresholds: (1.5, 0.0, 0.0), max_travel: 0.1, store: "cut"))"#,
            &[wall],
            false,
            15.0,
            noise,
        );
        assert_eq!(r.status, RunStatus::Success, "{}", last_error(&r));
        let cut = r.cut.expect("the onset is stored");
        assert!(
            (cut.x - 0.45).abs() < 0.0003,
            "{stiffness} N/m, ±{noise} N: onset at x {}",
            cut.x
        );
    }
}

#[test]
fn a_food_too_soft_for_the_threshold_is_found_by_the_sustained_rise_of_its_force() {
    // A knife coming down at 20 mm/s into a block that resists with 0.5 N, half the 1 N threshold,
    // through ±0.25 N of noise and a drift of 2 N per metre of descent.
    let tree = |soft_rise: f64| {
        format!(
            r#"Skill("move_until_contact", (direction: (0.0, 0.0, -1.0), speed: 0.02, thresholds: (0.0, 0.0, 1.0), max_travel: 0.08, store: "cut", soft_rise: {soft_rise}))"#
        )
    };
    let rig = |force: f64, drift: f64| {
        let mut rig = Rig::new(false);
        rig.noise_z = 0.25;
        rig.drift_z = drift;
        rig.soft = Some(SoftBlock { top: 0.26, force });
        rig
    };
    let found = run_rig(&tree(0.3), rig(0.5, 2.0), 10.0);
    assert_eq!(found.status, RunStatus::Success, "{}", last_error(&found));
    let cut = found.cut.expect("the onset is stored");
    assert!((cut.z - 0.26).abs() < 0.0015, "onset at z {}", cut.z);
    let end = found.cycles.last().unwrap();
    assert_eq!(end.knife.target.translation.vector, end.knife_at, "held");
    // Off by default: the same block is no contact, and the move fails at its travel limit.
    let off = run_rig(&tree(0.0), rig(0.5, 2.0), 10.0);
    assert_eq!(off.status, RunStatus::Failure);
    assert!(last_error(&off).contains("no contact within 80.0 mm"));
    // Noise and drift alone, or a rise smaller than asked for, are no contact.
    for (force, drift) in [(0.0, 2.0), (0.0, 6.0), (0.2, 2.0)] {
        let r = run_rig(&tree(0.3), rig(force, drift), 10.0);
        assert_eq!(r.status, RunStatus::Failure, "{force} N, drift {drift} N/m");
    }
}

#[test]
fn a_stored_contact_is_a_goal_for_move_to_and_a_floor_for_the_next_descent() {
    let r = run(
        r#"Sequence([
            Skill("move_until_contact", (direction: (0.0, 0.0, -1.0), speed: 0.05, thresholds: (0.0, 0.0, 3.0), store: "board", store_at: "contact")),
            Skill("move_to", (from_key: "board", dz: 0.05, dx: 0.02, speed: 0.1)),
            Skill("move_to", (from_key: "board", dz: 0.01, axes: "z")),
            Skill("move_until_contact", (direction: (0.0, 0.0, -1.0), speed: 0.02, thresholds: (0.0, 0.0, 50.0), floor_key: "board", floor_margin: 0.004)),
        ])"#,
        &[floor(0.25)],
        false,
        20.0,
    );
    assert_eq!(r.status, RunStatus::Failure);
    assert!(
        last_error(&r).contains("came down to the height of `board`"),
        "{}",
        last_error(&r)
    );
    let end = r.cycles.last().unwrap();
    assert!(
        (end.knife_at.x - 0.52).abs() < 0.003,
        "x {}",
        end.knife_at.x
    );
    assert!(
        end.knife_at.z > 0.25 && end.knife_at.z < 0.2545,
        "z {}",
        end.knife_at.z
    );
}

#[test]
fn a_minimum_jerk_move_starts_and_ends_at_rest_and_arrives() {
    let r = run(
        r#"Skill("move_relative", (dz: 0.05, dx: -0.02, speed: 0.05))"#,
        &[],
        false,
        10.0,
    );
    assert_eq!(r.status, RunStatus::Success);
    let targets: Vec<Vector3<f64>> = r
        .cycles
        .iter()
        .map(|c| c.knife.target.translation.vector)
        .collect();
    let start = Vector3::new(0.5, 0.0, 0.3);
    let goal = start + Vector3::new(-0.02, 0.0, 0.05);
    assert!((targets.last().unwrap() - goal).norm() < 1e-9);
    assert!((r.cycles.last().unwrap().knife_at - goal).norm() <= 0.003);
    let dt = 0.001;
    let v: Vec<f64> = targets
        .windows(2)
        .map(|w| (w[1] - w[0]).norm() / dt)
        .collect();
    let peak = v.iter().cloned().fold(0.0, f64::max);
    // Peak speed as asked, zero speed at both ends.
    assert!((peak - 0.05).abs() < 0.002, "peak {peak}");
    assert!(
        v[0] < 1e-3 && v[v.len() - 1] < 1e-3,
        "{} {}",
        v[0],
        v[v.len() - 1]
    );
    // Smooth: no jump in speed from one cycle to the next (a step would be ≈ 0.05 m/s).
    let jump = v
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(0.0, f64::max);
    assert!(jump < 1e-3, "largest change of speed in one cycle {jump}");
    // A straight line: every target lies on the segment.
    let dir = (goal - start).normalize();
    for p in &targets {
        let off = (p - start) - dir * (p - start).dot(&dir);
        assert!(off.norm() < 1e-9);
    }
}

#[test]
fn a_blocked_move_fails_with_how_far_it_is_from_its_goal() {
    let r = run(
        r#"Skill("move_relative", (dz: -0.1, speed: 0.05, settle: 0.5))"#,
        &[floor(0.25)],
        false,
        10.0,
    );
    assert_eq!(r.status, RunStatus::Failure);
    let e = last_error(&r);
    assert!(
        e.starts_with("the knife arm stopped 4") && e.contains("something blocks it"),
        "{e}"
    );
}

#[test]
fn lift_goes_straight_up() {
    let r = run(r#"Skill("lift", (height: 0.03))"#, &[], false, 10.0);
    assert_eq!(r.status, RunStatus::Success);
    let end = r.cycles.last().unwrap().knife.target.translation.vector;
    assert!((end - Vector3::new(0.5, 0.0, 0.33)).norm() < 1e-9);
}

#[test]
fn a_halted_move_leaves_the_arm_still_where_it_was() {
    let r = run(
        r#"Sequence([ForceSuccess(Timeout(0.3, Skill("move_relative", (dz: 0.1, speed: 0.05)))), Wait(0.5)])"#,
        &[],
        false,
        10.0,
    );
    assert_eq!(r.status, RunStatus::Success);
    assert_eq!(r.report.halts, 1);
    let halted = r.cycles.iter().position(|c| c.t >= 0.3 - 1e-9).unwrap();
    let at = r.cycles[halted].knife_at;
    assert_eq!(r.cycles[halted].knife.target.translation.vector, at);
    for c in &r.cycles[halted..] {
        assert_eq!(
            c.knife.target.translation.vector, at,
            "the target stays where the arm was halted"
        );
        assert!(
            (c.knife_at - at).norm() < 2e-4,
            "the arm drifted to {:?}",
            c.knife_at
        );
    }
}

#[test]
fn hold_keeps_the_pose_for_its_duration() {
    let r = run(
        r#"Sequence([Skill("lift", (height: 0.01)), Skill("hold", (duration: 0.4))])"#,
        &[],
        false,
        10.0,
    );
    assert_eq!(r.status, RunStatus::Success);
    let n = r.cycles.len();
    let held = r.cycles[n - 1].knife.target;
    assert!(r.cycles[n - 400..].iter().all(|c| c.knife.target == held));
}

#[test]
fn press_sinks_into_a_soft_surface_and_gives_up_on_a_hard_one() {
    let soft = Wall {
        arm: 0,
        axis: 2,
        position: 0.3,
        sign: -1.0,
        stiffness: 800.0,
    };
    let s = run(
        r#"Skill("press", (force: 20.0, rate: 40.0, advance: 0.004))"#,
        &[soft],
        false,
        10.0,
    );
    assert_eq!(s.status, RunStatus::Success, "{:?}", s.report.errors);
    let hard = Wall {
        arm: 0,
        axis: 2,
        position: 0.3,
        sign: -1.0,
        stiffness: 1.0e6,
    };
    let h = run(
        r#"Skill("press", (force: 20.0, rate: 40.0, advance: 0.004, dwell: 0.5))"#,
        &[hard],
        false,
        10.0,
    );
    assert_eq!(h.status, RunStatus::Failure);
    let e = last_error(&h);
    assert!(
        e.contains("pressed with 20 N for 0.5 s") && e.contains("cannot be cut"),
        "{e}"
    );
    // The push is bounded by construction: the force on the hard surface stays at the limit.
    assert!(
        h.report.peak_force[0] <= 20.5,
        "peak {}",
        h.report.peak_force[0]
    );
}

#[test]
fn tong_hold_reaches_the_food_and_keeps_pressing_until_halted() {
    let food = Wall {
        arm: 1,
        axis: 2,
        position: 0.2,
        sign: -1.0,
        stiffness: 20000.0,
    };
    let r = run(
        r#"Timeout(6.0, Skill("tong_hold", (above: (0.5, 0.3, 0.25), force: 8.0, squeeze: 10.0)))"#,
        &[food],
        false,
        20.0,
    );
    // The skill never ends by itself; the timeout halts it.
    assert_eq!(r.status, RunStatus::Failure);
    assert_eq!(r.report.halts, 1);
    assert_eq!(r.food_held, Some(false), "released when halted");
    let pressing: Vec<&Cycle> = r
        .cycles
        .iter()
        .filter(|c| c.tong.feedforward.force.z < -7.99)
        .collect();
    assert!(
        pressing.len() > 2000,
        "pressed at full force for {} cycles",
        pressing.len()
    );
    let first = pressing[0];
    assert!((first.tong.target.translation.vector.z - 0.2).abs() < 0.003);
    assert!(pressing.iter().all(|c| {
        c.tong
            .gripper
            .is_some_and(|g| g.width == 0.0 && g.force == 10.0)
    }));
    // Pressing is steady: the last full-force cycle before the halt still presses.
    let before_halt = &r.cycles[r.cycles.len() - 2];
    assert!(before_halt.tong.feedforward.force.z < -7.99);
}

#[test]
fn tong_hold_fails_when_there_is_no_food_under_it() {
    let r = run(
        r#"Skill("tong_hold", (above: (0.5, 0.3, 0.25), max_travel: 0.02))"#,
        &[],
        false,
        20.0,
    );
    assert_eq!(r.status, RunStatus::Failure);
    assert!(
        last_error(&r)
            .contains("the tongs found no food within 20.0 mm below (0.500, 0.300, 0.250)"),
        "{}",
        last_error(&r)
    );
}

#[test]
fn below_is_true_once_the_tool_is_down_at_the_stored_height() {
    let r = run(
        r#"Sequence([
            Skill("move_until_contact", (direction: (0.0, 0.0, -1.0), speed: 0.05, thresholds: (0.0, 0.0, 3.0), store: "board", store_at: "contact")),
            Condition("below", (key: "board", margin: 0.001)),
            Skill("lift", (height: 0.01)),
            Invert(Condition("below", (key: "board", margin: 0.001))),
        ])"#,
        &[floor(0.25)],
        false,
        10.0,
    );
    assert_eq!(r.status, RunStatus::Success, "{:?}", r.report.errors);
}

#[test]
fn clear_of_measures_a_stored_point_against_the_other_tool_across_the_board() {
    // The knife stores its contact at (0.5, 0, 0.25); the tong's tool is at (0.5, 0.3, 0.3).
    let check = |dx: f64, dy: f64| {
        run(
            &format!(
                r#"Sequence([
                    Skill("move_until_contact", (direction: (0.0, 0.0, -1.0), speed: 0.05, thresholds: (0.0, 0.0, 3.0), store: "cut", store_at: "contact")),
                    Condition("clear_of", (from_key: "cut", dx: {dx}, dy: {dy}, other: "tong", margin: 0.012)),
                ])"#
            ),
            &[floor(0.25)],
            false,
            10.0,
        )
        .status
    };
    assert_eq!(check(0.0, 0.28), RunStatus::Success, "20 mm away");
    assert_eq!(check(0.0, 0.29), RunStatus::Failure, "10 mm away");
    // Across the board only: the 50 mm of height between them do not count.
    assert_eq!(check(0.011, 0.3), RunStatus::Failure, "11 mm away");
    assert_eq!(check(-0.013, 0.3), RunStatus::Success, "13 mm away");
}

#[test]
fn bad_parameters_are_refused_before_anything_moves() {
    let mut registry = Registry::with_core();
    registry
        .add_package(
            &MotionPackage,
            Origin::Builtin {
                package: "sous.motion".into(),
            },
        )
        .unwrap();
    let dir = std::env::temp_dir().join(format!("sous-motion-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.ron");
    let info = ScriptedBackend::bimanual().info().clone();
    for (root, expect) in [
        (
            r#"Skill("move_until_contact", (direction: (0.0, 0.0, 0.0)))"#,
            "non-zero vector",
        ),
        (
            r#"Skill("move_until_contact", (direction: (0.0, 0.0, -1.0), thresholds: (0.0, 0.0, 0.0)))"#,
            "at least one axis",
        ),
        (r#"Skill("move_to", (dx: 0.1))"#, "needs a goal"),
        (r#"Skill("lift", (arm: "spoon"))"#, "no arm named `spoon`"),
    ] {
        std::fs::write(
            &path,
            format!("Tree(requires: [\"sous.motion\"], root: {root})"),
        )
        .unwrap();
        let tree = load_tree(
            &path,
            &registry,
            &LoadOptions {
                backend: Some(info.clone()),
                ..Default::default()
            },
        );
        let message = match tree {
            Err(d) => d.to_string(),
            Ok(t) => build_tree(&t, &registry, &info, &dir)
                .map(|_| ())
                .unwrap_err()
                .to_string(),
        };
        assert!(message.contains(expect), "{root}: {message}");
    }
}

#[test]
fn a_halted_descent_and_a_halted_press_leave_the_arm_still() {
    // The descent is halted in the air; the press while it pushes on a surface that does not give.
    let hard = Wall {
        arm: 0,
        axis: 2,
        position: 0.3,
        sign: -1.0,
        stiffness: 1.0e6,
    };
    for (skill, wall) in [
        (
            r#"Skill("move_until_contact", (direction: (0.0, 0.0, -1.0), speed: 0.05, max_travel: 0.2))"#,
            floor(0.1),
        ),
        (r#"Skill("press", (force: 20.0, rate: 10.0))"#, hard),
    ] {
        let r = run(
            &format!("Sequence([ForceSuccess(Timeout(0.4, {skill})), Wait(0.3)])"),
            &[wall],
            false,
            10.0,
        );
        assert_eq!(r.status, RunStatus::Success, "{skill}");
        assert_eq!(r.report.halts, 1, "{skill}");
        let halted = r.cycles.iter().position(|c| c.t >= 0.4 - 1e-9).unwrap();
        let at = r.cycles[halted].knife_at;
        for c in &r.cycles[halted..] {
            assert_eq!(
                c.knife.target.translation.vector, at,
                "{skill}: the target stays where the arm was halted"
            );
            assert_eq!(c.knife.feedforward, sous_api::Wrench::zeros());
            assert!(
                (c.knife_at - at).norm() < 2e-4,
                "{skill}: the arm drifted to {:?}",
                c.knife_at
            );
        }
    }
}

#[test]
fn progress_lets_a_moving_arm_be_and_fails_a_stalled_or_overloaded_one() {
    let moving = run(
        r#"Parallel(Race, [Skill("move_relative", (dz: -0.05, speed: 0.1)), Skill("progress", (window: 0.3))])"#,
        &[],
        false,
        10.0,
    );
    assert_eq!(
        moving.status,
        RunStatus::Success,
        "{:?}",
        moving.report.errors
    );
    let stalled = run(
        r#"Parallel(Race, [Skill("hold"), Skill("progress", (window: 0.5))])"#,
        &[],
        false,
        10.0,
    );
    assert_eq!(stalled.status, RunStatus::Failure);
    assert_eq!(
        last_error(&stalled),
        "the knife arm advanced only 0.0 mm in 0.5 s of cutting: the food does not give"
    );
    assert!((stalled.cycles.last().unwrap().t - 0.5).abs() < 0.002);
    let hard = Wall {
        arm: 0,
        axis: 2,
        position: 0.29,
        sign: -1.0,
        stiffness: 1.0e6,
    };
    let pushed = run(
        r#"Parallel(Race, [Skill("move_relative", (dz: -0.05, speed: 0.05, settle: 5.0)), Skill("progress", (window: 5.0, max_force: 8.0, doing: "chopping"))])"#,
        &[hard],
        false,
        10.0,
    );
    assert_eq!(pushed.status, RunStatus::Failure);
    let e = last_error(&pushed);
    assert!(
        e.contains("force rose") && e.contains("while chopping, past the 8 N allowed"),
        "{e}"
    );
    assert!(
        pushed.report.peak_force[0] < 12.0,
        "stopped near its limit: {}",
        pushed.report.peak_force[0]
    );
}

/// The goals of the first `moves` starts of a spread `move_to`: the last target of a tree that
/// repeats it once, twice, … (each move ends holding its goal).
fn spread_goals(seed: u64, moves: usize) -> Vec<Vector3<f64>> {
    let one = format!(
        r#"Skill("move_to", (position: (0.5, 0.0, 0.25), spread: (0.04, 0.02, 0.0), seed: {seed}, speed: 0.2, tolerance: 0.001))"#
    );
    (1..=moves)
        .map(|n| {
            let r = run(&format!("Repeat({n}, {one})"), &[], false, 30.0);
            assert_eq!(r.status, RunStatus::Success, "{}", last_error(&r));
            r.cycles.last().unwrap().knife.target.translation.vector
        })
        .collect()
}

#[test]
fn move_to_with_a_spread_lands_at_seeded_random_places_within_it() {
    let goals = spread_goals(7, 4);
    assert_eq!(goals.len(), 4, "{goals:?}");
    let centre = Vector3::new(0.5, 0.0, 0.25);
    for g in &goals {
        let d = g - centre;
        assert!(
            d.x.abs() <= 0.04 && d.y.abs() <= 0.02 && d.z.abs() < 1e-9,
            "{d:?}"
        );
    }
    // Every start draws anew; the same seed draws the same places, another seed others.
    assert!((goals[0] - goals[1]).norm() > 1e-4);
    assert_eq!(goals, spread_goals(7, 4));
    assert!((spread_goals(8, 1)[0] - goals[0]).norm() > 1e-4);
}
