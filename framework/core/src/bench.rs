//! Tick-overhead benchmarks of the engine, shared by the criterion bench and `sous bench tree`.
//!
//! The shapes are those of sous's behavior-tree reference measurements:
//! - **A**: a memory `Sequence` of N skills that succeed at once, so the whole tree completes and
//!   restarts every tick (every leaf is started and ended each tick);
//! - **B**: a `ReactiveSequence` of N−1 blackboard conditions and one skill that stays Running, so
//!   every tick re-walks all N children.
//!
//! Both go through the framework's full path: trees written in sous's format, loaded, validated and
//! built through the registry, ticked by the engine with leaf ids, start and halt bookkeeping,
//! transition records and blackboard reads.

use crate::build::build_tree;
use crate::engine::{Cycle, Engine};
use crate::registry::{Origin, Registry};
use crate::tree::load::{LoadOptions, load_tree};
use sous_api::{
    ArmCommand, ArmCommands, Blackboard, Factory, NodeError, NodeKind, NodeSpec, Observation,
    Package, RegisterError, Registrar, Skill, Status, TickContext,
};
use std::time::Instant;

/// Which tree shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// Sequence of N skills that succeed at once.
    Sequence,
    /// Reactive sequence of N−1 conditions and one Running skill.
    Reactive,
}

struct Instant0;
impl Skill for Instant0 {
    fn tick(&mut self, _ctx: &mut TickContext<'_>) -> Result<Status, NodeError> {
        Ok(Status::Success)
    }
}

struct Forever;
impl Skill for Forever {
    fn tick(&mut self, _ctx: &mut TickContext<'_>) -> Result<Status, NodeError> {
        Ok(Status::Running)
    }
}

/// The `bench` package: `bench.succeed` and `bench.forever`.
#[derive(Debug, Clone, Copy)]
pub struct BenchPackage;

impl Package for BenchPackage {
    fn id(&self) -> &str {
        "bench"
    }

    fn version(&self) -> &str {
        env!("CARGO_PKG_VERSION")
    }

    fn register(&self, r: &mut dyn Registrar) -> Result<(), RegisterError> {
        let spec = |name: &str, summary: &str| NodeSpec {
            name: name.into(),
            kind: NodeKind::Skill,
            summary: summary.into(),
            params: vec![],
        };
        r.register(
            spec("bench.succeed", "Succeeds at once."),
            Factory::Skill(Box::new(|_, _| Ok(Box::new(Instant0)))),
        )?;
        r.register(
            spec("bench.forever", "Runs forever."),
            Factory::Skill(Box::new(|_, _| Ok(Box::new(Forever)))),
        )
    }
}

/// The tree text of a shape with `n` leaves.
pub fn tree_text(shape: Shape, n: usize) -> String {
    let n = n.max(1);
    let children: Vec<String> = match shape {
        Shape::Sequence => (0..n).map(|_| "Skill(\"succeed\")".to_string()).collect(),
        Shape::Reactive => {
            let mut v: Vec<String> = (0..n - 1)
                .map(|_| "Condition(key: \"ready\", eq: true)".to_string())
                .collect();
            v.push("Skill(\"forever\")".into());
            v
        }
    };
    let composite = match shape {
        Shape::Sequence => "Sequence",
        Shape::Reactive => "ReactiveSequence",
    };
    let set = if shape == Shape::Reactive {
        "Set(\"ready\", true), "
    } else {
        ""
    };
    format!(
        "Tree(requires: [\"bench\"], root: Sequence([{set}{composite}([{}])]))",
        children.join(", ")
    )
}

/// A ready-to-tick engine of a shape, with its blackboard and an observation of one arm.
pub struct Bench {
    engine: Engine,
    blackboard: Blackboard,
    obs: Observation,
    commands: ArmCommands,
    t: f64,
    n: usize,
}

impl std::fmt::Debug for Bench {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bench")
            .field("nodes", &self.engine.node_count())
            .finish()
    }
}

impl Bench {
    /// Loads, validates and builds the tree of a shape through the registry.
    pub fn new(shape: Shape, n: usize) -> Result<Bench, String> {
        let mut registry = Registry::with_core();
        registry
            .add_package(
                &BenchPackage,
                Origin::Builtin {
                    package: "bench".into(),
                },
            )
            .map_err(|e| e.to_string())?;
        let dir = std::env::temp_dir().join(format!("sous-bench-{}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
        let path = dir.join(format!("{shape:?}-{n}.ron"));
        std::fs::write(&path, tree_text(shape, n)).map_err(|e| e.to_string())?;
        let backend = crate::scripted::ScriptedBackend::new(&[("arm", Default::default())]);
        let info = sous_api::Backend::info(&backend).clone();
        let tree = load_tree(
            &path,
            &registry,
            &LoadOptions {
                backend: Some(info.clone()),
                ..Default::default()
            },
        )
        .map_err(|d| d.to_string())?;
        let built = build_tree(&tree, &registry, &info, &dir).map_err(|d| d.to_string())?;
        let mut obs = Observation::default();
        obs.arms.push(Default::default());
        let commands = ArmCommands::new(vec![ArmCommand::hold(obs.arms[0].pose)]);
        let mut b = Bench {
            engine: built.engine,
            blackboard: built.blackboard,
            obs,
            commands,
            t: 0.0,
            n: n.max(1),
        };
        // The first tick sets the blackboard key the conditions read and starts the Running leaf.
        b.tick();
        Ok(b)
    }

    /// One tick of the whole tree; returns the root status.
    #[inline]
    pub fn tick(&mut self) -> Status {
        self.engine.clear_transitions();
        self.t += 0.001;
        let mut c = Cycle {
            t: self.t,
            dt: 0.001,
            obs: &self.obs,
            blackboard: &mut self.blackboard,
            commands: &mut self.commands,
            cycle: (self.t * 1000.0) as u64,
        };
        self.engine.tick(&mut c)
    }

    /// Number of nodes ticked per tick in the measured composite (N).
    pub fn leaves(&self) -> usize {
        self.n
    }
}

/// Median nanoseconds per leaf per tick over `repeats` runs of `ticks` ticks each, by wall time on
/// the calling thread. The expected root status is checked every tick.
pub fn measure(shape: Shape, n: usize, ticks: usize, repeats: usize) -> Result<f64, String> {
    let mut bench = Bench::new(shape, n)?;
    let expect = match shape {
        Shape::Sequence => Status::Success,
        Shape::Reactive => Status::Running,
    };
    for _ in 0..1000 {
        if bench.tick() != expect {
            return Err("unexpected status during warm-up".into());
        }
    }
    let mut per_node = Vec::with_capacity(repeats);
    for _ in 0..repeats.max(1) {
        let start = Instant::now();
        let mut ok = true;
        for _ in 0..ticks {
            ok &= bench.tick() == expect;
        }
        let ns = start.elapsed().as_nanos() as f64;
        if !ok {
            return Err("unexpected status".into());
        }
        per_node.push(ns / ticks as f64 / bench.leaves() as f64);
    }
    per_node.sort_by(f64::total_cmp);
    Ok(per_node[per_node.len() / 2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_shapes_tick_to_their_expected_status() {
        let mut a = Bench::new(Shape::Sequence, 10).unwrap();
        assert_eq!(a.leaves(), 10);
        assert_eq!(a.tick(), Status::Success);
        assert_eq!(a.tick(), Status::Success);
        let mut b = Bench::new(Shape::Reactive, 10).unwrap();
        assert_eq!(b.leaves(), 10);
        assert_eq!(b.tick(), Status::Running);
        assert_eq!(b.tick(), Status::Running);
    }
}
