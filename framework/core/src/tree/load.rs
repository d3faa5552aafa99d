//! Loading a tree: its file and includes, parameters and overrides, subtrees, and every check that
//! must hold before anything is built or moves.

use super::format::{
    ControlOp, DecoratorOp, LeafKind, MonitorDef, NodeAst, SubtreeDef, TreeFile, TreeNode,
    decode_tree_file,
};
use super::params::{Scope, check_params, coerce, literal_of, resolve};
use crate::diag::{Diagnostics, did_you_mean};
use crate::registry::{LookupError, Registry};
use crate::ron_ast::{self, Name, Node, Span};
use sous_api::{BackendInfo, Literal, NodeKind, ParamType};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub use super::format::{CompareOp, ParallelPolicy};

/// Deepest tree accepted (after subtrees are inlined).
pub const MAX_DEPTH: usize = 256;
/// Most nodes accepted in one tree (after subtrees are inlined).
pub const MAX_NODES: usize = 100_000;

/// A validated tree, ready to be built.
#[derive(Debug, Clone)]
pub struct LoadedTree {
    /// The tree file.
    pub file: Arc<Path>,
    /// What the tree does.
    pub doc: Option<String>,
    /// Packages it requires.
    pub requires: Vec<String>,
    /// Its parameters, overrides applied.
    pub params: Vec<(String, Literal)>,
    /// The root of the inlined tree.
    pub root: PlanNode,
    /// Every leaf, indexed by [`PlanKind::Leaf`].
    pub leaves: Vec<LeafPlan>,
    /// Monitors that run with the tree.
    pub monitors: Vec<MonitorPlan>,
}

/// A node of the inlined tree.
#[derive(Debug, Clone)]
pub struct PlanNode {
    /// What it does.
    pub kind: PlanKind,
    /// A short label (`Sequence`, `move_relative`, `SubTree localize`).
    pub label: String,
    /// Its file.
    pub file: Arc<Path>,
    /// Its position.
    pub span: Span,
}

/// What an inlined node does.
#[derive(Debug, Clone)]
pub enum PlanKind {
    /// A composite.
    Control(ControlOp, Vec<PlanNode>),
    /// `Invert`, `ForceSuccess`, `ForceFailure`.
    Decorator(DecoratorOp, Box<PlanNode>),
    /// Fails when the child runs longer than this many seconds.
    Timeout(f64, Box<PlanNode>),
    /// Up to this many attempts.
    Retry(u32, Box<PlanNode>),
    /// This many repetitions, or forever.
    Repeat(Option<u32>, Box<PlanNode>),
    /// Body until condition.
    Until(Box<PlanNode>, Box<PlanNode>),
    /// Seconds to wait.
    Wait(f64),
    /// A leaf, by index into [`LoadedTree::leaves`].
    Leaf(usize),
    /// Always succeeds.
    Succeed,
    /// Always fails.
    Fail,
    /// An inlined subtree (kept as a node for display and for recording paths).
    SubTree(String, Box<PlanNode>),
}

/// A leaf of the tree.
#[derive(Debug, Clone)]
pub struct LeafPlan {
    /// What the leaf does.
    pub kind: LeafPlanKind,
    /// A readable path from the root (`root/Sequence[2]/Until/move_until_contact`).
    pub path: String,
    /// Its file.
    pub file: Arc<Path>,
    /// Its position.
    pub span: Span,
    /// Where each given parameter is, to locate build errors.
    pub param_spans: Vec<(String, Span)>,
}

/// What a leaf does.
#[derive(Debug, Clone)]
pub enum LeafPlanKind {
    /// A registered skill or condition.
    Registered {
        /// The registry entry's full name.
        entry: String,
        /// Its kind.
        kind: NodeKind,
        /// The validated parameters as RON text.
        config: String,
        /// The validated parameters.
        values: Vec<(String, Literal)>,
    },
    /// Compares a blackboard key with a value.
    Compare {
        /// The key.
        key: String,
        /// The operator.
        op: CompareOp,
        /// The value.
        value: Literal,
    },
    /// Fails with a message.
    Fail {
        /// The message.
        message: String,
    },
    /// Writes a blackboard key.
    Set {
        /// The key.
        key: String,
        /// The value.
        value: Literal,
    },
}

/// A monitor of the tree.
#[derive(Debug, Clone)]
pub struct MonitorPlan {
    /// The registry entry's full name.
    pub entry: String,
    /// The validated parameters as RON text.
    pub config: String,
    /// Its file.
    pub file: Arc<Path>,
    /// Its position.
    pub span: Span,
    /// Where each given parameter is.
    pub param_spans: Vec<(String, Span)>,
}

/// What a load may override and check against.
#[derive(Debug, Clone, Default)]
pub struct LoadOptions {
    /// `name=value` overrides of tree parameters (`--set`); naming a parameter the tree lacks is an
    /// error.
    pub overrides: Vec<(String, String)>,
    /// Overrides applied only when the tree has the parameter (`--food` sets the simulator's food
    /// and, when the tree has one, its `food` parameter).
    pub optional_overrides: Vec<(String, String)>,
    /// The robot, to check arm names.
    pub backend: Option<BackendInfo>,
    /// Accept a file of subtrees only (no `root`), checking every subtree with its own defaults.
    pub library: bool,
}

/// Loads and checks a tree file. Every problem of the file, its includes and its parameters is
/// returned at once.
pub fn load_tree(
    path: &Path,
    registry: &Registry,
    options: &LoadOptions,
) -> Result<LoadedTree, Diagnostics> {
    let mut diags = Diagnostics::new();
    let mut files = Files::default();
    let root_file: Arc<Path> = Arc::from(path);
    let Some(main) = files.read(&root_file, None, &mut diags) else {
        return Err(diags);
    };

    // Includes, depth first, each file once; a cycle is an error.
    let mut subtrees: HashMap<String, (Arc<Path>, SubtreeDef)> = HashMap::new();
    let mut stack = vec![root_file.clone()];
    // Packages required by the tree and by every file it includes, with where each is named.
    let mut required: Vec<(String, Span, Arc<Path>)> = Vec::new();
    collect_subtrees(
        &root_file,
        &main,
        &mut files,
        &mut subtrees,
        &mut required,
        &mut stack,
        &mut diags,
    );

    // Tree parameters, in order. A default may refer to earlier parameters (`"foods/$food.ron"`), so
    // it follows their overrides; an override replaces a default and keeps its type.
    let optional = options
        .optional_overrides
        .iter()
        .filter(|(n, _)| main.params.iter().any(|(p, _)| &p.text == n));
    let overrides: Vec<&(String, String)> = options.overrides.iter().chain(optional).collect();
    for (name, _) in &overrides {
        if !main.params.iter().any(|(p, _)| &p.text == name) {
            let names: Vec<&str> = main.params.iter().map(|(p, _)| p.text.as_str()).collect();
            diags.general(
                format!("--set {name}=…: the tree has no parameter `{name}`"),
                did_you_mean(name, names.iter().copied())
                    .or_else(|| Some(format!("its parameters are: {}", names.join(", ")))),
            );
        }
    }
    let mut params: Vec<(String, Literal)> = Vec::new();
    for (name, value) in &main.params {
        if !is_param_name(&name.text) {
            diags.error(
                &root_file,
                name.span,
                format!(
                    "`{}` is not a valid parameter name (letters, digits, _)",
                    name.text
                ),
            );
            continue;
        }
        let Some(default) = resolve(&root_file, value, &Scope::root(params.clone()), &mut diags)
        else {
            continue;
        };
        let value = match overrides.iter().rev().find(|(n, _)| *n == name.text) {
            Some((_, text)) => match override_value(text, &default) {
                Ok(v) => v,
                Err(msg) => {
                    diags.general(format!("--set {}={text}: {msg}", name.text), None);
                    continue;
                }
            },
            None => default,
        };
        params.push((name.text.clone(), value));
    }

    let mut requires: Vec<String> = Vec::new();
    for (id, span, file) in &required {
        if !requires.contains(id) {
            requires.push(id.clone());
        }
        if registry.package(id).is_none() {
            let ids: Vec<&str> = registry.packages().iter().map(|p| p.id.as_str()).collect();
            diags.error_help(
                file,
                *span,
                format!("required package `{id}` is not available"),
                did_you_mean(id, ids.iter().copied()).or_else(|| {
                    Some(format!(
                        "available packages: {}; load a plugin with --plugin PATH",
                        ids.join(", ")
                    ))
                }),
            );
        }
    }
    requires.push("sous.core".into());

    let mut x = Expander {
        registry,
        backend: options.backend.as_ref(),
        subtrees: &subtrees,
        requires: &requires,
        diags: &mut diags,
        leaves: Vec::new(),
        stack: Vec::new(),
        count: 0,
    };
    let scope = Scope::root(params.clone());
    // A file of subtrees only is checked, when asked, as if each subtree were used once with its
    // own defaults.
    let library_root =
        (main.root.is_none() && options.library && !main.subtrees.is_empty()).then(|| {
            let uses = main
                .subtrees
                .iter()
                .map(|s| TreeNode {
                    ast: NodeAst::SubTree {
                        name: s.name.clone(),
                        remap: Vec::new(),
                    },
                    span: s.name.span,
                })
                .collect();
            TreeNode {
                ast: NodeAst::Control {
                    op: ControlOp::Sequence,
                    children: uses,
                },
                span: Span::default(),
            }
        });
    let root = match main.root.as_ref().or(library_root.as_ref()) {
        Some(r) => x.expand(&root_file, r, &scope, "root", 0),
        None => {
            let help = (!main.subtrees.is_empty()).then(|| {
                "this file provides subtrees only: include it from a tree, or check it with `sous validate`".to_string()
            });
            x.diags
                .error_help(&root_file, Span::default(), "this tree has no `root`", help);
            None
        }
    };
    let monitors: Vec<MonitorPlan> = main
        .monitors
        .iter()
        .filter_map(|m| x.monitor(&root_file, m, &scope))
        .collect();
    let leaves = std::mem::take(&mut x.leaves);
    if let Some(r) = &root {
        check_loops(r, &leaves, &mut diags);
    }
    match root {
        Some(root) if diags.is_empty() => Ok(LoadedTree {
            file: root_file,
            doc: main.doc.clone(),
            requires,
            params,
            root,
            leaves,
            monitors,
        }),
        _ => Err(diags),
    }
}

/// An override's value, parsed as RON (a bare word is a string) and given the type of the default it
/// replaces: a number stays a number.
fn override_value(text: &str, default: &Literal) -> Result<Literal, String> {
    let parsed = ron_ast::parse(text).ok().and_then(|n| literal_of(&n).ok());
    let value = parsed.unwrap_or_else(|| Literal::Text(text.to_string()));
    let ty = match default {
        Literal::Number(_) => ParamType::NUMBER,
        Literal::Integer(_) => ParamType::Integer {
            min: None,
            max: None,
        },
        Literal::Bool(_) => ParamType::Bool,
        Literal::Text(_) => ParamType::Text,
        Literal::Vector(v) => ParamType::Vector(v.len()),
    };
    coerce(value, &ty, None)
}

fn is_param_name(s: &str) -> bool {
    !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

#[derive(Default)]
struct Files {
    seen: Vec<PathBuf>,
}

impl Files {
    fn read(
        &mut self,
        file: &Arc<Path>,
        from: Option<(&Arc<Path>, Span)>,
        diags: &mut Diagnostics,
    ) -> Option<TreeFile> {
        let text = match std::fs::read_to_string(file) {
            Ok(t) => t,
            Err(err) => {
                match from {
                    Some((parent, span)) => diags.error(
                        parent,
                        span,
                        format!("cannot read included file {}: {err}", file.display()),
                    ),
                    None => diags.push(crate::diag::Diagnostic {
                        file: Some(file.clone()),
                        pos: Default::default(),
                        message: format!("cannot read the tree file: {err}"),
                        help: None,
                    }),
                }
                return None;
            }
        };
        self.seen.push(file.to_path_buf());
        match ron_ast::parse(&text) {
            Ok(node) => Some(decode_tree_file(file, &node, diags)),
            Err(e) => {
                diags.push(crate::diag::Diagnostic {
                    file: Some(file.clone()),
                    pos: e.pos,
                    message: e.message,
                    help: None,
                });
                None
            }
        }
    }
}

fn collect_subtrees(
    file: &Arc<Path>,
    tree: &TreeFile,
    files: &mut Files,
    subtrees: &mut HashMap<String, (Arc<Path>, SubtreeDef)>,
    required: &mut Vec<(String, Span, Arc<Path>)>,
    stack: &mut Vec<Arc<Path>>,
    diags: &mut Diagnostics,
) {
    for (id, span) in &tree.requires {
        required.push((id.clone(), *span, file.clone()));
    }
    for def in &tree.subtrees {
        if let Some((other, _)) = subtrees.get(&def.name.text) {
            diags.error(
                file,
                def.name.span,
                format!(
                    "subtree `{}` is already defined in {}",
                    def.name.text,
                    other.display()
                ),
            );
            continue;
        }
        subtrees.insert(def.name.text.clone(), (file.clone(), def.clone()));
    }
    let dir = file.parent().map(Path::to_path_buf).unwrap_or_default();
    for (inc, span) in &tree.include {
        let path: Arc<Path> = Arc::from(dir.join(inc).as_path());
        if stack.iter().any(|p| same_file(p, &path)) {
            diags.error(
                file,
                *span,
                format!("`{inc}` includes itself (through {})", chain(stack)),
            );
            continue;
        }
        if files.seen.iter().any(|p| same_file(p, &path)) {
            continue;
        }
        let Some(included) = files.read(&path, Some((file, *span)), diags) else {
            continue;
        };
        let extra: Vec<&str> = [
            ("root", included.root.is_some()),
            ("params", !included.params.is_empty()),
            ("monitors", !included.monitors.is_empty()),
        ]
        .iter()
        .filter(|(_, present)| *present)
        .map(|(name, _)| *name)
        .collect();
        if !extra.is_empty() {
            diags.error_help(
                file,
                *span,
                format!(
                    "`{inc}` has {}, but an included file provides subtrees only",
                    extra.join(", ")
                ),
                Some("move them into a subtree of it, or into this tree".into()),
            );
        }
        stack.push(path.clone());
        collect_subtrees(&path, &included, files, subtrees, required, stack, diags);
        stack.pop();
    }
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

fn chain(stack: &[Arc<Path>]) -> String {
    stack
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(" → ")
}

struct Expander<'a> {
    registry: &'a Registry,
    backend: Option<&'a BackendInfo>,
    subtrees: &'a HashMap<String, (Arc<Path>, SubtreeDef)>,
    requires: &'a [String],
    diags: &'a mut Diagnostics,
    leaves: Vec<LeafPlan>,
    stack: Vec<String>,
    count: usize,
}

impl Expander<'_> {
    fn node(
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

    fn expand(
        &mut self,
        file: &Arc<Path>,
        n: &TreeNode,
        scope: &Scope,
        path: &str,
        depth: usize,
    ) -> Option<PlanNode> {
        self.count += 1;
        if depth > MAX_DEPTH {
            self.diags.error(
                file,
                n.span,
                format!("the tree is nested deeper than {MAX_DEPTH} levels"),
            );
            return None;
        }
        if self.count > MAX_NODES {
            if self.count == MAX_NODES + 1 {
                self.diags.error(
                    file,
                    n.span,
                    format!("the tree has more than {MAX_NODES} nodes"),
                );
            }
            return None;
        }
        match &n.ast {
            NodeAst::Control { op, children } => {
                let label = match op {
                    ControlOp::Sequence => "Sequence".to_string(),
                    ControlOp::ReactiveSequence => "ReactiveSequence".into(),
                    ControlOp::Fallback => "Fallback".into(),
                    ControlOp::ReactiveFallback => "ReactiveFallback".into(),
                    ControlOp::Parallel(p) => format!("Parallel({p:?})"),
                };
                if children.is_empty() {
                    self.diags.error_help(
                        file,
                        n.span,
                        format!("`{label}` has no children"),
                        Some(
                            "an empty composite has no meaning: give it at least one child".into(),
                        ),
                    );
                    return None;
                }
                let mut out = Vec::with_capacity(children.len());
                let mut ok = true;
                for (i, c) in children.iter().enumerate() {
                    match self.expand(file, c, scope, &format!("{path}/{label}[{i}]"), depth + 1) {
                        Some(p) => out.push(p),
                        None => ok = false,
                    }
                }
                ok.then(|| self.node(PlanKind::Control(*op, out), label, file, n.span))
            }
            NodeAst::Decorator { op, arg, child } => {
                let label = format!("{op:?}");
                let arg_value = arg
                    .as_ref()
                    .map(|a| (a, resolve(file, a, scope, self.diags)));
                let child = self.expand(file, child, scope, &format!("{path}/{label}"), depth + 1);
                let kind = match op {
                    DecoratorOp::Invert | DecoratorOp::ForceSuccess | DecoratorOp::ForceFailure => {
                        PlanKind::Decorator(*op, Box::new(child?))
                    }
                    DecoratorOp::Timeout => {
                        let secs = self.number_arg(
                            file,
                            arg_value,
                            "Timeout",
                            "seconds",
                            ParamType::Number {
                                min: Some(0.0),
                                max: None,
                            },
                        )?;
                        if secs <= 0.0 {
                            self.diags.error(
                                file,
                                n.span,
                                "`Timeout` needs a positive number of seconds",
                            );
                            return None;
                        }
                        PlanKind::Timeout(secs, Box::new(child?))
                    }
                    DecoratorOp::Retry => {
                        let k = self.count_arg(file, arg_value, "Retry", "attempts")?;
                        PlanKind::Retry(k, Box::new(child?))
                    }
                    DecoratorOp::Repeat => {
                        let k = match arg_value {
                            None => None,
                            some => Some(self.count_arg(file, some, "Repeat", "count")?),
                        };
                        PlanKind::Repeat(k, Box::new(child?))
                    }
                };
                Some(self.node(kind, label, file, n.span))
            }
            NodeAst::Until { body, condition } => {
                let b = self.expand(file, body, scope, &format!("{path}/Until"), depth + 1);
                let c = self.expand(
                    file,
                    condition,
                    scope,
                    &format!("{path}/Until.condition"),
                    depth + 1,
                );
                Some(self.node(
                    PlanKind::Until(Box::new(b?), Box::new(c?)),
                    "Until",
                    file,
                    n.span,
                ))
            }
            NodeAst::Wait { seconds } => {
                let v = resolve(file, seconds, scope, self.diags);
                let secs = self.number_arg(
                    file,
                    Some((seconds, v)),
                    "Wait",
                    "seconds",
                    ParamType::non_negative(),
                )?;
                Some(self.node(PlanKind::Wait(secs), format!("Wait({secs}s)"), file, n.span))
            }
            NodeAst::Succeed => Some(self.node(PlanKind::Succeed, "Succeed", file, n.span)),
            NodeAst::Fail(None) => Some(self.node(PlanKind::Fail, "Fail", file, n.span)),
            NodeAst::Fail(Some(message)) => match resolve(file, message, scope, self.diags)? {
                Literal::Text(message) => {
                    let label = format!("Fail({message:?})");
                    Some(self.push_leaf(
                        file,
                        n.span,
                        LeafPlanKind::Fail { message },
                        &label,
                        path,
                        vec![],
                    ))
                }
                other => {
                    self.diags.error(
                        file,
                        message.span,
                        format!("a failure message is a string, found {}", other.to_ron()),
                    );
                    None
                }
            },
            NodeAst::Leaf { kind, name, params } => {
                self.leaf(file, n.span, *kind, name, params, scope, path)
            }
            NodeAst::Compare {
                key,
                op,
                value,
                op_span,
            } => {
                let key = self.key(file, key, scope)?;
                let value = resolve(file, value, scope, self.diags)?;
                let ordered = !matches!(op, CompareOp::Eq | CompareOp::Ne);
                if ordered && !matches!(value, Literal::Number(_) | Literal::Integer(_)) {
                    self.diags.error(
                        file,
                        *op_span,
                        format!("`{}` compares numbers, found {}", op.name(), value.to_ron()),
                    );
                    return None;
                }
                let label = format!("{key} {} {}", op.name(), value.to_ron());
                Some(self.push_leaf(
                    file,
                    n.span,
                    LeafPlanKind::Compare {
                        key,
                        op: *op,
                        value,
                    },
                    &label,
                    path,
                    vec![],
                ))
            }
            NodeAst::Set { key, value } => {
                let key = self.key(file, key, scope)?;
                let value = resolve(file, value, scope, self.diags)?;
                let label = format!("Set {key} = {}", value.to_ron());
                Some(self.push_leaf(
                    file,
                    n.span,
                    LeafPlanKind::Set { key, value },
                    &label,
                    path,
                    vec![],
                ))
            }
            NodeAst::SubTree { name, remap } => {
                self.subtree(file, n.span, name, remap, scope, path, depth)
            }
        }
    }

    fn key(&mut self, file: &Arc<Path>, key: &Node, scope: &Scope) -> Option<String> {
        match resolve(file, key, scope, self.diags)? {
            Literal::Text(s) if !s.is_empty() => Some(s),
            other => {
                self.diags.error(
                    file,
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

    #[expect(
        clippy::too_many_arguments,
        reason = "the expander's recursion state, passed down once"
    )]
    fn leaf(
        &mut self,
        file: &Arc<Path>,
        span: Span,
        kind: LeafKind,
        name: &Name,
        params: &[(Name, Node)],
        scope: &Scope,
        path: &str,
    ) -> Option<PlanNode> {
        let want = match kind {
            LeafKind::Skill => NodeKind::Skill,
            LeafKind::Condition => NodeKind::Condition,
        };
        let word = match kind {
            LeafKind::Skill => "skill",
            LeafKind::Condition => "condition",
        };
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
                NodeKind::Skill => "write it as `Skill(…)`",
                NodeKind::Condition => "write it as `Condition(…)`",
                NodeKind::Monitor => "monitors go in the tree's `monitors` list",
            };
            self.diags.error_help(
                file,
                name.span,
                format!(
                    "`{}` is a {}, not a {word}",
                    entry.spec.name,
                    entry.spec.kind.name()
                ),
                Some(hint.into()),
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
            scope,
            self.backend,
            self.diags,
        )?;
        let label = super::super::registry::short_name(&entry.spec.name).to_string();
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
        Some(self.push_leaf(file, span, kind, &label, path, spans))
    }

    fn check_required(&mut self, file: &Arc<Path>, name: &Name, entry: &crate::registry::Entry) {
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

    fn push_leaf(
        &mut self,
        file: &Arc<Path>,
        span: Span,
        kind: LeafPlanKind,
        label: &str,
        path: &str,
        param_spans: Vec<(String, Span)>,
    ) -> PlanNode {
        let index = self.leaves.len();
        self.leaves.push(LeafPlan {
            kind,
            path: format!("{path}/{label}"),
            file: file.clone(),
            span,
            param_spans,
        });
        self.node(PlanKind::Leaf(index), label, file, span)
    }

    #[expect(
        clippy::too_many_arguments,
        reason = "the expander's recursion state, passed down once"
    )]
    fn subtree(
        &mut self,
        file: &Arc<Path>,
        span: Span,
        name: &Name,
        remap: &[(Name, Node)],
        scope: &Scope,
        path: &str,
        depth: usize,
    ) -> Option<PlanNode> {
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
        // The subtree's own parameters: its defaults, replaced by the caller's values.
        let mut inner: Vec<(String, Literal)> = Vec::new();
        for (pname, pvalue) in &def.params {
            match literal_of(pvalue) {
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
                self.diags.error_help(
                    file,
                    pname.span,
                    format!("subtree `{}` has no parameter `{}`", name.text, pname.text),
                    did_you_mean(&pname.text, inner.iter().map(|(n, _)| n.as_str())).or_else(
                        || {
                            Some(format!(
                                "its parameters are: {}",
                                inner
                                    .iter()
                                    .map(|(n, _)| n.as_str())
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            ))
                        },
                    ),
                );
                continue;
            };
            if let Some(v) = resolve(file, pvalue, scope, self.diags) {
                inner[pos].1 = v;
            }
        }
        // Unresolved names inside the subtree fall back to the tree's parameters.
        let root_scope = Scope {
            layers: scope.layers.last().cloned().into_iter().collect(),
        };
        let inner_scope = root_scope.with_inner(inner);
        self.stack.push(name.text.clone());
        let body = self.expand(
            def_file,
            &def.root,
            &inner_scope,
            &format!("{path}/{}", name.text),
            depth + 1,
        );
        self.stack.pop();
        let label = format!("SubTree {}", name.text);
        Some(self.node(
            PlanKind::SubTree(name.text.clone(), Box::new(body?)),
            label,
            file,
            span,
        ))
    }

    fn monitor(&mut self, file: &Arc<Path>, m: &MonitorDef, scope: &Scope) -> Option<MonitorPlan> {
        let entry = match self.registry.lookup(&m.kind.text) {
            Ok(e) if e.spec.kind == NodeKind::Monitor => e,
            Ok(e) => {
                self.diags.error(
                    file,
                    m.kind.span,
                    format!(
                        "`{}` is a {}, not a monitor",
                        e.spec.name,
                        e.spec.kind.name()
                    ),
                );
                return None;
            }
            Err(LookupError::NotFound { .. }) => {
                let names = self.registry.names_of(NodeKind::Monitor);
                self.diags.error_help(
                    file,
                    m.kind.span,
                    format!("unknown monitor `{}`", m.kind.text),
                    self.registry
                        .suggest(&m.kind.text, NodeKind::Monitor)
                        .or_else(|| Some(format!("the monitors are: {}", names.join(", ")))),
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
        Some(MonitorPlan {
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

/// Whether a node can ever return Running, i.e. can take time.
pub fn can_take_time(n: &PlanNode, leaves: Option<&[LeafPlan]>) -> bool {
    match &n.kind {
        PlanKind::Control(_, children) => children.iter().any(|c| can_take_time(c, leaves)),
        PlanKind::Decorator(_, c)
        | PlanKind::Timeout(_, c)
        | PlanKind::Retry(_, c)
        | PlanKind::Repeat(_, c)
        | PlanKind::SubTree(_, c) => can_take_time(c, leaves),
        PlanKind::Until(b, c) => can_take_time(b, leaves) || can_take_time(c, leaves),
        PlanKind::Wait(s) => *s > 0.0,
        PlanKind::Leaf(i) => match leaves.and_then(|l| l.get(*i)) {
            Some(LeafPlan {
                kind: LeafPlanKind::Registered { kind, .. },
                ..
            }) => *kind == NodeKind::Skill,
            Some(_) => false,
            None => true,
        },
        PlanKind::Succeed | PlanKind::Fail => false,
    }
}

/// Refuses a `Repeat` without a count around a body that never takes time: it would spin forever
/// inside one cycle.
fn check_loops(n: &PlanNode, leaves: &[LeafPlan], diags: &mut Diagnostics) {
    if let PlanKind::Repeat(None, body) = &n.kind
        && !can_take_time(body, Some(leaves))
    {
        {
            diags.error_help(
                &n.file,
                n.span,
                "this `Repeat` has no count and its body can never take time: it would never end and do nothing but repeat every cycle (bonsai-bt, into which trees compile, would loop forever within one tick)",
                Some("give it a count, or put a skill or a `Wait` in its body".into()),
            );
        }
    }
    match &n.kind {
        PlanKind::Control(_, cs) => cs.iter().for_each(|c| check_loops(c, leaves, diags)),
        PlanKind::Decorator(_, c)
        | PlanKind::Timeout(_, c)
        | PlanKind::Retry(_, c)
        | PlanKind::Repeat(_, c)
        | PlanKind::SubTree(_, c) => check_loops(c, leaves, diags),
        PlanKind::Until(b, c) => {
            check_loops(b, leaves, diags);
            check_loops(c, leaves, diags);
        }
        _ => {}
    }
}
