//! Plugins over the C ABI: the example plugin loads and runs, bad libraries are refused before any
//! call, and a panicking plugin fails its node and holds its arm while the process goes on.

use crate::support::{registry, scratch, write};
use sous_framework::build::build_tree;
use sous_framework::executor::{Executor, RunStatus};
use sous_framework::plugin::{PluginError, load_plugin};
use sous_framework::scripted::{ScriptedBackend, Wall};
use sous_framework::{LoadOptions, Origin, load_tree};
use std::path::PathBuf;

/// The folder `cargo test` builds the workspace's plugin libraries into: beside this test binary.
pub fn plugin_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().unwrap().to_path_buf()
}

/// The library of a workspace plugin package, built next to this test binary by `cargo test`.
pub fn plugin_path(package: &str) -> PathBuf {
    let path = plugin_dir().join(sous_framework::plugin::library_file_name(package));
    assert!(path.exists(), "{} was not built", path.display());
    path
}

/// Loads and builds the tree at `path` against the scripted bimanual robot.
fn built_tree(
    path: &std::path::Path,
    reg: &sous_framework::Registry,
) -> Result<(ScriptedBackend, sous_framework::build::BuiltTree), String> {
    let backend = ScriptedBackend::bimanual();
    let info = sous_api::Backend::info(&backend).clone();
    let tree = load_tree(
        path,
        reg,
        &LoadOptions {
            backend: Some(info.clone()),
            ..Default::default()
        },
    )
    .map_err(|d| d.to_string())?;
    let dir = path.parent().unwrap();
    let built = build_tree(&tree, reg, &info, dir).map_err(|d| d.to_string())?;
    Ok((backend, built))
}

/// Runs a built tree to its end; returns its status, the cycles it took and the executor.
fn run_to_end<'o>(
    backend: ScriptedBackend,
    built: sous_framework::build::BuiltTree,
) -> (RunStatus, usize, Executor<'o, ScriptedBackend>) {
    let mut ex = Executor::new(backend, built, vec![], crate::support::options()).unwrap();
    let mut cycles = 0;
    let status = loop {
        cycles += 1;
        if let Some(s) = ex.step() {
            break s;
        }
    };
    (status, cycles, ex)
}

#[test]
fn the_example_plugin_registers_its_nodes_with_their_origin_and_schema() {
    let (mut reg, _) = registry();
    let path = plugin_path("sous.example");
    let loaded = load_plugin(&path, &mut reg).unwrap();
    assert_eq!(loaded.name, "sous.example");
    assert_eq!(
        loaded.nodes,
        [
            "example.wiggle",
            "example.force_peak",
            "example.above",
            "example.stream_peak"
        ]
    );
    let wiggle = reg.lookup("wiggle").unwrap();
    assert_eq!(
        wiggle.origin,
        Origin::Plugin {
            package: "sous.example".into(),
            path: path.clone()
        }
    );
    assert_eq!(wiggle.spec.kind, sous_api::NodeKind::Skill);
    let names: Vec<&str> = wiggle.spec.params.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["arm", "amplitude", "period", "cycles"]);
    // Loading it a second time is a duplicate, not a silent override.
    let again = load_plugin(&path, &mut reg).unwrap_err();
    assert!(matches!(again, PluginError::Register { .. }), "{again}");
    assert!(again.to_string().contains("sous.example"), "{again}");
}

#[test]
fn a_tree_runs_a_plugin_skill_and_a_plugin_monitor() {
    let (mut reg, _) = registry();
    load_plugin(&plugin_path("sous.example"), &mut reg).unwrap();
    let dir = scratch();
    let path = write(
        &dir,
        "t.ron",
        r#"Tree(
            requires: ["test", "sous.example"],
            monitors: [Monitor("force_peak", (arm: "knife", above: 0.3, event: "touch"))],
            root: Sequence([
                Skill("wiggle", (arm: "knife", amplitude: 0.01, period: 0.5, cycles: 1)),
                Until(Skill("probe", (name: "down", ticks: 5000, moves: true)), Condition("event", (is: "touch"))),
            ]),
        )"#,
    );
    let mut backend = ScriptedBackend::bimanual();
    backend.walls.push(Wall {
        arm: 0,
        axis: 2,
        position: 0.25,
        sign: -1.0,
        stiffness: 5000.0,
    });
    let info = sous_api::Backend::info(&backend).clone();
    let tree = load_tree(
        &path,
        &reg,
        &LoadOptions {
            backend: Some(info.clone()),
            ..Default::default()
        },
    )
    .unwrap();
    let built = build_tree(&tree, &reg, &info, &dir).unwrap();
    let mut ys = Vec::new();
    let mut ex = Executor::new(backend, built, vec![], crate::support::options()).unwrap();
    let status = loop {
        if let Some(s) = ex.step() {
            break s;
        }
        ys.push(ex.observation().arms[0].pose.translation.vector.y);
    };
    assert_eq!(status, RunStatus::Success);
    let (lo, hi) = ys
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), y| (a.min(*y), b.max(*y)));
    assert!(
        hi - lo > 0.015,
        "the plugin skill moved the knife {:.4} m side to side",
        hi - lo
    );
    let (report, backend) = ex.into_report();
    assert_eq!(
        report.events.iter().filter(|e| e.kind == "touch").count(),
        1,
        "{:?}",
        report.events
    );
    assert!(
        backend.position(0).z < 0.2505,
        "the knife reached the wall: {}",
        backend.position(0).z
    );
}

#[test]
fn a_file_that_is_not_a_library_is_refused() {
    let (mut reg, _) = registry();
    let path = write(&scratch(), "libnot_a_plugin.so", "this is a text file");
    let err = load_plugin(&path, &mut reg).unwrap_err();
    assert!(matches!(err, PluginError::NotALibrary { .. }), "{err}");
    assert!(err.to_string().contains("not a loadable library"), "{err}");
    let err = load_plugin(&scratch().join("missing.so"), &mut reg).unwrap_err();
    assert!(matches!(err, PluginError::Missing { .. }), "{err}");
}

/// A shared library this process has loaded that is certainly not a sous plugin (the C library).
fn foreign_library() -> PathBuf {
    let maps = std::fs::read_to_string("/proc/self/maps").unwrap();
    maps.lines()
        .filter_map(|l| l.split_whitespace().nth(5))
        .map(PathBuf::from)
        .find(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("libc.so"))
                && p.exists()
        })
        .expect("the C library is mapped")
}

#[test]
fn a_library_without_the_entry_symbol_is_refused() {
    let (mut reg, _) = registry();
    let err = load_plugin(&foreign_library(), &mut reg).unwrap_err();
    assert!(matches!(err, PluginError::MissingEntry { .. }), "{err}");
    assert!(
        err.to_string()
            .contains("does not export `sous_plugin_entry`"),
        "{err}"
    );
}

#[test]
fn a_plugin_built_for_another_abi_is_refused_before_any_other_call() {
    let (mut reg, _) = registry();
    let err = load_plugin(&plugin_path("sous.old"), &mut reg).unwrap_err();
    assert!(matches!(err, PluginError::AbiMismatch { .. }), "{err}");
    assert!(
        err.to_string()
            .contains("built for sous plugin ABI 1.0, this sous speaks 2.0"),
        "{err}"
    );
    assert_eq!(
        reg.packages().len(),
        2,
        "nothing of the refused plugin was registered"
    );
}

#[test]
fn a_panicking_plugin_fails_its_node_holds_its_arm_and_the_tree_goes_on() {
    let (mut reg, log) = registry();
    load_plugin(&plugin_path("sous.faulty"), &mut reg).unwrap();
    let dir = scratch();
    let path = write(
        &dir,
        "t.ron",
        r#"Tree(
            requires: ["test", "sous.faulty"],
            root: Fallback([Skill("panic_after", (arm: "knife", ticks: 4)), Skill("probe", (name: "after"))]),
        )"#,
    );
    let backend = ScriptedBackend::bimanual();
    let info = sous_api::Backend::info(&backend).clone();
    let tree = load_tree(
        &path,
        &reg,
        &LoadOptions {
            backend: Some(info.clone()),
            ..Default::default()
        },
    )
    .unwrap();
    let paths = tree.leaves.iter().map(|l| l.path.clone()).collect();
    let built = build_tree(&tree, &reg, &info, &dir).unwrap();
    let mut ex = Executor::new(backend, built, paths, crate::support::options()).unwrap();
    let mut cycles = 0;
    let status = loop {
        cycles += 1;
        if let Some(s) = ex.step() {
            break s;
        }
    };
    assert_eq!(cycles, 4, "the panic happens on the fourth tick");
    let (cmd, pose) = (ex.commands()[0], ex.observation().arms[0].pose);
    assert_eq!(
        cmd.target, pose,
        "the knife holds still where it was measured"
    );
    assert_eq!(status, RunStatus::Success);
    let (report, _) = ex.into_report();
    assert_eq!(report.errors.len(), 1);
    assert!(
        report.errors[0]
            .1
            .contains("panicked: deliberate panic on tick 4"),
        "{:?}",
        report.errors
    );
    assert_eq!(*log.lock().unwrap(), ["start:after", "tick:after"]);
}

#[test]
fn a_package_linked_in_and_the_same_package_loaded_as_a_plugin_register_the_same_nodes() {
    let mut linked = sous_framework::Registry::new();
    linked
        .add_package(
            &sous_example::ExamplePackage,
            Origin::Builtin {
                package: "sous.example".into(),
            },
        )
        .unwrap();
    let mut loaded = sous_framework::Registry::new();
    let path = plugin_path("sous.example");
    load_plugin(&path, &mut loaded).unwrap();
    let specs = |r: &sous_framework::Registry| -> Vec<sous_api::NodeSpec> {
        r.entries().iter().map(|e| e.spec.clone()).collect()
    };
    assert_eq!(specs(&linked), specs(&loaded));
    assert_eq!(specs(&linked).len(), 4);
    assert!(loaded.entries().iter().all(|e| e.origin
        == Origin::Plugin {
            package: "sous.example".into(),
            path: path.clone()
        }));
}

/// A host skill that writes one value of every type under `rt.*`, then succeeds.
struct WriteAll {
    keys: Vec<(sous_api::KeyId, sous_api::Value)>,
}

impl sous_api::Skill for WriteAll {
    fn tick(
        &mut self,
        ctx: &mut sous_api::TickContext<'_>,
    ) -> Result<sous_api::Status, sous_api::NodeError> {
        for (k, v) in &self.keys {
            ctx.blackboard.set(*k, v.clone()).unwrap();
        }
        Ok(sous_api::Status::Success)
    }
}

fn every_type() -> Vec<(&'static str, sous_api::Value)> {
    use sous_api::nalgebra::{Isometry3, Translation3, UnitQuaternion};
    use sous_api::{ClassProbabilities, Value};
    vec![
        ("bool", Value::Bool(true)),
        ("number", Value::Number(-2.5e-3)),
        ("text", Value::Text("tomato (old)".into())),
        ("vector", Value::Vector(vec![0.019, 0.013, -1.0])),
        (
            "pose",
            Value::Pose(Isometry3::from_parts(
                Translation3::new(0.64, -0.02, 0.031),
                UnitQuaternion::from_euler_angles(3.1, 0.05, -0.4),
            )),
        ),
        (
            "classes",
            Value::Classes(ClassProbabilities {
                labels: vec!["cucumber".into(), "zucchini".into(), "tofu".into()],
                p: vec![0.7, 0.25, 0.05],
            }),
        ),
    ]
}

#[test]
fn blackboard_values_of_every_type_cross_the_plugin_boundary_both_ways() {
    use sous_api::{Factory, NodeKind, NodeSpec, Value};
    let (mut reg, _) = registry();
    reg.insert(
        NodeSpec {
            name: "test.write_all".into(),
            kind: NodeKind::Skill,
            summary: "writes a value of every type".into(),
            params: vec![],
        },
        Factory::Skill(Box::new(|_, ctx| {
            let mut keys = Vec::new();
            for (name, v) in every_type() {
                keys.push((ctx.writes("key", &format!("rt.{name}"), v.value_type())?, v));
            }
            Ok(Box::new(WriteAll { keys }))
        })),
        Origin::Builtin {
            package: "test".into(),
        },
    )
    .unwrap();
    load_plugin(&plugin_path("sous.faulty"), &mut reg).unwrap();
    let dir = scratch();
    let path = write(
        &dir,
        "t.ron",
        r#"Tree(
            requires: ["test", "sous.faulty"],
            root: Sequence([Skill("write_all"), Skill("echo", (prefix: "rt"))]),
        )"#,
    );
    let (backend, built) = built_tree(&path, &reg).unwrap();
    let (status, _, ex) = run_to_end(backend, built);
    assert_eq!(status, RunStatus::Success);
    let bb = ex.blackboard();
    let back = |name: &str| bb.get(bb.key(&format!("rt.{name}.back")).unwrap()).cloned();
    for (name, sent) in every_type() {
        let got = back(name).unwrap_or_else(|| panic!("rt.{name}.back was not written"));
        match (sent, got) {
            (Value::Bool(a), Value::Bool(b)) => assert_eq!(b, !a),
            (Value::Number(a), Value::Number(b)) => assert_eq!(b, a + 1.0),
            (Value::Text(a), Value::Text(b)) => assert_eq!(b, format!("{a}!")),
            (Value::Vector(a), Value::Vector(b)) => {
                assert_eq!(b, a.into_iter().rev().collect::<Vec<_>>())
            }
            (Value::Pose(a), Value::Pose(b)) => {
                let want = sous_api::nalgebra::Translation3::new(0.01, 0.0, 0.0)
                    * a
                    * sous_api::nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, 0.1);
                assert!((b.translation.vector - want.translation.vector).norm() < 1e-12);
                assert!(b.rotation.angle_to(&want.rotation) < 1e-9);
            }
            (Value::Classes(a), Value::Classes(b)) => {
                assert_eq!(b.labels, a.labels.into_iter().rev().collect::<Vec<_>>());
                assert_eq!(b.p, a.p.into_iter().rev().collect::<Vec<_>>());
            }
            (sent, got) => panic!("{name}: sent {sent:?}, got {got:?}"),
        }
    }
}

#[test]
fn a_plugin_node_reading_a_key_nothing_writes_is_refused_at_its_parameter() {
    let (mut reg, _) = registry();
    load_plugin(&plugin_path("sous.example"), &mut reg).unwrap();
    let dir = scratch();
    let path = write(
        &dir,
        "t.ron",
        "Tree(\n  requires: [\"sous.example\"],\n  root: Condition(\"example.above\", (key: \"nobody_writes\", value: 1.0)),\n)",
    );
    let err = built_tree(&path, &reg).map(|_| ()).unwrap_err();
    assert!(
        err.contains(":3:42:"),
        "located at the `key` parameter: {err}"
    );
    assert!(
        err.contains("`example.above` reads blackboard key `nobody_writes`"),
        "{err}"
    );
}

#[test]
fn a_plugin_node_is_built_against_the_real_backend_description() {
    let (mut reg, _) = registry();
    load_plugin(&plugin_path("sous.example"), &mut reg).unwrap();
    let dir = scratch();
    let path = write(
        &dir,
        "t.ron",
        "Tree(\n  requires: [\"sous.example\"],\n  root: Skill(\"example.wiggle\", (arm: \"spoon\")),\n)",
    );
    let backend = ScriptedBackend::bimanual();
    let info = sous_api::Backend::info(&backend).clone();
    let tree = load_tree(&path, &reg, &LoadOptions::default()).unwrap();
    let err = build_tree(&tree, &reg, &info, &dir)
        .unwrap_err()
        .to_string();
    let arms: Vec<&str> = info.arms.iter().map(|a| a.name.as_str()).collect();
    assert!(
        err.contains(&format!("its arms are: {}", arms.join(", "))),
        "the plugin saw the backend's arms: {err}"
    );
    assert!(err.contains(":3:"), "located in the tree: {err}");
}

/// A backend for `NetSetup(address: "…")` files whose `open` connects to the robot at that address;
/// `describe` reads only the file.
struct NetKind;

impl sous_api::BackendKind for NetKind {
    fn summary(&self) -> &str {
        "a networked robot, for the test"
    }

    fn describe(
        &self,
        setup: &std::path::Path,
    ) -> Result<sous_api::BackendDescription, sous_api::SetupError> {
        let text =
            std::fs::read_to_string(setup).map_err(|e| sous_api::SetupError::new(e.to_string()))?;
        if !text.contains("address:") {
            return Err(sous_api::SetupError::new("no address"));
        }
        Ok(sous_api::BackendDescription {
            info: sous_api::Backend::info(&ScriptedBackend::bimanual()).clone(),
            safety: sous_api::SafetyLimits::reference(),
        })
    }

    fn open(
        &self,
        _setup: &std::path::Path,
        _options: &sous_api::OpenOptions,
    ) -> Result<Box<dyn sous_api::Backend>, sous_api::SetupError> {
        panic!("validating a tree must not connect to the robot");
    }
}

struct NetPackage;

impl sous_api::Package for NetPackage {
    fn id(&self) -> &str {
        "test.net"
    }
    fn version(&self) -> &str {
        "0.0.0"
    }
    fn register(&self, r: &mut dyn sous_api::Registrar) -> Result<(), sous_api::RegisterError> {
        r.register_backend("NetSetup", Box::new(NetKind))
    }
}

#[test]
fn a_tree_is_checked_against_a_setup_file_without_connecting_to_its_robot() {
    let (mut reg, _) = registry();
    reg.add_package(
        &NetPackage,
        Origin::Builtin {
            package: "test.net".into(),
        },
    )
    .unwrap();
    let dir = scratch();
    // 192.0.2.0/24 is reserved for documentation: nothing answers there, and nothing is sent.
    let setup = write(&dir, "net.ron", "NetSetup(address: \"192.0.2.1\")");
    let description = reg.describe_setup(&setup).unwrap();
    let tree = write(
        &dir,
        "t.ron",
        r#"Tree(requires: ["test"], root: Skill("probe", (name: "a")))"#,
    );
    let loaded = load_tree(
        &tree,
        &reg,
        &LoadOptions {
            backend: Some(description.info.clone()),
            ..Default::default()
        },
    )
    .unwrap();
    build_tree(&loaded, &reg, &description.info, &dir).unwrap();
    // A setup file of a kind no backend opens is a located error naming the kinds there are.
    let other = write(&dir, "other.ron", "FrankaSetup(arms: [])");
    let err = reg.describe_setup(&other).unwrap_err().to_string();
    assert!(err.contains(&format!("{}:1:1:", other.display())), "{err}");
    assert!(err.contains("`NetSetup(…)`"), "{err}");
}

#[test]
fn events_posted_on_the_host_reach_a_plugin_condition() {
    let (mut reg, _) = registry();
    load_plugin(&plugin_path("sous.faulty"), &mut reg).unwrap();
    let dir = scratch();
    let path = write(
        &dir,
        "t.ron",
        r#"Tree(
            requires: ["test", "sous.faulty"],
            monitors: [Monitor("post_at", (event: "ping", at: 0.02))],
            root: Until(Skill("probe", (name: "wait", ticks: 1000, succeed: false)), Condition("saw", (event: "ping"))),
        )"#,
    );
    let (backend, built) = built_tree(&path, &reg).unwrap();
    let (status, cycles, _) = run_to_end(backend, built);
    assert_eq!(
        status,
        RunStatus::Success,
        "the plugin condition saw the event"
    );
    assert!((20..=22).contains(&cycles), "{cycles} cycles");
}
