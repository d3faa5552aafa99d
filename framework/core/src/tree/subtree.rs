//! Inlining a `SubTree(name, remap)`: finding the subtree, refusing recursion, binding its
//! parameters (defaults replaced by the caller's values) and expanding its root in its own file.

use super::expand::{At, Expander};
use super::load::{MAX_PARAMS, PlanKind, PlanNode};
use super::nodes::NodeTag;
use super::params::{is_finite, literal_of, resolve};
use crate::diag::did_you_mean;
use crate::ron_ast::{Name, Node, Span};
use sous_api::Literal;

impl Expander<'_> {
    pub(super) fn subtree(
        &mut self,
        at: At<'_>,
        span: Span,
        name: &Name,
        remap: &[(Name, Node)],
    ) -> Option<PlanNode> {
        let file = at.file;
        let Some((def_file, def)) = self.subtrees.get(&name.text) else {
            let mut names: Vec<&str> = self.subtrees.keys().map(String::as_str).collect();
            names.sort();
            self.diags.error_help(
                file,
                name.span,
                format!("unknown subtree `{}`", name.text),
                did_you_mean(&name.text, names.iter().copied()).or_else(|| {
                    Some(if names.is_empty() {
                        "no subtrees are defined: add them to `subtrees` or `include` a file that has them".into()
                    } else {
                        format!("the subtrees are: {}", names.join(", "))
                    })
                }),
            );
            return None;
        };
        if self.stack.contains(&name.text) {
            let mut cycle = self.stack.clone();
            cycle.push(name.text.clone());
            self.diags.error(
                file,
                name.span,
                format!(
                    "subtree `{}` includes itself: {}",
                    name.text,
                    cycle.join(" → ")
                ),
            );
            return None;
        }
        if def.params.len() > MAX_PARAMS {
            self.diags.error(
                def_file,
                def.name.span,
                format!(
                    "subtree `{}` has {} parameters; at most {MAX_PARAMS}",
                    name.text,
                    def.params.len()
                ),
            );
            return None;
        }
        // The subtree's own parameters: its defaults, replaced by the caller's values.
        let mut inner: Vec<(String, Literal)> = Vec::new();
        for (pname, pvalue) in &def.params {
            match literal_of(pvalue) {
                Ok(l) if !is_finite(&l) => self.diags.error(
                    def_file,
                    pvalue.span,
                    format!(
                        "parameter `{}` must be a finite number, found {}",
                        pname.text,
                        l.to_ron()
                    ),
                ),
                Ok(l) => inner.push((pname.text.clone(), l)),
                Err(msg) => self.diags.error(
                    def_file,
                    pvalue.span,
                    format!("parameter `{}`: {msg}", pname.text),
                ),
            }
        }
        for (pname, pvalue) in remap {
            let Some(pos) = inner.iter().position(|(n, _)| *n == pname.text) else {
                let names: Vec<&str> = inner.iter().map(|(n, _)| n.as_str()).collect();
                self.diags.error_help(
                    file,
                    pname.span,
                    format!("subtree `{}` has no parameter `{}`", name.text, pname.text),
                    did_you_mean(&pname.text, names.iter().copied())
                        .or_else(|| Some(format!("its parameters are: {}", names.join(", ")))),
                );
                continue;
            };
            if let Some(v) = resolve(file, pvalue, at.scope, self.diags) {
                inner[pos].1 = v;
            }
        }
        // Unresolved names inside the subtree fall back to the tree's parameters.
        let root_scope = at.scope.outermost();
        let inner_scope = root_scope.with_inner(inner);
        let path = format!("{}/{}", at.path, name.text);
        let inside = At {
            file: def_file,
            scope: &inner_scope,
            path: &path,
            depth: at.depth + 1,
        };
        self.stack.push(name.text.clone());
        let body = self.expand(&def.root, inside);
        self.stack.pop();
        let label = format!("{} {}", NodeTag::SubTree.name(), name.text);
        Some(self.node(
            PlanKind::SubTree(name.text.clone(), Box::new(body?)),
            label,
            file,
            span,
        ))
    }
}
