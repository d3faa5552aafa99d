//! The tree as Graphviz DOT (`sous validate --dot`).

use crate::tree::load::{LoadedTree, PlanKind, PlanNode};

/// Writes the inlined tree as a DOT digraph: composites as boxes, leaves as ellipses (skills) or
/// diamonds (checks), subtrees as clusters.
pub fn to_dot(tree: &LoadedTree) -> String {
    let mut out = String::from(
        "digraph tree {\n  rankdir=TB;\n  node [fontname=\"Helvetica\", fontsize=11];\n",
    );
    let mut next = 0usize;
    emit(&tree.root, tree, &mut out, &mut next, None);
    out.push_str("}\n");
    out
}

fn escape(s: &str) -> String {
    s.replace('\\', "\\\\").replace('"', "\\\"")
}

fn emit(
    n: &PlanNode,
    tree: &LoadedTree,
    out: &mut String,
    next: &mut usize,
    parent: Option<usize>,
) -> usize {
    let id = *next;
    *next += 1;
    let (shape, label) = match &n.kind {
        PlanKind::Leaf(i) => {
            let is_skill = matches!(
                tree.leaves.get(*i).map(|l| &l.kind),
                Some(crate::tree::load::LeafPlanKind::Registered {
                    kind: sous_api::NodeKind::Skill,
                    ..
                })
            );
            (
                if is_skill { "ellipse" } else { "diamond" },
                n.label.clone(),
            )
        }
        PlanKind::SubTree(name, _) => ("folder", format!("SubTree {name}")),
        PlanKind::Wait(_) => ("ellipse", n.label.clone()),
        _ => ("box", n.label.clone()),
    };
    out.push_str(&format!(
        "  n{id} [shape={shape}, label=\"{}\", tooltip=\"{}:{}\"];\n",
        escape(&label),
        escape(&n.file.display().to_string()),
        n.span.start
    ));
    if let Some(p) = parent {
        out.push_str(&format!("  n{p} -> n{id};\n"));
    }
    let children: Vec<&PlanNode> = match &n.kind {
        PlanKind::Control(_, cs) => cs.iter().collect(),
        PlanKind::Decorator(_, c)
        | PlanKind::Timeout(_, c)
        | PlanKind::Retry(_, c)
        | PlanKind::Repeat(_, c)
        | PlanKind::SubTree(_, c) => vec![c.as_ref()],
        PlanKind::Until(b, c) => vec![b.as_ref(), c.as_ref()],
        _ => Vec::new(),
    };
    for c in children {
        emit(c, tree, out, next, Some(id));
    }
    id
}
