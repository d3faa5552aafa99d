//! Monitors and sensors: registered nodes that run beside the tree for its whole run. Both are
//! looked up among entries of their own kind, package-checked, and their parameters checked as a
//! leaf's are.

use super::expand::Expander;
use super::format::{AttachedDef, AttachedList};
use super::load::AttachedPlan;
use super::params::{Scope, check_params};
use crate::registry::LookupError;
use std::path::Path;
use std::sync::Arc;

impl Expander<'_> {
    /// Checks one entry of `list` (`monitors` or `sensors`).
    pub(super) fn attached(
        &mut self,
        file: &Arc<Path>,
        list: &AttachedList,
        m: &AttachedDef,
        scope: &Scope,
    ) -> Option<AttachedPlan> {
        let word = list.kind.name();
        let entry = match self.registry.lookup(&m.kind.text) {
            Ok(e) if e.spec.kind == list.kind => e,
            Ok(e) => {
                self.diags.error(
                    file,
                    m.kind.span,
                    format!(
                        "`{}` is a {}, not a {word}",
                        e.spec.name,
                        e.spec.kind.name()
                    ),
                );
                return None;
            }
            Err(LookupError::NotFound { .. }) => {
                let names = self.registry.names_of(list.kind);
                self.diags.error_help(
                    file,
                    m.kind.span,
                    format!("unknown {word} `{}`", m.kind.text),
                    self.registry
                        .suggest(&m.kind.text, list.kind)
                        .or_else(|| Some(format!("the {word}s are: {}", names.join(", ")))),
                );
                return None;
            }
            Err(LookupError::Ambiguous(all)) => {
                self.diags.error_help(
                    file,
                    m.kind.span,
                    format!("`{}` is ambiguous", m.kind.text),
                    Some(format!("write one of: {}", all.join(", "))),
                );
                return None;
            }
        };
        self.check_required(file, &m.kind, entry);
        let (config, _) = check_params(
            file,
            m.span,
            &entry.spec.name,
            &entry.spec.params,
            &m.params,
            scope,
            self.backend,
            self.diags,
        )?;
        Some(AttachedPlan {
            entry: entry.spec.name.clone(),
            config,
            file: file.clone(),
            span: m.span,
            param_spans: m
                .params
                .iter()
                .map(|(n, v)| (n.text.clone(), v.span))
                .collect(),
        })
    }
}
