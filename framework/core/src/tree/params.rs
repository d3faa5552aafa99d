//! Parameter values: `$name` references, literals, and checking them against a node's schema.

use super::load::{MAX_RESOLVED_BYTES, MAX_VALUE_BYTES};
use crate::diag::{Diagnostics, did_you_mean};
use crate::ron_ast::{Node, Ron, Span};
use sous_api::{BackendInfo, Literal, ParamSpec, ParamType, format_float};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The parameters visible where a value is resolved: a subtree's own, then the tree's. Layers are
/// shared, not copied, by the scopes made from one another.
#[derive(Debug, Clone, Default)]
pub struct Scope {
    /// Innermost first: the subtree's parameters, then each enclosing scope's.
    layers: Vec<Arc<Vec<(String, Literal)>>>,
    /// Bytes of values resolved so far, shared by every scope made from this one (see
    /// [`MAX_RESOLVED_BYTES`]).
    resolved: Arc<AtomicUsize>,
}

impl Scope {
    /// A scope of the tree's parameters.
    pub fn root(params: Vec<(String, Literal)>) -> Self {
        Scope {
            layers: vec![Arc::new(params)],
            resolved: Arc::default(),
        }
    }

    /// This scope with an inner layer in front.
    pub fn with_inner(&self, inner: Vec<(String, Literal)>) -> Self {
        let mut layers = vec![Arc::new(inner)];
        layers.extend(self.layers.iter().cloned());
        Scope {
            layers,
            resolved: Arc::clone(&self.resolved),
        }
    }

    /// The outermost layer alone (the tree's own parameters), sharing this scope's budget.
    pub fn outermost(&self) -> Self {
        Scope {
            layers: self.layers.last().cloned().into_iter().collect(),
            resolved: Arc::clone(&self.resolved),
        }
    }

    /// Adds a parameter to the outermost layer.
    pub fn push_outermost(&mut self, name: String, value: Literal) {
        if let Some(layer) = self.layers.last_mut() {
            Arc::make_mut(layer).push((name, value));
        }
    }

    /// The parameters of the outermost layer.
    pub fn into_outermost(mut self) -> Vec<(String, Literal)> {
        self.layers
            .pop()
            .map(Arc::unwrap_or_clone)
            .unwrap_or_default()
    }

    /// Whether the values resolved in this scope and those made from it are still within
    /// [`MAX_RESOLVED_BYTES`].
    fn within_budget(&self) -> bool {
        self.resolved.load(Ordering::Relaxed) <= MAX_RESOLVED_BYTES
    }

    /// Counts `bytes` more resolved.
    fn charge(&self, bytes: usize) {
        self.resolved.fetch_add(bytes, Ordering::Relaxed);
    }

    /// The value of `name`.
    pub fn get(&self, name: &str) -> Option<&Literal> {
        self.layers
            .iter()
            .find_map(|l| l.iter().find(|(n, _)| n == name).map(|(_, v)| v))
    }

    fn names(&self) -> impl Iterator<Item = &str> {
        self.layers
            .iter()
            .flat_map(|l| l.iter())
            .map(|(n, _)| n.as_str())
    }
}

/// Converts a RON value that holds no `$` references to a literal.
pub fn literal_of(node: &Node) -> Result<Literal, String> {
    match &node.value {
        Ron::Int(v) => Ok(Literal::Integer(*v)),
        Ron::Float(v) => Ok(Literal::Number(*v)),
        Ron::Bool(v) => Ok(Literal::Bool(*v)),
        Ron::Str(s) | Ron::Ident(s) => Ok(Literal::Text(s.clone())),
        Ron::Tuple { name: None, fields } => {
            let mut v = Vec::with_capacity(fields.len());
            for f in fields {
                let crate::ron_ast::Field::Positional(n) = f else {
                    return Err("expected a tuple of numbers `(x, y, z)`".into());
                };
                match &n.value {
                    Ron::Int(i) => v.push(*i as f64),
                    Ron::Float(x) => v.push(*x),
                    other => {
                        return Err(format!(
                            "expected numbers in the tuple, found {}",
                            other.describe()
                        ));
                    }
                }
            }
            Ok(Literal::Vector(v))
        }
        Ron::List(items) => {
            let mut v = Vec::with_capacity(items.len());
            for n in items {
                match &n.value {
                    Ron::Int(i) => v.push(*i as f64),
                    Ron::Float(x) => v.push(*x),
                    other => {
                        return Err(format!(
                            "expected numbers in the list, found {}",
                            other.describe()
                        ));
                    }
                }
            }
            Ok(Literal::Vector(v))
        }
        other => Err(format!(
            "expected a number, string, bool or tuple of numbers, found {}",
            other.describe()
        )),
    }
}

/// Whether every number of a value is finite (RON reads `NaN` and `inf` literals).
pub fn is_finite(v: &Literal) -> bool {
    match v {
        Literal::Number(x) => x.is_finite(),
        Literal::Vector(v) => v.iter().all(|x| x.is_finite()),
        _ => true,
    }
}

/// The bytes a value takes: its text, 8 per number of a vector, 8 for a scalar.
fn value_bytes(v: &Literal) -> usize {
    match v {
        Literal::Text(s) => s.len(),
        Literal::Vector(v) => 8 * v.len(),
        _ => 8,
    }
}

/// Resolves a value: `"$name"` is the parameter's value, `"-$name"` its negation, and `$name` inside a
/// longer string is replaced by the parameter's text (`"foods/$food.ron"`); `$$` is a literal `$`.
///
/// A value longer than [`MAX_VALUE_BYTES`], or resolving more than [`MAX_RESOLVED_BYTES`] in one
/// tree, is an error at the value: parameters that refer to others, repeated, cannot blow up.
pub fn resolve(
    file: &Arc<Path>,
    node: &Node,
    scope: &Scope,
    diags: &mut Diagnostics,
) -> Option<Literal> {
    if !scope.within_budget() {
        diags.error(
            file,
            node.span,
            format!(
                "resolving the tree's parameters gives more than {MAX_RESOLVED_BYTES} bytes of values in all; do parameters refer to each other, repeated, or is a large subtree inlined many times?"
            ),
        );
        return None;
    }
    let value = resolve_value(file, node, scope, diags)?;
    let bytes = value_bytes(&value);
    scope.charge(bytes);
    if bytes > MAX_VALUE_BYTES {
        diags.error(
            file,
            node.span,
            format!("this value is {bytes} bytes long; a parameter value may be at most {MAX_VALUE_BYTES}"),
        );
        return None;
    }
    Some(value)
}

fn resolve_value(
    file: &Arc<Path>,
    node: &Node,
    scope: &Scope,
    diags: &mut Diagnostics,
) -> Option<Literal> {
    // A tuple or list of numbers may hold references too: `(0.0, 0.0, "-$depth")`.
    let elements: Option<Vec<&Node>> = match &node.value {
        Ron::Tuple { name: None, fields } => fields
            .iter()
            .map(|f| match f {
                crate::ron_ast::Field::Positional(n) => Some(n),
                crate::ron_ast::Field::Named(..) => None,
            })
            .collect(),
        Ron::List(items) => Some(items.iter().collect()),
        _ => None,
    };
    if let Some(elements) = elements.filter(|e| e.iter().any(|n| matches!(n.value, Ron::Str(_)))) {
        let mut v = Vec::with_capacity(elements.len());
        let mut ok = true;
        for n in elements {
            match resolve(file, n, scope, diags) {
                Some(Literal::Number(x)) => v.push(x),
                Some(Literal::Integer(i)) => v.push(i as f64),
                Some(other) => {
                    diags.error(
                        file,
                        n.span,
                        format!("expected a number in the tuple, found {}", other.to_ron()),
                    );
                    ok = false;
                }
                None => ok = false,
            }
        }
        return ok.then_some(Literal::Vector(v));
    }
    let Ron::Str(s) = &node.value else {
        return match literal_of(node) {
            Ok(l) => Some(l),
            Err(msg) => {
                diags.error(file, node.span, msg);
                None
            }
        };
    };
    if !s.contains('$') {
        return Some(Literal::Text(s.clone()));
    }
    let lookup = |name: &str, diags: &mut Diagnostics| -> Option<Literal> {
        match scope.get(name) {
            Some(v) => Some(v.clone()),
            None if diags.is_full() => {
                diags.error(file, node.span, format!("unknown parameter `${name}`"));
                None
            }
            None => {
                diags.error_help(
                    file,
                    node.span,
                    format!("unknown parameter `${name}`"),
                    did_you_mean(name, scope.names()).or_else(|| {
                        let names: Vec<&str> = scope.names().collect();
                        Some(if names.is_empty() {
                            "this tree declares no parameters: add them to `params`".into()
                        } else {
                            format!("the parameters here are: {}", names.join(", "))
                        })
                    }),
                );
                None
            }
        }
    };
    if let Some(name) = whole_reference(s) {
        return lookup(name, diags);
    }
    if let Some(name) = s.strip_prefix('-').and_then(whole_reference) {
        return match lookup(name, diags)? {
            Literal::Number(v) => Some(Literal::Number(-v)),
            Literal::Integer(v) => v.checked_neg().map(Literal::Integer).or_else(|| {
                diags.error(file, node.span, format!("`-${name}` is out of range"));
                None
            }),
            other => {
                diags.error(
                    file,
                    node.span,
                    format!(
                        "`-${name}` negates a number, but `${name}` is {}",
                        other.to_ron()
                    ),
                );
                None
            }
        };
    }
    // Interpolation inside a longer string.
    let mut out = String::new();
    let mut chars = s.chars().peekable();
    let mut ok = true;
    while let Some(c) = chars.next() {
        if c != '$' {
            out.push(c);
            continue;
        }
        if chars.peek() == Some(&'$') {
            chars.next();
            out.push('$');
            continue;
        }
        let mut name = String::new();
        while let Some(&n) = chars.peek() {
            if n.is_ascii_alphanumeric() || n == '_' {
                name.push(n);
                chars.next();
            } else {
                break;
            }
        }
        if name.is_empty() {
            diags.error(
                file,
                node.span,
                "a `$` must be followed by a parameter name (write `$$` for a dollar sign)",
            );
            ok = false;
            continue;
        }
        let value = lookup(&name, diags);
        if let Some(v) = &value
            && out.len() + value_bytes(v) > MAX_VALUE_BYTES
        {
            diags.error(
                file,
                node.span,
                format!(
                    "putting `${name}` into this string makes it longer than {MAX_VALUE_BYTES} bytes; do parameters refer to each other, repeated?"
                ),
            );
            return None;
        }
        match value {
            Some(Literal::Text(t)) => out.push_str(&t),
            Some(Literal::Number(v)) => out.push_str(&format_float(v)),
            Some(Literal::Integer(v)) => out.push_str(&v.to_string()),
            Some(Literal::Bool(v)) => out.push_str(&v.to_string()),
            Some(Literal::Vector(_)) => {
                diags.error(
                    file,
                    node.span,
                    format!("`${name}` is a vector and cannot be put inside a string"),
                );
                ok = false;
            }
            None => ok = false,
        }
    }
    ok.then_some(Literal::Text(out))
}

fn whole_reference(s: &str) -> Option<&str> {
    let name = s.strip_prefix('$')?;
    (!name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'))
        .then_some(name)
}

/// Checks a literal against a parameter type, converting where the meaning is the same (an integer
/// where a number is expected, a whole number where an integer is).
pub fn coerce(
    value: Literal,
    ty: &ParamType,
    backend: Option<&BackendInfo>,
) -> Result<Literal, String> {
    let shown = value.to_ron();
    let wrong = |what: &str| Err(format!("expected {what}, found {shown}"));
    match ty {
        ParamType::Number { min, max } => {
            let v = match value {
                Literal::Number(v) => v,
                Literal::Integer(v) => v as f64,
                _ => return wrong("a number"),
            };
            if !v.is_finite() {
                return Err(format!("expected a finite number, found {shown}"));
            }
            if min.is_some_and(|m| v < m) || max.is_some_and(|m| v > m) {
                return Err(format!(
                    "{shown} is out of range: expected {}",
                    ty.describe()
                ));
            }
            Ok(Literal::Number(v))
        }
        ParamType::Integer { min, max } => {
            let v = match value {
                Literal::Integer(v) => v,
                Literal::Number(v) if v == v.trunc() && v.abs() < 9e15 => v as i64,
                _ => return wrong("an integer"),
            };
            if min.is_some_and(|m| v < m) || max.is_some_and(|m| v > m) {
                return Err(format!(
                    "{shown} is out of range: expected {}",
                    ty.describe()
                ));
            }
            Ok(Literal::Integer(v))
        }
        ParamType::Bool => match value {
            Literal::Bool(_) => Ok(value),
            _ => wrong("`true` or `false`"),
        },
        ParamType::Text | ParamType::Path | ParamType::Key | ParamType::Event => match value {
            Literal::Text(ref s)
                if matches!(ty, ParamType::Key | ParamType::Event) && s.is_empty() =>
            {
                wrong("a non-empty name")
            }
            Literal::Text(_) => Ok(value),
            _ => wrong("a string"),
        },
        ParamType::Choice(choices) => match value {
            Literal::Text(ref s) if choices.iter().any(|c| c == s) => Ok(value),
            Literal::Text(ref s) => Err(format!(
                "`{s}` is not one of {}{}",
                choices.join(", "),
                did_you_mean(s, choices.iter().map(String::as_str))
                    .map(|h| format!("; {h}"))
                    .unwrap_or_default()
            )),
            _ => wrong(&format!("one of {}", choices.join(", "))),
        },
        ParamType::Vector(n) => match value {
            Literal::Vector(ref v) if v.len() == *n && v.iter().all(|x| x.is_finite()) => Ok(value),
            Literal::Vector(ref v) if v.len() == *n => {
                Err(format!("expected finite numbers, found {shown}"))
            }
            _ => wrong(&format!("a tuple of {n} numbers")),
        },
        ParamType::Arm => match value {
            Literal::Text(ref s) => match backend {
                Some(info) if info.arm_index(s).is_none() => {
                    let names: Vec<&str> = info.arms.iter().map(|a| a.name.as_str()).collect();
                    Err(format!(
                        "no arm named `{s}` on this robot{}",
                        did_you_mean(s, names.iter().copied())
                            .map(|h| format!("; {h}"))
                            .unwrap_or_else(|| format!("; its arms are: {}", names.join(", ")))
                    ))
                }
                _ => Ok(value),
            },
            _ => wrong("an arm name"),
        },
    }
}

/// Checks a node's given parameters against its schema and returns the complete parameters as RON
/// text `(name: value, …)`, defaults included. Every problem goes to `diags`.
#[expect(
    clippy::too_many_arguments,
    reason = "one call site; grouping these would only add a struct"
)]
pub fn check_params(
    file: &Arc<Path>,
    node_span: Span,
    node_name: &str,
    specs: &[ParamSpec],
    given: &[(crate::ron_ast::Name, Node)],
    scope: &Scope,
    backend: Option<&BackendInfo>,
    diags: &mut Diagnostics,
) -> Option<(String, Vec<(String, Literal)>)> {
    let before = diags.len();
    let mut values: Vec<(String, Literal)> = Vec::new();
    for (name, value) in given {
        let Some(spec) = specs.iter().find(|s| s.name == name.text) else {
            if diags.is_full() {
                let message = format!("`{node_name}` has no parameter `{}`", name.text);
                diags.error(file, name.span, message);
                continue;
            }
            let names: Vec<&str> = specs.iter().map(|s| s.name.as_str()).collect();
            diags.error_help(
                file,
                name.span,
                format!("`{node_name}` has no parameter `{}`", name.text),
                did_you_mean(&name.text, names.iter().copied()).or_else(|| {
                    Some(if names.is_empty() {
                        format!("`{node_name}` takes no parameters")
                    } else {
                        format!("its parameters are: {}", names.join(", "))
                    })
                }),
            );
            continue;
        };
        let Some(lit) = resolve(file, value, scope, diags) else {
            continue;
        };
        match coerce(lit, &spec.ty, backend) {
            Ok(v) => values.push((spec.name.clone(), v)),
            Err(msg) => diags.error(
                file,
                value.span,
                format!("parameter `{}` of `{node_name}`: {msg}", spec.name),
            ),
        }
    }
    for spec in specs {
        if given.iter().any(|(n, _)| n.text == spec.name) {
            continue;
        }
        match &spec.default {
            Some(d) => values.push((spec.name.clone(), d.clone())),
            None if spec.optional => {}
            None => diags.error(
                file,
                node_span,
                format!(
                    "`{node_name}` needs parameter `{}` ({}): {}",
                    spec.name,
                    spec.ty.describe(),
                    spec.doc
                ),
            ),
        }
    }
    if diags.len() > before {
        return None;
    }
    // Keep the schema's order so the RON text is stable.
    values.sort_by_key(|(n, _)| specs.iter().position(|s| &s.name == n));
    let text = config_ron(&values);
    Some((text, values))
}

/// The RON text of a node configuration: every name and text value (choices, arms, keys, paths) as a
/// RON string, numbers as numbers, vectors as tuples. It enables RON's `implicit_some`, so that an
/// omittable parameter maps to an `Option` field without `Some(…)` around its value.
pub fn config_ron(values: &[(String, Literal)]) -> String {
    let parts: Vec<String> = values
        .iter()
        .map(|(n, v)| format!("{n}: {}", v.to_ron()))
        .collect();
    format!("#![enable(implicit_some)]\n({})", parts.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ron_ast::parse;

    fn file() -> Arc<Path> {
        Arc::from(Path::new("t.ron"))
    }

    #[test]
    fn references_negations_and_interpolation() {
        let scope = Scope::root(vec![
            ("t".into(), Literal::Number(0.01)),
            ("food".into(), Literal::Text("carrot".into())),
        ]);
        let mut d = Diagnostics::new();
        let get =
            |s: &str, d: &mut Diagnostics| resolve(&file(), &parse(s).expect("ron"), &scope, d);
        assert_eq!(get("\"$t\"", &mut d), Some(Literal::Number(0.01)));
        assert_eq!(get("\"-$t\"", &mut d), Some(Literal::Number(-0.01)));
        assert_eq!(
            get("\"foods/$food.ron\"", &mut d),
            Some(Literal::Text("foods/carrot.ron".into()))
        );
        assert_eq!(get("\"$$5\"", &mut d), Some(Literal::Text("$5".into())));
        assert_eq!(
            get("(1, \"-$t\", 0.5)", &mut d),
            Some(Literal::Vector(vec![1.0, -0.01, 0.5]))
        );
        assert!(d.is_empty());
        assert_eq!(get("\"$fod\"", &mut d), None);
        let msg = d.iter().next().map(|x| x.to_string()).unwrap_or_default();
        assert!(
            msg.contains("unknown parameter `$fod`") && msg.contains("did you mean `food`"),
            "{msg}"
        );
    }

    #[test]
    fn coercion_accepts_same_meaning_and_refuses_the_rest() {
        let num = ParamType::range(0.0, 1.0);
        assert_eq!(
            coerce(Literal::Integer(1), &num, None),
            Ok(Literal::Number(1.0))
        );
        assert!(coerce(Literal::Number(1.5), &num, None).is_err());
        assert!(coerce(Literal::Text("fast".into()), &num, None).is_err());
        let int = ParamType::Integer {
            min: Some(1),
            max: None,
        };
        assert_eq!(
            coerce(Literal::Number(3.0), &int, None),
            Ok(Literal::Integer(3))
        );
        assert!(coerce(Literal::Number(2.5), &int, None).is_err());
        assert!(coerce(Literal::Integer(0), &int, None).is_err());
        assert!(coerce(Literal::Vector(vec![0.0, 1.0]), &ParamType::Vector(3), None).is_err());
    }
}
