//! sous's tree file format, decoded from RON with every position kept.
//!
//! ```ron
//! Tree(
//!     doc: "What the tree does.",
//!     requires: ["sous.motion"],
//!     params: { "speed": 0.02 },
//!     include: ["common.ron"],
//!     monitors: [ Monitor("force.threshold", (arm: knife, axis: z, above: 5.0, event: "contact_z")) ],
//!     subtrees: { "approach": Subtree(params: { "dz": -0.05 }, root: Skill("move_relative", (arm: knife, dz: "$dz"))) },
//!     root: Sequence([ SubTree("approach", { "dz": -0.02 }), Wait(0.5) ]),
//! )
//! ```
//!
//! Decoding never stops at the first problem: every unknown node, misspelt field, missing argument
//! and wrong type is collected as a [`Diagnostic`](crate::diag::Diagnostic) with its line and column.

use crate::diag::{Diagnostics, did_you_mean};
use crate::ron_ast::{Field, Name, Node, Ron, Span};
use std::path::Path;
use std::sync::Arc;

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
    pub monitors: Vec<MonitorDef>,
    /// Named subtrees.
    pub subtrees: Vec<SubtreeDef>,
    /// The root node (absent in a file that only provides subtrees).
    pub root: Option<TreeNode>,
}

/// A monitor declaration.
#[derive(Debug, Clone)]
pub struct MonitorDef {
    /// The registered monitor kind.
    pub kind: Name,
    /// Its parameters.
    pub params: Vec<(Name, Node)>,
    /// The whole declaration.
    pub span: Span,
}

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
    const ALL: [(&'static str, CompareOp); 6] = [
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

/// Every node name of the format, for "did you mean".
pub const NODE_NAMES: &[&str] = &[
    "Sequence",
    "ReactiveSequence",
    "Fallback",
    "ReactiveFallback",
    "Parallel",
    "Invert",
    "ForceSuccess",
    "ForceFailure",
    "Timeout",
    "Retry",
    "Repeat",
    "Until",
    "Wait",
    "Skill",
    "Condition",
    "Set",
    "SubTree",
    "Succeed",
    "Fail",
];

const TREE_FIELDS: &[&str] = &[
    "doc", "requires", "params", "include", "monitors", "subtrees", "root",
];

/// Decodes a parsed tree file, collecting every problem into `diags`.
pub fn decode_tree_file(file: &Arc<Path>, node: &Node, diags: &mut Diagnostics) -> TreeFile {
    let mut out = TreeFile::default();
    let fields = match &node.value {
        Ron::Tuple {
            name: Some(n),
            fields,
        } if n.text == "Tree" => fields,
        Ron::Tuple { name: None, fields } => fields,
        other => {
            diags.error_help(
                file,
                node.span,
                format!("a tree file holds `Tree(…)`, found {}", other.describe()),
                Some("start the file with `Tree(root: …)`".into()),
            );
            return out;
        }
    };
    let mut d = Decoder { file, diags };
    let mut seen: Vec<&str> = Vec::new();
    for field in fields {
        let Field::Named(name, value) = field else {
            let Field::Positional(v) = field else {
                continue;
            };
            d.diags.error(
                file,
                v.span,
                "the fields of `Tree(…)` are named: write `root: …`",
            );
            continue;
        };
        if seen.contains(&name.text.as_str()) {
            d.diags.error(
                file,
                name.span,
                format!("field `{}` is given twice", name.text),
            );
            continue;
        }
        seen.push(&name.text);
        match name.text.as_str() {
            "doc" => out.doc = d.string(value).map(|(s, _)| s),
            "requires" => out.requires = d.string_list(value),
            "include" => out.include = d.string_list(value),
            "params" => out.params = d.named_values(value, "tree parameters"),
            "monitors" => out.monitors = d.monitors(value),
            "subtrees" => out.subtrees = d.subtrees(value),
            "root" => out.root = d.node(value),
            other => d.diags.error_help(
                file,
                name.span,
                format!("unknown field `{other}` in `Tree(…)`"),
                did_you_mean(other, TREE_FIELDS.iter().copied())
                    .or_else(|| Some(format!("the fields are: {}", TREE_FIELDS.join(", ")))),
            ),
        }
    }
    out
}

struct Decoder<'a> {
    file: &'a Arc<Path>,
    diags: &'a mut Diagnostics,
}

impl Decoder<'_> {
    fn string(&mut self, node: &Node) -> Option<(String, Span)> {
        match &node.value {
            Ron::Str(s) => Some((s.clone(), node.span)),
            other => {
                self.diags.error(
                    self.file,
                    node.span,
                    format!("expected a string, found {}", other.describe()),
                );
                None
            }
        }
    }

    fn string_list(&mut self, node: &Node) -> Vec<(String, Span)> {
        match &node.value {
            Ron::List(items) => items.iter().filter_map(|i| self.string(i)).collect(),
            other => {
                self.diags.error(
                    self.file,
                    node.span,
                    format!(
                        "expected a list of strings `[\"…\"]`, found {}",
                        other.describe()
                    ),
                );
                Vec::new()
            }
        }
    }

    /// `{ "name": value }` or `(name: value)`: parameter definitions and remaps.
    fn named_values(&mut self, node: &Node, what: &str) -> Vec<(Name, Node)> {
        let mut out: Vec<(Name, Node)> = Vec::new();
        let mut add = |name: Name, value: Node, diags: &mut Diagnostics| {
            if out.iter().any(|(n, _)| n.text == name.text) {
                diags.error(
                    self.file,
                    name.span,
                    format!("`{}` is given twice", name.text),
                );
            } else {
                out.push((name, value));
            }
        };
        match &node.value {
            Ron::Map(entries) => {
                for (k, v) in entries {
                    match &k.value {
                        Ron::Str(s) | Ron::Ident(s) => add(
                            Name {
                                text: s.clone(),
                                span: k.span,
                            },
                            v.clone(),
                            self.diags,
                        ),
                        other => self.diags.error(
                            self.file,
                            k.span,
                            format!(
                                "the names of {what} are strings, found {}",
                                other.describe()
                            ),
                        ),
                    }
                }
            }
            Ron::Tuple { name: None, fields } => {
                for f in fields {
                    match f {
                        Field::Named(n, v) => add(n.clone(), v.clone(), self.diags),
                        Field::Positional(v) => self.diags.error(
                            self.file,
                            v.span,
                            format!("{what} are named: write `name: value`"),
                        ),
                    }
                }
            }
            other => self.diags.error(
                self.file,
                node.span,
                format!(
                    "expected {what} as `{{\"name\": value}}` or `(name: value)`, found {}",
                    other.describe()
                ),
            ),
        }
        out
    }

    fn monitors(&mut self, node: &Node) -> Vec<MonitorDef> {
        let Ron::List(items) = &node.value else {
            self.diags.error(
                self.file,
                node.span,
                "expected a list of `Monitor(kind, params)`",
            );
            return Vec::new();
        };
        let mut out = Vec::new();
        for item in items {
            match &item.value {
                Ron::Tuple {
                    name: Some(n),
                    fields,
                } if n.text == "Monitor" => {
                    let args = self.bind(
                        item.span,
                        "Monitor",
                        fields,
                        &[("kind", true), ("params", false)],
                    );
                    let Some(kind) = args[0].as_ref().and_then(|k| self.string(k)) else {
                        continue;
                    };
                    let params = args[1].as_ref().map(|p| self.params(p)).unwrap_or_default();
                    out.push(MonitorDef {
                        kind: Name {
                            text: kind.0,
                            span: kind.1,
                        },
                        params,
                        span: item.span,
                    });
                }
                other => self.diags.error_help(
                    self.file,
                    item.span,
                    format!(
                        "expected `Monitor(kind, params)`, found {}",
                        other.describe()
                    ),
                    None,
                ),
            }
        }
        out
    }

    fn subtrees(&mut self, node: &Node) -> Vec<SubtreeDef> {
        let Ron::Map(entries) = &node.value else {
            self.diags.error(
                self.file,
                node.span,
                "expected subtrees as `{\"name\": node}`",
            );
            return Vec::new();
        };
        let mut out: Vec<SubtreeDef> = Vec::new();
        for (k, v) in entries {
            let Ron::Str(name) = &k.value else {
                self.diags
                    .error(self.file, k.span, "a subtree's name is a string");
                continue;
            };
            if out.iter().any(|s| &s.name.text == name) {
                self.diags.error(
                    self.file,
                    k.span,
                    format!("subtree `{name}` is defined twice"),
                );
                continue;
            }
            let name = Name {
                text: name.clone(),
                span: k.span,
            };
            let (params, root) = match &v.value {
                Ron::Tuple {
                    name: Some(n),
                    fields,
                } if n.text == "Subtree" => {
                    let args = self.bind(
                        v.span,
                        "Subtree",
                        fields,
                        &[("params", false), ("root", true)],
                    );
                    let params = args[0]
                        .as_ref()
                        .map(|p| self.named_values(p, "subtree parameters"));
                    (
                        params.unwrap_or_default(),
                        args[1].as_ref().and_then(|r| self.node(r)),
                    )
                }
                _ => (Vec::new(), self.node(v)),
            };
            if let Some(root) = root {
                out.push(SubtreeDef { name, params, root });
            }
        }
        out
    }

    /// Node parameters: `(name: value, …)`; `()` or absent for none.
    fn params(&mut self, node: &Node) -> Vec<(Name, Node)> {
        self.named_values(node, "node parameters")
    }

    /// Matches the fields of `Name(…)` to the node's argument names, positional or named.
    fn bind(
        &mut self,
        span: Span,
        node: &str,
        fields: &[Field],
        spec: &[(&str, bool)],
    ) -> Vec<Option<Node>> {
        let mut out: Vec<Option<Node>> = vec![None; spec.len()];
        let mut next_positional = 0;
        for f in fields {
            match f {
                Field::Positional(v) => {
                    if next_positional >= spec.len() {
                        self.diags.error(
                            self.file,
                            v.span,
                            format!(
                                "`{node}` takes {} argument(s): {}",
                                spec.len(),
                                arg_list(spec)
                            ),
                        );
                        continue;
                    }
                    out[next_positional] = Some(v.clone());
                    next_positional += 1;
                }
                Field::Named(n, v) => match spec.iter().position(|(s, _)| *s == n.text) {
                    Some(i) if out[i].is_some() => {
                        self.diags
                            .error(self.file, n.span, format!("`{}` is given twice", n.text));
                    }
                    Some(i) => out[i] = Some(v.clone()),
                    None => self.diags.error_help(
                        self.file,
                        n.span,
                        format!("`{node}` has no argument `{}`", n.text),
                        did_you_mean(&n.text, spec.iter().map(|(s, _)| *s))
                            .or_else(|| Some(format!("its arguments are: {}", arg_list(spec)))),
                    ),
                },
            }
        }
        for (i, (name, required)) in spec.iter().enumerate() {
            if *required && out[i].is_none() {
                self.diags.error(
                    self.file,
                    span,
                    format!("`{node}` needs its argument `{name}`"),
                );
            }
        }
        out
    }

    fn children(&mut self, node: &Node, parent: &str) -> Vec<TreeNode> {
        match &node.value {
            Ron::List(items) => items.iter().filter_map(|i| self.node(i)).collect(),
            other => {
                self.diags.error(
                    self.file,
                    node.span,
                    format!(
                        "`{parent}` takes a list of children `[…]`, found {}",
                        other.describe()
                    ),
                );
                Vec::new()
            }
        }
    }

    fn boxed(&mut self, node: Option<&Node>) -> Option<Box<TreeNode>> {
        node.and_then(|n| self.node(n)).map(Box::new)
    }

    /// Decodes one tree node.
    fn node(&mut self, node: &Node) -> Option<TreeNode> {
        let span = node.span;
        let (name, fields): (&Name, &[Field]) = match &node.value {
            Ron::Tuple {
                name: Some(n),
                fields,
            } => (n, fields),
            Ron::Ident(id) => {
                return match id.as_str() {
                    "Succeed" => Some(TreeNode {
                        ast: NodeAst::Succeed,
                        span,
                    }),
                    "Fail" => Some(TreeNode {
                        ast: NodeAst::Fail(None),
                        span,
                    }),
                    known if NODE_NAMES.contains(&known) => {
                        self.diags.error(
                            self.file,
                            span,
                            format!("`{known}` needs its arguments: write `{known}(…)`"),
                        );
                        None
                    }
                    other => {
                        self.unknown_node(other, span);
                        None
                    }
                };
            }
            other => {
                self.diags.error_help(
                    self.file,
                    span,
                    format!("expected a tree node, found {}", other.describe()),
                    Some(
                        "nodes look like `Sequence([…])`, `Skill(\"kind\", (…))`, `Wait(1.0)`"
                            .into(),
                    ),
                );
                return None;
            }
        };
        let ast = match name.text.as_str() {
            n @ ("Sequence" | "ReactiveSequence" | "Fallback" | "ReactiveFallback") => {
                let args = self.bind(span, n, fields, &[("children", true)]);
                let op = match n {
                    "Sequence" => ControlOp::Sequence,
                    "ReactiveSequence" => ControlOp::ReactiveSequence,
                    "Fallback" => ControlOp::Fallback,
                    _ => ControlOp::ReactiveFallback,
                };
                let children = args[0]
                    .as_ref()
                    .map(|c| self.children(c, n))
                    .unwrap_or_default();
                NodeAst::Control { op, children }
            }
            "Parallel" => {
                let args = self.bind(
                    span,
                    "Parallel",
                    fields,
                    &[("policy", true), ("children", true)],
                );
                let policy = args[0].as_ref().and_then(|p| self.policy(p));
                let children = args[1]
                    .as_ref()
                    .map(|c| self.children(c, "Parallel"))
                    .unwrap_or_default();
                NodeAst::Control {
                    op: ControlOp::Parallel(policy?),
                    children,
                }
            }
            n @ ("Invert" | "ForceSuccess" | "ForceFailure") => {
                let args = self.bind(span, n, fields, &[("child", true)]);
                let op = match n {
                    "Invert" => DecoratorOp::Invert,
                    "ForceSuccess" => DecoratorOp::ForceSuccess,
                    _ => DecoratorOp::ForceFailure,
                };
                NodeAst::Decorator {
                    op,
                    arg: None,
                    child: self.boxed(args[0].as_ref())?,
                }
            }
            "Timeout" => {
                let args = self.bind(
                    span,
                    "Timeout",
                    fields,
                    &[("seconds", true), ("child", true)],
                );
                let child = self.boxed(args[1].as_ref())?;
                NodeAst::Decorator {
                    op: DecoratorOp::Timeout,
                    arg: args[0].clone(),
                    child,
                }
            }
            "Retry" => {
                let args = self.bind(
                    span,
                    "Retry",
                    fields,
                    &[("attempts", true), ("child", true)],
                );
                let child = self.boxed(args[1].as_ref())?;
                NodeAst::Decorator {
                    op: DecoratorOp::Retry,
                    arg: args[0].clone(),
                    child,
                }
            }
            "Repeat" => {
                // `Repeat(body)` repeats forever; `Repeat(count, body)` a number of times.
                let positional = fields
                    .iter()
                    .filter(|f| matches!(f, Field::Positional(_)))
                    .count();
                let all_positional = positional == fields.len();
                let args = if all_positional && positional == 1 {
                    let a = self.bind(span, "Repeat", fields, &[("body", true)]);
                    vec![None, a[0].clone()]
                } else {
                    self.bind(span, "Repeat", fields, &[("count", false), ("body", true)])
                };
                let child = self.boxed(args[1].as_ref())?;
                NodeAst::Decorator {
                    op: DecoratorOp::Repeat,
                    arg: args[0].clone(),
                    child,
                }
            }
            "Until" => {
                let args = self.bind(
                    span,
                    "Until",
                    fields,
                    &[("body", true), ("condition", true)],
                );
                let body = self.boxed(args[0].as_ref());
                let condition = self.boxed(args[1].as_ref());
                NodeAst::Until {
                    body: body?,
                    condition: condition?,
                }
            }
            "Wait" => {
                let args = self.bind(span, "Wait", fields, &[("seconds", true)]);
                NodeAst::Wait {
                    seconds: args[0].clone()?,
                }
            }
            n @ "Skill" => self.leaf(span, n, LeafKind::Skill, fields)?,
            "Condition" => {
                let named_key = fields
                    .iter()
                    .any(|f| matches!(f, Field::Named(n, _) if n.text == "key"));
                if named_key {
                    self.compare(span, fields)?
                } else {
                    self.leaf(span, "Condition", LeafKind::Condition, fields)?
                }
            }
            "Set" => {
                let args = self.bind(span, "Set", fields, &[("key", true), ("value", true)]);
                NodeAst::Set {
                    key: args[0].clone()?,
                    value: args[1].clone()?,
                }
            }
            "SubTree" => {
                let args = self.bind(span, "SubTree", fields, &[("name", true), ("remap", false)]);
                let (text, name_span) = self.string(args[0].as_ref()?)?;
                let remap = args[1]
                    .as_ref()
                    .map(|r| self.named_values(r, "subtree parameters"));
                NodeAst::SubTree {
                    name: Name {
                        text,
                        span: name_span,
                    },
                    remap: remap.unwrap_or_default(),
                }
            }
            "Succeed" => NodeAst::Succeed,
            "Fail" => {
                let args = self.bind(span, "Fail", fields, &[("message", false)]);
                NodeAst::Fail(args[0].clone())
            }
            other => {
                self.unknown_node(other, name.span);
                return None;
            }
        };
        Some(TreeNode { ast, span })
    }

    fn unknown_node(&mut self, name: &str, span: Span) {
        self.diags.error_help(
            self.file,
            span,
            format!("unknown node `{name}`"),
            did_you_mean(name, NODE_NAMES.iter().copied())
                .or_else(|| Some(format!("the nodes are: {}", NODE_NAMES.join(", ")))),
        );
    }

    fn policy(&mut self, node: &Node) -> Option<ParallelPolicy> {
        let text = match &node.value {
            Ron::Ident(s) | Ron::Str(s) => s.as_str(),
            _ => "",
        };
        match text {
            "All" | "all" => Some(ParallelPolicy::All),
            "Any" | "any" => Some(ParallelPolicy::Any),
            "Race" | "race" => Some(ParallelPolicy::Race),
            _ => {
                self.diags.error_help(
                    self.file,
                    node.span,
                    format!("unknown parallel policy {}", node.value.describe()),
                    did_you_mean(text, ["All", "Any", "Race"])
                        .or(Some("the policies are All, Any, Race".into())),
                );
                None
            }
        }
    }

    fn leaf(
        &mut self,
        span: Span,
        node: &str,
        kind: LeafKind,
        fields: &[Field],
    ) -> Option<NodeAst> {
        let args = self.bind(span, node, fields, &[("kind", true), ("params", false)]);
        let (text, name_span) = self.string(args[0].as_ref()?)?;
        let params = args[1].as_ref().map(|p| self.params(p)).unwrap_or_default();
        Some(NodeAst::Leaf {
            kind,
            name: Name {
                text,
                span: name_span,
            },
            params,
        })
    }

    fn compare(&mut self, span: Span, fields: &[Field]) -> Option<NodeAst> {
        let ops: Vec<&str> = CompareOp::ALL.iter().map(|(n, _)| *n).collect();
        let mut key = None;
        let mut found: Option<(CompareOp, Node, Span)> = None;
        for f in fields {
            let Field::Named(n, v) = f else {
                let Field::Positional(v) = f else { continue };
                self.diags.error(
                    self.file,
                    v.span,
                    "a blackboard condition is written `Condition(key: \"k\", gt: 1.0)`",
                );
                continue;
            };
            if n.text == "key" {
                key = Some(v.clone());
            } else if let Some((_, op)) = CompareOp::ALL.iter().find(|(name, _)| *name == n.text) {
                if found.is_some() {
                    self.diags.error(
                        self.file,
                        n.span,
                        "a blackboard condition has exactly one comparison",
                    );
                } else {
                    found = Some((*op, v.clone(), n.span));
                }
            } else {
                self.diags.error_help(
                    self.file,
                    n.span,
                    format!("unknown comparison `{}`", n.text),
                    did_you_mean(&n.text, ops.iter().copied())
                        .or(Some(format!("the comparisons are: {}", ops.join(", ")))),
                );
            }
        }
        let key = key?;
        let Some((op, value, op_span)) = found else {
            self.diags.error(
                self.file,
                span,
                "a blackboard condition needs a comparison: eq, ne, lt, le, gt or ge",
            );
            return None;
        };
        Some(NodeAst::Compare {
            key,
            op,
            value,
            op_span,
        })
    }
}

fn arg_list(spec: &[(&str, bool)]) -> String {
    spec.iter()
        .map(|(n, req)| {
            if *req {
                (*n).to_string()
            } else {
                format!("{n} (optional)")
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}
