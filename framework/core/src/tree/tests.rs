//! Loading trees against a test registry: a condition, a monitor and a sensor registered by hand.

use super::load::{LoadOptions, LoadedTree, load_tree};
use crate::diag::Diagnostics;
use crate::registry::{Origin, Registry};
use sous_api::{
    Condition, Factory, Monitor, MonitorContext, NodeError, NodeKind, NodeSpec, Observation,
    Package, ParamSpec, ParamType, RegisterError, Registrar, Sensor, StreamInfo, TickContext,
};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

struct Never;

impl Condition for Never {
    fn check(&mut self, _ctx: &mut TickContext<'_>) -> Result<bool, NodeError> {
        Ok(false)
    }
}

struct Quiet;

impl Monitor for Quiet {
    fn period(&self) -> f64 {
        0.01
    }

    fn update(&mut self, _ctx: &mut MonitorContext<'_>) -> Result<(), NodeError> {
        Ok(())
    }
}

struct EdgeSpeed;

impl Sensor for EdgeSpeed {
    fn stream(&self) -> StreamInfo {
        StreamInfo {
            name: "edge_speed".into(),
            rate: 100.0,
            channels: vec!["along".into()],
        }
    }

    fn sample(&mut self, _obs: &Observation, frame: &mut [f64]) -> Result<(), NodeError> {
        frame.fill(0.0);
        Ok(())
    }
}

/// The `test` package: `test.never` (condition), `test.quiet` (monitor), `test.edge_speed`
/// (sensor, with a required `rate` between 1 and 1000 and an optional `smoothing`).
struct TestPackage;

fn spec(name: &str, kind: NodeKind, params: Vec<ParamSpec>) -> NodeSpec {
    NodeSpec {
        name: name.into(),
        kind,
        summary: "a test node".into(),
        params,
    }
}

impl Package for TestPackage {
    fn id(&self) -> &str {
        "test"
    }

    fn version(&self) -> &str {
        "0.0.0"
    }

    fn register(&self, r: &mut dyn Registrar) -> Result<(), RegisterError> {
        r.register(
            spec("test.never", NodeKind::Condition, vec![]),
            Factory::Condition(Box::new(|_, _| Ok(Box::new(Never)))),
        )?;
        r.register(
            spec("test.quiet", NodeKind::Monitor, vec![]),
            Factory::Monitor(Box::new(|_, _| Ok(Box::new(Quiet)))),
        )?;
        r.register(
            spec(
                "test.edge_speed",
                NodeKind::Sensor,
                vec![
                    ParamSpec::required("rate", ParamType::range(1.0, 1000.0), "frames per second"),
                    ParamSpec::optional(
                        "smoothing",
                        ParamType::Bool,
                        sous_api::Literal::Bool(false),
                        "whether frames are smoothed",
                    ),
                ],
            ),
            Factory::Sensor(Box::new(|_, _| Ok(Box::new(EdgeSpeed)))),
        )
    }
}

fn registry() -> Registry {
    let mut r = Registry::with_core();
    r.add_package(
        &TestPackage,
        Origin::Builtin {
            package: "test".into(),
        },
    )
    .expect("the test package registers");
    r
}

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// A fresh scratch folder.
fn scratch() -> PathBuf {
    let n = COUNTER.fetch_add(1, Ordering::SeqCst);
    let dir = std::env::temp_dir().join(format!("sous-tree-{}-{n}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}

/// Writes `text` as a tree file of its own and loads it.
fn load(text: &str) -> (PathBuf, Result<LoadedTree, Diagnostics>) {
    let path = scratch().join("tree.ron");
    std::fs::write(&path, text).expect("write the tree");
    let loaded = load_tree(&path, &registry(), &LoadOptions::default());
    (path, loaded)
}

/// The one diagnostic of a refused tree, as `file:line:col: message; help`.
fn only_error(text: &str) -> (PathBuf, String) {
    let (path, loaded) = load(text);
    let diags = loaded.expect_err("the tree is refused");
    let all: Vec<String> = diags.iter().map(|d| d.to_string()).collect();
    assert_eq!(all.len(), 1, "{all:#?}");
    (path, all[0].clone())
}

#[test]
fn a_sensor_loads_with_its_parameters_resolved() {
    let text = "Tree(\n  requires: [\"test\"],\n  params: { \"rate\": 250 },\n  sensors: [Sensor(\"edge_speed\", (rate: \"$rate\"))],\n  monitors: [Monitor(\"quiet\")],\n  root: Condition(\"never\"),\n)";
    let (path, loaded) = load(text);
    let tree = loaded.unwrap_or_else(|d| panic!("{d}"));
    assert_eq!(tree.sensors.len(), 1);
    let s = &tree.sensors[0];
    assert_eq!(s.entry, "test.edge_speed");
    assert_eq!(
        s.config,
        "#![enable(implicit_some)]\n(rate: 250.0, smoothing: false)"
    );
    assert_eq!(&*s.file, path.as_path());
    assert_eq!((s.span.start.line, s.span.start.col), (4, 13));
    assert_eq!(
        s.param_spans
            .iter()
            .map(|(n, _)| n.as_str())
            .collect::<Vec<_>>(),
        ["rate"]
    );
    assert_eq!(tree.monitors.len(), 1);
    assert_eq!(tree.monitors[0].entry, "test.quiet");
}

#[test]
fn a_monitor_under_sensors_is_refused_where_it_is_named() {
    let (path, msg) = only_error(
        "Tree(requires: [\"test\"],\n  sensors: [Sensor(\"quiet\")],\n  root: Condition(\"never\"))",
    );
    assert_eq!(
        msg,
        format!(
            "{}:2:20: `test.quiet` is a monitor, not a sensor",
            path.display()
        )
    );
    let (path, msg) = only_error(
        "Tree(requires: [\"test\"],\n  monitors: [Monitor(\"edge_speed\", (rate: 10))],\n  root: Condition(\"never\"))",
    );
    assert_eq!(
        msg,
        format!(
            "{}:2:22: `test.edge_speed` is a sensor, not a monitor",
            path.display()
        )
    );
    let (_, msg) =
        only_error("Tree(requires: [\"test\"], root: Condition(\"edge_speed\", (rate: 10)))");
    assert!(
        msg.ends_with(
            "`test.edge_speed` is a sensor, not a condition; sensors go in the tree's `sensors` list"
        ),
        "{msg}"
    );
}

#[test]
fn an_unknown_sensor_gets_a_suggestion_among_sensors() {
    let (path, msg) = only_error(
        "Tree(requires: [\"test\"], sensors: [Sensor(\"edge_sped\", (rate: 10))], root: Condition(\"never\"))",
    );
    assert_eq!(
        msg,
        format!(
            "{}:1:43: unknown sensor `edge_sped`; did you mean `edge_speed`?",
            path.display()
        )
    );
    // A monitor's name is no suggestion for a sensor.
    let (_, msg) = only_error(
        "Tree(requires: [\"test\"], sensors: [Sensor(\"quite\")], root: Condition(\"never\"))",
    );
    assert!(
        msg.ends_with("unknown sensor `quite`; the sensors are: test.edge_speed"),
        "{msg}"
    );
}

#[test]
fn a_sensor_is_checked_as_a_monitor_is() {
    // Its parameters against its schema.
    let (_, msg) = only_error(
        "Tree(requires: [\"test\"], sensors: [Sensor(\"edge_speed\", (rate: 5000))], root: Condition(\"never\"))",
    );
    assert!(
        msg.contains("parameter `rate` of `test.edge_speed`: 5000 is out of range"),
        "{msg}"
    );
    // Its package must be required.
    let (_, msg) = only_error(
        "Tree(requires: [], sensors: [Sensor(\"edge_speed\", (rate: 5))], root: Succeed)",
    );
    assert!(
        msg.contains(
            "`test.edge_speed` comes from package `test`, which this tree does not require"
        ),
        "{msg}"
    );
    // Anything but `Sensor(…)` in the list.
    let (_, msg) =
        only_error("Tree(requires: [\"test\"], sensors: [Monitor(\"quiet\")], root: Succeed)");
    assert!(
        msg.contains("expected `Sensor(kind, params)`, found"),
        "{msg}"
    );
}

#[test]
fn an_included_file_with_sensors_is_refused_at_its_include() {
    let dir = scratch();
    let path = dir.join("tree.ron");
    std::fs::write(&path, "Tree(include: [\"lib.ron\"], root: Succeed)").expect("write");
    std::fs::write(
        dir.join("lib.ron"),
        "Tree(sensors: [Sensor(\"edge_speed\", (rate: 5))], subtrees: {})",
    )
    .expect("write");
    let loaded = load_tree(&path, &registry(), &LoadOptions::default());
    let msg = loaded
        .expect_err("refused")
        .iter()
        .map(|d| d.to_string())
        .collect::<Vec<_>>()
        .join("\n");
    assert!(
        msg.contains("`lib.ron` has sensors, but an included file provides subtrees only"),
        "{msg}"
    );
}

/// Trees that would make the loader blow up (parameters that refer to others, repeated; subtrees
/// that double their argument; a million nodes; durations of 1e300 s) are refused at a location,
/// quickly, and a file of a million faults keeps only the first [`MAX_DIAGNOSTICS`] problems.
///
/// [`MAX_DIAGNOSTICS`]: crate::diag::MAX_DIAGNOSTICS
#[test]
fn hostile_trees_are_refused_with_a_located_error_in_bounded_time() {
    let doubling: Vec<String> = std::iter::once(r#""p0": "xxxxxxxxxxxxxxxx""#.to_string())
        .chain((1..64).map(|i| format!(r#""p{i}": "$p{}$p{}""#, i - 1, i - 1)))
        .collect();
    let exp_params = format!("Tree(params: {{{}}}, root: Succeed)", doubling.join(", "));
    let subtrees: Vec<String> = std::iter::once(
        r#""s0": Subtree(params: {"v": ""}, root: Fail("$v"))"#.to_string(),
    )
    .chain((1..64).map(|i| {
        format!(
            r#""s{i}": Subtree(params: {{"v": ""}}, root: SubTree("s{}", {{"v": "$v$v"}}))"#,
            i - 1
        )
    }))
    .collect();
    let exp_subtrees = format!(
        r#"Tree(params: {{"x": "abcdefgh"}}, subtrees: {{{}}}, root: SubTree("s63", {{"v": "$x"}}))"#,
        subtrees.join(", ")
    );
    let many_params = format!(
        "Tree(params: {{{}}}, root: Succeed)",
        (0..1001)
            .map(|i| format!(r#""q{i}": 1"#))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let many_values = format!(
        "Tree(root: Sequence([{}]))",
        vec!["Succeed"; 600_000].join(",")
    );
    let many_requires = format!(
        "Tree(requires: [{}], root: Succeed)",
        (0..300)
            .map(|i| format!(r#""p{i}""#))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let cases = [
        (exp_params.as_str(), "longer than 65536 bytes"),
        (many_requires.as_str(), "at most 256 required packages"),
        (exp_subtrees.as_str(), "longer than 65536 bytes"),
        (many_params.as_str(), "at most 1000"),
        (many_values.as_str(), "more than 500000 values"),
        ("Tree(root: Wait(1e300))", "out of range"),
        ("Tree(root: Wait(inf))", "finite"),
        (
            r#"Tree(params: {"v": NaN}, root: Succeed)"#,
            "must be a finite number",
        ),
        (
            r#"Tree(subtrees: {"s": Subtree(params: {"v": (1.0, -inf)}, root: Succeed)}, root: SubTree("s"))"#,
            "must be a finite number",
        ),
        ("Tree(root: Timeout(1e9, Succeed))", "out of range"),
    ];
    for (text, says) in cases {
        let start = std::time::Instant::now();
        let (path, loaded) = load(text);
        let diags = loaded.expect_err(says);
        let shown = diags.to_string();
        assert!(shown.contains(says), "expected `{says}`: {shown}");
        assert!(
            shown.starts_with(&format!("{}:", path.display())),
            "{shown}"
        );
        assert!(
            start.elapsed().as_secs() < 10,
            "{says}: {:?}",
            start.elapsed()
        );
    }
    let unknown = format!(
        "Tree(root: Sequence([{}]))",
        vec!["Sukceed"; 5000].join(",")
    );
    let (_, loaded) = load(&unknown);
    let diags = loaded.expect_err("unknown nodes");
    assert!(diags.len() >= 5000, "{}", diags.len());
    assert_eq!(diags.iter().count(), crate::diag::MAX_DIAGNOSTICS);
    let more = diags.len() - crate::diag::MAX_DIAGNOSTICS;
    assert!(
        diags
            .to_string()
            .contains(&format!("… and {more} more problems"))
    );
}
