//! Plugins over the C ABI: the example plugin loads and runs, bad libraries are refused before any
//! call, and a panicking plugin fails its node and holds its arm while the process goes on.

use crate::support::{registry, scratch, write};
use sous_framework::build::build_tree;
use sous_framework::executor::{Executor, RunStatus};
use sous_framework::plugin::{PluginError, load_plugin};
use sous_framework::scripted::{ScriptedBackend, Wall};
use sous_framework::{LoadOptions, Origin, load_tree};
use std::path::PathBuf;

/// The cdylib of a workspace plugin crate, built next to this test binary by `cargo test`.
pub fn plugin_path(crate_name: &str) -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap();
    let file = format!(
        "{}{}{}",
        std::env::consts::DLL_PREFIX,
        crate_name.replace('-', "_"),
        std::env::consts::DLL_SUFFIX
    );
    let path = deps.join(&file);
    assert!(path.exists(), "{} was not built", path.display());
    path
}

#[test]
fn the_example_plugin_registers_its_nodes_with_their_origin_and_schema() {
    let (mut reg, _) = registry();
    let path = plugin_path("sous-plugin-example");
    let loaded = load_plugin(&path, &mut reg).unwrap();
    assert_eq!(loaded.name, "sous.example");
    assert_eq!(loaded.nodes, ["example.wiggle", "example.force_peak"]);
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
    load_plugin(&plugin_path("sous-plugin-example"), &mut reg).unwrap();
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
    let mut ex = Executor::new(backend, built, vec![], Default::default()).unwrap();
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
    let err = load_plugin(&plugin_path("sous-plugin-old-abi"), &mut reg).unwrap_err();
    assert!(matches!(err, PluginError::AbiMismatch { .. }), "{err}");
    assert!(
        err.to_string().contains("built for sous plugin ABI 0.7"),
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
    load_plugin(&plugin_path("sous-plugin-faulty"), &mut reg).unwrap();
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
    let mut ex = Executor::new(backend, built, paths, Default::default()).unwrap();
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
