//! Loading a tree: its file and includes, parameters and overrides, subtrees, and every check that
//! must hold before anything is built or moves.
//!
//! This file holds what a loaded tree is and [`load_tree`], which runs the steps in order: read the
//! file and its includes (`includes.rs`), the tree's parameters (`overrides.rs`), its required
//! packages (`requires.rs`), expand the root (`expand.rs`, `leaf.rs`, `subtree.rs`), check its
//! monitors and sensors (`attached.rs`), then its loops (`loops.rs`).

use super::expand::{At, Expander};
use super::format::{
    AttachedDef, AttachedList, ControlOp, DecoratorOp, MONITORS, NodeAst, SENSORS, SubtreeDef,
    TreeFile, TreeNode,
};
use super::includes::{Collected, Files, collect};
use super::overrides::tree_params;
use super::params::Scope;
use super::requires::check_requires;
use crate::diag::Diagnostics;
use crate::registry::Registry;
use crate::ron_ast::{Name, Span};
use sous_api::{BackendInfo, Literal, NodeKind};
use std::path::Path;
use std::sync::Arc;

pub use super::format::{CompareOp, ParallelPolicy};
pub use super::loops::can_take_time;

/// Deepest tree accepted (after subtrees are inlined).
pub const MAX_DEPTH: usize = 256;
/// Most nodes accepted in one tree (after subtrees are inlined).
pub const MAX_NODES: usize = 100_000;
/// Longest `Wait` or `Timeout` (s): one day; a run is bounded by its own time limit anyway.
pub const MAX_SECONDS: f64 = 86_400.0;
/// Deepest chain of includes (a tree that includes a file that includes …).
pub const MAX_INCLUDE_DEPTH: usize = 32;
/// Most files one tree reads, itself and its includes.
pub const MAX_FILES: usize = 256;
/// Most entries of `requires` in a tree and its includes together (each package is named once
/// per file).
pub const MAX_REQUIRES: usize = 256;
/// Most parameters of a tree, and of one subtree.
pub const MAX_PARAMS: usize = 1000;
/// Longest value one `$param` reference or interpolation gives (bytes of text; a vector counts 8
/// bytes per number).
pub const MAX_VALUE_BYTES: usize = 64 * 1024;
/// Most bytes of values that resolving the parameters of one tree may produce in all, every
/// inlined subtree included: a parameter that refers to others, repeated, must not grow without
/// bound.
pub const MAX_RESOLVED_BYTES: usize = 64 * 1024 * 1024;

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
    pub monitors: Vec<AttachedPlan>,
    /// Sensors that publish their streams while the tree runs, sampled before the monitors.
    pub sensors: Vec<AttachedPlan>,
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

/// A monitor or sensor of the tree: a registered node that runs beside the tree for its whole run.
#[derive(Debug, Clone)]
pub struct AttachedPlan {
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

/// A monitor of the tree (the name it had before sensors shared it).
pub type MonitorPlan = AttachedPlan;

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
    let Some(main) = files.read::<TreeFile>(&root_file, None, &mut diags) else {
        return Err(diags);
    };
    // Includes, depth first, each file once; a cycle is an error.
    let Collected { subtrees, required } = collect(&root_file, &main, &mut files, &mut diags);
    let params = tree_params(&root_file, &main, options, &mut diags);
    let requires = check_requires(&required, registry, &mut diags);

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
    let library_root = if options.library {
        library_root(&main, &subtrees)
    } else {
        None
    };
    let root = match main.root.as_ref().or(library_root.as_ref()) {
        Some(r) => {
            let at = At {
                file: &root_file,
                scope: &scope,
                path: "root",
                depth: 0,
            };
            x.expand(r, at)
        }
        None => {
            let help = (!main.subtrees.is_empty()).then(|| {
                "this file provides subtrees only: include it from a tree, or check it with `sous validate`".to_string()
            });
            x.diags
                .error_help(&root_file, Span::default(), "this tree has no `root`", help);
            None
        }
    };
    let mut attached = |list: &AttachedList, defs: &[AttachedDef]| -> Vec<AttachedPlan> {
        defs.iter()
            .filter_map(|m| x.attached(&root_file, list, m, &scope))
            .collect()
    };
    let monitors = attached(&MONITORS, &main.monitors);
    let sensors = attached(&SENSORS, &main.sensors);
    let leaves = std::mem::take(&mut x.leaves);
    if let Some(r) = &root {
        super::loops::check_loops(r, &leaves, &mut diags);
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
            sensors,
        }),
        _ => Err(diags),
    }
}

/// The root of a file of subtrees only, checked (when asked) as if each subtree were used once with
/// its own defaults: the file's own, then those of the files it includes (by name), so that a key one
/// of its subtrees reads is found written by an included one, as it is in a tree that uses them.
fn library_root(
    main: &TreeFile,
    subtrees: &std::collections::HashMap<String, (Arc<Path>, SubtreeDef)>,
) -> Option<TreeNode> {
    if main.root.is_some() || main.subtrees.is_empty() {
        return None;
    }
    let own: Vec<&Name> = main.subtrees.iter().map(|s| &s.name).collect();
    let mut included: Vec<&Name> = subtrees
        .values()
        .map(|(_, def)| &def.name)
        .filter(|n| !own.iter().any(|o| o.text == n.text))
        .collect();
    included.sort_by(|a, b| a.text.cmp(&b.text));
    let uses = own
        .into_iter()
        .chain(included)
        .map(|name| TreeNode {
            ast: NodeAst::SubTree {
                name: name.clone(),
                remap: Vec::new(),
            },
            span: name.span,
        })
        .collect();
    Some(TreeNode {
        ast: NodeAst::Control {
            op: ControlOp::Sequence,
            children: uses,
        },
        span: Span::default(),
    })
}
