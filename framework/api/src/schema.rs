//! Parameter schemas and node descriptions: what the registry knows about each node kind.
//!
//! A node kind declares its parameters (name, type, default, documentation). The framework checks a
//! tree's parameters against the schema before building anything, reporting every problem with its
//! location, then hands the node its complete, validated parameters as RON text, which the node
//! deserializes into its own configuration struct. The same RON text crosses the plugin ABI.

use crate::backend::BackendKind;
use crate::node::{BuildContext, BuildError, Condition, Monitor, Skill};
use crate::sensor::Sensor;
use serde::{Deserialize, Serialize};

/// The type of one parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum ParamType {
    /// A real number, optionally bounded (inclusive).
    Number {
        /// Smallest allowed value.
        min: Option<f64>,
        /// Largest allowed value.
        max: Option<f64>,
    },
    /// A whole number, optionally bounded (inclusive).
    Integer {
        /// Smallest allowed value.
        min: Option<i64>,
        /// Largest allowed value.
        max: Option<i64>,
    },
    /// `true` or `false`.
    Bool,
    /// Any string.
    Text,
    /// One of a fixed set of names.
    Choice(Vec<String>),
    /// A fixed number of numbers, written as a tuple `(x, y, z)`.
    Vector(usize),
    /// The name of an arm of the robot setup.
    Arm,
    /// A path relative to the project root.
    Path,
    /// A blackboard key.
    Key,
    /// An event name.
    Event,
}

impl ParamType {
    /// An unbounded number.
    pub const NUMBER: ParamType = ParamType::Number {
        min: None,
        max: None,
    };

    /// A number that must be positive or zero.
    pub fn non_negative() -> ParamType {
        ParamType::Number {
            min: Some(0.0),
            max: None,
        }
    }

    /// A number within `[min, max]`.
    pub fn range(min: f64, max: f64) -> ParamType {
        ParamType::Number {
            min: Some(min),
            max: Some(max),
        }
    }

    /// How the type reads in messages and docs.
    pub fn describe(&self) -> String {
        fn bound<T: std::fmt::Display>(min: &Option<T>, max: &Option<T>) -> String {
            match (min, max) {
                (Some(a), Some(b)) => format!(" in [{a}, {b}]"),
                (Some(a), None) => format!(" ≥ {a}"),
                (None, Some(b)) => format!(" ≤ {b}"),
                (None, None) => String::new(),
            }
        }
        match self {
            ParamType::Number { min, max } => format!("number{}", bound(min, max)),
            ParamType::Integer { min, max } => format!("integer{}", bound(min, max)),
            ParamType::Bool => "bool".into(),
            ParamType::Text => "text".into(),
            ParamType::Choice(c) => format!("one of {}", c.join(", ")),
            ParamType::Vector(n) => format!("{n} numbers"),
            ParamType::Arm => "arm name".into(),
            ParamType::Path => "path".into(),
            ParamType::Key => "blackboard key".into(),
            ParamType::Event => "event name".into(),
        }
    }
}

/// A literal parameter value (a default, or a validated value).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Literal {
    /// A number.
    Number(f64),
    /// A whole number.
    Integer(i64),
    /// A boolean.
    Bool(bool),
    /// A string (also names: arms, choices, keys, events, paths).
    Text(String),
    /// A tuple of numbers.
    Vector(Vec<f64>),
}

impl Literal {
    /// The literal as RON text.
    pub fn to_ron(&self) -> String {
        match self {
            Literal::Number(v) => format_float(*v),
            Literal::Integer(v) => v.to_string(),
            Literal::Bool(v) => v.to_string(),
            Literal::Text(s) => format!("{s:?}"),
            Literal::Vector(v) => {
                let parts: Vec<String> = v.iter().map(|x| format_float(*x)).collect();
                format!("({})", parts.join(", "))
            }
        }
    }
}

/// A float as RON reads it back as a float (always with a decimal point or exponent).
pub fn format_float(v: f64) -> String {
    if v.is_finite() && v == v.trunc() && v.abs() < 1e15 {
        format!("{v:.1}")
    } else {
        format!("{v:?}")
    }
}

/// One declared parameter of a node kind.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParamSpec {
    /// The parameter's name in the tree file.
    pub name: String,
    /// Its type.
    pub ty: ParamType,
    /// Its default; `None` makes the parameter required unless it is `optional`.
    pub default: Option<Literal>,
    /// Whether the parameter may be left out with no default: the node then receives no value for it
    /// (deserialize it into an `Option` with `#[serde(default)]`).
    #[serde(default)]
    pub optional: bool,
    /// One sentence for people, with the unit.
    pub doc: String,
    /// A value that a required parameter can take, for documentation and for the test that builds
    /// every registered node from its schema alone.
    #[serde(default)]
    pub example: Option<Literal>,
}

impl ParamSpec {
    /// A required parameter.
    pub fn required(name: &str, ty: ParamType, doc: &str) -> Self {
        ParamSpec {
            name: name.into(),
            ty,
            default: None,
            optional: false,
            doc: doc.into(),
            example: None,
        }
    }

    /// A parameter that may be left out, with no default: the node receives no value for it.
    pub fn omittable(name: &str, ty: ParamType, doc: &str) -> Self {
        ParamSpec {
            name: name.into(),
            ty,
            default: None,
            optional: true,
            doc: doc.into(),
            example: None,
        }
    }

    /// An optional parameter with a default.
    pub fn optional(name: &str, ty: ParamType, default: Literal, doc: &str) -> Self {
        ParamSpec {
            name: name.into(),
            ty,
            default: Some(default),
            optional: true,
            doc: doc.into(),
            example: None,
        }
    }
}

impl ParamSpec {
    /// The same parameter with an example value.
    pub fn with_example(mut self, example: Literal) -> Self {
        self.example = Some(example);
        self
    }
}

/// A node's parameters, declared once: a struct whose derive (`#[derive(NodeParams)]` from
/// `sous-derive`) produces the schema that `sous nodes` shows and the framework validates against,
/// while serde parses the validated RON text into the same struct. Defaults live only in the schema:
/// the framework fills them in before the node is built.
pub trait NodeParams: for<'de> Deserialize<'de> {
    /// The parameter schema, in declaration order.
    fn schema() -> Vec<ParamSpec>;

    /// Parses a node's validated parameters (RON text, every default filled in).
    fn parse(config: &str) -> Result<Self, BuildError> {
        ron::from_str(config).map_err(|e| {
            // ron names the field at fault in its message; point at it when it is one of ours.
            let message = e.to_string();
            let param = Self::schema()
                .into_iter()
                .map(|p| p.name)
                .find(|n| message.contains(&format!("`{n}`")));
            BuildError {
                message: format!("bad parameters: {message}"),
                param,
            }
        })
    }
}

/// What kind of node an entry builds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NodeKind {
    /// An action that may run over many cycles ([`Skill`]).
    Skill,
    /// An instant check ([`Condition`]).
    Condition,
    /// A sensor-stream watcher ([`Monitor`]).
    Monitor,
    /// A sensor stream of its own ([`Sensor`]).
    Sensor,
}

impl NodeKind {
    /// The kind's name.
    pub fn name(self) -> &'static str {
        match self {
            NodeKind::Skill => "skill",
            NodeKind::Condition => "condition",
            NodeKind::Monitor => "monitor",
            NodeKind::Sensor => "sensor",
        }
    }
}

/// The description of one node kind.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NodeSpec {
    /// Namespaced name, `family.node` (`motion.move_until_contact`); trees may use the part after the
    /// last dot when it is unambiguous.
    pub name: String,
    /// Skill, condition or monitor.
    pub kind: NodeKind,
    /// One line for people.
    pub summary: String,
    /// The parameters.
    pub params: Vec<ParamSpec>,
}

/// Builds a skill from its validated parameters (RON text).
pub type SkillFactory =
    Box<dyn Fn(&str, &mut BuildContext<'_>) -> Result<Box<dyn Skill>, BuildError> + Send + Sync>;
/// Builds a condition from its validated parameters (RON text).
pub type ConditionFactory = Box<
    dyn Fn(&str, &mut BuildContext<'_>) -> Result<Box<dyn Condition>, BuildError> + Send + Sync,
>;
/// Builds a monitor from its validated parameters (RON text).
pub type MonitorFactory =
    Box<dyn Fn(&str, &mut BuildContext<'_>) -> Result<Box<dyn Monitor>, BuildError> + Send + Sync>;

/// Builds a sensor from its validated parameters (RON text).
pub type SensorFactory =
    Box<dyn Fn(&str, &mut BuildContext<'_>) -> Result<Box<dyn Sensor>, BuildError> + Send + Sync>;

/// How a node kind is built.
pub enum Factory {
    /// A skill factory.
    Skill(SkillFactory),
    /// A condition factory.
    Condition(ConditionFactory),
    /// A monitor factory.
    Monitor(MonitorFactory),
    /// A sensor factory.
    Sensor(SensorFactory),
}

impl std::fmt::Debug for Factory {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let kind = match self {
            Factory::Skill(_) => "skill",
            Factory::Condition(_) => "condition",
            Factory::Monitor(_) => "monitor",
            Factory::Sensor(_) => "sensor",
        };
        write!(f, "Factory::{kind}")
    }
}

impl Factory {
    /// The kind of node this factory builds.
    pub fn kind(&self) -> NodeKind {
        match self {
            Factory::Skill(_) => NodeKind::Skill,
            Factory::Condition(_) => NodeKind::Condition,
            Factory::Monitor(_) => NodeKind::Monitor,
            Factory::Sensor(_) => NodeKind::Sensor,
        }
    }
}

/// Why a registration was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RegisterError {
    /// Two entries share a name.
    #[error("node kind `{name}` is registered twice: by {first} and by {second}")]
    Duplicate {
        /// The name.
        name: String,
        /// Where the first registration came from.
        first: String,
        /// Where the second one came from.
        second: String,
    },
    /// The name does not have the form `family.node` of lower-case words.
    #[error("node kind name `{0}` must look like `family.node` (lower case, digits, underscores)")]
    BadName(String),
    /// The registrar cannot take this kind of entry.
    #[error("{0}")]
    Unsupported(String),
    /// The factory builds another kind of node than the spec says.
    #[error("node kind `{name}` is declared as a {declared} but its factory builds a {built}")]
    KindMismatch {
        /// The name.
        name: String,
        /// Kind in the spec.
        declared: &'static str,
        /// Kind of the factory.
        built: &'static str,
    },
}

/// Where node kinds and backends are registered: the framework's registry implements it, and so does
/// the plugin SDK's side of the plugin boundary, so a package is written once and is either linked in
/// or built as a plugin.
pub trait Registrar {
    /// Registers one node kind.
    fn register(&mut self, spec: NodeSpec, factory: Factory) -> Result<(), RegisterError>;

    /// Registers a backend for setup files whose top-level struct is `setup_kind` (`SimSetup`).
    fn register_backend(
        &mut self,
        setup_kind: &str,
        backend: Box<dyn BackendKind>,
    ) -> Result<(), RegisterError> {
        let _ = backend;
        Err(RegisterError::Unsupported(format!(
            "backend `{setup_kind}`: backends are linked into sous, not loaded as plugins"
        )))
    }
}

/// A node package: a named set of node kinds (`sous.motion`), as trees `require` them.
pub trait Package {
    /// The package id trees name in `requires` (`sous.motion`).
    fn id(&self) -> &str;
    /// The package version.
    fn version(&self) -> &str;
    /// Registers every node kind of the package.
    fn register(&self, registrar: &mut dyn Registrar) -> Result<(), RegisterError>;
}

/// Typed registration: a node kind declared by its parameter struct and a build function, so that
/// its schema, its defaults and its parsing come from one declaration.
///
/// ```ignore
/// fn register(&self, r: &mut dyn Registrar) -> Result<(), RegisterError> {
///     r.skill("motion.hold", "Hold the tool still.", |p: HoldParams, ctx| Hold::new(p, ctx))?;
///     r.monitor("force.threshold", "Posts an event above a force.", Threshold::new)
/// }
/// ```
impl dyn Registrar + '_ {
    /// Registers a skill built from parameters `P`.
    pub fn skill<P, S>(
        &mut self,
        name: &str,
        summary: &str,
        build: fn(P, &mut BuildContext<'_>) -> Result<S, BuildError>,
    ) -> Result<(), RegisterError>
    where
        P: NodeParams + 'static,
        S: Skill + 'static,
    {
        let factory: SkillFactory =
            Box::new(move |config, ctx| Ok(Box::new(build(P::parse(config)?, ctx)?)));
        self.register(
            spec::<P>(name, NodeKind::Skill, summary),
            Factory::Skill(factory),
        )
    }

    /// Registers a condition built from parameters `P`.
    pub fn condition<P, C>(
        &mut self,
        name: &str,
        summary: &str,
        build: fn(P, &mut BuildContext<'_>) -> Result<C, BuildError>,
    ) -> Result<(), RegisterError>
    where
        P: NodeParams + 'static,
        C: Condition + 'static,
    {
        let factory: ConditionFactory =
            Box::new(move |config, ctx| Ok(Box::new(build(P::parse(config)?, ctx)?)));
        self.register(
            spec::<P>(name, NodeKind::Condition, summary),
            Factory::Condition(factory),
        )
    }

    /// Registers a monitor built from parameters `P`.
    pub fn monitor<P, M>(
        &mut self,
        name: &str,
        summary: &str,
        build: fn(P, &mut BuildContext<'_>) -> Result<M, BuildError>,
    ) -> Result<(), RegisterError>
    where
        P: NodeParams + 'static,
        M: Monitor + 'static,
    {
        let factory: MonitorFactory =
            Box::new(move |config, ctx| Ok(Box::new(build(P::parse(config)?, ctx)?)));
        self.register(
            spec::<P>(name, NodeKind::Monitor, summary),
            Factory::Monitor(factory),
        )
    }

    /// Registers a sensor built from parameters `P`.
    pub fn sensor<P, S>(
        &mut self,
        name: &str,
        summary: &str,
        build: fn(P, &mut BuildContext<'_>) -> Result<S, BuildError>,
    ) -> Result<(), RegisterError>
    where
        P: NodeParams + 'static,
        S: Sensor + 'static,
    {
        let factory: SensorFactory =
            Box::new(move |config, ctx| Ok(Box::new(build(P::parse(config)?, ctx)?)));
        self.register(
            spec::<P>(name, NodeKind::Sensor, summary),
            Factory::Sensor(factory),
        )
    }
}

fn spec<P: NodeParams>(name: &str, kind: NodeKind, summary: &str) -> NodeSpec {
    NodeSpec {
        name: name.to_string(),
        kind,
        summary: summary.to_string(),
        params: P::schema(),
    }
}
