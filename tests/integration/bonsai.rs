//! sous's engine against bonsai-bt: on trees where nothing is pre-empted (memory composites,
//! decorators, retries and repeats), both must call the same leaves in the same order and return the
//! same statuses tick after tick. Trees are generated from a fixed seed (`rand_chacha::ChaCha8Rng`).
//!
//! The reference compile of a loaded tree to a `bonsai_bt::Behavior` lives here, in [`compile`]: it
//! is the only user of bonsai-bt, which is why bonsai-bt is a dev-dependency of this test crate and
//! not a dependency of sous-framework.

use crate::support::{Log, scratch, write};
use bonsai_bt::{BT, Event, Status as BStatus, UpdateArgs};
use compile::{BonsaiLeaf, to_behavior};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;
use sous_api::{
    BuildContext, BuildError, Factory, Literal, NodeError, NodeKind, NodeSpec, Package, ParamSpec,
    ParamType, RegisterError, Registrar, Skill, Status, TickContext,
};
use sous_framework::build::build_tree;
use sous_framework::engine::Cycle;
use sous_framework::tree::load::LeafPlanKind;
use sous_framework::{LoadOptions, Origin, Registry, load_tree};
use std::sync::{Arc, Mutex};

#[derive(Deserialize)]
struct LeafConfig {
    id: i64,
    run: i64,
    succeed: bool,
}

/// Runs `run` ticks, then returns its result; logs its id on every tick.
struct Scripted {
    c: LeafConfig,
    count: i64,
    log: Log,
}

impl Skill for Scripted {
    fn start(&mut self, _ctx: &mut TickContext<'_>) -> Result<(), NodeError> {
        self.count = 0;
        Ok(())
    }

    fn tick(&mut self, _ctx: &mut TickContext<'_>) -> Result<Status, NodeError> {
        self.log.lock().unwrap().push(self.c.id.to_string());
        self.count += 1;
        if self.count <= self.c.run {
            return Ok(Status::Running);
        }
        Ok(if self.c.succeed {
            Status::Success
        } else {
            Status::Failure
        })
    }
}

struct DiffPackage(Log);

impl Package for DiffPackage {
    fn id(&self) -> &str {
        "diff"
    }
    fn version(&self) -> &str {
        "0"
    }
    fn register(&self, r: &mut dyn Registrar) -> Result<(), RegisterError> {
        let log = self.0.clone();
        let int = ParamType::Integer {
            min: Some(0),
            max: None,
        };
        r.register(
            NodeSpec {
                name: "diff.leaf".into(),
                kind: NodeKind::Skill,
                summary: "Scripted leaf.".into(),
                params: vec![
                    ParamSpec::required("id", int.clone(), "Id in the log."),
                    ParamSpec::required("run", int, "Running ticks before the result."),
                    ParamSpec::optional("succeed", ParamType::Bool, Literal::Bool(true), "Result."),
                ],
            },
            Factory::Skill(Box::new(move |config, _ctx: &mut BuildContext<'_>| {
                let c: LeafConfig =
                    ron::from_str(config).map_err(|e| BuildError::new(e.to_string()))?;
                Ok(Box::new(Scripted {
                    c,
                    count: 0,
                    log: log.clone(),
                }))
            })),
        )
    }
}

/// The same tree as a `bonsai_bt::Behavior`, the reference semantics of the engine.
///
/// Every construct has a bonsai-bt form: `Retry(n)` becomes a `Select` of `n` copies of its child and
/// `Repeat(n)` a `Sequence` of `n` copies (bonsai-bt has neither), `ForceFailure` is
/// `Invert(AlwaysSucceed(…))`, `Until(body, cond)` is `Race([body, cond-as-a-wait])`. Leaves become
/// `Action(BonsaiLeaf)` carrying the leaf's id, since bonsai-bt gives actions no identity of its own.
/// What bonsai-bt cannot express is halting: its ticks of this behavior never tell a pre-empted leaf.
mod compile {
    use bonsai_bt::Behavior;
    use sous_framework::tree::format::{ControlOp, DecoratorOp, ParallelPolicy};
    use sous_framework::tree::load::{PlanKind, PlanNode};

    /// A leaf as a bonsai-bt action.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum BonsaiLeaf {
        /// Tick leaf `id` once.
        Tick(u32),
        /// Return Running until leaf `id` (a condition) succeeds, then Success.
        WaitFor(u32),
        /// Fail at once (the `Fail` node).
        Fail,
    }

    /// Largest number of copies an unrolled `Retry` or `Repeat` may make.
    pub const MAX_UNROLL: u32 = 1000;

    /// Compiles an inlined tree to a bonsai-bt behavior; `None` when a `Repeat` has no count or a
    /// count above [`MAX_UNROLL`] (bonsai-bt would need a loop that never ends or an enormous tree).
    pub fn to_behavior(n: &PlanNode) -> Option<Behavior<BonsaiLeaf>> {
        Some(match &n.kind {
            PlanKind::Control(op, cs) => {
                let kids: Option<Vec<_>> = cs.iter().map(to_behavior).collect();
                let kids = kids?;
                match op {
                    ControlOp::Sequence => Behavior::Sequence(kids),
                    ControlOp::ReactiveSequence => Behavior::Sequence(kids).memory(false),
                    ControlOp::Fallback => Behavior::Select(kids),
                    ControlOp::ReactiveFallback => Behavior::Select(kids).memory(false),
                    ControlOp::Parallel(ParallelPolicy::All) => Behavior::WhenAll(kids),
                    ControlOp::Parallel(ParallelPolicy::Any) => Behavior::WhenAny(kids),
                    ControlOp::Parallel(ParallelPolicy::Race) => Behavior::Race(kids),
                }
            }
            PlanKind::Decorator(op, c) => {
                let c = Box::new(to_behavior(c)?);
                match op {
                    DecoratorOp::Invert => Behavior::Invert(c),
                    DecoratorOp::ForceSuccess => Behavior::AlwaysSucceed(c),
                    _ => Behavior::Invert(Box::new(Behavior::AlwaysSucceed(c))),
                }
            }
            PlanKind::Timeout(s, c) => Behavior::Timeout(*s, Box::new(to_behavior(c)?)),
            PlanKind::Retry(k, c) if *k <= MAX_UNROLL => {
                Behavior::Select(vec![to_behavior(c)?; *k as usize])
            }
            PlanKind::Repeat(Some(k), c) if *k <= MAX_UNROLL => {
                Behavior::Sequence(vec![to_behavior(c)?; *k as usize])
            }
            PlanKind::Retry(..) | PlanKind::Repeat(..) => return None,
            PlanKind::Until(b, c) => {
                let cond = match &c.kind {
                    PlanKind::Leaf(i) => Behavior::Action(BonsaiLeaf::WaitFor(*i as u32)),
                    _ => return None,
                };
                Behavior::Race(vec![to_behavior(b)?, cond])
            }
            PlanKind::Wait(s) => Behavior::Wait(*s),
            PlanKind::Leaf(i) => Behavior::Action(BonsaiLeaf::Tick(*i as u32)),
            PlanKind::Succeed => {
                Behavior::AlwaysSucceed(Box::new(Behavior::Action(BonsaiLeaf::Fail)))
            }
            PlanKind::Fail => Behavior::Action(BonsaiLeaf::Fail),
            PlanKind::SubTree(_, body) => to_behavior(body)?,
        })
    }
}

/// Uniform in `0..n`.
fn below(rng: &mut ChaCha8Rng, n: u64) -> u64 {
    rng.random_range(0..n)
}

fn gen_node(rng: &mut ChaCha8Rng, depth: u32, next_id: &mut i64) -> String {
    let leaf = depth == 0 || below(rng, 3) == 0;
    if leaf {
        let id = *next_id;
        *next_id += 1;
        let run = below(rng, 3);
        let succeed = below(rng, 3) != 0;
        return format!("Skill(\"leaf\", (id: {id}, run: {run}, succeed: {succeed}))");
    }
    match below(rng, 7) {
        0..=2 => {
            let name = if below(rng, 2) == 0 {
                "Sequence"
            } else {
                "Fallback"
            };
            let n = 1 + below(rng, 4);
            let kids: Vec<String> = (0..n).map(|_| gen_node(rng, depth - 1, next_id)).collect();
            format!("{name}([{}])", kids.join(", "))
        }
        3 => format!("Invert({})", gen_node(rng, depth - 1, next_id)),
        4 => {
            let d = if below(rng, 2) == 0 {
                "ForceSuccess"
            } else {
                "ForceFailure"
            };
            format!("{d}({})", gen_node(rng, depth - 1, next_id))
        }
        5 => format!(
            "Retry({}, {})",
            1 + below(rng, 3),
            gen_node(rng, depth - 1, next_id)
        ),
        _ => format!(
            "Repeat({}, {})",
            1 + below(rng, 3),
            gen_node(rng, depth - 1, next_id)
        ),
    }
}

fn status_of(s: BStatus) -> Status {
    match s {
        BStatus::Success => Status::Success,
        BStatus::Failure => Status::Failure,
        BStatus::Running => Status::Running,
    }
}

#[test]
fn the_engine_ticks_like_bonsai_bt_where_nothing_is_pre_empted() {
    let mut rng = ChaCha8Rng::seed_from_u64(2019);
    for case in 0..60 {
        let mut next_id = 0;
        let root = gen_node(&mut rng, 4, &mut next_id);
        let text = format!("Tree(requires: [\"diff\"], root: {root})");
        let log: Log = Arc::new(Mutex::new(Vec::new()));
        let mut registry = Registry::with_core();
        registry
            .add_package(
                &DiffPackage(log.clone()),
                Origin::Builtin {
                    package: "diff".into(),
                },
            )
            .unwrap();
        let dir = scratch();
        let path = write(&dir, "t.ron", &text);
        let tree = load_tree(&path, &registry, &LoadOptions::default()).unwrap();
        let backend = sous_framework::scripted::ScriptedBackend::bimanual();
        let mut built =
            build_tree(&tree, &registry, sous_api::Backend::info(&backend), &dir).unwrap();

        // The bonsai side: the same plan, leaves scripted from the same parameters.
        let behavior = to_behavior(&tree.root).expect("every generated tree compiles to bonsai-bt");
        let scripts: Vec<(i64, i64, bool)> = tree
            .leaves
            .iter()
            .map(|l| match &l.kind {
                LeafPlanKind::Registered { values, .. } => {
                    let get = |n: &str| values.iter().find(|(k, _)| k == n).map(|(_, v)| v.clone());
                    let int = |n: &str| match get(n) {
                        Some(Literal::Integer(i)) => i,
                        _ => panic!("{n}"),
                    };
                    let succeed = matches!(get("succeed"), Some(Literal::Bool(true)));
                    (int("id"), int("run"), succeed)
                }
                _ => panic!("only scripted leaves"),
            })
            .collect();
        let mut bt = BT::new(behavior, ());
        let mut counts = vec![0i64; scripts.len()];
        let mut bonsai_log: Vec<String> = Vec::new();

        let mut obs = sous_api::Observation::default();
        obs.arms.resize_with(2, Default::default);
        let mut commands =
            sous_api::ArmCommands::new(vec![sous_api::ArmCommand::hold(Default::default()); 2]);
        let event: Event = UpdateArgs { dt: 0.001 }.into();
        for tick in 0..40 {
            let mut cycle = Cycle {
                t: tick as f64 * 0.001,
                dt: 0.001,
                obs: &obs,
                blackboard: &mut built.blackboard,
                commands: &mut commands,
                cycle: tick,
            };
            let ours = built.engine.tick(&mut cycle);
            let theirs = bt.tick(
                &event,
                &mut |args: bonsai_bt::ActionArgs<Event, BonsaiLeaf>, _: &mut ()| match *args.action
                {
                    BonsaiLeaf::Tick(i) => {
                        let (id, run, succeed) = scripts[i as usize];
                        bonsai_log.push(id.to_string());
                        counts[i as usize] += 1;
                        if counts[i as usize] <= run {
                            return bonsai_bt::RUNNING;
                        }
                        counts[i as usize] = 0;
                        (
                            if succeed {
                                BStatus::Success
                            } else {
                                BStatus::Failure
                            },
                            args.dt,
                        )
                    }
                    BonsaiLeaf::Fail | BonsaiLeaf::WaitFor(_) => (BStatus::Failure, args.dt),
                },
            );
            let theirs = theirs
                .map(|(s, _)| status_of(s))
                .expect("bonsai ticks until its root finishes");
            assert_eq!(ours, theirs, "case {case} tick {tick}: {text}");
            if theirs != Status::Running {
                bt.reset_bt();
            }
        }
        assert_eq!(*log.lock().unwrap(), bonsai_log, "case {case}: {text}");
    }
}
