//! sous's tree file format, decoded from RON with every position kept.
//!
//! ```ron
//! Tree(
//!     doc: "What the tree does.",
//!     requires: ["sous.motion"],
//!     params: { "speed": 0.02 },
//!     include: ["common.ron"],
//!     monitors: [ Monitor("force.threshold", (arm: knife, axis: z, above: 5.0, event: "contact_z")) ],
//!     sensors: [ Sensor("motion.edge_speed", (arm: knife)) ],
//!     subtrees: { "approach": Subtree(params: { "dz": -0.05 }, root: Skill("move_relative", (arm: knife, dz: "$dz"))) },
//!     root: Sequence([ SubTree("approach", { "dz": -0.02 }), Wait(0.5) ]),
//! )
//! ```
//!
//! Decoding never stops at the first problem: every unknown node, misspelt field, missing argument
//! and wrong type is collected as a [`Diagnostic`](crate::diag::Diagnostic) with its line and column.
//!
//! This file holds what a decoded file is; the node names and their arguments are the table of
//! [`nodes`](super::nodes), and the decoder is in `decode.rs` (the file's fields) and
//! `decode_node.rs` (the nodes).

use crate::ron_ast::{Name, Node, Span};
use sous_api::NodeKind;

pub use super::decode::decode_tree_file;
pub use super::nodes::NODE_NAMES;

/// A decoded tree file.
#[derive(Debug, Clone, Default)]
pub struct TreeFile {
    /// What the tree does.
    pub doc: Option<String>,
    /// Node packages the tree needs.
    pub requires: Vec<(String, Span)>,
    /// Tree parameters and their defaults.
    pub params: Vec<(Name, Node)>,
    /// Other tree files whose subtrees this one uses (relative to this file).
    pub include: Vec<(String, Span)>,
    /// Monitors that run for the whole tree.
    pub monitors: Vec<AttachedDef>,
    /// Sensors that publish their streams for the whole tree.
    pub sensors: Vec<AttachedDef>,
    /// Named subtrees.
    pub subtrees: Vec<SubtreeDef>,
    /// The root node (absent in a file that only provides subtrees).
    pub root: Option<TreeNode>,
}

/// The part of a tree file that is read before the registry is complete: the packages it requires
/// and the files it includes.
#[derive(Debug, Clone, Default)]
pub struct TreeHeader {
    /// Node packages the tree needs.
    pub requires: Vec<(String, Span)>,
    /// Other tree files (relative to this file).
    pub include: Vec<(String, Span)>,
}

/// A list of registered nodes that run beside the tree for its whole run, declared in a field of
/// `Tree(…)` as `Wrapper("kind", (params…))`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AttachedList {
    /// The field of `Tree(…)` (`monitors`).
    pub field: &'static str,
    /// The name around each entry (`Monitor`).
    pub wrapper: &'static str,
    /// The registry kind of its entries.
    pub kind: NodeKind,
}

/// `monitors: [Monitor("kind", (params…)), …]`.
pub const MONITORS: AttachedList = AttachedList {
    field: "monitors",
    wrapper: "Monitor",
    kind: NodeKind::Monitor,
};

/// `sensors: [Sensor("kind", (params…)), …]`.
pub const SENSORS: AttachedList = AttachedList {
    field: "sensors",
    wrapper: "Sensor",
    kind: NodeKind::Sensor,
};

/// A monitor or sensor declaration.
#[derive(Debug, Clone)]
pub struct AttachedDef {
    /// The registered kind.
    pub kind: Name,
    /// Its parameters.
    pub params: Vec<(Name, Node)>,
    /// The whole declaration.
    pub span: Span,
}

/// A monitor declaration (the name it had before sensors shared it).
pub type MonitorDef = AttachedDef;

/// A named subtree.
#[derive(Debug, Clone)]
pub struct SubtreeDef {
    /// Its name.
    pub name: Name,
    /// Its parameters with their defaults.
    pub params: Vec<(Name, Node)>,
    /// Its root.
    pub root: TreeNode,
}

/// A tree node with its position.
#[derive(Debug, Clone)]
pub struct TreeNode {
    /// What it is.
    pub ast: NodeAst,
    /// Where it is.
    pub span: Span,
}

/// Composite nodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControlOp {
    /// Ticks children in order, resuming a Running child; fails on the first failure.
    Sequence,
    /// Re-checks every child from the first on each tick; halts a Running child pre-empted by an
    /// earlier one.
    ReactiveSequence,
    /// Tries children in order until one succeeds.
    Fallback,
    /// A fallback that re-checks from the first child on each tick.
    ReactiveFallback,
    /// Ticks every child each cycle; see [`ParallelPolicy`].
    Parallel(ParallelPolicy),
}

/// When a `Parallel` ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParallelPolicy {
    /// Success when all children succeed; failure at the first failure.
    All,
    /// Success at the first success; failure when all fail.
    Any,
    /// The first child to finish decides, success or failure.
    Race,
}

/// Decorators with one child.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DecoratorOp {
    /// Swaps Success and Failure.
    Invert,
    /// Turns Failure into Success.
    ForceSuccess,
    /// Turns Success into Failure.
    ForceFailure,
    /// Fails (halting the child) when the child runs longer than the argument, in seconds.
    Timeout,
    /// Ticks the child again after a failure, up to the argument's number of attempts.
    Retry,
    /// Ticks the child again after a success, the argument's number of times (forever without one).
    Repeat,
}

/// Comparison operators of a blackboard condition.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CompareOp {
    /// Equal.
    Eq,
    /// Not equal.
    Ne,
    /// Less than.
    Lt,
    /// Less than or equal.
    Le,
    /// Greater than.
    Gt,
    /// Greater than or equal.
    Ge,
}

impl CompareOp {
    /// Every operator with its field name.
    pub const ALL: [(&'static str, CompareOp); 6] = [
        ("eq", CompareOp::Eq),
        ("ne", CompareOp::Ne),
        ("lt", CompareOp::Lt),
        ("le", CompareOp::Le),
        ("gt", CompareOp::Gt),
        ("ge", CompareOp::Ge),
    ];

    /// The operator's field name.
    pub fn name(self) -> &'static str {
        Self::ALL
            .iter()
            .find(|(_, o)| *o == self)
            .map(|(n, _)| *n)
            .unwrap_or("eq")
    }
}

/// Which registry kind a leaf must be.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LeafKind {
    /// `Skill(kind, params)`.
    Skill,
    /// `Condition(kind, params)`.
    Condition,
}

/// What a node is.
#[derive(Debug, Clone)]
pub enum NodeAst {
    /// A composite.
    Control {
        /// Which one.
        op: ControlOp,
        /// Its children.
        children: Vec<TreeNode>,
    },
    /// A decorator.
    Decorator {
        /// Which one.
        op: DecoratorOp,
        /// Its numeric argument (seconds, attempts, count), possibly a `$param`.
        arg: Option<Node>,
        /// Its child.
        child: Box<TreeNode>,
    },
    /// Runs `body` until `condition` succeeds (then halts `body` and succeeds).
    Until {
        /// The node that does the work.
        body: Box<TreeNode>,
        /// The stop condition, checked every cycle before the body.
        condition: Box<TreeNode>,
    },
    /// Runs for a number of seconds, then succeeds.
    Wait {
        /// Seconds, possibly a `$param`.
        seconds: Node,
    },
    /// A registered skill or condition.
    Leaf {
        /// Skill or condition.
        kind: LeafKind,
        /// The registered name (full or short).
        name: Name,
        /// Its parameters.
        params: Vec<(Name, Node)>,
    },
    /// A blackboard comparison.
    Compare {
        /// The key.
        key: Node,
        /// The operator.
        op: CompareOp,
        /// The value compared with.
        value: Node,
        /// Where the operator is.
        op_span: Span,
    },
    /// Writes a value to the blackboard and succeeds.
    Set {
        /// The key.
        key: Node,
        /// The value.
        value: Node,
    },
    /// Inlines a named subtree.
    SubTree {
        /// Its name.
        name: Name,
        /// Values for its parameters.
        remap: Vec<(Name, Node)>,
    },
    /// Always succeeds.
    Succeed,
    /// Always fails; with a message, the failure is reported with it (`Fail("too soft to cut")`).
    Fail(Option<Node>),
}
