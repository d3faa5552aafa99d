//! Decoding one tree node: its name is looked up in the node table ([`NODES`](super::nodes::NODES)),
//! its fields are bound to the table's arguments, and the arguments become a [`NodeAst`].

use super::decode::Decoder;
use super::format::{CompareOp, ControlOp, LeafKind, NodeAst, ParallelPolicy, TreeNode};
use super::load::MAX_NODES;
use super::nodes::{NODE_NAMES, NodeDef, NodeTag, node_def};
use crate::diag::did_you_mean;
use crate::ron_ast::{Field, Name, Node, Ron, Span};

impl Decoder<'_> {
    /// Decodes one tree node.
    pub(super) fn node(&mut self, node: &Node) -> Option<TreeNode> {
        let span = node.span;
        // A file of millions of nodes is refused here, before each is checked (and named in an
        // error with a hint) one by one.
        self.nodes += 1;
        if self.nodes > MAX_NODES {
            if self.nodes == MAX_NODES + 1 {
                self.diags.error(
                    self.file,
                    span,
                    format!("the file has more than {MAX_NODES} tree nodes"),
                );
            }
            return None;
        }
        let ast = match &node.value {
            Ron::Tuple {
                name: Some(n),
                fields,
            } => match node_def(&n.text) {
                Some(def) => self.known(def, span, fields)?,
                None => {
                    self.unknown_node(&n.text, n.span);
                    return None;
                }
            },
            Ron::Ident(id) => match node_def(id) {
                // A bare name is the node with no arguments.
                Some(def) if def.bare => self.known(def, span, &[])?,
                Some(def) => {
                    let known = def.name;
                    self.diags.error(
                        self.file,
                        span,
                        format!("`{known}` needs its arguments: write `{known}(…)`"),
                    );
                    return None;
                }
                None => {
                    self.unknown_node(id, span);
                    return None;
                }
            },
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
        Some(TreeNode { ast, span })
    }

    /// Decodes a node of the table from its fields.
    fn known(&mut self, def: &NodeDef, span: Span, fields: &[Field]) -> Option<NodeAst> {
        match def.tag {
            // `Succeed`'s fields have never been looked at.
            NodeTag::Succeed => return Some(NodeAst::Succeed),
            NodeTag::Leaf(LeafKind::Condition) if has_named(fields, "key") => {
                return self.compare(span, fields);
            }
            _ => {}
        }
        let args = self.bind_node(def, span, fields);
        let ast = match def.tag {
            NodeTag::Control(op) => NodeAst::Control {
                op,
                children: self.children(args[0].as_ref(), def.name),
            },
            NodeTag::Parallel => {
                let policy = args[0].as_ref().and_then(|p| self.policy(p));
                let children = self.children(args[1].as_ref(), def.name);
                NodeAst::Control {
                    op: ControlOp::Parallel(policy?),
                    children,
                }
            }
            NodeTag::Decorator(op) => {
                // The child is the last argument; a numeric argument, when there is one, the first.
                let (arg, child) = match args.as_slice() {
                    [child] => (None, child),
                    [arg, child] => (arg.clone(), child),
                    _ => return None,
                };
                NodeAst::Decorator {
                    op,
                    arg,
                    child: self.boxed(child.as_ref())?,
                }
            }
            NodeTag::Until => {
                let body = self.boxed(args[0].as_ref());
                let condition = self.boxed(args[1].as_ref());
                NodeAst::Until {
                    body: body?,
                    condition: condition?,
                }
            }
            NodeTag::Wait => NodeAst::Wait {
                seconds: args[0].clone()?,
            },
            NodeTag::Leaf(kind) => {
                let (text, name_span) = self.string(args[0].as_ref()?)?;
                let params = args[1].as_ref().map(|p| self.params(p)).unwrap_or_default();
                NodeAst::Leaf {
                    kind,
                    name: Name {
                        text,
                        span: name_span,
                    },
                    params,
                }
            }
            NodeTag::Set => NodeAst::Set {
                key: args[0].clone()?,
                value: args[1].clone()?,
            },
            NodeTag::SubTree => {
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
            NodeTag::Succeed => NodeAst::Succeed,
            NodeTag::Fail => NodeAst::Fail(args[0].clone()),
        };
        Some(ast)
    }

    /// Binds a node's fields to the table's arguments, one slot per argument. When every field is
    /// positional and there are exactly as many as the required arguments, they are the required
    /// ones (`Repeat(body)`).
    fn bind_node(&mut self, def: &NodeDef, span: Span, fields: &[Field]) -> Vec<Option<Node>> {
        let required: Vec<_> = def.args.iter().copied().filter(|a| a.required).collect();
        let all_positional = fields.iter().all(|f| matches!(f, Field::Positional(_)));
        if !(all_positional && fields.len() == required.len() && required.len() < def.args.len()) {
            return self.bind(span, def.name, fields, def.args);
        }
        let mut bound = self.bind(span, def.name, fields, &required).into_iter();
        def.args
            .iter()
            .map(|a| {
                if a.required {
                    bound.next().flatten()
                } else {
                    None
                }
            })
            .collect()
    }

    fn children(&mut self, node: Option<&Node>, parent: &str) -> Vec<TreeNode> {
        let Some(node) = node else {
            return Vec::new();
        };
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

    fn unknown_node(&mut self, name: &str, span: Span) {
        if self.diags.is_full() {
            self.diags
                .error(self.file, span, format!("unknown node `{name}`"));
            return;
        }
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

    /// `Condition(key: "k", gt: 1.0)`: a blackboard comparison.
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

fn has_named(fields: &[Field], name: &str) -> bool {
    fields
        .iter()
        .any(|f| matches!(f, Field::Named(n, _) if n.text == name))
}
