//! The tick engine: a flattened behavior tree with BehaviorTree.CPP's semantics and exact halting.
//!
//! The engine owns the lifecycle that bonsai-bt leaves out: every leaf has an id, a leaf's first tick
//! calls `start()`, and whenever a composite stops ticking a Running child (a race another child won,
//! a timeout, a reactive re-check, a satisfied `Until`) it halts that child's whole subtree *in the
//! same cycle*, calling `halt()` exactly once on each Running leaf and holding its arms still.
//!
//! Nodes live in one array with their children contiguous in another, and per-node state is a small
//! fixed record, so a tick is a walk over arrays with one dynamic call per leaf and no allocation.

use crate::tree::format::ControlOp;
use crate::tree::format::{CompareOp, DecoratorOp};
use crate::tree::load::{LeafPlan, LeafPlanKind, ParallelPolicy, PlanKind, PlanNode};
use sous_api::{
    ArmCommand, ArmCommands, Blackboard, Condition, KeyId, NodeError, Observation, Skill, Status,
    TickContext, Value,
};

/// Most runs of a `Retry` or `Repeat` body within one cycle; the rest continue in the next cycles.
pub const MAX_RUNS_PER_CYCLE: u32 = 1000;

/// Slack when comparing times, so that a 1.0 s timeout ticked at 1 ms expires after exactly 1000 cycles.
const TIME_EPS: f64 = 1e-9;

/// A built leaf.
pub enum LeafNode {
    /// A skill.
    Skill(Box<dyn Skill>),
    /// A condition.
    Condition(Box<dyn Condition>),
    /// A blackboard comparison.
    Compare {
        /// The key.
        key: KeyId,
        /// The operator.
        op: CompareOp,
        /// The value compared with.
        value: Value,
    },
    /// A failure with a message.
    Fail {
        /// The message.
        message: String,
    },
    /// A blackboard write.
    Set {
        /// The key.
        key: KeyId,
        /// The value written.
        value: Value,
    },
}

impl std::fmt::Debug for LeafNode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LeafNode::Skill(_) => write!(f, "Skill"),
            LeafNode::Condition(_) => write!(f, "Condition"),
            LeafNode::Compare { key, op, value } => write!(f, "Compare({key:?} {op:?} {value:?})"),
            LeafNode::Set { key, value } => write!(f, "Set({key:?} = {value:?})"),
            LeafNode::Fail { message } => write!(f, "Fail({message:?})"),
        }
    }
}

/// What happened to a leaf.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TransitionKind {
    /// First tick: `start()` was called.
    Started,
    /// It returned Success.
    Succeeded,
    /// It returned Failure.
    Failed,
    /// It was pre-empted while Running: `halt()` was called.
    Halted,
    /// It raised an error (a panic in a plugin counts); it failed and its arms hold still.
    Error,
}

/// One leaf transition, in the order they happened.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// The leaf's id (index into the tree's leaves).
    pub leaf: u32,
    /// What happened.
    pub kind: TransitionKind,
    /// When (s).
    pub t: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Op {
    Sequence,
    ReactiveSequence,
    Fallback,
    ReactiveFallback,
    Parallel(ParallelPolicy),
    Invert,
    ForceSuccess,
    ForceFailure,
    Timeout(f64),
    Retry(u32),
    Repeat(Option<u32>),
    Until,
    Wait(f64),
    Leaf(u32),
    Succeed,
    Fail,
}

#[derive(Debug, Clone, Copy)]
struct EngineNode {
    op: Op,
    first: u32,
    len: u32,
}

#[derive(Debug, Clone, Copy, Default)]
struct NodeState {
    running: bool,
    cursor: u32,
    count: u32,
    t0: f64,
}

/// Parallel child results: not finished yet, succeeded, failed.
const PENDING: u8 = 0;
const SUCCEEDED: u8 = 1;
const FAILED: u8 = 2;

/// Everything a tick may touch besides the tree.
#[derive(Debug)]
pub struct Cycle<'a> {
    /// Backend time (s).
    pub t: f64,
    /// Control period (s).
    pub dt: f64,
    /// This cycle's observation.
    pub obs: &'a Observation,
    /// The blackboard.
    pub blackboard: &'a mut Blackboard,
    /// The arms' command slots.
    pub commands: &'a mut ArmCommands,
    /// The executor's cycle count: which cycle's writes to the command slots are current.
    pub cycle: u64,
}

impl Cycle<'_> {
    /// The context a leaf sees, with events visible from `scope_start`.
    fn context(&mut self, scope_start: f64) -> TickContext<'_> {
        TickContext {
            t: self.t,
            dt: self.dt,
            scope_start,
            obs: self.obs,
            blackboard: self.blackboard,
            commands: self.commands,
        }
    }
}

#[derive(Debug)]
struct LeafSlot {
    node: LeafNode,
    node_id: u32,
    error: Option<String>,
}

/// A built tree, ready to tick.
#[derive(Debug)]
pub struct Engine {
    nodes: Vec<EngineNode>,
    children: Vec<u32>,
    state: Vec<NodeState>,
    child_result: Vec<u8>,
    leaves: Vec<LeafSlot>,
    transitions: Vec<Transition>,
    halts: u64,
}

impl Engine {
    /// Flattens a plan; `leaves[i]` is the built node of the plan's leaf `i`.
    pub fn new(root: &PlanNode, leaves: Vec<LeafNode>) -> Engine {
        let mut e = Engine {
            nodes: Vec::new(),
            children: Vec::new(),
            state: Vec::new(),
            child_result: Vec::new(),
            leaves: leaves
                .into_iter()
                .map(|node| LeafSlot {
                    node,
                    node_id: 0,
                    error: None,
                })
                .collect(),
            transitions: Vec::with_capacity(1024),
            halts: 0,
        };
        e.flatten(root);
        e.state = vec![NodeState::default(); e.nodes.len()];
        e.child_result = vec![PENDING; e.children.len()];
        e
    }

    fn flatten(&mut self, n: &PlanNode) -> u32 {
        let op = match &n.kind {
            PlanKind::Control(op, _) => match op {
                ControlOp::Sequence => Op::Sequence,
                ControlOp::ReactiveSequence => Op::ReactiveSequence,
                ControlOp::Fallback => Op::Fallback,
                ControlOp::ReactiveFallback => Op::ReactiveFallback,
                ControlOp::Parallel(p) => Op::Parallel(*p),
            },
            PlanKind::Decorator(op, _) => match op {
                DecoratorOp::Invert => Op::Invert,
                DecoratorOp::ForceSuccess => Op::ForceSuccess,
                _ => Op::ForceFailure,
            },
            PlanKind::Timeout(s, _) => Op::Timeout(*s),
            PlanKind::Retry(k, _) => Op::Retry(*k),
            PlanKind::Repeat(k, _) => Op::Repeat(*k),
            PlanKind::Until(..) => Op::Until,
            PlanKind::Wait(s) => Op::Wait(*s),
            PlanKind::Leaf(i) => Op::Leaf(*i as u32),
            PlanKind::Succeed => Op::Succeed,
            PlanKind::Fail => Op::Fail,
            // A subtree is only a name around its body: the body is the node.
            PlanKind::SubTree(_, body) => return self.flatten(body),
        };
        let kids: Vec<&PlanNode> = match &n.kind {
            PlanKind::Control(_, cs) => cs.iter().collect(),
            PlanKind::Decorator(_, c)
            | PlanKind::Timeout(_, c)
            | PlanKind::Retry(_, c)
            | PlanKind::Repeat(_, c) => {
                vec![c.as_ref()]
            }
            PlanKind::Until(b, c) => vec![b.as_ref(), c.as_ref()],
            _ => Vec::new(),
        };
        let id = self.nodes.len() as u32;
        let first = self.children.len() as u32;
        self.nodes.push(EngineNode {
            op,
            first,
            len: kids.len() as u32,
        });
        self.children.extend(std::iter::repeat_n(0, kids.len()));
        for (k, child) in kids.into_iter().enumerate() {
            let cid = self.flatten(child);
            self.children[first as usize + k] = cid;
        }
        if let Op::Leaf(i) = op
            && let Some(slot) = self.leaves.get_mut(i as usize)
        {
            slot.node_id = id;
        }
        id
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Number of leaves.
    pub fn leaf_count(&self) -> usize {
        self.leaves.len()
    }

    /// Whether a leaf is Running now.
    pub fn is_running(&self, leaf: usize) -> bool {
        self.leaves
            .get(leaf)
            .is_some_and(|l| self.state[l.node_id as usize].running)
    }

    /// Whether the leaf is a skill (as opposed to a check).
    pub fn is_skill(&self, leaf: usize) -> bool {
        matches!(
            self.leaves.get(leaf).map(|l| &l.node),
            Some(LeafNode::Skill(_))
        )
    }

    /// The arms a skill leaf declares it moves (empty for other leaves): what a recording or a
    /// dataset says the knife was doing is the skill running on the knife's arm.
    pub fn skill_arms(&self, leaf: usize) -> &[usize] {
        match self.leaves.get(leaf).map(|l| &l.node) {
            Some(LeafNode::Skill(skill)) => skill.arms(),
            _ => &[],
        }
    }

    /// The error of a leaf's last failure, if it raised one.
    pub fn leaf_error(&self, leaf: usize) -> Option<&str> {
        self.leaves.get(leaf).and_then(|l| l.error.as_deref())
    }

    /// Transitions since the last [`clear_transitions`](Engine::clear_transitions).
    pub fn transitions(&self) -> &[Transition] {
        &self.transitions
    }

    /// Forgets the recorded transitions (keeps the buffer).
    pub fn clear_transitions(&mut self) {
        self.transitions.clear();
    }

    /// Number of halts so far.
    pub fn halt_count(&self) -> u64 {
        self.halts
    }

    /// Ticks the tree once. When the root returns Success or Failure it is idle again, so the next
    /// tick starts the tree over.
    pub fn tick(&mut self, c: &mut Cycle<'_>) -> Status {
        let root = 0;
        self.tick_node(root, c, f64::NEG_INFINITY)
    }

    /// Ticks the tree once, with events visible from `scope_start` for nodes outside any `Until`.
    pub fn tick_from(&mut self, c: &mut Cycle<'_>, scope_start: f64) -> Status {
        self.tick_node(0, c, scope_start)
    }

    /// Halts every Running node (an abort, a safety stop, the end of a run).
    pub fn halt_all(&mut self, c: &mut Cycle<'_>) {
        if !self.nodes.is_empty() {
            self.halt(0, c);
        }
    }

    fn child(&self, n: u32, k: u32) -> u32 {
        self.children[(self.nodes[n as usize].first + k) as usize]
    }

    fn tick_node(&mut self, id: u32, c: &mut Cycle<'_>, scope: f64) -> Status {
        let node = self.nodes[id as usize];
        let i = id as usize;
        match node.op {
            Op::Leaf(leaf) => self.tick_leaf(id, leaf, c, scope),
            Op::Sequence | Op::Fallback => {
                let (keep_going, stop) = if node.op == Op::Sequence {
                    (Status::Success, Status::Failure)
                } else {
                    (Status::Failure, Status::Success)
                };
                if !self.state[i].running {
                    self.state[i].running = true;
                    self.state[i].cursor = 0;
                }
                let mut k = self.state[i].cursor;
                while k < node.len {
                    let s = self.tick_node(self.child(id, k), c, scope);
                    if s == Status::Running {
                        self.state[i].cursor = k;
                        return Status::Running;
                    }
                    if s == stop {
                        self.state[i].running = false;
                        return stop;
                    }
                    debug_assert_eq!(s, keep_going);
                    k += 1;
                }
                self.state[i].running = false;
                keep_going
            }
            Op::ReactiveSequence | Op::ReactiveFallback => {
                let stop = if node.op == Op::ReactiveSequence {
                    Status::Failure
                } else {
                    Status::Success
                };
                self.state[i].running = true;
                for k in 0..node.len {
                    let s = self.tick_node(self.child(id, k), c, scope);
                    if s == Status::Running || s == stop {
                        // Whatever ran after this child before is pre-empted.
                        for j in k + 1..node.len {
                            self.halt(self.child(id, j), c);
                        }
                        if s == stop {
                            self.state[i].running = false;
                        }
                        return s;
                    }
                }
                self.state[i].running = false;
                if stop == Status::Failure {
                    Status::Success
                } else {
                    Status::Failure
                }
            }
            Op::Parallel(policy) => self.tick_parallel(id, policy, c, scope),
            Op::Invert | Op::ForceSuccess | Op::ForceFailure => {
                self.state[i].running = true;
                let s = self.tick_node(self.child(id, 0), c, scope);
                if s == Status::Running {
                    return s;
                }
                self.state[i].running = false;
                match (node.op, s) {
                    (Op::Invert, Status::Success) => Status::Failure,
                    (Op::Invert, _) => Status::Success,
                    (Op::ForceSuccess, _) => Status::Success,
                    _ => Status::Failure,
                }
            }
            Op::Timeout(limit) => {
                if !self.state[i].running {
                    self.state[i].running = true;
                    self.state[i].t0 = c.t;
                }
                if c.t - self.state[i].t0 >= limit - TIME_EPS {
                    self.halt(self.child(id, 0), c);
                    self.state[i].running = false;
                    return Status::Failure;
                }
                let s = self.tick_node(self.child(id, 0), c, scope);
                if s != Status::Running {
                    self.state[i].running = false;
                }
                s
            }
            Op::Retry(attempts) => self.tick_loop(id, c, Status::Failure, Some(attempts)),
            Op::Repeat(times) => self.tick_loop(id, c, Status::Success, times),
            Op::Until => {
                if !self.state[i].running {
                    self.state[i].running = true;
                    self.state[i].t0 = c.t;
                }
                let t0 = self.state[i].t0;
                let (body, cond) = (self.child(id, 0), self.child(id, 1));
                if self.tick_node(cond, c, t0) == Status::Success {
                    self.halt(body, c);
                    self.state[i].running = false;
                    return Status::Success;
                }
                let s = self.tick_node(body, c, t0);
                if s != Status::Running {
                    self.halt(cond, c);
                    self.state[i].running = false;
                }
                s
            }
            Op::Wait(secs) => {
                if !self.state[i].running {
                    self.state[i].running = true;
                    self.state[i].t0 = c.t;
                }
                if c.t - self.state[i].t0 >= secs - TIME_EPS {
                    self.state[i].running = false;
                    Status::Success
                } else {
                    Status::Running
                }
            }
            Op::Succeed => Status::Success,
            Op::Fail => Status::Failure,
        }
    }

    /// `Retry` (again after a Failure) and `Repeat` (again after a Success): the next attempt starts
    /// in the cycle the previous one ended, up to `limit` runs; without a limit, one run per cycle.
    /// However large the count, at most [`MAX_RUNS_PER_CYCLE`] runs happen in one cycle, so a tree
    /// cannot hold up the control loop (and with it the monitors and the safety envelope).
    fn tick_loop(
        &mut self,
        id: u32,
        c: &mut Cycle<'_>,
        again_on: Status,
        limit: Option<u32>,
    ) -> Status {
        let i = id as usize;
        if !self.state[i].running {
            self.state[i].running = true;
            self.state[i].count = 0;
            self.state[i].t0 = c.t;
        }
        for _ in 0..MAX_RUNS_PER_CYCLE {
            let s = self.tick_node(self.child(id, 0), c, self.state[i].t0);
            if s != again_on {
                if s != Status::Running {
                    self.state[i].running = false;
                }
                return s;
            }
            self.state[i].count = self.state[i].count.saturating_add(1);
            self.state[i].t0 = c.t;
            match limit {
                Some(n) if self.state[i].count >= n => {
                    self.state[i].running = false;
                    return s;
                }
                Some(_) => {}
                None => return Status::Running,
            }
        }
        Status::Running
    }

    fn tick_parallel(
        &mut self,
        id: u32,
        policy: ParallelPolicy,
        c: &mut Cycle<'_>,
        scope: f64,
    ) -> Status {
        let node = self.nodes[id as usize];
        let i = id as usize;
        let base = node.first as usize;
        if !self.state[i].running {
            self.state[i].running = true;
            self.child_result[base..base + node.len as usize].fill(PENDING);
        }
        let mut decided = None;
        for k in 0..node.len {
            if self.child_result[base + k as usize] != PENDING {
                continue;
            }
            let s = self.tick_node(self.child(id, k), c, scope);
            let r = match s {
                Status::Running => continue,
                Status::Success => SUCCEEDED,
                Status::Failure => FAILED,
            };
            self.child_result[base + k as usize] = r;
            let decisive = match policy {
                ParallelPolicy::Race => true,
                ParallelPolicy::All => r == FAILED,
                ParallelPolicy::Any => r == SUCCEEDED,
            };
            if decisive {
                decided = Some(s);
                break;
            }
        }
        if decided.is_none() {
            let results = &self.child_result[base..base + node.len as usize];
            if results.iter().all(|r| *r != PENDING) {
                decided = Some(match policy {
                    ParallelPolicy::Any => Status::Failure,
                    _ => Status::Success,
                });
            }
        }
        match decided {
            Some(s) => {
                for k in 0..node.len {
                    self.halt(self.child(id, k), c);
                }
                self.state[i].running = false;
                s
            }
            None => Status::Running,
        }
    }

    fn tick_leaf(&mut self, id: u32, leaf: u32, c: &mut Cycle<'_>, scope: f64) -> Status {
        let first = !self.state[id as usize].running;
        let t = c.t;
        c.commands.begin_writes(leaf, c.cycle);
        let slot = &mut self.leaves[leaf as usize];
        let mut ctx = c.context(scope);
        let result: Result<Status, NodeError> = match &mut slot.node {
            LeafNode::Skill(skill) => {
                if first {
                    self.transitions.push(Transition {
                        leaf,
                        kind: TransitionKind::Started,
                        t,
                    });
                }
                // A panicking skill fails like one that returned an error: its arms hold and the
                // tree goes on (or stops) as it would on that error.
                contained(|| {
                    let started = if first { skill.start(&mut ctx) } else { Ok(()) };
                    started.and_then(|()| skill.tick(&mut ctx))
                })
            }
            LeafNode::Condition(cond) => contained(|| {
                let started = if first { cond.start(&mut ctx) } else { Ok(()) };
                started.and_then(|()| cond.check(&mut ctx)).map(status_of)
            }),
            LeafNode::Compare { key, op, value } => {
                Ok(status_of(compare(ctx.blackboard.get(*key), *op, value)))
            }
            LeafNode::Fail { message } => Err(NodeError::new(message.clone())),
            LeafNode::Set { key, value } => ctx
                .blackboard
                .set(*key, value.clone())
                .map(|()| Status::Success)
                .map_err(|e| NodeError::new(e.to_string())),
        };
        match result {
            Ok(Status::Running) => {
                self.state[id as usize].running = true;
                Status::Running
            }
            Ok(s) => {
                self.state[id as usize].running = false;
                if let LeafNode::Skill(skill) = &slot.node {
                    // A skill that gives up leaves its arms still, not pushing toward its last target.
                    if s == Status::Failure {
                        hold_leaf_arms(leaf, skill.arms(), c);
                    }
                    let kind = if s == Status::Success {
                        TransitionKind::Succeeded
                    } else {
                        TransitionKind::Failed
                    };
                    self.transitions.push(Transition { leaf, kind, t: c.t });
                }
                s
            }
            Err(err) => {
                self.state[id as usize].running = false;
                slot.error = Some(err.message);
                if let LeafNode::Skill(skill) = &slot.node {
                    hold_leaf_arms(leaf, skill.arms(), c);
                }
                self.transitions.push(Transition {
                    leaf,
                    kind: TransitionKind::Error,
                    t: c.t,
                });
                Status::Failure
            }
        }
    }

    fn halt(&mut self, id: u32, c: &mut Cycle<'_>) {
        if !self.state[id as usize].running {
            return;
        }
        self.state[id as usize].running = false;
        let node = self.nodes[id as usize];
        if let Op::Leaf(leaf) = node.op {
            let slot = &mut self.leaves[leaf as usize];
            if let LeafNode::Skill(skill) = &mut slot.node {
                c.commands.begin_writes(leaf, c.cycle);
                // A skill that panics while halting is held all the same.
                if let Err(e) = contained(|| {
                    skill.halt(&mut c.context(c.t));
                    Ok(())
                }) {
                    slot.error = Some(e.message);
                }
                hold_leaf_arms(leaf, skill.arms(), c);
                self.halts += 1;
                self.transitions.push(Transition {
                    leaf,
                    kind: TransitionKind::Halted,
                    t: c.t,
                });
            }
            return;
        }
        for k in 0..node.len {
            self.halt(self.child(id, k), c);
        }
    }
}

/// Runs a node's code, turning a panic into the node's error.
fn contained<T>(f: impl FnOnce() -> Result<T, NodeError>) -> Result<T, NodeError> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f))
        .unwrap_or_else(|panic| Err(NodeError::new(crate::executor::panic_message(&*panic))))
}

/// Holds the arms a leaf moves: those it declares and those it wrote last, except an arm that another
/// leaf has commanded in this same cycle (a pre-empting sibling's first target must stand).
fn hold_leaf_arms(leaf: u32, declared: &[usize], c: &mut Cycle<'_>) {
    for arm in 0..c.commands.len() {
        let last = c.commands.last_write(arm);
        let moved = declared.contains(&arm) || last.is_some_and(|w| w.leaf == leaf);
        let taken = last.is_some_and(|w| w.leaf != leaf && w.cycle == c.cycle);
        if moved && !taken {
            c.commands.begin_writes(leaf, c.cycle);
            hold_arms(&[arm], c.obs, c.commands);
        }
    }
}

/// Holds each arm still at its measured pose: the target becomes where the tool is, the push stops,
/// and stiffness and gripper stay as they were (a tong that holds the food keeps holding it).
pub fn hold_arms(arms: &[usize], obs: &Observation, commands: &mut ArmCommands) {
    for &arm in arms {
        if let Some(state) = obs.arms.get(arm) {
            let mut hold = ArmCommand::hold(state.pose);
            if let Some(previous) = commands.get(arm) {
                hold.stiffness = previous.stiffness;
                hold.damping_ratio = previous.damping_ratio;
                hold.gripper = previous.gripper;
            }
            // The arm index came from the backend's own list, so the slot exists.
            let _ = commands.set(arm, hold);
        }
    }
}

fn status_of(b: bool) -> Status {
    if b { Status::Success } else { Status::Failure }
}

fn compare(current: Option<&Value>, op: CompareOp, value: &Value) -> bool {
    let Some(current) = current else { return false };
    match (current, value) {
        (Value::Number(a), Value::Number(b)) => match op {
            CompareOp::Eq => a == b,
            CompareOp::Ne => a != b,
            CompareOp::Lt => a < b,
            CompareOp::Le => a <= b,
            CompareOp::Gt => a > b,
            CompareOp::Ge => a >= b,
        },
        (a, b) => match op {
            CompareOp::Eq => a == b,
            CompareOp::Ne => a != b,
            _ => false,
        },
    }
}

/// Converts a validated literal to a blackboard value.
pub fn value_of(l: &sous_api::Literal) -> Value {
    match l {
        sous_api::Literal::Number(v) => Value::Number(*v),
        sous_api::Literal::Integer(v) => Value::Number(*v as f64),
        sous_api::Literal::Bool(v) => Value::Bool(*v),
        sous_api::Literal::Text(s) => Value::Text(s.clone()),
        sous_api::Literal::Vector(v) => Value::Vector(v.clone()),
    }
}

/// The leaves of a plan in id order (as the engine numbers them), for display.
pub fn leaf_labels(leaves: &[LeafPlan]) -> Vec<String> {
    leaves
        .iter()
        .map(|l| match &l.kind {
            LeafPlanKind::Registered { entry, .. } => {
                crate::registry::short_name(entry).to_string()
            }
            LeafPlanKind::Compare { key, op, value } => {
                format!("{key} {} {}", op.name(), value.to_ron())
            }
            LeafPlanKind::Set { key, value } => format!("Set {key} = {}", value.to_ron()),
            LeafPlanKind::Fail { message } => format!("Fail({message:?})"),
        })
        .collect()
}
