//! Leaves of the plan: registered skills and conditions (looked up, kind-checked, package-checked,
//! their parameters checked against the schema), blackboard comparisons and writes, and `Fail` with
//! a message.

use super::expand::{At, Expander};
use super::format::{CompareOp, LeafKind, MONITORS, SENSORS};
use super::load::{LeafPlan, LeafPlanKind, PlanKind, PlanNode};
use super::nodes::NodeTag;
use super::params::{check_params, resolve};
use crate::registry::{Entry, LookupError, short_name};
use crate::ron_ast::{Name, Node, Span};
use sous_api::{Literal, NodeKind};
use std::path::Path;
use std::sync::Arc;

impl Expander<'_> {
    /// A registered skill or condition.
    pub(super) fn leaf(
        &mut self,
        at: At<'_>,
        span: Span,
        kind: LeafKind,
        name: &Name,
        params: &[(Name, Node)],
    ) -> Option<PlanNode> {
        let file = at.file;
        let want = match kind {
            LeafKind::Skill => NodeKind::Skill,
            LeafKind::Condition => NodeKind::Condition,
        };
        let word = want.name();
        let entry = match self.registry.lookup(&name.text) {
            Ok(e) => e,
            Err(LookupError::NotFound { .. }) => {
                // Suggest only nodes of the kind the tree asks for.
                let names = self.registry.names_of(want);
                self.diags.error_help(
                    file,
                    name.span,
                    format!("unknown {word} `{}`", name.text),
                    self.registry
                        .suggest(&name.text, want)
                        .or_else(|| Some(format!("the {word}s are: {}", names.join(", ")))),
                );
                return None;
            }
            Err(LookupError::Ambiguous(all)) => {
                self.diags.error_help(
                    file,
                    name.span,
                    format!("`{}` is ambiguous", name.text),
                    Some(format!("write one of: {}", all.join(", "))),
                );
                return None;
            }
        };
        if entry.spec.kind != want {
            let hint = match entry.spec.kind {
                NodeKind::Skill => format!("write it as `{}(…)`", LeafKind::Skill.name()),
                NodeKind::Condition => format!("write it as `{}(…)`", LeafKind::Condition.name()),
                NodeKind::Monitor => format!("monitors go in the tree's `{}` list", MONITORS.field),
                NodeKind::Sensor => format!("sensors go in the tree's `{}` list", SENSORS.field),
            };
            self.diags.error_help(
                file,
                name.span,
                format!(
                    "`{}` is a {}, not a {word}",
                    entry.spec.name,
                    entry.spec.kind.name()
                ),
                Some(hint),
            );
            return None;
        }
        self.check_required(file, name, entry);
        let (config, values) = check_params(
            file,
            span,
            &entry.spec.name,
            &entry.spec.params,
            params,
            at.scope,
            self.backend,
            self.diags,
        )?;
        let label = short_name(&entry.spec.name).to_string();
        let spans = params
            .iter()
            .map(|(n, v)| (n.text.clone(), v.span))
            .collect();
        let kind = LeafPlanKind::Registered {
            entry: entry.spec.name.clone(),
            kind: want,
            config,
            values,
        };
        Some(self.push_leaf(at, span, kind, &label, spans))
    }

    /// Refuses an entry of a package the tree does not require.
    pub(super) fn check_required(&mut self, file: &Arc<Path>, name: &Name, entry: &Entry) {
        let package = entry.origin.package();
        if !self.requires.iter().any(|r| r == package) {
            self.diags.error_help(
                file,
                name.span,
                format!(
                    "`{}` comes from package `{package}`, which this tree does not require",
                    entry.spec.name
                ),
                Some(format!("add \"{package}\" to the tree's `requires`")),
            );
        }
    }

    /// `Fail("message")`.
    pub(super) fn fail(&mut self, at: At<'_>, span: Span, message: &Node) -> Option<PlanNode> {
        match resolve(at.file, message, at.scope, self.diags)? {
            Literal::Text(message) => {
                let label = format!("{}({message:?})", NodeTag::Fail.name());
                Some(self.push_leaf(at, span, LeafPlanKind::Fail { message }, &label, vec![]))
            }
            other => {
                self.diags.error(
                    at.file,
                    message.span,
                    format!("a failure message is a string, found {}", other.to_ron()),
                );
                None
            }
        }
    }

    /// `Condition(key: "k", gt: 1.0)`.
    pub(super) fn compare(
        &mut self,
        at: At<'_>,
        span: Span,
        key: &Node,
        op: CompareOp,
        value: &Node,
        op_span: Span,
    ) -> Option<PlanNode> {
        let key = self.key(at, key)?;
        let value = resolve(at.file, value, at.scope, self.diags)?;
        let ordered = !matches!(op, CompareOp::Eq | CompareOp::Ne);
        if ordered && !matches!(value, Literal::Number(_) | Literal::Integer(_)) {
            self.diags.error(
                at.file,
                op_span,
                format!("`{}` compares numbers, found {}", op.name(), value.to_ron()),
            );
            return None;
        }
        let label = format!("{key} {} {}", op.name(), value.to_ron());
        let kind = LeafPlanKind::Compare { key, op, value };
        Some(self.push_leaf(at, span, kind, &label, vec![]))
    }

    /// `Set(key, value)`.
    pub(super) fn set(
        &mut self,
        at: At<'_>,
        span: Span,
        key: &Node,
        value: &Node,
    ) -> Option<PlanNode> {
        let key = self.key(at, key)?;
        let value = resolve(at.file, value, at.scope, self.diags)?;
        let label = format!("{} {key} = {}", NodeTag::Set.name(), value.to_ron());
        Some(self.push_leaf(at, span, LeafPlanKind::Set { key, value }, &label, vec![]))
    }

    fn key(&mut self, at: At<'_>, key: &Node) -> Option<String> {
        match resolve(at.file, key, at.scope, self.diags)? {
            Literal::Text(s) if !s.is_empty() => Some(s),
            other => {
                self.diags.error(
                    at.file,
                    key.span,
                    format!(
                        "a blackboard key is a non-empty string, found {}",
                        other.to_ron()
                    ),
                );
                None
            }
        }
    }

    fn push_leaf(
        &mut self,
        at: At<'_>,
        span: Span,
        kind: LeafPlanKind,
        label: &str,
        param_spans: Vec<(String, Span)>,
    ) -> PlanNode {
        let index = self.leaves.len();
        self.leaves.push(LeafPlan {
            kind,
            path: format!("{}/{label}", at.path),
            file: at.file.clone(),
            span,
            param_spans,
        });
        self.node(PlanKind::Leaf(index), label, at.file, span)
    }
}
