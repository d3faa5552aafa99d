//! The `sous` command line as a person uses it: exit codes, located messages, plugins, recordings.

use crate::plugins::plugin_path;
use crate::support::{scratch, write};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn sous(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sous"))
        .args(args)
        .output()
        .expect("sous runs")
}

/// `sous` run from the project root, as a user in a fresh clone runs it.
fn sous_in_project(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sous"))
        .current_dir(project_root())
        .args(args)
        .output()
        .expect("sous runs")
}

fn project_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn setup() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/sim.ron")
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn validate_points_at_a_typo_and_exits_2() {
    let dir = scratch();
    let tree = write(
        &dir,
        "typo.ron",
        "Tree(\n  root: Sequence([\n    Wait(0.1),\n    Condition(\"event\", (iss: \"hit_board\")),\n  ]),\n)",
    );
    let out = sous(&[
        "validate",
        tree.to_str().unwrap(),
        "--robot",
        setup().to_str().unwrap(),
    ]);
    let (_, err) = text(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    let expected = format!(
        "{}:4:25: `core.event` has no parameter `iss`; did you mean `is`?",
        tree.display()
    );
    assert!(err.contains(&expected), "{err}");
}

#[test]
fn validate_accepts_a_good_tree_and_prints_it_as_dot() {
    let tree = write(
        &scratch(),
        "ok.ron",
        "Tree(root: Sequence([Wait(0.1), ForceSuccess(Fail)]))",
    );
    let robot = setup();
    let out = sous(&[
        "validate",
        tree.to_str().unwrap(),
        "--robot",
        robot.to_str().unwrap(),
    ]);
    let (stdout, err) = text(&out);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(stdout.contains("valid (4 nodes"), "{stdout}");
    let out = sous(&[
        "validate",
        tree.to_str().unwrap(),
        "--robot",
        robot.to_str().unwrap(),
        "--dot",
    ]);
    let (dot, _) = text(&out);
    assert!(
        dot.starts_with("digraph tree {") && dot.contains("ForceSuccess") && dot.contains("-> n"),
        "{dot}"
    );
}

#[test]
fn refused_plugins_exit_2_with_their_reason_and_nothing_runs() {
    let tree = write(&scratch(), "ok.ron", "Tree(root: Wait(0.1))");
    let not_lib = write(&scratch(), "libtext.so", "text");
    let old = plugin_path("sous-plugin-old-abi");
    let robot = setup();
    for (plugin, says) in [
        (not_lib.as_path(), "not a loadable library"),
        (old.as_path(), "incompatible plugin ABI"),
        (
            Path::new("/nonexistent/libnothing.so"),
            "cannot open the plugin",
        ),
    ] {
        let out = sous(&[
            "run",
            tree.to_str().unwrap(),
            "--robot",
            robot.to_str().unwrap(),
            "--plugin",
            plugin.to_str().unwrap(),
        ]);
        let (stdout, err) = text(&out);
        assert_eq!(out.status.code(), Some(2), "{plugin:?}: {err}");
        assert!(err.contains(says), "{plugin:?}: {err}");
        assert!(!stdout.contains("running"), "nothing may run: {stdout}");
    }
}

#[test]
fn nodes_lists_plugin_nodes_with_their_origin() {
    let lib = plugin_path("sous-plugin-example");
    let out = sous(&["nodes", "--plugin", lib.to_str().unwrap()]);
    let (stdout, err) = text(&out);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(
        stdout.contains("example.wiggle") && stdout.contains("from plugin `sous.example`"),
        "{stdout}"
    );
    assert!(stdout.contains("core.event"), "{stdout}");
    let md = text(&sous(&["nodes", "--markdown"])).0;
    assert!(
        md.contains("## `core.event` (condition)")
            && md.contains("| `is` | event name | required |"),
        "{md}"
    );
}

#[test]
fn every_built_in_node_kind_is_documented_and_its_docs_are_current() {
    let out = sous(&["nodes", "--check"]);
    assert_eq!(out.status.code(), Some(0), "{:?}", text(&out));
    let generated = text(&sous(&["nodes", "--markdown"])).0;
    let committed =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/nodes.md"))
            .unwrap_or_default();
    assert!(
        generated == committed,
        "docs/nodes.md is out of date: regenerate it with `cargo run -p sous -- nodes --markdown > docs/nodes.md`"
    );
}

#[test]
fn run_writes_a_summary_and_a_recording_foxglove_can_read() {
    let dir = scratch();
    let tree = write(
        &dir,
        "wait.ron",
        "Tree(root: Sequence([Set(\"food\", \"tofu\"), Wait(0.05)]))",
    );
    let summary = dir.join("s.json");
    let record = dir.join("r.mcap");
    let robot = setup();
    let out = sous(&[
        "run",
        tree.to_str().unwrap(),
        "--robot",
        robot.to_str().unwrap(),
        "--summary",
        summary.to_str().unwrap(),
        "--record",
        record.to_str().unwrap(),
        "--quiet",
    ]);
    let (stdout, err) = text(&out);
    assert_eq!(out.status.code(), Some(0), "{stdout}{err}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(s["status"], "success");
    assert_eq!(s["exit_code"], 0);
    assert_eq!(s["food_predicted"], "tofu");
    assert_eq!(s["cycles"], 51);
    assert!(
        (s["sim_time_s"].as_f64().unwrap() - 0.051).abs() < 1e-9,
        "{s}"
    );
    let bytes = std::fs::read(&record).unwrap();
    let mut topics = std::collections::BTreeMap::<String, usize>::new();
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        *topics.entry(msg.channel.topic.clone()).or_default() += 1;
        serde_json::from_slice::<serde_json::Value>(&msg.data).expect("messages are JSON");
    }
    assert_eq!(topics.get("/sous/arms"), Some(&51), "{topics:?}");
    assert_eq!(topics.get("/sous/tree"), Some(&51), "{topics:?}");
    // The first cycle's observation comes before the simulator has produced any sound.
    assert_eq!(topics.get("/sous/audio"), Some(&50), "{topics:?}");
    assert_eq!(topics.get("/sous/blackboard"), Some(&1), "{topics:?}");
}

#[test]
fn a_failing_tree_exits_1_and_a_missing_robot_exits_2() {
    let tree = write(
        &scratch(),
        "fail.ron",
        "Tree(params: { \"why\": \"too soft\" }, root: Sequence([Wait(0.01), Fail(\"the food is $why to cut\")]))",
    );
    let robot = setup();
    let out = sous(&[
        "run",
        tree.to_str().unwrap(),
        "--robot",
        robot.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(out.status.code(), Some(1), "{:?}", text(&out));
    let err = text(&out).1;
    assert!(
        err.contains("the tree failed")
            && err.contains("Fail(\"the food is too soft to cut\"): the food is too soft to cut"),
        "{err}"
    );
    let out = sous(&[
        "run",
        tree.to_str().unwrap(),
        "--robot",
        "/nonexistent/setup.ron",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out).1.contains("/nonexistent/setup.ron"),
        "{:?}",
        text(&out)
    );
    let out = sous(&[
        "run",
        "/nonexistent/tree.ron",
        "--robot",
        robot.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out)
            .1
            .contains("/nonexistent/tree.ron:1:1: cannot read the tree file"),
        "{:?}",
        text(&out)
    );
}

#[test]
fn a_file_of_subtrees_validates_on_its_own_but_does_not_run() {
    let dir = scratch();
    let lib = write(
        &dir,
        "lib.ron",
        "Tree(subtrees: { \"pause\": Subtree(params: { \"s\": 0.1 }, root: Wait(\"$s\")), \"stop\": Fail(\"stopped\") })",
    );
    let robot = setup();
    let out = sous(&[
        "validate",
        lib.to_str().unwrap(),
        "--robot",
        robot.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{:?}", text(&out));
    assert!(text(&out).0.contains("valid ("), "{:?}", text(&out));
    let out = sous(&[
        "run",
        lib.to_str().unwrap(),
        "--robot",
        robot.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out)
            .1
            .contains("this tree has no `root`; this file provides subtrees only"),
        "{:?}",
        text(&out)
    );
}

#[test]
fn bench_cutting_prints_a_time_per_slice_for_each_food() {
    let out = sous_in_project(&[
        "bench", "cutting", "--trials", "1", "--slices", "1", "--foods", "carrot",
    ]);
    let (stdout, err) = text(&out);
    assert_eq!(out.status.code(), Some(0), "{stdout}{err}");
    let row = stdout
        .lines()
        .find(|l| l.starts_with("carrot"))
        .unwrap_or_else(|| panic!("{stdout}"));
    let cells: Vec<&str> = row.split_whitespace().collect();
    let fixed: f64 = cells[1].parse().unwrap_or_else(|_| panic!("{row}"));
    assert!(fixed > 0.1 && fixed < 30.0, "{row}");
    assert_eq!(
        cells[3], "3.98",
        "the paper's figure is shown next to ours: {row}"
    );
}

#[test]
fn every_shipped_tree_validates() {
    let mut checked = 0;
    for entry in std::fs::read_dir(project_root().join("trees")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "ron") {
            let out = sous_in_project(&["validate", path.to_str().unwrap()]);
            assert_eq!(
                out.status.code(),
                Some(0),
                "{}: {:?}",
                path.display(),
                text(&out)
            );
            checked += 1;
        }
    }
    assert!(checked >= 4, "trees/ holds the shipped trees");
}

/// `robots/sim.ron` with `faults` replaced, written to a scratch folder.
fn faulty_setup(fault: &str) -> PathBuf {
    let robots = Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots");
    let text = std::fs::read_to_string(robots.join("sim.ron")).unwrap();
    let text = text
        .replace(
            "urdf: \"panda.urdf\"",
            &format!("urdf: {:?}", robots.join("panda.urdf")),
        )
        .replace(
            "foods_dir: \"../foods\"",
            &format!("foods_dir: {:?}", robots.join("../foods")),
        )
        .replace("    faults: [],", &format!("    faults: [{fault}],"));
    assert!(text.contains(fault), "the fault went into the setup");
    write(&scratch(), "faulty.ron", &text)
}

#[test]
fn every_simulated_sensor_fault_stops_the_run_safely() {
    let tree = Path::new(env!("CARGO_MANIFEST_DIR")).join("../trees/touch.ron");
    for (fault, says) in [
        (
            "MicDropout(mic: \"board_a\", start: 1.0, duration: None)",
            "microphone 2 has dropped out",
        ),
        (
            "WrenchStall(arm: \"knife\", start: 1.0, duration: None)",
            "wrench stream has not updated",
        ),
        (
            "NanSample(stream: Wrench(\"knife\"), at: 1.0)",
            "non-finite state or wrench",
        ),
        (
            "NanSample(stream: Mic(\"tong\"), at: 1.0)",
            "microphone sample is not finite",
        ),
        (
            "WrenchSpike(arm: \"knife\", at: 1.0, force: (0.0, 0.0, 80.0))",
            "above the 50.0 N safety limit",
        ),
    ] {
        let dir = scratch();
        let summary = dir.join("s.json");
        let setup = faulty_setup(fault);
        let out = sous(&[
            "run",
            tree.to_str().unwrap(),
            "--robot",
            setup.to_str().unwrap(),
            "--summary",
            summary.to_str().unwrap(),
            "--quiet",
        ]);
        let (stdout, err) = text(&out);
        assert_eq!(out.status.code(), Some(1), "{fault}: {stdout}{err}");
        assert!(
            err.contains("safety stop") && err.contains(says),
            "{fault}: {err}"
        );
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
        assert_eq!(s["status"], "safety_stop", "{fault}");
        let t = s["safety_stops"][0]["t"].as_f64().unwrap();
        assert!((1.0..1.06).contains(&t), "{fault}: stopped at {t} s");
    }
}
