//! Decoding the fields of `Tree(…)`: the whole file, or only its header (`requires`, `include`);
//! its parameters, monitors and sensors, and subtrees; and the decoder's shared pieces (strings,
//! named values, binding arguments to names). The nodes themselves are decoded in `decode_node.rs`.

use super::format::{
    AttachedDef, AttachedList, MONITORS, SENSORS, SubtreeDef, TreeFile, TreeHeader,
};
use super::nodes::Arg;
use crate::diag::{Diagnostics, did_you_mean};
use crate::ron_ast::{Field, Name, Node, Ron, Span};
use std::path::Path;
use std::sync::Arc;

const TREE_FIELDS: &[&str] = &[
    "doc",
    "requires",
    "params",
    "include",
    MONITORS.field,
    SENSORS.field,
    "subtrees",
    "root",
];

/// The arguments of `Monitor(…)` and `Sensor(…)`.
const ATTACHED_ARGS: &[Arg] = &[
    Arg {
        name: "kind",
        required: true,
    },
    Arg {
        name: "params",
        required: false,
    },
];

/// The arguments of `Subtree(…)`.
const SUBTREE_ARGS: &[Arg] = &[
    Arg {
        name: "params",
        required: false,
    },
    Arg {
        name: "root",
        required: true,
    },
];

/// Decodes a parsed tree file, collecting every problem into `diags`.
pub fn decode_tree_file(file: &Arc<Path>, node: &Node, diags: &mut Diagnostics) -> TreeFile {
    let mut out = TreeFile::default();
    let Some(fields) = tree_fields(file, node, diags) else {
        return out;
    };
    let mut d = Decoder {
        file,
        diags,
        nodes: 0,
    };
    let mut seen: Vec<&str> = Vec::new();
    for field in fields {
        let Field::Named(name, value) = field else {
            let Field::Positional(v) = field else {
                continue;
            };
            d.diags.error(
                file,
                v.span,
                "the fields of `Tree(…)` are named: write `root: …`",
            );
            continue;
        };
        if seen.contains(&name.text.as_str()) {
            d.diags.error(
                file,
                name.span,
                format!("field `{}` is given twice", name.text),
            );
            continue;
        }
        seen.push(&name.text);
        match name.text.as_str() {
            "doc" => out.doc = d.string(value).map(|(s, _)| s),
            "requires" => out.requires = d.string_list(value),
            "include" => out.include = d.string_list(value),
            "params" => out.params = d.named_values(value, "tree parameters"),
            f if f == MONITORS.field => out.monitors = d.attached(value, &MONITORS),
            f if f == SENSORS.field => out.sensors = d.attached(value, &SENSORS),
            "subtrees" => out.subtrees = d.subtrees(value),
            "root" => out.root = d.node(value),
            other => d.diags.error_help(
                file,
                name.span,
                format!("unknown field `{other}` in `Tree(…)`"),
                did_you_mean(other, TREE_FIELDS.iter().copied())
                    .or_else(|| Some(format!("the fields are: {}", TREE_FIELDS.join(", ")))),
            ),
        }
    }
    out
}

/// Decodes only `requires` and `include` of a parsed tree file: the other fields are not looked at
/// (their problems are [`decode_tree_file`]'s to report). A field given twice counts once, the
/// first time, as in [`decode_tree_file`].
pub(super) fn decode_tree_header(
    file: &Arc<Path>,
    node: &Node,
    diags: &mut Diagnostics,
) -> TreeHeader {
    let mut out = TreeHeader::default();
    let Some(fields) = tree_fields(file, node, diags) else {
        return out;
    };
    let mut d = Decoder {
        file,
        diags,
        nodes: 0,
    };
    let (mut requires, mut include) = (false, false);
    for field in fields {
        let Field::Named(name, value) = field else {
            continue;
        };
        match name.text.as_str() {
            "requires" if !requires => {
                requires = true;
                out.requires = d.string_list(value);
            }
            "include" if !include => {
                include = true;
                out.include = d.string_list(value);
            }
            _ => {}
        }
    }
    out
}

/// The fields of `Tree(…)` (or of an unnamed tuple); an error when the file holds anything else.
fn tree_fields<'n>(
    file: &Arc<Path>,
    node: &'n Node,
    diags: &mut Diagnostics,
) -> Option<&'n [Field]> {
    match &node.value {
        Ron::Tuple {
            name: Some(n),
            fields,
        } if n.text == "Tree" => Some(fields),
        Ron::Tuple { name: None, fields } => Some(fields),
        other => {
            diags.error_help(
                file,
                node.span,
                format!("a tree file holds `Tree(…)`, found {}", other.describe()),
                Some("start the file with `Tree(root: …)`".into()),
            );
            None
        }
    }
}

/// Decodes the values of one file, reporting each problem at its place in the file.
pub(super) struct Decoder<'a> {
    pub(super) file: &'a Arc<Path>,
    pub(super) diags: &'a mut Diagnostics,
    /// Tree nodes decoded so far in this file (at most [`MAX_NODES`](super::load::MAX_NODES)).
    pub(super) nodes: usize,
}

impl Decoder<'_> {
    pub(super) fn string(&mut self, node: &Node) -> Option<(String, Span)> {
        match &node.value {
            Ron::Str(s) => Some((s.clone(), node.span)),
            other => {
                self.diags.error(
                    self.file,
                    node.span,
                    format!("expected a string, found {}", other.describe()),
                );
                None
            }
        }
    }

    fn string_list(&mut self, node: &Node) -> Vec<(String, Span)> {
        match &node.value {
            Ron::List(items) => items.iter().filter_map(|i| self.string(i)).collect(),
            other => {
                self.diags.error(
                    self.file,
                    node.span,
                    format!(
                        "expected a list of strings `[\"…\"]`, found {}",
                        other.describe()
                    ),
                );
                Vec::new()
            }
        }
    }

    /// `{ "name": value }` or `(name: value)`: parameter definitions and remaps.
    pub(super) fn named_values(&mut self, node: &Node, what: &str) -> Vec<(Name, Node)> {
        let mut out: Vec<(Name, Node)> = Vec::new();
        let mut add = |name: Name, value: Node, diags: &mut Diagnostics| {
            if out.iter().any(|(n, _)| n.text == name.text) {
                diags.error(
                    self.file,
                    name.span,
                    format!("`{}` is given twice", name.text),
                );
            } else {
                out.push((name, value));
            }
        };
        match &node.value {
            Ron::Map(entries) => {
                for (k, v) in entries {
                    match &k.value {
                        Ron::Str(s) | Ron::Ident(s) => add(
                            Name {
                                text: s.clone(),
                                span: k.span,
                            },
                            v.clone(),
                            self.diags,
                        ),
                        other => self.diags.error(
                            self.file,
                            k.span,
                            format!(
                                "the names of {what} are strings, found {}",
                                other.describe()
                            ),
                        ),
                    }
                }
            }
            Ron::Tuple { name: None, fields } => {
                for f in fields {
                    match f {
                        Field::Named(n, v) => add(n.clone(), v.clone(), self.diags),
                        Field::Positional(v) => self.diags.error(
                            self.file,
                            v.span,
                            format!("{what} are named: write `name: value`"),
                        ),
                    }
                }
            }
            other => self.diags.error(
                self.file,
                node.span,
                format!(
                    "expected {what} as `{{\"name\": value}}` or `(name: value)`, found {}",
                    other.describe()
                ),
            ),
        }
        out
    }

    /// Node parameters: `(name: value, …)`; `()` or absent for none.
    pub(super) fn params(&mut self, node: &Node) -> Vec<(Name, Node)> {
        self.named_values(node, "node parameters")
    }

    /// `[Monitor("kind", (params…)), …]`, or the same with the wrapper of another attached list.
    fn attached(&mut self, node: &Node, list: &AttachedList) -> Vec<AttachedDef> {
        let wrapper = list.wrapper;
        let Ron::List(items) = &node.value else {
            self.diags.error(
                self.file,
                node.span,
                format!("expected a list of `{wrapper}(kind, params)`"),
            );
            return Vec::new();
        };
        let mut out = Vec::new();
        for item in items {
            match &item.value {
                Ron::Tuple {
                    name: Some(n),
                    fields,
                } if n.text == wrapper => {
                    let args = self.bind(item.span, wrapper, fields, ATTACHED_ARGS);
                    let Some(kind) = args[0].as_ref().and_then(|k| self.string(k)) else {
                        continue;
                    };
                    let params = args[1].as_ref().map(|p| self.params(p)).unwrap_or_default();
                    out.push(AttachedDef {
                        kind: Name {
                            text: kind.0,
                            span: kind.1,
                        },
                        params,
                        span: item.span,
                    });
                }
                other => self.diags.error_help(
                    self.file,
                    item.span,
                    format!(
                        "expected `{wrapper}(kind, params)`, found {}",
                        other.describe()
                    ),
                    None,
                ),
            }
        }
        out
    }

    fn subtrees(&mut self, node: &Node) -> Vec<SubtreeDef> {
        let Ron::Map(entries) = &node.value else {
            self.diags.error(
                self.file,
                node.span,
                "expected subtrees as `{\"name\": node}`",
            );
            return Vec::new();
        };
        let mut out: Vec<SubtreeDef> = Vec::new();
        for (k, v) in entries {
            let Ron::Str(name) = &k.value else {
                self.diags
                    .error(self.file, k.span, "a subtree's name is a string");
                continue;
            };
            if out.iter().any(|s| &s.name.text == name) {
                self.diags.error(
                    self.file,
                    k.span,
                    format!("subtree `{name}` is defined twice"),
                );
                continue;
            }
            let name = Name {
                text: name.clone(),
                span: k.span,
            };
            let (params, root) = match &v.value {
                Ron::Tuple {
                    name: Some(n),
                    fields,
                } if n.text == "Subtree" => {
                    let args = self.bind(v.span, "Subtree", fields, SUBTREE_ARGS);
                    let params = args[0]
                        .as_ref()
                        .map(|p| self.named_values(p, "subtree parameters"));
                    (
                        params.unwrap_or_default(),
                        args[1].as_ref().and_then(|r| self.node(r)),
                    )
                }
                _ => (Vec::new(), self.node(v)),
            };
            if let Some(root) = root {
                out.push(SubtreeDef { name, params, root });
            }
        }
        out
    }

    /// Matches the fields of `Name(…)` to the node's argument names, positional or named.
    pub(super) fn bind(
        &mut self,
        span: Span,
        node: &str,
        fields: &[Field],
        spec: &[Arg],
    ) -> Vec<Option<Node>> {
        let mut out: Vec<Option<Node>> = vec![None; spec.len()];
        let mut next_positional = 0;
        for f in fields {
            match f {
                Field::Positional(v) => {
                    if next_positional >= spec.len() {
                        self.diags.error(
                            self.file,
                            v.span,
                            format!(
                                "`{node}` takes {} argument(s): {}",
                                spec.len(),
                                arg_list(spec)
                            ),
                        );
                        continue;
                    }
                    out[next_positional] = Some(v.clone());
                    next_positional += 1;
                }
                Field::Named(n, v) => match spec.iter().position(|a| a.name == n.text) {
                    Some(i) if out[i].is_some() => {
                        self.diags
                            .error(self.file, n.span, format!("`{}` is given twice", n.text));
                    }
                    Some(i) => out[i] = Some(v.clone()),
                    None => self.diags.error_help(
                        self.file,
                        n.span,
                        format!("`{node}` has no argument `{}`", n.text),
                        did_you_mean(&n.text, spec.iter().map(|a| a.name))
                            .or_else(|| Some(format!("its arguments are: {}", arg_list(spec)))),
                    ),
                },
            }
        }
        for (i, arg) in spec.iter().enumerate() {
            if arg.required && out[i].is_none() {
                self.diags.error(
                    self.file,
                    span,
                    format!("`{node}` needs its argument `{}`", arg.name),
                );
            }
        }
        out
    }
}

fn arg_list(spec: &[Arg]) -> String {
    spec.iter()
        .map(|a| {
            if a.required {
                a.name.to_string()
            } else {
                format!("{} (optional)", a.name)
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}
