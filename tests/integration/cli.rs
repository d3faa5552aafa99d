//! The `sous` command line as a person uses it: exit codes, located messages, plugins, recordings.

use crate::plugins::{plugin_dir, plugin_path};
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
    let old = plugin_path("sous.old");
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
    let lib = plugin_path("sous.example");
    let out = sous(&["nodes", "--plugin", lib.to_str().unwrap()]);
    let (stdout, err) = text(&out);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(
        stdout.contains("example.wiggle") && stdout.contains("from plugin `sous.example`"),
        "{stdout}"
    );
    assert!(stdout.contains("core.event"), "{stdout}");
    let out = sous(&["nodes", "--json", "--plugin", lib.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{:?}", text(&out));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let nodes = json["nodes"].as_array().unwrap();
    let find = |name: &str| nodes.iter().find(|n| n["name"] == name).unwrap().clone();
    let wiggle = find("example.wiggle");
    assert_eq!(wiggle["package"], "sous.example");
    assert_eq!(wiggle["origin"], "plugin");
    assert_eq!(wiggle["path"], lib.to_str().unwrap());
    assert_eq!(wiggle["kind"], "skill");
    assert_eq!(wiggle["params"][0]["name"], "arm");
    let contact = find("motion.move_until_contact");
    assert_eq!(contact["package"], "sous.motion");
    assert_eq!(contact["origin"], "builtin");
    assert!(contact["path"].is_null());
    assert!(
        nodes
            .iter()
            .all(|n| n["package"].is_string() && n["origin"].is_string()),
        "every node names its package and origin"
    );
    let backends = json["backends"].as_array().unwrap();
    assert!(
        backends
            .iter()
            .any(|b| b["setup_kind"] == "SimSetup" && b["package"] == "sous.sim"),
        "{backends:?}"
    );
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
        // Audio is binary (CDR); every other topic is JSON.
        if msg.channel.topic == "/sous/audio" {
            assert_eq!(msg.channel.message_encoding, "cdr");
        } else {
            serde_json::from_slice::<serde_json::Value>(&msg.data).expect("messages are JSON");
        }
    }
    assert_eq!(topics.get("/sous/arms"), Some(&51), "{topics:?}");
    assert_eq!(topics.get("/sous/tree"), Some(&51), "{topics:?}");
    // The first cycle's observation comes before the simulator has produced any sound.
    assert_eq!(topics.get("/sous/audio"), Some(&50), "{topics:?}");
    assert_eq!(topics.get("/sous/blackboard"), Some(&1), "{topics:?}");
    // The simulator's ground truth, every cycle: the knife touches nothing while the tree waits.
    assert_eq!(topics.get("/sous/truth"), Some(&51), "{topics:?}");
    let truth = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .find(|m| m.channel.topic == "/sous/truth")
        .unwrap();
    let truth: serde_json::Value = serde_json::from_slice(&truth.data).unwrap();
    assert_eq!(truth["contact"], "in_air", "{truth}");
    assert_eq!(truth["slices"], 0, "{truth}");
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
    // food, paper set, the paper's two figures and change, then the simulator's columns.
    let cells: Vec<&str> = row.split_whitespace().collect();
    let fixed: f64 = cells[5].parse().unwrap_or_else(|_| panic!("{row}"));
    assert!(fixed > 0.1 && fixed < 30.0, "{row}");
    assert_eq!(
        cells[2], "3.98",
        "the paper's figure is shown next to ours: {row}"
    );
}

#[test]
fn every_shipped_tree_validates() {
    let mut checked = 0;
    let trees = project_root().join("trees");
    let collect = std::fs::read_dir(trees.join("collect")).unwrap();
    for entry in std::fs::read_dir(&trees).unwrap().chain(collect) {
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
    assert!(
        checked >= 12,
        "trees/ and trees/collect/ hold the shipped trees"
    );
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

/// `sous` run from the project root with the plugin search path set to the folder `cargo test`
/// builds the workspace's plugins into.
fn sous_with_plugins(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sous"))
        .current_dir(project_root())
        .env("SOUS_PLUGIN_PATH", plugin_dir())
        .args(args)
        .output()
        .expect("sous runs")
}

#[test]
fn the_example_plugin_demo_runs_with_its_plugin_found_by_the_search_path() {
    let out = sous_with_plugins(&["run", "plugins/example/demo.ron"]);
    let (stdout, err) = text(&out);
    assert_eq!(out.status.code(), Some(0), "{stdout}{err}");
    assert!(
        stdout.contains("example.wiggle") || stdout.contains("wiggle"),
        "{stdout}"
    );
    assert!(stdout.contains("event pressed from force_peak"), "{stdout}");
}

#[test]
fn a_required_package_that_is_nowhere_is_a_located_error_naming_where_sous_looked() {
    let dir = scratch();
    let tree = write(
        &dir,
        "peel.ron",
        "Tree(\n  requires: [\"sous.motion\", \"acme.peeler\"],\n  root: Wait(0.1),\n)",
    );
    let out = sous_with_plugins(&["validate", tree.to_str().unwrap()]);
    let (_, err) = text(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    let at = format!("{}:2:29:", tree.display());
    assert!(err.contains(&at), "{err}");
    assert!(err.contains("package `acme.peeler`"), "{err}");
    assert!(err.contains("libacme_peeler.so"), "{err}");
    assert!(
        err.contains(&dir.join("plugins").display().to_string())
            && err.contains(&plugin_dir().display().to_string()),
        "names the folders it looked in: {err}"
    );
}

#[test]
fn a_sensor_plugin_stream_feeds_a_monitor_of_another_plugin_and_is_recorded() {
    let dir = scratch();
    let record = dir.join("edge.mcap");
    let summary = dir.join("edge.json");
    let out = sous_with_plugins(&[
        "run",
        "plugins/edge/demo.ron",
        "--record",
        record.to_str().unwrap(),
        "--summary",
        summary.to_str().unwrap(),
        "--quiet",
    ]);
    let (stdout, err) = text(&out);
    assert_eq!(out.status.code(), Some(0), "{stdout}{err}");
    let bytes = std::fs::read(&record).unwrap();
    let mut frames = 0;
    let mut peak_along: f64 = 0.0;
    let mut peak_written = false;
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        if msg.channel.message_encoding != "json" {
            continue;
        }
        let v: serde_json::Value = serde_json::from_slice(&msg.data).unwrap();
        if msg.channel.topic == "/sous/stream/knife_edge_speed" {
            assert_eq!(
                v["channels"],
                serde_json::json!(["along", "across", "down", "accel"])
            );
            for f in v["frames"].as_array().unwrap() {
                frames += 1;
                peak_along = peak_along.max(f[0].as_f64().unwrap().abs());
            }
        }
        if msg.channel.topic == "/sous/blackboard"
            && v["key"] == "edge_stroke_peak"
            && v["value"]["Number"].as_f64().is_some_and(|p| p > 0.1)
        {
            peak_written = true;
        }
    }
    // 500 frames a second over a run of more than a second.
    assert!(frames > 500, "{frames} frames recorded");
    assert!(
        peak_along > 0.1,
        "the wiggle sawed the knife along its edge: {peak_along}"
    );
    assert!(
        peak_written,
        "the monitor of the other plugin wrote the stroke's peak, which ended the wiggle"
    );
}

#[test]
fn validate_reads_the_setup_file_and_starts_no_simulation() {
    // A setup whose food folder does not exist: opening the simulator reads it, describing the robot
    // does not.
    let robots = project_root().join("robots");
    let text_of = std::fs::read_to_string(robots.join("sim.ron")).unwrap();
    let dir = scratch();
    std::fs::copy(robots.join("panda.urdf"), dir.join("panda.urdf")).unwrap();
    let moved = text_of.replace("foods_dir: \"../foods\"", "foods_dir: \"no/such/folder\"");
    assert_ne!(moved, text_of, "robots/sim.ron names its food folder");
    let robot = write(&dir, "sim.ron", &moved);
    let tree = project_root().join("trees/cut.ron");
    let out = sous(&[
        "validate",
        tree.to_str().unwrap(),
        "--robot",
        robot.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{:?}", text(&out));
    let out = sous(&[
        "run",
        tree.to_str().unwrap(),
        "--robot",
        robot.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(out.status.code(), Some(2), "{:?}", text(&out));
}

#[test]
fn a_condition_reading_a_key_nothing_writes_is_a_located_error() {
    let tree = write(
        &scratch(),
        "reads.ron",
        "Tree(\n  root: Sequence([\n    Wait(0.1),\n    Condition(key: \"board_found\", eq: true),\n  ]),\n)",
    );
    let out = sous(&[
        "validate",
        tree.to_str().unwrap(),
        "--robot",
        setup().to_str().unwrap(),
    ]);
    let (_, err) = text(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains(&format!("{}:4:5:", tree.display())), "{err}");
    assert!(
        err.contains(
            "reads blackboard key `board_found`, which nothing in this tree writes or sets"
        ),
        "{err}"
    );
}

#[test]
fn nodes_lists_the_plugins_found_on_the_search_path() {
    let out = sous_with_plugins(&["nodes", "--json"]);
    let (_, err) = text(&out);
    assert_eq!(out.status.code(), Some(0), "{err}");
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let nodes = json["nodes"].as_array().unwrap();
    let speed = nodes
        .iter()
        .find(|n| n["name"] == "edge.knife_speed")
        .expect("the sensor plugin's node is listed");
    assert_eq!(speed["kind"], "sensor");
    assert_eq!(speed["origin"], "plugin");
    assert_eq!(
        speed["path"],
        plugin_path("sous.edge").to_str().unwrap(),
        "with the library it came from"
    );
    // The plugin built for the previous ABI is skipped, and says why.
    assert!(err.contains("built for sous plugin ABI 1.0"), "{err}");
    let out = sous_with_plugins(&["nodes", "--json", "--no-search"]);
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(
        json["nodes"]
            .as_array()
            .unwrap()
            .iter()
            .all(|n| n["origin"] == "builtin"),
        "--no-search lists the built-ins only"
    );
}

/// Starts `sous run` on the cutting tree and returns once the run has begun (its first line of
/// progress is out: the signal handlers are in place and the robot is moving).
fn start_cutting(extra: &[&str]) -> std::process::Child {
    use std::io::BufRead;
    let mut child = Command::new(env!("CARGO_BIN_EXE_sous"))
        .current_dir(project_root())
        .args([
            "run",
            "trees/cut.ron",
            "--food",
            "cucumber",
            "--slices",
            "3",
        ])
        .args(extra)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("sous runs");
    let stdout = child.stdout.take().unwrap();
    let mut lines = std::io::BufReader::new(stdout).lines();
    let first = lines.next().unwrap().unwrap();
    assert!(first.starts_with("running"), "{first}");
    // Keep reading so that a full pipe never blocks the run.
    std::thread::spawn(move || for _ in lines {});
    child
}

/// Waits for a child at most `limit`, killing it if it takes longer.
fn wait_at_most(
    child: &mut std::process::Child,
    limit: std::time::Duration,
) -> std::process::ExitStatus {
    let start = std::time::Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("sous did not end within {limit:?}");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

#[test]
fn sigint_and_sigterm_halt_the_tree_hold_the_arms_and_exit_1() {
    for signal in ["-INT", "-TERM"] {
        let dir = scratch();
        let record = dir.join("run.mcap");
        let mut child = start_cutting(&["--record", record.to_str().unwrap()]);
        std::thread::sleep(std::time::Duration::from_millis(300));
        let sent = Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status()
            .unwrap();
        assert!(sent.success());
        let status = wait_at_most(&mut child, std::time::Duration::from_secs(20));
        let mut err = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
        assert_eq!(status.code(), Some(1), "{signal}: {err}");
        assert!(
            err.contains("a signal (SIGINT or SIGTERM) halted the tree"),
            "{err}"
        );
        // The recording was closed: it has its summary and footer.
        let bytes = std::fs::read(&record).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap();
        assert!(summary.is_some_and(|s| s.stats.is_some_and(|st| st.message_count > 0)));
    }
}

#[test]
fn a_recording_killed_with_sigkill_is_readable_up_to_its_last_flush() {
    let dir = scratch();
    let record = dir.join("killed.mcap");
    let mut child = start_cutting(&["--record", record.to_str().unwrap()]);
    std::thread::sleep(std::time::Duration::from_millis(1500));
    child.kill().unwrap();
    child.wait().unwrap();
    let bytes = std::fs::read(&record).unwrap();
    let mut arms = 0;
    let mut last = 0;
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.expect("every message up to the last flush reads");
        if msg.channel.topic == "/sous/arms" {
            arms += 1;
            last = last.max(msg.log_time);
        }
    }
    assert!(arms > 0 && last > 0, "{arms} arm messages");
}
