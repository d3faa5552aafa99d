//! The expander: turns decoded nodes into the inlined plan, resolving `$param`s on the way. This
//! file holds its state, the dispatch on a node's kind, and the composites, decorators, `Until` and
//! `Wait`; leaves are in `leaf.rs`, subtrees in `subtree.rs`, monitors and sensors in `attached.rs`.

use super::format::{ControlOp, DecoratorOp, NodeAst, SubtreeDef, TreeNode};
use super::load::{LeafPlan, MAX_DEPTH, MAX_NODES, MAX_SECONDS, PlanKind, PlanNode};
use super::nodes::NodeTag;
use super::params::{Scope, coerce, resolve};
use crate::diag::Diagnostics;
use crate::registry::Registry;
use crate::ron_ast::{Node, Span};
use sous_api::{BackendInfo, Literal, ParamType};
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

/// Expands a tree, collecting its leaves and every problem.
pub(super) struct Expander<'a> {
    pub(super) registry: &'a Registry,
    pub(super) backend: Option<&'a BackendInfo>,
    pub(super) subtrees: &'a HashMap<String, (Arc<Path>, SubtreeDef)>,
    /// The packages the tree requires, `sous.core` included.
    pub(super) requires: &'a [String],
    pub(super) diags: &'a mut Diagnostics,
    /// Every leaf so far, indexed by [`PlanKind::Leaf`].
    pub(super) leaves: Vec<LeafPlan>,
    /// The subtrees being expanded, outermost first.
    pub(super) stack: Vec<String>,
    /// Nodes expanded so far.
    pub(super) count: usize,
}

/// Where a node is expanded: its file, the parameters in scope, its path from the root, its depth.
#[derive(Clone, Copy)]
pub(super) struct At<'a> {
    pub(super) file: &'a Arc<Path>,
    pub(super) scope: &'a Scope,
    /// A readable path from the root (`root/Sequence[2]/Until`).
    pub(super) path: &'a str,
    pub(super) depth: usize,
}

impl<'a> At<'a> {
    /// The place of a child of this node, at `path`.
    pub(super) fn child<'b>(&self, path: &'b str) -> At<'b>
    where
        'a: 'b,
    {
        At {
            path,
            depth: self.depth + 1,
            ..*self
        }
    }
}

impl Expander<'_> {
    pub(super) fn node(
        &self,
        kind: PlanKind,
        label: impl Into<String>,
        file: &Arc<Path>,
        span: Span,
    ) -> PlanNode {
        PlanNode {
            kind,
            label: label.into(),
            file: file.clone(),
            span,
        }
    }

    /// Expands one node and everything below it.
    pub(super) fn expand(&mut self, n: &TreeNode, at: At<'_>) -> Option<PlanNode> {
        self.count += 1;
        if at.depth > MAX_DEPTH {
            self.diags.error(
                at.file,
                n.span,
                format!("the tree is nested deeper than {MAX_DEPTH} levels"),
            );
            return None;
        }
        if self.count > MAX_NODES {
            if self.count == MAX_NODES + 1 {
                self.diags.error(
                    at.file,
                    n.span,
                    format!("the tree has more than {MAX_NODES} nodes"),
                );
            }
            return None;
        }
        let span = n.span;
        match &n.ast {
            NodeAst::Control { op, children } => self.control(at, span, *op, children),
            NodeAst::Decorator { op, arg, child } => {
                self.decorator(at, span, *op, arg.as_ref(), child)
            }
            NodeAst::Until { body, condition } => self.until(at, span, body, condition),
            NodeAst::Wait { seconds } => self.wait(at, span, seconds),
            NodeAst::Succeed => {
                Some(self.node(PlanKind::Succeed, NodeTag::Succeed.name(), at.file, span))
            }
            NodeAst::Fail(None) => {
                Some(self.node(PlanKind::Fail, NodeTag::Fail.name(), at.file, span))
            }
            NodeAst::Fail(Some(message)) => self.fail(at, span, message),
            NodeAst::Leaf { kind, name, params } => self.leaf(at, span, *kind, name, params),
            NodeAst::Compare {
                key,
                op,
                value,
                op_span,
            } => self.compare(at, span, key, *op, value, *op_span),
            NodeAst::Set { key, value } => self.set(at, span, key, value),
            NodeAst::SubTree { name, remap } => self.subtree(at, span, name, remap),
        }
    }

    fn control(
        &mut self,
        at: At<'_>,
        span: Span,
        op: ControlOp,
        children: &[TreeNode],
    ) -> Option<PlanNode> {
        let label = match op {
            ControlOp::Parallel(p) => format!("{}({p:?})", op.name()),
            op => op.name().to_string(),
        };
        if children.is_empty() {
            self.diags.error_help(
                at.file,
                span,
                format!("`{label}` has no children"),
                Some("an empty composite has no meaning: give it at least one child".into()),
            );
            return None;
        }
        let mut out = Vec::with_capacity(children.len());
        let mut ok = true;
        for (i, c) in children.iter().enumerate() {
            let path = format!("{}/{label}[{i}]", at.path);
            match self.expand(c, at.child(&path)) {
                Some(p) => out.push(p),
                None => ok = false,
            }
        }
        ok.then(|| self.node(PlanKind::Control(op, out), label, at.file, span))
    }

    fn decorator(
        &mut self,
        at: At<'_>,
        span: Span,
        op: DecoratorOp,
        arg: Option<&Node>,
        child: &TreeNode,
    ) -> Option<PlanNode> {
        let (file, label, what) = (at.file, op.name(), op.arg_name());
        let arg_value = arg.map(|a| (a, resolve(file, a, at.scope, self.diags)));
        let path = format!("{}/{label}", at.path);
        let child = self.expand(child, at.child(&path));
        let kind = match op {
            DecoratorOp::Invert | DecoratorOp::ForceSuccess | DecoratorOp::ForceFailure => {
                PlanKind::Decorator(op, Box::new(child?))
            }
            DecoratorOp::Timeout => {
                let secs = self.number_arg(
                    file,
                    arg_value,
                    label,
                    what,
                    ParamType::Number {
                        min: Some(0.0),
                        max: Some(MAX_SECONDS),
                    },
                )?;
                if secs <= 0.0 {
                    self.diags.error(
                        file,
                        span,
                        format!("`{label}` needs a positive number of {what}"),
                    );
                    return None;
                }
                PlanKind::Timeout(secs, Box::new(child?))
            }
            DecoratorOp::Retry => {
                let k = self.count_arg(file, arg_value, label, what)?;
                PlanKind::Retry(k, Box::new(child?))
            }
            DecoratorOp::Repeat => {
                let k = match arg_value {
                    None => None,
                    some => Some(self.count_arg(file, some, label, what)?),
                };
                PlanKind::Repeat(k, Box::new(child?))
            }
        };
        Some(self.node(kind, label, file, span))
    }

    fn until(
        &mut self,
        at: At<'_>,
        span: Span,
        body: &TreeNode,
        condition: &TreeNode,
    ) -> Option<PlanNode> {
        let label = NodeTag::Until.name();
        let body_path = format!("{}/{label}", at.path);
        let b = self.expand(body, at.child(&body_path));
        let condition_path = format!("{}/{label}.condition", at.path);
        let c = self.expand(condition, at.child(&condition_path));
        Some(self.node(
            PlanKind::Until(Box::new(b?), Box::new(c?)),
            label,
            at.file,
            span,
        ))
    }

    fn wait(&mut self, at: At<'_>, span: Span, seconds: &Node) -> Option<PlanNode> {
        let def = NodeTag::Wait.def();
        let v = resolve(at.file, seconds, at.scope, self.diags);
        let secs = self.number_arg(
            at.file,
            Some((seconds, v)),
            def.name,
            def.arg(0),
            ParamType::Number {
                min: Some(0.0),
                max: Some(MAX_SECONDS),
            },
        )?;
        let label = format!("{}({secs}s)", def.name);
        Some(self.node(PlanKind::Wait(secs), label, at.file, span))
    }

    fn number_arg(
        &mut self,
        file: &Arc<Path>,
        arg: Option<(&Node, Option<Literal>)>,
        node: &str,
        what: &str,
        ty: ParamType,
    ) -> Option<f64> {
        let (n, v) = arg?;
        match coerce(v?, &ty, None) {
            Ok(Literal::Number(x)) => Some(x),
            Ok(_) => None,
            Err(msg) => {
                self.diags
                    .error(file, n.span, format!("`{node}` {what}: {msg}"));
                None
            }
        }
    }

    fn count_arg(
        &mut self,
        file: &Arc<Path>,
        arg: Option<(&Node, Option<Literal>)>,
        node: &str,
        what: &str,
    ) -> Option<u32> {
        let (n, v) = arg?;
        match coerce(
            v?,
            &ParamType::Integer {
                min: Some(1),
                max: Some(u32::MAX as i64),
            },
            None,
        ) {
            Ok(Literal::Integer(k)) => u32::try_from(k).ok(),
            Ok(_) => None,
            Err(msg) => {
                self.diags
                    .error(file, n.span, format!("`{node}` {what}: {msg}"));
                None
            }
        }
    }
}
