//! The schema `#[derive(NodeParams)]` generates, field by field, and the parsing of the RON text the
//! framework hands a node into the same struct.

use serde::Deserialize;
use sous_api::{Literal, NodeParams, ParamSpec, ParamType};
use sous_derive::NodeParams;
use std::path::PathBuf;

const DEFAULT_DMP: &str = "skills/slice_dmp/stroke.dmp.ron";
const GAIN: f64 = 600.0;

#[derive(Debug, Deserialize, NodeParams)]
#[serde(deny_unknown_fields)]
#[allow(dead_code, reason = "only the schema and the parsing are under test")]
struct Every {
    /// The arm to move.
    #[param(arm, default = "knife")]
    arm: String,
    /// Direction of motion, world frame (normalised; (0, 0, -1) is down).
    #[param(example = (0.0, 0.0, -1.0))]
    direction: (f64, f64, f64),
    /// Speed of the target (m/s).
    #[param(default = 0.02, min = 1e-4, max = 0.25)]
    speed: f64,
    /// A number default written as an integer,
    /// over two lines.
    #[param(default = 30, min = 0)]
    force: f64,
    /// Unbounded, negative.
    #[param(default = -1.5)]
    offset: f32,
    /// Succeed after this many strokes.
    #[param(default = 0)]
    strokes: u32,
    /// A signed integer with bounds.
    #[param(default = -2, min = -10, max = 10)]
    level: i64,
    /// Also stop on contact flags.
    #[param(default = true)]
    contact_flags: bool,
    /// What the skill does, for messages.
    #[param(default = "cutting")]
    doing: String,
    /// Which pose to keep.
    #[param(choice("onset", "contact"), default = "onset")]
    store_at: String,
    /// Where to store the pose.
    #[param(key)]
    #[serde(default)]
    store: Option<String>,
    /// The key set once held.
    #[param(key, default = "food_held")]
    held_key: String,
    /// The event posted.
    #[param(event, example = "hit_board")]
    event: String,
    /// The DMP file.
    #[param(path, default = DEFAULT_DMP)]
    dmp: String,
    /// A path typed as one.
    #[param(example = "foods/cucumber.ron")]
    food: PathBuf,
    /// An omittable number with a lower bound.
    #[param(min = 0.01)]
    #[serde(default)]
    duration: Option<f64>,
    /// An omittable vector with an example.
    #[param(example = [0.5, 0.0, 0.2])]
    #[serde(default)]
    position: Option<(f64, f64, f64)>,
    /// Stiffness from a constant, repeated.
    #[param(default = [GAIN; 3])]
    stiffness: [f64; 3],
    /// Two numbers.
    #[param(default = (2000, 600.0))]
    pair: (f64, f64),
    /// Renamed for serde, and so in the schema.
    #[serde(rename = "type")]
    #[param(default = 1.0)]
    kind: f64,
    /// A raw identifier names the parameter without its prefix.
    #[param(default = false)]
    r#loop: bool,
}

fn number(min: Option<f64>, max: Option<f64>) -> ParamType {
    ParamType::Number { min, max }
}

fn text(s: &str) -> Literal {
    Literal::Text(s.into())
}

#[test]
fn the_schema_has_every_field_in_order_with_its_type_default_and_doc() {
    let expected = vec![
        ParamSpec::optional("arm", ParamType::Arm, text("knife"), "The arm to move."),
        ParamSpec::required(
            "direction",
            ParamType::Vector(3),
            "Direction of motion, world frame (normalised; (0, 0, -1) is down).",
        )
        .with_example(Literal::Vector(vec![0.0, 0.0, -1.0])),
        ParamSpec::optional(
            "speed",
            number(Some(1e-4), Some(0.25)),
            Literal::Number(0.02),
            "Speed of the target (m/s).",
        ),
        ParamSpec::optional(
            "force",
            number(Some(0.0), None),
            Literal::Number(30.0),
            "A number default written as an integer, over two lines.",
        ),
        ParamSpec::optional(
            "offset",
            ParamType::NUMBER,
            Literal::Number(-1.5),
            "Unbounded, negative.",
        ),
        ParamSpec::optional(
            "strokes",
            ParamType::Integer {
                min: Some(0),
                max: None,
            },
            Literal::Integer(0),
            "Succeed after this many strokes.",
        ),
        ParamSpec::optional(
            "level",
            ParamType::Integer {
                min: Some(-10),
                max: Some(10),
            },
            Literal::Integer(-2),
            "A signed integer with bounds.",
        ),
        ParamSpec::optional(
            "contact_flags",
            ParamType::Bool,
            Literal::Bool(true),
            "Also stop on contact flags.",
        ),
        ParamSpec::optional(
            "doing",
            ParamType::Text,
            text("cutting"),
            "What the skill does, for messages.",
        ),
        ParamSpec::optional(
            "store_at",
            ParamType::Choice(vec!["onset".into(), "contact".into()]),
            text("onset"),
            "Which pose to keep.",
        ),
        ParamSpec::omittable("store", ParamType::Key, "Where to store the pose."),
        ParamSpec::optional(
            "held_key",
            ParamType::Key,
            text("food_held"),
            "The key set once held.",
        ),
        ParamSpec::required("event", ParamType::Event, "The event posted.")
            .with_example(text("hit_board")),
        ParamSpec::optional("dmp", ParamType::Path, text(DEFAULT_DMP), "The DMP file."),
        ParamSpec::required("food", ParamType::Path, "A path typed as one.")
            .with_example(text("foods/cucumber.ron")),
        ParamSpec::omittable(
            "duration",
            number(Some(0.01), None),
            "An omittable number with a lower bound.",
        ),
        ParamSpec::omittable(
            "position",
            ParamType::Vector(3),
            "An omittable vector with an example.",
        )
        .with_example(Literal::Vector(vec![0.5, 0.0, 0.2])),
        ParamSpec::optional(
            "stiffness",
            ParamType::Vector(3),
            Literal::Vector(vec![GAIN; 3]),
            "Stiffness from a constant, repeated.",
        ),
        ParamSpec::optional(
            "pair",
            ParamType::Vector(2),
            Literal::Vector(vec![2000.0, 600.0]),
            "Two numbers.",
        ),
        ParamSpec::optional(
            "type",
            ParamType::NUMBER,
            Literal::Number(1.0),
            "Renamed for serde, and so in the schema.",
        ),
        ParamSpec::optional(
            "loop",
            ParamType::Bool,
            Literal::Bool(false),
            "A raw identifier names the parameter without its prefix.",
        ),
    ];
    let schema = Every::schema();
    assert_eq!(schema.len(), expected.len());
    for (got, want) in schema.iter().zip(&expected) {
        assert_eq!(got, want, "parameter `{}`", want.name);
    }
}

/// The RON text the framework builds: every default filled in, `implicit_some` on.
fn config(specs: &[ParamSpec], given: &[(&str, Literal)]) -> String {
    let parts: Vec<String> = specs
        .iter()
        .filter_map(|s| {
            let v = given
                .iter()
                .find(|(n, _)| *n == s.name)
                .map(|(_, v)| v.clone())
                .or_else(|| s.default.clone())
                .or_else(|| (!s.optional).then(|| s.example.clone()).flatten())?;
            Some(format!("{}: {}", s.name, v.to_ron()))
        })
        .collect();
    format!("#![enable(implicit_some)]\n({})", parts.join(", "))
}

#[test]
fn the_completed_parameters_parse_into_the_struct() {
    let text = config(
        &Every::schema(),
        &[("store", text("board")), ("duration", Literal::Number(2.0))],
    );
    let p = Every::parse(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
    assert_eq!(p.arm, "knife");
    assert_eq!(p.direction, (0.0, 0.0, -1.0));
    assert_eq!(p.force, 30.0);
    assert_eq!(p.offset, -1.5);
    assert_eq!(p.strokes, 0);
    assert_eq!(p.level, -2);
    assert_eq!(p.store.as_deref(), Some("board"));
    assert_eq!(p.duration, Some(2.0));
    assert_eq!(p.position, None);
    assert_eq!(p.stiffness, [600.0; 3]);
    assert_eq!(p.food, PathBuf::from("foods/cucumber.ron"));
    assert_eq!(p.kind, 1.0);
    assert!(!p.r#loop);
}

#[test]
fn a_parse_error_names_the_parameter_at_fault() {
    let text = config(&Every::schema(), &[("speed", text("fast"))]);
    let e = Every::parse(&text).expect_err("a string for a number");
    assert!(e.message.starts_with("bad parameters: "), "{}", e.message);
    let unknown = "(arm: \"knife\", bogus: 1.0)";
    let e = Every::parse(unknown).expect_err("unknown field");
    assert!(e.message.contains("bogus"), "{}", e.message);
}

/// A struct without fields: a node that takes no parameters.
#[derive(Debug, Deserialize, NodeParams)]
#[serde(deny_unknown_fields)]
struct Nothing {}

#[test]
fn a_node_may_take_no_parameters() {
    assert!(Nothing::schema().is_empty());
    assert!(Nothing::parse("()").is_ok());
}
