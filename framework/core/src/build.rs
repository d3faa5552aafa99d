//! Building a validated tree: every leaf and monitor is constructed before the first tick, so a node
//! that cannot be built (a missing model, a bad path, a type conflict on the blackboard) stops the run
//! before anything moves.

use crate::diag::Diagnostics;
use crate::engine::{Engine, LeafNode, value_of};
use crate::registry::Registry;
use crate::ron_ast::Span;
use crate::tree::load::{LeafPlanKind, LoadedTree};
use sous_api::{
    BackendInfo, Blackboard, BuildContext, BuildError, Factory, KeyAccess, KeyUse, Monitor, Sensor,
    StreamInfo, Value, ValueType,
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

/// A sensor with its stream.
pub struct SensorSlot {
    /// The registry name.
    pub name: String,
    /// The sensor.
    pub sensor: Box<dyn Sensor>,
    /// The stream it publishes.
    pub stream: StreamInfo,
}

impl std::fmt::Debug for SensorSlot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SensorSlot")
            .field("name", &self.name)
            .field("stream", &self.stream)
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
    /// The sensors, in stream order ([`sous_api::StreamId`]).
    pub sensors: Vec<SensorSlot>,
    /// The blackboard, with every key declared.
    pub blackboard: Blackboard,
}

/// One use of a blackboard key by a node of the tree, with where to point when it is wrong.
struct LocatedUse {
    key: KeyUse,
    node: String,
    file: Arc<Path>,
    span: Span,
}

/// Takes the key uses a node declared while it was built, located at the parameter that named each
/// key (else at the node).
fn record_uses(
    uses: &mut Vec<LocatedUse>,
    ctx: &mut BuildContext<'_>,
    node: &str,
    file: &Arc<Path>,
    span: Span,
    param_spans: &[(String, Span)],
) {
    for key in ctx.take_key_uses() {
        let span = param_span(key.param.as_deref(), span, param_spans);
        uses.push(LocatedUse {
            key,
            node: node.to_string(),
            file: file.clone(),
            span,
        });
    }
}

/// Where a problem with parameter `param` points: at that parameter when the node's file gives it,
/// else at the node (`span`).
fn param_span(param: Option<&str>, span: Span, param_spans: &[(String, Span)]) -> Span {
    param
        .and_then(|p| param_spans.iter().find(|(n, _)| n == p).map(|(_, s)| *s))
        .unwrap_or(span)
}

/// Where a build error points: at the parameter it names, when the node has it, else at the node.
fn locate(err: &BuildError, span: Span, param_spans: &[(String, Span)]) -> Span {
    param_span(err.param.as_deref(), span, param_spans)
}

/// Builds every sensor, leaf and monitor of a loaded tree, then checks that every blackboard key a
/// node reads is written by a node or set by the tree.
pub fn build_tree(
    tree: &LoadedTree,
    registry: &Registry,
    backend: &BackendInfo,
    base_dir: &Path,
) -> Result<BuiltTree, Diagnostics> {
    let mut diags = Diagnostics::new();
    let mut blackboard = Blackboard::new();
    let mut uses: Vec<LocatedUse> = Vec::new();
    // Sensors first: their streams are what monitors subscribe to.
    let mut sensors = Vec::new();
    let mut streams: Vec<StreamInfo> = Vec::new();
    for s in &tree.sensors {
        let Some(Factory::Sensor(f)) = registry.lookup(&s.entry).ok().map(|e| &e.factory) else {
            diags.error(
                &s.file,
                s.span,
                format!("`{}` is not a registered sensor", s.entry),
            );
            continue;
        };
        let mut ctx = BuildContext::new(backend, &mut blackboard, base_dir, &[]);
        let built = f(&s.config, &mut ctx);
        record_uses(
            &mut uses,
            &mut ctx,
            &s.entry,
            &s.file,
            s.span,
            &s.param_spans,
        );
        match built {
            Ok(sensor) => {
                let stream = sensor.stream();
                let period = 1.0 / stream.rate;
                let problem = if !(stream.rate.is_finite() && stream.rate > 0.0) {
                    Some(format!(
                        "publishes at {} Hz; the rate must be positive",
                        stream.rate
                    ))
                } else if period < backend.control_period * (1.0 - 1e-9) {
                    Some(format!(
                        "publishes at {} Hz, faster than the control rate of {} Hz",
                        stream.rate,
                        1.0 / backend.control_period
                    ))
                } else if stream.channels.is_empty() {
                    Some("publishes a stream without channels".to_string())
                } else if streams.iter().any(|o| o.name == stream.name) {
                    Some(format!(
                        "publishes stream `{}`, which another sensor of this tree publishes already",
                        stream.name
                    ))
                } else {
                    None
                };
                if let Some(problem) = problem {
                    diags.error(&s.file, s.span, format!("sensor `{}` {problem}", s.entry));
                    continue;
                }
                streams.push(stream.clone());
                sensors.push(SensorSlot {
                    name: s.entry.clone(),
                    sensor,
                    stream,
                });
            }
            Err(err) => diags.error(
                &s.file,
                locate(&err, s.span, &s.param_spans),
                format!("cannot build sensor `{}`: {}", s.entry, err.message),
            ),
        }
    }

    let mut leaves = Vec::with_capacity(tree.leaves.len());
    for leaf in &tree.leaves {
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
                let mut ctx = BuildContext::new(backend, &mut blackboard, base_dir, &streams);
                let result = match &e.factory {
                    Factory::Skill(f) => f(config, &mut ctx).map(LeafNode::Skill),
                    Factory::Condition(f) => f(config, &mut ctx).map(LeafNode::Condition),
                    Factory::Monitor(_) | Factory::Sensor(_) => Err(BuildError::new(format!(
                        "a {} cannot be a leaf",
                        e.factory.kind().name()
                    ))),
                };
                record_uses(
                    &mut uses,
                    &mut ctx,
                    entry,
                    &leaf.file,
                    leaf.span,
                    &leaf.param_spans,
                );
                result.map_err(|err| {
                    (
                        locate(&err, leaf.span, &leaf.param_spans),
                        format!("cannot build `{entry}`: {}", err.message),
                    )
                })
            }
            LeafPlanKind::Compare { key, op, value } => {
                let v = value_of(value);
                uses.push(LocatedUse {
                    key: KeyUse {
                        name: key.clone(),
                        ty: v.value_type(),
                        access: KeyAccess::Read,
                        param: None,
                    },
                    node: format!("Condition(key: {key:?})"),
                    file: leaf.file.clone(),
                    span: leaf.span,
                });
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
                uses.push(LocatedUse {
                    key: KeyUse {
                        name: key.clone(),
                        ty: v.value_type(),
                        access: KeyAccess::Write,
                        param: None,
                    },
                    node: format!("Set({key:?})"),
                    file: leaf.file.clone(),
                    span: leaf.span,
                });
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
        let Some(Factory::Monitor(f)) = registry.lookup(&m.entry).ok().map(|e| &e.factory) else {
            diags.error(
                &m.file,
                m.span,
                format!("`{}` is not a registered monitor", m.entry),
            );
            continue;
        };
        let mut ctx = BuildContext::new(backend, &mut blackboard, base_dir, &streams);
        let built = f(&m.config, &mut ctx);
        record_uses(
            &mut uses,
            &mut ctx,
            &m.entry,
            &m.file,
            m.span,
            &m.param_spans,
        );
        match built {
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
            Err(err) => diags.error(
                &m.file,
                locate(&err, m.span, &m.param_spans),
                format!("cannot build monitor `{}`: {}", m.entry, err.message),
            ),
        }
    }
    check_reads(&uses, &mut diags);
    if !diags.is_empty() {
        return Err(diags);
    }
    Ok(BuiltTree {
        engine: Engine::new(&tree.root, leaves),
        monitors,
        sensors,
        blackboard,
    })
}

/// Every key some node reads must be written by another node or set by the tree: a condition
/// waiting on a key nothing writes would wait forever, and a skill reading a missing pose would fail
/// only once the arm is moving.
fn check_reads(uses: &[LocatedUse], diags: &mut Diagnostics) {
    let written: Vec<&str> = uses
        .iter()
        .filter(|u| u.key.access == KeyAccess::Write)
        .map(|u| u.key.name.as_str())
        .collect();
    for u in uses.iter().filter(|u| u.key.access == KeyAccess::Read) {
        if written.contains(&u.key.name.as_str()) {
            continue;
        }
        let hint = crate::diag::did_you_mean(&u.key.name, written.iter().copied()).or_else(|| {
            Some(if written.is_empty() {
                "no node of this tree writes any key; write this one with a node that stores it, or `Set(…)` it".to_string()
            } else {
                format!("the keys written in this tree are: {}", {
                    let mut w = written.clone();
                    w.sort_unstable();
                    w.dedup();
                    w.join(", ")
                })
            })
        });
        diags.error_help(
            &u.file,
            u.span,
            format!(
                "`{}` reads blackboard key `{}`, which nothing in this tree writes or sets",
                u.node, u.key.name
            ),
            hint,
        );
    }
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
