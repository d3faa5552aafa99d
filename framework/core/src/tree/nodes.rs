//! The one table of the format's nodes: each node's name, the arguments it takes and what it
//! decodes to.
//!
//! The decoder finds a node by its name here, "did you mean" suggests among these names, and error
//! messages and plan labels take a node's name from its [`NodeTag`] here: no node name is spelt
//! anywhere else.

use super::format::{ControlOp, DecoratorOp, LeafKind};

/// One argument of a node: its name, and whether it must be given.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Arg {
    /// Its name, for `name: value` and for messages.
    pub name: &'static str,
    /// Whether it must be given.
    pub required: bool,
}

const fn req(name: &'static str) -> Arg {
    Arg {
        name,
        required: true,
    }
}

const fn opt(name: &'static str) -> Arg {
    Arg {
        name,
        required: false,
    }
}

/// What a node decodes to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeTag {
    /// A composite with a list of children (not `Parallel`, whose policy is an argument).
    Control(ControlOp),
    /// `Parallel(policy, [children])`.
    Parallel,
    /// A decorator: the child is the last argument, the numeric argument (if any) the first.
    Decorator(DecoratorOp),
    /// `Until(body, condition)`.
    Until,
    /// `Wait(seconds)`.
    Wait,
    /// `Skill(kind, params)` or `Condition(kind, params)` (a `Condition` with a `key:` argument is a
    /// blackboard comparison instead).
    Leaf(LeafKind),
    /// `Set(key, value)`.
    Set,
    /// `SubTree(name, remap)`.
    SubTree,
    /// `Succeed`.
    Succeed,
    /// `Fail` or `Fail(message)`.
    Fail,
}

/// A node of the format.
#[derive(Debug, Clone, Copy)]
pub struct NodeDef {
    /// Its name in a tree file.
    pub name: &'static str,
    /// Its arguments, in positional order. When every argument given is positional and there are
    /// exactly as many as the required ones, they are the required ones: the optional ones before
    /// them are left out (`Repeat(body)` beside `Repeat(count, body)`).
    pub args: &'static [Arg],
    /// Whether it may be written without parentheses (`Succeed`, `Fail`).
    pub bare: bool,
    /// What it decodes to.
    pub tag: NodeTag,
}

const fn node(name: &'static str, args: &'static [Arg], tag: NodeTag) -> NodeDef {
    NodeDef {
        name,
        args,
        bare: false,
        tag,
    }
}

const fn bare(name: &'static str, args: &'static [Arg], tag: NodeTag) -> NodeDef {
    NodeDef {
        name,
        args,
        bare: true,
        tag,
    }
}

/// Every node of the format, in the order messages list them.
pub const NODES: &[NodeDef] = &[
    node(
        "Sequence",
        &[req("children")],
        NodeTag::Control(ControlOp::Sequence),
    ),
    node(
        "ReactiveSequence",
        &[req("children")],
        NodeTag::Control(ControlOp::ReactiveSequence),
    ),
    node(
        "Fallback",
        &[req("children")],
        NodeTag::Control(ControlOp::Fallback),
    ),
    node(
        "ReactiveFallback",
        &[req("children")],
        NodeTag::Control(ControlOp::ReactiveFallback),
    ),
    node(
        "Parallel",
        &[req("policy"), req("children")],
        NodeTag::Parallel,
    ),
    node(
        "Invert",
        &[req("child")],
        NodeTag::Decorator(DecoratorOp::Invert),
    ),
    node(
        "ForceSuccess",
        &[req("child")],
        NodeTag::Decorator(DecoratorOp::ForceSuccess),
    ),
    node(
        "ForceFailure",
        &[req("child")],
        NodeTag::Decorator(DecoratorOp::ForceFailure),
    ),
    node(
        "Timeout",
        &[req("seconds"), req("child")],
        NodeTag::Decorator(DecoratorOp::Timeout),
    ),
    node(
        "Retry",
        &[req("attempts"), req("child")],
        NodeTag::Decorator(DecoratorOp::Retry),
    ),
    node(
        "Repeat",
        &[opt("count"), req("body")],
        NodeTag::Decorator(DecoratorOp::Repeat),
    ),
    node("Until", &[req("body"), req("condition")], NodeTag::Until),
    node("Wait", &[req("seconds")], NodeTag::Wait),
    node(
        "Skill",
        &[req("kind"), opt("params")],
        NodeTag::Leaf(LeafKind::Skill),
    ),
    node(
        "Condition",
        &[req("kind"), opt("params")],
        NodeTag::Leaf(LeafKind::Condition),
    ),
    node("Set", &[req("key"), req("value")], NodeTag::Set),
    node("SubTree", &[req("name"), opt("remap")], NodeTag::SubTree),
    bare("Succeed", &[], NodeTag::Succeed),
    bare("Fail", &[opt("message")], NodeTag::Fail),
];

const NAMES: [&str; NODES.len()] = {
    let mut names = [""; NODES.len()];
    let mut i = 0;
    while i < NODES.len() {
        names[i] = NODES[i].name;
        i += 1;
    }
    names
};

/// Every node name of the format, in the order of [`NODES`], for "did you mean".
pub const NODE_NAMES: &[&str] = &NAMES;

/// The node named `name`.
pub fn node_def(name: &str) -> Option<&'static NodeDef> {
    NODES.iter().find(|d| d.name == name)
}

impl NodeDef {
    /// The name of argument `i` (empty when it has none).
    pub fn arg(&self, i: usize) -> &'static str {
        self.args.get(i).map(|a| a.name).unwrap_or_default()
    }
}

impl NodeTag {
    /// The table's entry for this tag (every tag has one: see the table's test).
    pub fn def(self) -> &'static NodeDef {
        const UNKNOWN: NodeDef = node("?", &[], NodeTag::Succeed);
        NODES.iter().find(|d| d.tag == self).unwrap_or(&UNKNOWN)
    }

    /// The node's name.
    pub fn name(self) -> &'static str {
        self.def().name
    }
}

impl ControlOp {
    /// The node's name (`Parallel` for every policy).
    pub fn name(self) -> &'static str {
        match self {
            ControlOp::Parallel(_) => NodeTag::Parallel.name(),
            op => NodeTag::Control(op).name(),
        }
    }
}

impl DecoratorOp {
    /// The node's name.
    pub fn name(self) -> &'static str {
        NodeTag::Decorator(self).name()
    }

    /// The name of its numeric argument (`seconds`, `attempts`, `count`), empty for none.
    pub fn arg_name(self) -> &'static str {
        let def = NodeTag::Decorator(self).def();
        if def.args.len() == 2 { def.arg(0) } else { "" }
    }
}

impl LeafKind {
    /// The node's name (`Skill`, `Condition`).
    pub fn name(self) -> &'static str {
        NodeTag::Leaf(self).name()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tree::format::ParallelPolicy;

    #[test]
    fn every_tag_has_one_entry_and_every_name_is_unique() {
        let tags = [
            NodeTag::Control(ControlOp::Sequence),
            NodeTag::Control(ControlOp::ReactiveSequence),
            NodeTag::Control(ControlOp::Fallback),
            NodeTag::Control(ControlOp::ReactiveFallback),
            NodeTag::Parallel,
            NodeTag::Decorator(DecoratorOp::Invert),
            NodeTag::Decorator(DecoratorOp::ForceSuccess),
            NodeTag::Decorator(DecoratorOp::ForceFailure),
            NodeTag::Decorator(DecoratorOp::Timeout),
            NodeTag::Decorator(DecoratorOp::Retry),
            NodeTag::Decorator(DecoratorOp::Repeat),
            NodeTag::Until,
            NodeTag::Wait,
            NodeTag::Leaf(LeafKind::Skill),
            NodeTag::Leaf(LeafKind::Condition),
            NodeTag::Set,
            NodeTag::SubTree,
            NodeTag::Succeed,
            NodeTag::Fail,
        ];
        assert_eq!(tags.len(), NODES.len());
        for tag in tags {
            assert_eq!(NODES.iter().filter(|d| d.tag == tag).count(), 1, "{tag:?}");
        }
        for (i, d) in NODES.iter().enumerate() {
            assert_eq!(NODE_NAMES[i], d.name);
            assert_eq!(node_def(d.name).map(|e| e.tag), Some(d.tag));
        }
        assert_eq!(ControlOp::Parallel(ParallelPolicy::Race).name(), "Parallel");
        assert_eq!(DecoratorOp::Timeout.arg_name(), "seconds");
        assert_eq!(DecoratorOp::Invert.arg_name(), "");
    }

    #[test]
    fn decorators_take_their_child_last() {
        for d in NODES {
            if let NodeTag::Decorator(_) = d.tag {
                assert!(matches!(d.args.last(), Some(a) if a.required), "{}", d.name);
                assert!(d.args.len() <= 2, "{}", d.name);
            }
        }
    }
}
