//! Building a validated tree: every leaf and monitor is constructed before the first tick, so a node
//! that cannot be built (a missing model, a bad path, a type conflict on the blackboard) stops the run
//! before anything moves.

use crate::diag::Diagnostics;
use crate::engine::{Engine, LeafNode, value_of};
use crate::registry::Registry;
use crate::ron_ast::Span;
use crate::tree::load::{LeafPlanKind, LoadedTree};
use sous_api::{
    BackendInfo, Blackboard, BuildContext, BuildError, Factory, Monitor, Value, ValueType,
};
use std::path::Path;
use std::sync::Arc;

/// A monitor with its schedule.
pub struct MonitorSlot {
    /// The registry name.
    pub name: String,
    /// The monitor.
    pub monitor: Box<dyn Monitor>,
    /// Seconds between updates.
    pub period: f64,
    /// Its event-source index on the blackboard.
    pub source: u32,
}

impl std::fmt::Debug for MonitorSlot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MonitorSlot")
            .field("name", &self.name)
            .field("period", &self.period)
            .finish()
    }
}

/// A tree built for one backend.
#[derive(Debug)]
pub struct BuiltTree {
    /// The tick engine.
    pub engine: Engine,
    /// The monitors.
    pub monitors: Vec<MonitorSlot>,
    /// The blackboard, with every key declared.
    pub blackboard: Blackboard,
}

/// Builds every leaf and monitor of a loaded tree.
pub fn build_tree(
    tree: &LoadedTree,
    registry: &Registry,
    backend: &BackendInfo,
    base_dir: &Path,
) -> Result<BuiltTree, Diagnostics> {
    let mut diags = Diagnostics::new();
    let mut blackboard = Blackboard::new();
    let mut leaves = Vec::with_capacity(tree.leaves.len());
    for leaf in &tree.leaves {
        let locate = |err: &BuildError| -> Span {
            err.param
                .as_ref()
                .and_then(|p| {
                    leaf.param_spans
                        .iter()
                        .find(|(n, _)| n == p)
                        .map(|(_, s)| *s)
                })
                .unwrap_or(leaf.span)
        };
        let built = match &leaf.kind {
            LeafPlanKind::Registered { entry, config, .. } => {
                let Ok(e) = registry.lookup(entry) else {
                    diags.error(
                        &leaf.file,
                        leaf.span,
                        format!("`{entry}` is no longer registered"),
                    );
                    continue;
                };
                let mut ctx = BuildContext {
                    backend,
                    blackboard: &mut blackboard,
                    base_dir,
                };
                let result = match &e.factory {
                    Factory::Skill(f) => f(config, &mut ctx).map(LeafNode::Skill),
                    Factory::Condition(f) => f(config, &mut ctx).map(LeafNode::Condition),
                    Factory::Monitor(_) => Err(BuildError::new("a monitor cannot be a leaf")),
                };
                result.map_err(|err| {
                    (
                        locate(&err),
                        format!("cannot build `{entry}`: {}", err.message),
                    )
                })
            }
            LeafPlanKind::Compare { key, op, value } => {
                let v = value_of(value);
                declare(&mut blackboard, key, &v)
                    .map(|k| LeafNode::Compare {
                        key: k,
                        op: *op,
                        value: v,
                    })
                    .map_err(|m| (leaf.span, m))
            }
            LeafPlanKind::Fail { message } => Ok(LeafNode::Fail {
                message: message.clone(),
            }),
            LeafPlanKind::Set { key, value } => {
                let v = value_of(value);
                declare(&mut blackboard, key, &v)
                    .map(|k| LeafNode::Set { key: k, value: v })
                    .map_err(|m| (leaf.span, m))
            }
        };
        match built {
            Ok(node) => leaves.push(node),
            Err((span, message)) => diags.error(&leaf.file, span, message),
        }
    }
    let mut monitors = Vec::new();
    for m in &tree.monitors {
        let Ok(e) = registry.lookup(&m.entry) else {
            diags.error(
                &m.file,
                m.span,
                format!("`{}` is no longer registered", m.entry),
            );
            continue;
        };
        let Factory::Monitor(f) = &e.factory else {
            continue;
        };
        let mut ctx = BuildContext {
            backend,
            blackboard: &mut blackboard,
            base_dir,
        };
        match f(&m.config, &mut ctx) {
            Ok(monitor) => {
                let period = monitor.period();
                if !(period.is_finite() && period > 0.0) {
                    diags.error(
                        &m.file,
                        m.span,
                        format!(
                            "monitor `{}` reports a period of {period} s; it must be positive",
                            m.entry
                        ),
                    );
                    continue;
                }
                let source = blackboard.add_source(crate::registry::short_name(&m.entry));
                monitors.push(MonitorSlot {
                    name: m.entry.clone(),
                    monitor,
                    period,
                    source,
                });
            }
            Err(err) => {
                let span = err
                    .param
                    .as_ref()
                    .and_then(|p| m.param_spans.iter().find(|(n, _)| n == p).map(|(_, s)| *s))
                    .unwrap_or(m.span);
                diags.error(
                    &m.file,
                    span,
                    format!("cannot build monitor `{}`: {}", m.entry, err.message),
                );
            }
        }
    }
    if !diags.is_empty() {
        return Err(diags);
    }
    Ok(BuiltTree {
        engine: Engine::new(&tree.root, leaves),
        monitors,
        blackboard,
    })
}

fn declare(bb: &mut Blackboard, key: &str, v: &Value) -> Result<sous_api::KeyId, String> {
    let ty: ValueType = v.value_type();
    bb.declare(key, ty).map_err(|e| e.to_string())
}

/// The folder that relative paths in a tree's parameters resolve against: the project root, found
/// as the nearest ancestor of the tree file that holds `robots/` or `Cargo.toml`, else the current
/// directory.
pub fn project_root(tree_file: &Arc<Path>) -> std::path::PathBuf {
    let start = tree_file
        .canonicalize()
        .unwrap_or_else(|_| tree_file.to_path_buf());
    for dir in start.ancestors().skip(1) {
        if dir.join("robots").is_dir() || dir.join("Cargo.toml").is_file() {
            return dir.to_path_buf();
        }
    }
    std::env::current_dir().unwrap_or_default()
}
