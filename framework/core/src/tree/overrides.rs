//! The tree's own parameters: their defaults, in order, with the command line's overrides applied.

use super::format::TreeFile;
use super::load::{LoadOptions, MAX_PARAMS};
use super::params::{Scope, coerce, is_finite, literal_of, resolve};
use crate::diag::{Diagnostics, did_you_mean};
use crate::ron_ast;
use sous_api::{Literal, ParamType};
use std::path::Path;
use std::sync::Arc;

/// The tree's parameters, in order. A default may refer to earlier parameters (`"foods/$food.ron"`),
/// so it follows their overrides; an override replaces a default and keeps its type.
pub(super) fn tree_params(
    file: &Arc<Path>,
    main: &TreeFile,
    options: &LoadOptions,
    diags: &mut Diagnostics,
) -> Vec<(String, Literal)> {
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
    // One scope for every default, so that a default sees the parameters before it.
    let mut scope = Scope::root(Vec::new());
    if let Some((name, _)) = main.params.get(MAX_PARAMS) {
        diags.error(
            file,
            name.span,
            format!(
                "the tree has {} parameters; at most {MAX_PARAMS}",
                main.params.len()
            ),
        );
        return Vec::new();
    }
    for (name, value) in &main.params {
        if !is_param_name(&name.text) {
            diags.error(
                file,
                name.span,
                format!(
                    "`{}` is not a valid parameter name (letters, digits, _)",
                    name.text
                ),
            );
            continue;
        }
        let Some(default) = resolve(file, value, &scope, diags) else {
            continue;
        };
        if !is_finite(&default) {
            diags.error(
                file,
                value.span,
                format!(
                    "parameter `{}` must be a finite number, found {}",
                    name.text,
                    default.to_ron()
                ),
            );
            continue;
        }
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
        scope.push_outermost(name.text.clone(), value);
    }
    scope.into_outermost()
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
