//! Test doubles and helpers: a `test` package of probe nodes that log every lifecycle call, tree files
//! written to a scratch folder, and a runner that steps a tree on the scripted backend.

use serde::Deserialize;
use sous_api::nalgebra::Vector3;
use sous_api::{
    ArmCommand, BuildContext, BuildError, EventKind, Factory, Literal, Monitor, MonitorContext,
    NodeError, NodeKind, NodeSpec, Package, ParamSpec, ParamType, RegisterError, Registrar, Skill,
    Status, TickContext,
};
use sous_framework::build::build_tree;
use sous_framework::engine::TransitionKind;
use sous_framework::executor::{Executor, RunOptions, RunStatus};
use sous_framework::scripted::ScriptedBackend;
use sous_framework::{LoadOptions, Origin, Registry, load_tree};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Every lifecycle call of the probes, as `start:a`, `tick:a`, `halt:a`.
pub type Log = Arc<Mutex<Vec<String>>>;

struct ProbeConfig {
    name: String,
    ticks: u32,
    succeed: bool,
    fail_first: u32,
    moves: bool,
    panic_at: u32,
}

/// A skill that runs for `ticks` ticks and then succeeds (or fails), logging each call.
struct Probe {
    c: ProbeConfig,
    count: u32,
    runs: u32,
    log: Log,
    arms: Vec<usize>,
}

impl Probe {
    fn log(&self, what: &str) {
        self.log
            .lock()
            .unwrap()
            .push(format!("{what}:{}", self.c.name));
    }
}

impl Skill for Probe {
    fn start(&mut self, _ctx: &mut TickContext<'_>) -> Result<(), NodeError> {
        self.log("start");
        self.count = 0;
        self.runs += 1;
        Ok(())
    }

    fn tick(&mut self, ctx: &mut TickContext<'_>) -> Result<Status, NodeError> {
        self.log("tick");
        self.count += 1;
        if self.count == self.c.panic_at {
            panic!("probe {} panics on tick {}", self.c.name, self.count);
        }
        if self.c.moves {
            let pose = ctx.obs.arms[0].pose;
            let mut target = pose;
            target.translation.vector += Vector3::new(0.0, 0.0, -0.001);
            ctx.commands
                .set(0, ArmCommand::hold(pose).with_target(target))?;
        }
        if self.count < self.c.ticks {
            return Ok(Status::Running);
        }
        let ok = self.c.succeed && self.runs > self.c.fail_first;
        Ok(if ok { Status::Success } else { Status::Failure })
    }

    fn halt(&mut self, _ctx: &mut TickContext<'_>) {
        self.log("halt");
    }

    fn arms(&self) -> &[usize] {
        &self.arms
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PostAtConfig {
    event: String,
    at: f64,
}

/// A monitor that posts one event at a given time.
struct PostAt {
    kind: EventKind,
    at: f64,
    done: bool,
}

impl Monitor for PostAt {
    fn period(&self) -> f64 {
        0.001
    }

    fn update(&mut self, ctx: &mut MonitorContext<'_>) -> Result<(), NodeError> {
        if !self.done && ctx.t + 1e-9 >= self.at {
            ctx.blackboard.post_event(self.kind, ctx.t, ctx.source);
            self.done = true;
        }
        Ok(())
    }
}

/// A monitor that fails at a given time.
struct FailAt {
    at: f64,
}

impl Monitor for FailAt {
    fn period(&self) -> f64 {
        0.001
    }

    fn update(&mut self, ctx: &mut MonitorContext<'_>) -> Result<(), NodeError> {
        if ctx.t + 1e-9 >= self.at {
            Err(NodeError::new("the test monitor gave up"))
        } else {
            Ok(())
        }
    }
}

/// The `test` package: `test.probe` (skill), `test.post_at` and `test.fail_at` (monitors).
pub struct TestPackage {
    pub log: Log,
}

impl Package for TestPackage {
    fn id(&self) -> &str {
        "test"
    }

    fn version(&self) -> &str {
        "0"
    }

    fn register(&self, r: &mut dyn Registrar) -> Result<(), RegisterError> {
        let log = self.log.clone();
        r.register(
            NodeSpec {
                name: "test.probe".into(),
                kind: NodeKind::Skill,
                summary: "Runs for a number of ticks, logging its lifecycle.".into(),
                params: vec![
                    ParamSpec::required("name", ParamType::Text, "Name in the log."),
                    ParamSpec::optional(
                        "ticks",
                        ParamType::Integer {
                            min: Some(1),
                            max: None,
                        },
                        Literal::Integer(1),
                        "Ticks until done.",
                    ),
                    ParamSpec::optional(
                        "succeed",
                        ParamType::Bool,
                        Literal::Bool(true),
                        "Succeed when done.",
                    ),
                    ParamSpec::optional(
                        "fail_first",
                        ParamType::Integer {
                            min: Some(0),
                            max: None,
                        },
                        Literal::Integer(0),
                        "Runs that fail before one succeeds.",
                    ),
                    ParamSpec::optional(
                        "moves",
                        ParamType::Bool,
                        Literal::Bool(false),
                        "Moves arm 0 down while running.",
                    ),
                    ParamSpec::optional(
                        "panic_at",
                        ParamType::Integer {
                            min: Some(0),
                            max: None,
                        },
                        Literal::Integer(0),
                        "The tick on which it panics (0: never).",
                    ),
                    ParamSpec::optional(
                        "speed",
                        ParamType::range(0.0, 1.0),
                        Literal::Number(0.1),
                        "Unused; a bounded number.",
                    ),
                ],
            },
            Factory::Skill(Box::new(move |config, _ctx: &mut BuildContext<'_>| {
                #[derive(Deserialize)]
                struct WithSpeed {
                    name: String,
                    ticks: u32,
                    succeed: bool,
                    fail_first: u32,
                    moves: bool,
                    panic_at: u32,
                    #[allow(dead_code, reason = "declared to test bounds, not used")]
                    speed: f64,
                }
                let w: WithSpeed =
                    ron::from_str(config).map_err(|e| BuildError::new(e.to_string()))?;
                let c = ProbeConfig {
                    name: w.name,
                    ticks: w.ticks,
                    succeed: w.succeed,
                    fail_first: w.fail_first,
                    moves: w.moves,
                    panic_at: w.panic_at,
                };
                let arms = if c.moves { vec![0] } else { vec![] };
                Ok(Box::new(Probe {
                    c,
                    count: 0,
                    runs: 0,
                    log: log.clone(),
                    arms,
                }))
            })),
        )?;
        r.register(
            NodeSpec {
                name: "test.post_at".into(),
                kind: NodeKind::Monitor,
                summary: "Posts an event at a time.".into(),
                params: vec![
                    ParamSpec::required("event", ParamType::Event, "Event kind."),
                    ParamSpec::required("at", ParamType::non_negative(), "Time (s)."),
                ],
            },
            Factory::Monitor(Box::new(|config, ctx| {
                let c: PostAtConfig =
                    ron::from_str(config).map_err(|e| BuildError::new(e.to_string()))?;
                Ok(Box::new(PostAt {
                    kind: ctx.event(&c.event),
                    at: c.at,
                    done: false,
                }))
            })),
        )?;
        r.register(
            NodeSpec {
                name: "test.fail_at".into(),
                kind: NodeKind::Monitor,
                summary: "Fails at a time.".into(),
                params: vec![ParamSpec::required(
                    "at",
                    ParamType::non_negative(),
                    "Time (s).",
                )],
            },
            Factory::Monitor(Box::new(|config, _ctx| {
                #[derive(Deserialize)]
                struct C {
                    at: f64,
                }
                let c: C = ron::from_str(config).map_err(|e| BuildError::new(e.to_string()))?;
                Ok(Box::new(FailAt { at: c.at }))
            })),
        )
    }
}

/// A registry with `sous.core` and the `test` package, and the log its probes write.
pub fn registry() -> (Registry, Log) {
    let log: Log = Arc::default();
    let mut r = Registry::with_core();
    r.add_package(
        &TestPackage { log: log.clone() },
        Origin::Builtin {
            package: "test".into(),
        },
    )
    .unwrap();
    (r, log)
}

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// A fresh scratch folder.
pub fn scratch() -> PathBuf {
    let n = COUNTER.fetch_add(1, Ordering::SeqCst);
    let dir = std::env::temp_dir().join(format!("sous-test-{}-{n}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes `text` as `name` in `dir` and returns its path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// A tree file whose root is `root`, requiring the test package.
pub fn tree_with_root(root: &str) -> String {
    format!("Tree(requires: [\"test\"], root: {root})")
}

/// The outcome of stepping a tree.
pub struct Stepped {
    /// The probes' log.
    pub log: Vec<String>,
    /// The root status after each cycle (`None` while running).
    pub ends: Vec<Option<RunStatus>>,
    /// Per cycle, the leaf transitions.
    pub transitions: Vec<Vec<(u32, TransitionKind)>>,
    /// Per cycle, the knife command sent and the knife pose observed.
    pub knife: Vec<(ArmCommand, sous_api::nalgebra::Isometry3<f64>)>,
    /// The final status.
    pub status: RunStatus,
}

/// Loads a tree text, builds it on the scripted backend and steps it to its end (at most `max` cycles).
pub fn step_tree(text: &str, overrides: &[(&str, &str)], max: usize) -> Stepped {
    let (registry, log) = registry();
    let dir = scratch();
    let path = write(&dir, "tree.ron", text);
    let backend = ScriptedBackend::bimanual();
    let options = LoadOptions {
        overrides: overrides
            .iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect(),
        backend: Some(sous_api::Backend::info(&backend).clone()),
        ..Default::default()
    };
    let tree =
        load_tree(&path, &registry, &options).unwrap_or_else(|d| panic!("tree refused:\n{d}"));
    let built = build_tree(&tree, &registry, sous_api::Backend::info(&backend), &dir)
        .unwrap_or_else(|d| panic!("{d}"));
    let paths = tree.leaves.iter().map(|l| l.path.clone()).collect();
    let mut ex = Executor::new(
        backend,
        built,
        paths,
        RunOptions::new(max as f64 * 0.001, sous_api::SafetyLimits::reference()),
    )
    .unwrap();
    let mut out = Stepped {
        log: vec![],
        ends: vec![],
        transitions: vec![],
        knife: vec![],
        status: RunStatus::TimeLimit,
    };
    for _ in 0..max {
        let end = ex.step();
        out.transitions
            .push(ex.transitions().iter().map(|t| (t.leaf, t.kind)).collect());
        out.knife
            .push((ex.commands()[0], ex.observation().arms[0].pose));
        out.ends.push(end.clone());
        if let Some(s) = end {
            out.status = s;
            break;
        }
    }
    out.log = log.lock().unwrap().clone();
    out
}

/// Run options for tests: a 600 s limit within the reference safety limits.
pub fn options() -> RunOptions {
    RunOptions::new(600.0, sous_api::SafetyLimits::reference())
}

/// How many entries of the log equal `what`.
pub fn count(log: &[String], what: &str) -> usize {
    log.iter().filter(|l| *l == what).count()
}

/// The registry `sous` makes (`cli/src/packages.rs`, without plugins): the core package and every
/// built-in package.
pub fn builtin_registry() -> Registry {
    let mut registry = Registry::with_core();
    let packages: [&dyn Package; 4] = [
        &sous_slice_dmp::skill::DmpPackage,
        &sous_skills_motion::MotionPackage,
        &sous_monitors_force::ForcePackage,
        &sous_sim::SimPackage,
    ];
    for p in packages {
        let origin = Origin::Builtin {
            package: p.id().to_string(),
        };
        registry
            .add_package(p, origin)
            .unwrap_or_else(|e| panic!("built-in package `{}`: {e}", p.id()));
    }
    registry
}
