//! The node registry: one table for built-in and dynamically loaded node kinds.
//!
//! Every entry has a namespaced name (`motion.move_until_contact`), a kind, a documented parameter
//! schema and its origin. Built-in packages and plugins register through the same [`Registrar`]
//! trait and the same [`Registry::add_package`]; a second registration of a name is an error naming
//! both origins, never a silent override, and a package registers all of its entries or none.
//!
//! Backends register the same way: a package names the setup-file kind it opens (`SimSetup`), and
//! [`Registry::backend_for`] finds the backend of a setup file by the name of its top-level struct.

use crate::diag::did_you_mean;
use sous_api::{BackendKind, Factory, NodeKind, NodeSpec, Package, RegisterError, Registrar};
use std::collections::HashMap;
use std::fmt;
use std::path::PathBuf;

/// Where a node kind comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Origin {
    /// Compiled into the `sous` binary, as part of a package.
    Builtin {
        /// The package id.
        package: String,
    },
    /// Loaded from a plugin library.
    Plugin {
        /// The package id the plugin declares.
        package: String,
        /// The library file.
        path: PathBuf,
    },
}

impl Origin {
    /// The package id.
    pub fn package(&self) -> &str {
        match self {
            Origin::Builtin { package } | Origin::Plugin { package, .. } => package,
        }
    }
}

impl fmt::Display for Origin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Origin::Builtin { package } => write!(f, "built-in package `{package}`"),
            Origin::Plugin { package, path } => {
                write!(f, "plugin `{package}` ({})", path.display())
            }
        }
    }
}

/// One registered node kind.
#[derive(Debug)]
pub struct Entry {
    /// Its description and parameter schema.
    pub spec: NodeSpec,
    /// How to build it.
    pub factory: Factory,
    /// Where it comes from.
    pub origin: Origin,
}

/// A package known to the registry.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PackageInfo {
    /// Its id (`sous.motion`).
    pub id: String,
    /// Its version.
    pub version: String,
    /// Where it comes from.
    pub origin: Origin,
}

/// Why a name did not resolve to one entry.
#[derive(Debug, Clone, PartialEq)]
pub enum LookupError {
    /// No entry has this name.
    NotFound {
        /// A suggestion, when a name is close.
        hint: Option<String>,
    },
    /// The short name matches several entries.
    Ambiguous(Vec<String>),
}

/// A registered backend: the setup-file kind it opens.
pub struct BackendEntry {
    /// The top-level struct name of its setup files (`SimSetup`).
    pub setup_kind: String,
    /// The backend.
    pub backend: Box<dyn BackendKind>,
    /// Where it comes from.
    pub origin: Origin,
}

impl fmt::Debug for BackendEntry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("BackendEntry")
            .field("setup_kind", &self.setup_kind)
            .field("origin", &self.origin)
            .finish()
    }
}

/// The registry of node kinds and backends.
#[derive(Debug, Default)]
pub struct Registry {
    entries: Vec<Entry>,
    by_name: HashMap<String, usize>,
    packages: Vec<PackageInfo>,
    backends: Vec<BackendEntry>,
}

/// What a package registers, held back until all of it is known to be acceptable.
#[derive(Default)]
struct Staging {
    entries: Vec<(NodeSpec, Factory)>,
    backends: Vec<(String, Box<dyn BackendKind>)>,
}

impl Registrar for Staging {
    fn register(&mut self, spec: NodeSpec, factory: Factory) -> Result<(), RegisterError> {
        validate_name(&spec.name)?;
        if factory.kind() != spec.kind {
            return Err(RegisterError::KindMismatch {
                name: spec.name,
                declared: spec.kind.name(),
                built: factory.kind().name(),
            });
        }
        self.entries.push((spec, factory));
        Ok(())
    }

    fn register_backend(
        &mut self,
        setup_kind: &str,
        backend: Box<dyn BackendKind>,
    ) -> Result<(), RegisterError> {
        self.backends.push((setup_kind.to_string(), backend));
        Ok(())
    }
}

impl Registry {
    /// An empty registry.
    pub fn new() -> Self {
        Self::default()
    }

    /// A registry holding the framework's own package (`sous.core`).
    pub fn with_core() -> Self {
        let mut r = Self::new();
        // The core package's names are fixed literals, checked by the registry invariant test.
        if let Err(err) = r.add_package(
            &crate::builtin::CorePackage,
            Origin::Builtin {
                package: "sous.core".into(),
            },
        ) {
            tracing::error!("core package failed to register: {err}");
        }
        r
    }

    /// Registers every node kind and backend of a package, recording `origin` for each: all of them,
    /// or, when one is refused (a bad name, a duplicate of an existing one), none.
    pub fn add_package(
        &mut self,
        package: &dyn Package,
        origin: Origin,
    ) -> Result<(), RegisterError> {
        if let Some(existing) = self.packages.iter().find(|p| p.id == package.id()) {
            return Err(RegisterError::Duplicate {
                name: package.id().to_string(),
                first: existing.origin.to_string(),
                second: origin.to_string(),
            });
        }
        let mut staged = Staging::default();
        package.register(&mut staged)?;
        for (i, (spec, _)) in staged.entries.iter().enumerate() {
            let first = match self.by_name.get(&spec.name) {
                Some(&k) => Some(self.entries[k].origin.to_string()),
                None if staged.entries[..i].iter().any(|(s, _)| s.name == spec.name) => {
                    Some(origin.to_string())
                }
                None => None,
            };
            if let Some(first) = first {
                return Err(RegisterError::Duplicate {
                    name: spec.name.clone(),
                    first,
                    second: origin.to_string(),
                });
            }
        }
        for (i, (kind, _)) in staged.backends.iter().enumerate() {
            let first = match self.backends.iter().find(|b| &b.setup_kind == kind) {
                Some(b) => Some(b.origin.to_string()),
                None if staged.backends[..i].iter().any(|(k, _)| k == kind) => {
                    Some(origin.to_string())
                }
                None => None,
            };
            if let Some(first) = first {
                return Err(RegisterError::Duplicate {
                    name: format!("backend {kind}"),
                    first,
                    second: origin.to_string(),
                });
            }
        }
        for (spec, factory) in staged.entries {
            self.by_name.insert(spec.name.clone(), self.entries.len());
            self.entries.push(Entry {
                spec,
                factory,
                origin: origin.clone(),
            });
        }
        for (setup_kind, backend) in staged.backends {
            self.backends.push(BackendEntry {
                setup_kind,
                backend,
                origin: origin.clone(),
            });
        }
        self.packages.push(PackageInfo {
            id: package.id().into(),
            version: package.version().into(),
            origin,
        });
        Ok(())
    }

    /// Registers one entry with an explicit origin, outside any package (tests use this).
    pub fn insert(
        &mut self,
        spec: NodeSpec,
        factory: Factory,
        origin: Origin,
    ) -> Result<(), RegisterError> {
        validate_name(&spec.name)?;
        if factory.kind() != spec.kind {
            return Err(RegisterError::KindMismatch {
                name: spec.name,
                declared: spec.kind.name(),
                built: factory.kind().name(),
            });
        }
        if let Some(&i) = self.by_name.get(&spec.name) {
            return Err(RegisterError::Duplicate {
                name: spec.name,
                first: self.entries[i].origin.to_string(),
                second: origin.to_string(),
            });
        }
        self.by_name.insert(spec.name.clone(), self.entries.len());
        self.entries.push(Entry {
            spec,
            factory,
            origin,
        });
        Ok(())
    }

    /// Every registered backend.
    pub fn backends(&self) -> &[BackendEntry] {
        &self.backends
    }

    /// The backend that opens setup files of kind `setup_kind`.
    pub fn backend(&self, setup_kind: &str) -> Option<&BackendEntry> {
        self.backends.iter().find(|b| b.setup_kind == setup_kind)
    }

    /// Every entry, in registration order.
    pub fn entries(&self) -> &[Entry] {
        &self.entries
    }

    /// Every package.
    pub fn packages(&self) -> &[PackageInfo] {
        &self.packages
    }

    /// The package with this id.
    pub fn package(&self, id: &str) -> Option<&PackageInfo> {
        self.packages.iter().find(|p| p.id == id)
    }

    /// Finds an entry by its full name, or by the part after its last dot when only one entry has it.
    pub fn lookup(&self, name: &str) -> Result<&Entry, LookupError> {
        if let Some(&i) = self.by_name.get(name) {
            return Ok(&self.entries[i]);
        }
        let matches: Vec<&Entry> = self
            .entries
            .iter()
            .filter(|e| short_name(&e.spec.name) == name)
            .collect();
        match matches.as_slice() {
            [one] => Ok(one),
            [] => {
                let candidates = self
                    .entries
                    .iter()
                    .flat_map(|e| [e.spec.name.as_str(), short_name(&e.spec.name)]);
                Err(LookupError::NotFound {
                    hint: did_you_mean(name, candidates),
                })
            }
            many => Err(LookupError::Ambiguous(
                many.iter().map(|e| e.spec.name.clone()).collect(),
            )),
        }
    }

    /// Names of `kind` close to `name`, full or short, as a hint.
    pub fn suggest(&self, name: &str, kind: NodeKind) -> Option<String> {
        let candidates = self
            .entries
            .iter()
            .filter(|e| e.spec.kind == kind)
            .flat_map(|e| [e.spec.name.as_str(), short_name(&e.spec.name)]);
        did_you_mean(name, candidates)
    }

    /// The names of every entry of `kind`.
    pub fn names_of(&self, kind: NodeKind) -> Vec<&str> {
        self.entries
            .iter()
            .filter(|e| e.spec.kind == kind)
            .map(|e| e.spec.name.as_str())
            .collect()
    }

    /// Problems with the entries themselves: an empty summary or parameter doc, a default that does not
    /// satisfy its own parameter type, two parameters with one name. Plugin authors run this through
    /// `sous nodes --check`.
    pub fn check_entries(&self) -> Vec<String> {
        let mut problems = Vec::new();
        for e in &self.entries {
            let name = &e.spec.name;
            if e.spec.summary.trim().is_empty() {
                problems.push(format!("`{name}` has no summary"));
            }
            for (i, p) in e.spec.params.iter().enumerate() {
                if p.doc.trim().is_empty() {
                    problems.push(format!(
                        "parameter `{}` of `{name}` has no documentation",
                        p.name
                    ));
                }
                if e.spec.params[..i].iter().any(|q| q.name == p.name) {
                    problems.push(format!(
                        "parameter `{}` of `{name}` is declared twice",
                        p.name
                    ));
                }
                if let Some(d) = &p.default {
                    let ok = match p.ty {
                        // An arm default names an arm of some robot; only its form can be checked.
                        sous_api::ParamType::Arm => matches!(d, sous_api::Literal::Text(_)),
                        _ => crate::tree::params::coerce(d.clone(), &p.ty, None).is_ok(),
                    };
                    if !ok {
                        problems.push(format!(
                            "the default {} of parameter `{}` of `{name}` is not {}",
                            d.to_ron(),
                            p.name,
                            p.ty.describe()
                        ));
                    }
                }
            }
        }
        problems
    }

    /// Markdown documentation of every entry, generated from the schemas.
    pub fn markdown(&self) -> String {
        let mut out = String::from(
            "# sous node kinds\n\nGenerated by `sous nodes --markdown` from the registry.\n",
        );
        for e in &self.entries {
            out.push_str(&format!(
                "\n## `{}` ({})\n\n{}\n\nFrom {}.\n",
                e.spec.name,
                e.spec.kind.name(),
                e.spec.summary,
                e.origin
            ));
            if e.spec.params.is_empty() {
                out.push_str("\nNo parameters.\n");
                continue;
            }
            out.push_str("\n| parameter | type | default | meaning |\n|---|---|---|---|\n");
            for p in &e.spec.params {
                let default = match (&p.default, p.optional) {
                    (Some(d), _) => format!("`{}`", d.to_ron()),
                    (None, true) => "optional".into(),
                    (None, false) => "required".into(),
                };
                out.push_str(&format!(
                    "| `{}` | {} | {} | {} |\n",
                    p.name,
                    p.ty.describe(),
                    default,
                    p.doc
                ));
            }
        }
        out
    }
}

/// The part of a namespaced name after its last dot.
pub fn short_name(name: &str) -> &str {
    name.rsplit('.').next().unwrap_or(name)
}

/// Checks that a name looks like `family.node`: lower-case letters, then dot-separated words of
/// lower-case letters, digits and underscores.
pub fn validate_name(name: &str) -> Result<(), RegisterError> {
    let mut parts = name.split('.');
    let first_ok = parts
        .next()
        .is_some_and(|p| !p.is_empty() && p.chars().all(|c| c.is_ascii_lowercase()));
    let rest: Vec<&str> = parts.collect();
    let rest_ok = !rest.is_empty()
        && rest.iter().all(|p| {
            !p.is_empty()
                && p.chars()
                    .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
        });
    if first_ok && rest_ok {
        Ok(())
    } else {
        Err(RegisterError::BadName(name.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sous_api::{Condition, NodeError, TickContext};

    struct Never;
    impl Condition for Never {
        fn check(&mut self, _ctx: &mut TickContext<'_>) -> Result<bool, NodeError> {
            Ok(false)
        }
    }

    fn spec(name: &str) -> NodeSpec {
        NodeSpec {
            name: name.into(),
            kind: NodeKind::Condition,
            summary: "never true".into(),
            params: vec![],
        }
    }

    fn factory() -> Factory {
        Factory::Condition(Box::new(|_, _| Ok(Box::new(Never))))
    }

    #[test]
    fn a_duplicate_name_is_refused_naming_both_origins() {
        let mut r = Registry::new();
        let a = Origin::Builtin {
            package: "test.a".into(),
        };
        let b = Origin::Plugin {
            package: "test.b".into(),
            path: "libb.so".into(),
        };
        r.insert(spec("test.never"), factory(), a)
            .expect("first registration");
        let err = r
            .insert(spec("test.never"), factory(), b)
            .expect_err("duplicate");
        let RegisterError::Duplicate { first, second, .. } = &err else {
            panic!("{err:?}")
        };
        assert!(
            first.contains("test.a") && second.contains("libb.so"),
            "{err}"
        );
        assert_eq!(r.entries().len(), 1);
    }

    /// A package of condition entries with the given names.
    struct Names(&'static str, Vec<&'static str>);

    impl Package for Names {
        fn id(&self) -> &str {
            self.0
        }
        fn version(&self) -> &str {
            "0.0.0"
        }
        fn register(&self, r: &mut dyn Registrar) -> Result<(), RegisterError> {
            for n in &self.1 {
                r.register(spec(n), factory())?;
            }
            Ok(())
        }
    }

    fn builtin(id: &str) -> Origin {
        Origin::Builtin { package: id.into() }
    }

    #[test]
    fn a_package_registers_all_of_its_entries_or_none() {
        let mut r = Registry::new();
        let bad_third = Names("test.a", vec!["test.one", "test.two", "Test.Three"]);
        assert!(matches!(
            r.add_package(&bad_third, builtin("test.a")),
            Err(RegisterError::BadName(_))
        ));
        assert!(
            r.entries().is_empty(),
            "nothing of the refused package stays"
        );
        assert!(r.packages().is_empty());

        r.add_package(&Names("test.b", vec!["test.two"]), builtin("test.b"))
            .expect("registers");
        let clash = Names("test.c", vec!["test.one", "test.three", "test.two"]);
        let err = r
            .add_package(
                &clash,
                Origin::Plugin {
                    package: "test.c".into(),
                    path: "libtest_c.so".into(),
                },
            )
            .expect_err("duplicate");
        assert!(
            err.to_string().contains("built-in package `test.b`")
                && err.to_string().contains("libtest_c.so"),
            "names both origins: {err}"
        );
        let names: Vec<&str> = r.entries().iter().map(|e| e.spec.name.as_str()).collect();
        assert_eq!(
            names,
            ["test.two"],
            "the clashing package left nothing behind"
        );
        let twice = Names("test.d", vec!["test.four", "test.four"]);
        assert!(r.add_package(&twice, builtin("test.d")).is_err());
        assert_eq!(r.entries().len(), 1);
    }

    #[test]
    fn names_must_be_namespaced_lower_case() {
        for bad in [
            "never",
            "Test.never",
            "test.",
            "test..x",
            "test.Never",
            ".x",
        ] {
            assert!(validate_name(bad).is_err(), "{bad} accepted");
        }
        for good in ["test.never", "motion.move_until_contact", "a.b.c2"] {
            assert!(validate_name(good).is_ok(), "{good} refused");
        }
    }

    #[test]
    fn short_names_resolve_when_unique_and_suggest_otherwise() {
        let mut r = Registry::new();
        let o = Origin::Builtin {
            package: "test".into(),
        };
        r.insert(spec("test.never"), factory(), o.clone())
            .expect("register");
        r.insert(spec("other.never"), factory(), o.clone())
            .expect("register");
        r.insert(spec("test.contact"), factory(), o)
            .expect("register");
        assert_eq!(
            r.lookup("contact").map(|e| e.spec.name.as_str()),
            Ok("test.contact")
        );
        assert!(matches!(r.lookup("never"), Err(LookupError::Ambiguous(v)) if v.len() == 2));
        let Err(LookupError::NotFound { hint }) = r.lookup("contcat") else {
            panic!("found")
        };
        assert!(hint.is_some_and(|h| h.contains("contact")));
    }
}
