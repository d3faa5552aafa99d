//! sous's engine against bonsai-bt: on trees where nothing is pre-empted (memory composites,
//! decorators, retries and repeats), both must call the same leaves in the same order and return the
//! same statuses tick after tick. Trees are generated from a fixed seed.

use crate::support::{Log, scratch, write};
use bonsai_bt::{BT, Event, Status as BStatus, UpdateArgs};
use serde::Deserialize;
use sous_api::{
    BuildContext, BuildError, Factory, Literal, NodeError, NodeKind, NodeSpec, Package, ParamSpec,
    ParamType, RegisterError, Registrar, Skill, Status, TickContext,
};
use sous_framework::bonsai::{BonsaiLeaf, to_behavior};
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

/// A small deterministic generator (SplitMix64).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

fn gen_node(rng: &mut Rng, depth: u32, next_id: &mut i64) -> String {
    let leaf = depth == 0 || rng.below(3) == 0;
    if leaf {
        let id = *next_id;
        *next_id += 1;
        let run = rng.below(3);
        let succeed = rng.below(3) != 0;
        return format!("Skill(\"leaf\", (id: {id}, run: {run}, succeed: {succeed}))");
    }
    match rng.below(7) {
        0..=2 => {
            let name = if rng.below(2) == 0 {
                "Sequence"
            } else {
                "Fallback"
            };
            let n = 1 + rng.below(4);
            let kids: Vec<String> = (0..n).map(|_| gen_node(rng, depth - 1, next_id)).collect();
            format!("{name}([{}])", kids.join(", "))
        }
        3 => format!("Invert({})", gen_node(rng, depth - 1, next_id)),
        4 => {
            let d = if rng.below(2) == 0 {
                "ForceSuccess"
            } else {
                "ForceFailure"
            };
            format!("{d}({})", gen_node(rng, depth - 1, next_id))
        }
        5 => format!(
            "Retry({}, {})",
            1 + rng.below(3),
            gen_node(rng, depth - 1, next_id)
        ),
        _ => format!(
            "Repeat({}, {})",
            1 + rng.below(3),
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
    let mut rng = Rng(2019);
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
