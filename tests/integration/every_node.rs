//! Every node kind built into `sous` builds from its schema alone: each parameter takes its default,
//! else its example, else a value of its type; the framework's parameter check accepts the values;
//! and the factory builds the node on the scripted backend, with the repository root as the project
//! folder. A schema whose defaults or examples do not build (a default out of its own range, a
//! required parameter without an example, a default file that is not there) fails here, listing every
//! node kind that did not build and why.

use crate::support::builtin_registry;
use sous_api::{
    Backend, BackendInfo, Blackboard, BuildContext, Factory, Literal, ParamSpec, ParamType,
};
use sous_framework::registry::Entry;
use sous_framework::scripted::ScriptedBackend;
use sous_framework::tree::params::{coerce, config_ron};
use std::path::{Path, PathBuf};

fn repository_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A value of a parameter's type, for a required parameter with neither default nor example.
fn value_of_type(ty: &ParamType, backend: &BackendInfo) -> Literal {
    match ty {
        ParamType::Number { min, max } => Literal::Number(match (min, max) {
            (Some(a), Some(b)) => (a + b) / 2.0,
            (Some(a), None) => a + 1.0,
            (None, Some(b)) => b - 1.0,
            (None, None) => 1.0,
        }),
        ParamType::Integer { min, max } => Literal::Integer(match (min, max) {
            (Some(a), Some(b)) => a + (b - a) / 2,
            (Some(a), None) => a + 1,
            (None, Some(b)) => b - 1,
            (None, None) => 1,
        }),
        ParamType::Bool => Literal::Bool(false),
        ParamType::Text | ParamType::Path => Literal::Text(String::new()),
        ParamType::Choice(choices) => Literal::Text(choices.first().cloned().unwrap_or_default()),
        ParamType::Vector(n) => Literal::Vector(vec![1.0; *n]),
        ParamType::Arm => Literal::Text(
            backend
                .arms
                .first()
                .map(|a| a.name.clone())
                .unwrap_or_default(),
        ),
        ParamType::Key => Literal::Text("every_node_key".into()),
        ParamType::Event => Literal::Text("every_node_event".into()),
    }
}

/// The value the test gives a parameter: its default, else its example, else (when it is required) a
/// value of its type. An omittable parameter without an example is left out.
fn value_for(spec: &ParamSpec, backend: &BackendInfo) -> Option<Literal> {
    spec.default
        .clone()
        .or_else(|| spec.example.clone())
        .or_else(|| (!spec.optional).then(|| value_of_type(&spec.ty, backend)))
}

/// Builds one entry from its schema; `Err` says why it did not build.
fn build_from_schema(entry: &Entry, backend: &BackendInfo, root: &Path) -> Result<(), String> {
    let spec = &entry.spec;
    let mut problems = Vec::new();
    let mut values = Vec::new();
    for p in &spec.params {
        if p.default.is_none() && !p.optional && p.example.is_none() {
            problems.push(format!(
                "required parameter `{}` has no example to build it with",
                p.name
            ));
        }
        let Some(value) = value_for(p, backend) else {
            continue;
        };
        match coerce(value, &p.ty, Some(backend)) {
            Ok(v) => values.push((p.name.clone(), v)),
            Err(e) => problems.push(format!("parameter `{}`: {e}", p.name)),
        }
    }
    if !problems.is_empty() {
        return Err(problems.join("; "));
    }
    let config = config_ron(&values);
    let mut blackboard = Blackboard::new();
    let mut ctx = BuildContext::new(backend, &mut blackboard, root, &[]);
    let built = match &entry.factory {
        Factory::Skill(f) => f(&config, &mut ctx).map(drop),
        Factory::Condition(f) => f(&config, &mut ctx).map(drop),
        Factory::Monitor(f) => f(&config, &mut ctx).map(drop),
        Factory::Sensor(f) => f(&config, &mut ctx).map(drop),
    };
    if let Err(e) = built {
        let at = e.param.map(|p| format!(" (at `{p}`)")).unwrap_or_default();
        return Err(format!("{}{at}, from {config:?}", e.message));
    }
    for key in ctx.key_uses() {
        if let Some(param) = &key.param
            && !spec.params.iter().any(|p| &p.name == param)
        {
            return Err(format!(
                "key `{}` is declared as named by parameter `{param}`, which the node does not have",
                key.name
            ));
        }
    }
    Ok(())
}

#[test]
fn every_registered_node_kind_builds_from_its_schema_alone() {
    let registry = builtin_registry();
    let backend = ScriptedBackend::bimanual().info().clone();
    let root = repository_root();
    let entries = registry.entries();
    assert!(
        entries.len() >= 13,
        "only {} node kinds registered",
        entries.len()
    );
    let problems: Vec<String> = entries
        .iter()
        .filter_map(|e| {
            build_from_schema(e, &backend, &root)
                .err()
                .map(|why| format!("`{}` ({}): {why}", e.spec.name, e.origin))
        })
        .collect();
    assert!(
        problems.is_empty(),
        "{} of {} node kinds do not build from their schema:\n{}",
        problems.len(),
        entries.len(),
        problems.join("\n")
    );
}
