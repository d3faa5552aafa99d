//! The packages a tree requires: read from the tree file and its includes before the registry is
//! complete (some are plugin libraries the CLI must find and load first), and checked against the
//! registry when the tree is loaded.

use super::format::TreeHeader;
use super::includes::Files;
use super::load::MAX_REQUIRES;
use crate::diag::{Diagnostics, did_you_mean};
use crate::registry::Registry;
use crate::ron_ast::Span;
use std::path::Path;
use std::sync::Arc;

/// A package named in a tree's `requires`, and where.
#[derive(Debug, Clone, PartialEq)]
pub struct Required {
    /// The package id (`acme.peeler`).
    pub id: String,
    /// The file that names it.
    pub file: Arc<Path>,
    /// Where in that file.
    pub span: Span,
}

/// Every package required by the tree file at `path` and by the files it includes (transitively),
/// each once, where it is first named (the tree's own `requires` first, then each include's, depth
/// first). Only `requires` and `include` are decoded, so a tree can be read before the nodes it uses
/// are registered; a file that cannot be read or parsed, an include cycle and a malformed `requires`
/// or `include` are reported as [`load_tree`](super::load::load_tree) reports them.
pub fn read_requires(path: &Path) -> Result<Vec<Required>, Diagnostics> {
    let mut diags = Diagnostics::new();
    let mut files = Files::default();
    let root: Arc<Path> = Arc::from(path);
    let Some(header) = files.read::<TreeHeader>(&root, None, &mut diags) else {
        return Err(diags);
    };
    let mut out: Vec<Required> = Vec::new();
    let mut named = 0usize;
    files.walk(&root, &header, &mut diags, &mut |file, header, _, diags| {
        for (id, span) in &header.requires {
            named += 1;
            if named > MAX_REQUIRES {
                if named == MAX_REQUIRES + 1 {
                    diags.error(
                        file,
                        *span,
                        format!("a tree and its includes may name at most {MAX_REQUIRES} required packages"),
                    );
                }
                return;
            }
            if !out.iter().any(|r| &r.id == id) {
                out.push(Required {
                    id: id.clone(),
                    file: file.clone(),
                    span: *span,
                });
            }
        }
    });
    if diags.is_empty() {
        Ok(out)
    } else {
        Err(diags)
    }
}

/// Checks that every required package is registered (an error at each place an unknown one is
/// named), and returns the package ids, each once, in the order first named, then `sous.core`.
pub(super) fn check_requires(
    required: &[Required],
    registry: &Registry,
    diags: &mut Diagnostics,
) -> Vec<String> {
    let mut requires: Vec<String> = Vec::new();
    for Required { id, file, span } in required {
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
    requires
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("sous-requires-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("scratch folder");
        dir
    }

    fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).expect("write");
        p
    }

    #[test]
    fn requires_of_the_tree_and_its_includes_are_read_each_once() {
        let dir = scratch("includes");
        let tree = write(
            &dir,
            "tree.ron",
            "Tree(\n  requires: [\"acme.peeler\", \"sous.motion\"],\n  include: [\"lib/common.ron\"],\n  root: Skill(\"not_registered_yet\", ()),\n)",
        );
        std::fs::create_dir_all(dir.join("lib")).expect("lib folder");
        // An include that leads back to the tree is refused, as `load_tree` refuses it.
        let common = write(
            &dir,
            "lib/common.ron",
            "Tree(requires: [\"acme.knives\"], include: [\"../tree.ron\"], subtrees: {})",
        );
        let err = read_requires(&tree).expect_err("the include cycle");
        let msg = err.iter().next().map(|d| d.to_string()).unwrap_or_default();
        assert!(msg.contains("`../tree.ron` includes itself"), "{msg}");

        let common_text =
            "Tree(requires: [\"acme.knives\", \"acme.peeler\"], subtrees: { \"s\": Fail })";
        std::fs::write(&common, common_text).expect("write");
        let req = read_requires(&tree).expect("requires");
        let ids: Vec<&str> = req.iter().map(|r| r.id.as_str()).collect();
        assert_eq!(ids, ["acme.peeler", "sous.motion", "acme.knives"]);
        assert_eq!(&*req[0].file, tree.as_path());
        assert_eq!((req[0].span.start.line, req[0].span.start.col), (2, 14));
        assert_eq!(&*req[2].file, common.as_path());
        assert_eq!((req[2].span.start.line, req[2].span.start.col), (1, 17));
    }

    #[test]
    fn a_syntax_error_is_located_as_load_tree_locates_it() {
        let dir = scratch("syntax");
        let tree = write(
            &dir,
            "tree.ron",
            "Tree(requires: [\"acme.peeler\"], include: [\"bad.ron\"], root: Wait(1.0))",
        );
        write(
            &dir,
            "bad.ron",
            "Tree(\n  requires: [\"acme.knives\" \"x\"])",
        );
        let err = read_requires(&tree).expect_err("syntax error");
        let d = err.iter().next().expect("one diagnostic");
        assert_eq!(d.file.as_deref(), Some(dir.join("bad.ron").as_path()));
        assert_eq!(d.pos.line, 2);
        let registry = Registry::new();
        let loaded = crate::tree::load::load_tree(&tree, &registry, &Default::default())
            .expect_err("syntax error");
        assert!(loaded.iter().any(|l| l == d), "{loaded}");

        let missing = read_requires(&dir.join("nowhere.ron")).expect_err("no file");
        let msg = missing
            .iter()
            .next()
            .map(|d| d.to_string())
            .unwrap_or_default();
        assert!(msg.contains("cannot read the tree file"), "{msg}");
    }
}
