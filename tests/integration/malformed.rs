//! A corpus of malformed trees: each must be refused before anything is built, with a message at the
//! right file, line and column.

use crate::support::{registry, scratch, write};
use sous_framework::scripted::ScriptedBackend;
use sous_framework::{LoadOptions, load_tree};

/// Where `needle` first occurs in `text`, as (line, column), 1-based.
fn position_of(text: &str, needle: &str) -> (u32, u32) {
    let offset = text
        .find(needle)
        .unwrap_or_else(|| panic!("`{needle}` not in the case"));
    let before = &text[..offset];
    let line = before.matches('\n').count() as u32 + 1;
    let col = before.rsplit('\n').next().unwrap_or("").chars().count() as u32 + 1;
    (line, col)
}

struct Case {
    name: &'static str,
    text: &'static str,
    /// The text the error must point at.
    at: &'static str,
    /// A fragment the message must contain.
    says: &'static str,
    overrides: &'static [(&'static str, &'static str)],
}

const CASES: &[Case] = &[
    Case {
        name: "syntax: a missing comma",
        text: "Tree(requires: [\"test\"], root: Sequence([\n    Wait(1.0)\n    Wait(2.0)]))",
        at: "Wait(2.0)",
        says: "expected `,` or `]`",
        overrides: &[],
    },
    Case {
        name: "misspelt node",
        text: "Tree(requires: [\"test\"], root: Sequnce([Wait(1.0)]))",
        at: "Sequnce",
        says: "unknown node `Sequnce`; did you mean `Sequence`?",
        overrides: &[],
    },
    Case {
        name: "misspelt tree field",
        text: "Tree(requires: [\"test\"],\n  rooot: Wait(1.0))",
        at: "rooot",
        says: "did you mean `root`?",
        overrides: &[],
    },
    Case {
        name: "misspelt skill kind",
        text: "Tree(requires: [\"test\"], root: Skill(\"prob\", (name: \"a\")))",
        at: "\"prob\"",
        says: "unknown skill `prob`; did you mean `probe`?",
        overrides: &[],
    },
    Case {
        name: "misspelt parameter",
        text: "Tree(requires: [\"test\"], root: Skill(\"probe\", (name: \"a\", tiks: 3)))",
        at: "tiks",
        says: "`test.probe` has no parameter `tiks`; did you mean `ticks`?",
        overrides: &[],
    },
    Case {
        name: "parameter of the wrong type",
        text: "Tree(requires: [\"test\"], root: Skill(\"probe\", (name: \"a\", ticks: \"many\")))",
        at: "\"many\"",
        says: "parameter `ticks` of `test.probe`: expected an integer",
        overrides: &[],
    },
    Case {
        name: "parameter out of range",
        text: "Tree(requires: [\"test\"], root: Skill(\"probe\", (name: \"a\", speed: 3.5)))",
        at: "3.5",
        says: "3.5 is out of range",
        overrides: &[],
    },
    Case {
        name: "missing required parameter",
        text: "Tree(requires: [\"test\"], root: Skill(\"probe\", (ticks: 2)))",
        at: "Skill(",
        says: "`test.probe` needs parameter `name`",
        overrides: &[],
    },
    Case {
        name: "empty composite",
        text: "Tree(requires: [\"test\"], root: Sequence([Fallback([])]))",
        at: "Fallback",
        says: "`Fallback` has no children",
        overrides: &[],
    },
    Case {
        name: "a subtree that includes itself",
        text: "Tree(requires: [\"test\"], subtrees: { \"a\": SubTree(\"b\"), \"b\": Sequence([SubTree(\"a\")]) }, root: SubTree(\"a\"))",
        at: "\"a\")]",
        says: "subtree `a` includes itself: a → b → a",
        overrides: &[],
    },
    Case {
        name: "misspelt subtree",
        text: "Tree(requires: [\"test\"], subtrees: { \"approach\": Wait(1.0) }, root: SubTree(\"aproach\"))",
        at: "\"aproach\"",
        says: "unknown subtree `aproach`; did you mean `approach`?",
        overrides: &[],
    },
    Case {
        name: "undefined parameter reference",
        text: "Tree(requires: [\"test\"], params: { \"ticks\": 3 }, root: Skill(\"probe\", (name: \"a\", ticks: \"$tick\")))",
        at: "\"$tick\"",
        says: "unknown parameter `$tick`; did you mean `ticks`?",
        overrides: &[],
    },
    Case {
        name: "an endless repeat of a body that never takes time",
        text: "Tree(requires: [\"test\"], root: Repeat(Sequence([Set(\"k\", 1), Condition(key: \"k\", eq: 1)])))",
        at: "Repeat",
        says: "it would never end and do nothing but repeat every cycle",
        overrides: &[],
    },
    Case {
        name: "negative timeout",
        text: "Tree(requires: [\"test\"], root: Timeout(-1.0, Wait(1.0)))",
        at: "-1.0",
        says: "out of range",
        overrides: &[],
    },
    Case {
        name: "misspelt parallel policy",
        text: "Tree(requires: [\"test\"], root: Parallel(Rase, [Wait(1.0)]))",
        at: "Rase",
        says: "did you mean `Race`?",
        overrides: &[],
    },
    Case {
        name: "unknown required package",
        text: "Tree(requires: [\"test\", \"sous.motoin\"], root: Wait(1.0))",
        at: "\"sous.motoin\"",
        says: "required package `sous.motoin` is not available",
        overrides: &[],
    },
    Case {
        name: "missing include",
        text: "Tree(requires: [\"test\"], include: [\"nowhere.ron\"], root: Wait(1.0))",
        at: "\"nowhere.ron\"",
        says: "cannot read included file",
        overrides: &[],
    },
    Case {
        name: "a skill used as a condition",
        text: "Tree(requires: [\"test\"], root: Condition(\"probe\", (name: \"a\")))",
        at: "\"probe\"",
        says: "`test.probe` is a skill, not a condition",
        overrides: &[],
    },
    Case {
        name: "a node from a package the tree does not require",
        text: "Tree(root: Skill(\"probe\", (name: \"a\")))",
        at: "\"probe\"",
        says: "which this tree does not require",
        overrides: &[],
    },
    Case {
        name: "a file that is not a tree",
        text: "[1, 2, 3]",
        at: "[",
        says: "a tree file holds `Tree(…)`",
        overrides: &[],
    },
    Case {
        name: "a node without its arguments",
        text: "Tree(requires: [\"test\"], root: Sequence)",
        at: "Sequence",
        says: "`Sequence` needs its arguments: write `Sequence(…)`",
        overrides: &[],
    },
    Case {
        name: "a file that includes itself",
        text: "Tree(requires: [\"test\"], include: [\"bad.ron\"], root: Wait(1.0))",
        at: "\"bad.ron\"",
        says: "includes itself",
        overrides: &[],
    },
    Case {
        name: "a field given twice",
        text: "Tree(requires: [\"test\"], root: Wait(1.0), root: Wait(2.0))",
        at: "root: Wait(2.0)",
        says: "field `root` is given twice",
        overrides: &[],
    },
    Case {
        name: "a decorator given a second child",
        text: "Tree(requires: [\"test\"], root: Invert(Wait(1.0), Wait(2.0)))",
        at: "Wait(2.0)",
        says: "`Invert` takes 1 argument(s)",
        overrides: &[],
    },
    Case {
        name: "a misspelt monitor parameter",
        text: "Tree(requires: [\"test\"], monitors: [Monitor(\"post_at\", (event: \"x\", at: 1.0, when: 2.0))], root: Wait(1.0))",
        at: "when",
        says: "has no parameter `when`",
        overrides: &[],
    },
];

#[test]
fn every_malformed_tree_is_refused_with_a_located_message() {
    let (reg, _) = registry();
    let backend = ScriptedBackend::bimanual();
    let options = LoadOptions {
        backend: Some(sous_api::Backend::info(&backend).clone()),
        ..Default::default()
    };
    assert!(CASES.len() >= 15);
    for case in CASES {
        let dir = scratch();
        let path = write(&dir, "bad.ron", case.text);
        let mut opts = options.clone();
        opts.overrides = case
            .overrides
            .iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect();
        let diags = match load_tree(&path, &reg, &opts) {
            Ok(_) => panic!("case `{}` was accepted", case.name),
            Err(d) => d,
        };
        let (line, col) = position_of(case.text, case.at);
        let expected_prefix = format!("{}:{line}:{col}: ", path.display());
        let shown: Vec<String> = diags.sorted().iter().map(|d| d.to_string()).collect();
        assert!(
            shown
                .iter()
                .any(|s| s.starts_with(&expected_prefix) && s.contains(case.says)),
            "case `{}`: expected `{expected_prefix}…{}…`, got:\n{}",
            case.name,
            case.says,
            shown.join("\n")
        );
    }
}

#[test]
fn all_errors_of_a_tree_are_reported_at_once() {
    let (reg, _) = registry();
    let text = "Tree(requires: [\"test\"], root: Sequence([\n  Skill(\"probe\", (name: \"a\", tiks: 1)),\n  Waitt(1.0),\n  Timeout(0.0, Skill(\"prbe\", ())),\n]))";
    let path = write(&scratch(), "many.ron", text);
    let diags = load_tree(&path, &reg, &LoadOptions::default()).unwrap_err();
    let shown = diags.to_string();
    for (needle, says) in [
        ("tiks", "no parameter `tiks`"),
        ("Waitt", "unknown node `Waitt`"),
        ("\"prbe\"", "unknown skill `prbe`"),
    ] {
        let (line, col) = position_of(text, needle);
        assert!(
            shown.contains(&format!(":{line}:{col}: ")) && shown.contains(says),
            "{needle}: {shown}"
        );
    }
    assert!(diags.len() >= 3);
}

#[test]
fn an_override_of_an_unknown_parameter_is_refused_with_a_suggestion() {
    let (reg, _) = registry();
    let path = write(
        &scratch(),
        "t.ron",
        "Tree(requires: [\"test\"], params: { \"slices\": 3 }, root: Wait(1.0))",
    );
    let opts = LoadOptions {
        overrides: vec![("slice".into(), "4".into())],
        ..Default::default()
    };
    let shown = load_tree(&path, &reg, &opts).unwrap_err().to_string();
    assert!(
        shown.contains("the tree has no parameter `slice`; did you mean `slices`?"),
        "{shown}"
    );
    let opts = LoadOptions {
        overrides: vec![("slices".into(), "many".into())],
        ..Default::default()
    };
    let shown = load_tree(&path, &reg, &opts).unwrap_err().to_string();
    assert!(
        shown.contains("--set slices=many: expected an integer"),
        "{shown}"
    );
}

#[test]
fn a_type_conflict_on_the_blackboard_is_a_build_error() {
    let (reg, _) = registry();
    let dir = scratch();
    let path = write(
        &dir,
        "t.ron",
        "Tree(requires: [\"test\"], root: Sequence([Set(\"food\", \"tofu\"), Condition(key: \"food\", gt: 1.0)]))",
    );
    let tree = load_tree(&path, &reg, &LoadOptions::default()).unwrap();
    let backend = ScriptedBackend::bimanual();
    let err =
        sous_framework::build::build_tree(&tree, &reg, sous_api::Backend::info(&backend), &dir)
            .unwrap_err();
    let (line, col) = position_of(
        "Tree(requires: [\"test\"], root: Sequence([Set(\"food\", \"tofu\"), Condition(key: \"food\", gt: 1.0)]))",
        "Condition(",
    );
    assert!(
        err.to_string().contains(&format!(
            ":{line}:{col}: blackboard key `food` was declared as text and is now used as number"
        )),
        "{err}"
    );
}

#[test]
fn an_included_file_with_a_root_is_refused_at_its_include() {
    let (reg, _) = registry();
    let dir = scratch();
    write(
        &dir,
        "lib.ron",
        "Tree(params: { \"x\": 1 }, root: Wait(1.0))",
    );
    let text = "Tree(requires: [\"test\"],\n  include: [\"lib.ron\"],\n  root: Wait(1.0))";
    let path = write(&dir, "main.ron", text);
    let shown = load_tree(&path, &reg, &LoadOptions::default())
        .unwrap_err()
        .to_string();
    let (line, col) = position_of(text, "\"lib.ron\"");
    assert!(
        shown.contains(&format!("main.ron:{line}:{col}: `lib.ron` has root, params, but an included file provides subtrees only")),
        "{shown}"
    );
}
