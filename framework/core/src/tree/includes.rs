//! A tree file and the files it includes: each read once, depth first, a cycle refused; and what a
//! load collects from them (subtrees, required packages).

use super::decode::decode_tree_header;
use super::format::{MONITORS, SENSORS, SubtreeDef, TreeFile, TreeHeader, decode_tree_file};
use super::load::{MAX_FILES, MAX_INCLUDE_DEPTH, MAX_REQUIRES};
use super::requires::Required;
use crate::diag::{Diagnostic, Diagnostics};
use crate::ron_ast::{self, Node, Span};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What is decoded of each file: the whole tree file, or only its header.
pub(super) trait Source: Sized {
    /// Decodes a parsed file.
    fn decode(file: &Arc<Path>, node: &Node, diags: &mut Diagnostics) -> Self;
    /// The files it includes, relative to it.
    fn includes(&self) -> &[(String, Span)];
}

impl Source for TreeFile {
    fn decode(file: &Arc<Path>, node: &Node, diags: &mut Diagnostics) -> Self {
        decode_tree_file(file, node, diags)
    }

    fn includes(&self) -> &[(String, Span)] {
        &self.include
    }
}

impl Source for TreeHeader {
    fn decode(file: &Arc<Path>, node: &Node, diags: &mut Diagnostics) -> Self {
        decode_tree_header(file, node, diags)
    }

    fn includes(&self) -> &[(String, Span)] {
        &self.include
    }
}

/// Where a file is included: the including file, and the entry of its `include`.
pub(super) struct Include<'a> {
    /// The including file.
    pub(super) parent: &'a Arc<Path>,
    /// The entry as written.
    pub(super) name: &'a str,
    /// Where the entry is.
    pub(super) span: Span,
}

/// The files read so far.
#[derive(Default)]
pub(super) struct Files {
    seen: Vec<PathBuf>,
}

impl Files {
    /// Reads and decodes one file; a file that cannot be read is reported where it is included
    /// (`from`), or as the tree file itself.
    pub(super) fn read<T: Source>(
        &mut self,
        file: &Arc<Path>,
        from: Option<(&Arc<Path>, Span)>,
        diags: &mut Diagnostics,
    ) -> Option<T> {
        let text = match sous_api::input::read_text(file) {
            Ok(t) => t,
            Err(err) => {
                match from {
                    Some((parent, span)) => diags.error(
                        parent,
                        span,
                        format!("cannot read included file {}: {err}", file.display()),
                    ),
                    None => diags.push(Diagnostic {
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
            Ok(node) => Some(T::decode(file, &node, diags)),
            Err(e) => {
                diags.push(Diagnostic {
                    file: Some(file.clone()),
                    pos: e.pos,
                    message: e.message,
                    help: None,
                });
                None
            }
        }
    }

    /// Visits `tree` (already read from `file`), then every file it includes, depth first, each
    /// once; an include that leads back to a file on the way is an error at that include.
    pub(super) fn walk<T: Source>(
        &mut self,
        file: &Arc<Path>,
        tree: &T,
        diags: &mut Diagnostics,
        visit: &mut impl FnMut(&Arc<Path>, &T, Option<Include<'_>>, &mut Diagnostics),
    ) {
        visit(file, tree, None, diags);
        let mut stack = vec![file.clone()];
        self.walk_includes(file, tree, &mut stack, diags, visit);
    }

    fn walk_includes<T: Source>(
        &mut self,
        file: &Arc<Path>,
        tree: &T,
        stack: &mut Vec<Arc<Path>>,
        diags: &mut Diagnostics,
        visit: &mut impl FnMut(&Arc<Path>, &T, Option<Include<'_>>, &mut Diagnostics),
    ) {
        let dir = file.parent().map(Path::to_path_buf).unwrap_or_default();
        for (inc, span) in tree.includes() {
            let path: Arc<Path> = Arc::from(dir.join(inc).as_path());
            if stack.iter().any(|p| same_file(p, &path)) {
                diags.error(
                    file,
                    *span,
                    format!("`{inc}` includes itself (through {})", chain(stack)),
                );
                continue;
            }
            if self.seen.iter().any(|p| same_file(p, &path)) {
                continue;
            }
            if stack.len() >= MAX_INCLUDE_DEPTH || self.seen.len() >= MAX_FILES {
                diags.error(
                    file,
                    *span,
                    format!(
                        "`{inc}` is one include too many: a tree reads at most {MAX_FILES} files, included at most {MAX_INCLUDE_DEPTH} deep"
                    ),
                );
                continue;
            }
            let Some(included) = self.read::<T>(&path, Some((file, *span)), diags) else {
                continue;
            };
            let from = Include {
                parent: file,
                name: inc,
                span: *span,
            };
            visit(&path, &included, Some(from), diags);
            stack.push(path.clone());
            self.walk_includes(&path, &included, stack, diags, visit);
            stack.pop();
        }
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

/// What a load takes from a tree file and the files it includes.
#[derive(Default)]
pub(super) struct Collected {
    /// Every subtree by name, with its file.
    pub(super) subtrees: HashMap<String, (Arc<Path>, SubtreeDef)>,
    /// Every required package, each time it is named.
    pub(super) required: Vec<Required>,
}

/// Collects the subtrees and required packages of `main` (read from `file`) and of every file it
/// includes; an included file provides subtrees (and requires) only.
pub(super) fn collect(
    file: &Arc<Path>,
    main: &TreeFile,
    files: &mut Files,
    diags: &mut Diagnostics,
) -> Collected {
    let mut out = Collected::default();
    files.walk(file, main, diags, &mut |file, tree, from, diags| {
        if let Some(from) = from {
            refuse_more_than_subtrees(tree, &from, diags);
        }
        for (id, span) in &tree.requires {
            if out.required.len() >= MAX_REQUIRES {
                diags.error(
                    file,
                    *span,
                    format!(
                        "a tree and its includes may name at most {MAX_REQUIRES} required packages"
                    ),
                );
                break;
            }
            out.required.push(Required {
                id: id.clone(),
                file: file.clone(),
                span: *span,
            });
        }
        for def in &tree.subtrees {
            if let Some((other, _)) = out.subtrees.get(&def.name.text) {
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
            out.subtrees
                .insert(def.name.text.clone(), (file.clone(), def.clone()));
        }
    });
    out
}

fn refuse_more_than_subtrees(included: &TreeFile, from: &Include<'_>, diags: &mut Diagnostics) {
    let extra: Vec<&str> = [
        ("root", included.root.is_some()),
        ("params", !included.params.is_empty()),
        (MONITORS.field, !included.monitors.is_empty()),
        (SENSORS.field, !included.sensors.is_empty()),
    ]
    .iter()
    .filter(|(_, present)| *present)
    .map(|(name, _)| *name)
    .collect();
    if !extra.is_empty() {
        diags.error_help(
            from.parent,
            from.span,
            format!(
                "`{}` has {}, but an included file provides subtrees only",
                from.name,
                extra.join(", ")
            ),
            Some("move them into a subtree of it, or into this tree".into()),
        );
    }
}
