//! `sous model check`: a PyTorch export and a sous-written model described and run, and the models
//! and inputs it must refuse with exit 2.

use crate::support::{scratch, write};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use sous_learned::onnx::{self, FeatureSet, ModelInfo};
use sous_learned::{Dataset, Matrix, Targets, TrainConfig};

fn sous(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sous"))
        .args(args)
        .output()
        .expect("sous runs")
}

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../monitors/learned/tests/fixtures")
        .join(name)
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

#[test]
fn model_check_describes_a_pytorch_export_and_runs_it_as_torch_does() {
    let model = fixture("torch_mlp.onnx");
    let o = sous(&["model", "check", p(&model)]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(out.contains("ONNX IR 8, opset 17"), "{out}");
    assert!(
        out.contains("inputs:\n  input float [batch, 20]\n"),
        "{out}"
    );
    assert!(
        out.contains("outputs:\n  probabilities float [batch, 3]\n"),
        "{out}"
    );

    let record: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(fixture("torch_mlp.json")).unwrap()).unwrap();
    let dir = scratch();
    let input = write(
        &dir,
        "in.json",
        &serde_json::json!({ "input": record["input"] }).to_string(),
    );
    let o = sous(&["model", "check", p(&model), "--input", p(&input)]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(
        err.contains("input float [batch, 20]"),
        "the description goes to stderr: {err}"
    );
    let got: serde_json::Value = serde_json::from_str(&out).unwrap();
    let got: Vec<Vec<f64>> =
        serde_json::from_value(got["outputs"]["probabilities"].clone()).unwrap();
    let want: Vec<Vec<f64>> = serde_json::from_value(record["probabilities"].clone()).unwrap();
    assert_eq!(got.len(), want.len());
    for (g, w) in got.iter().flatten().zip(want.iter().flatten()) {
        assert!((g - w).abs() <= 1e-5, "tract {g}, torch {w}");
    }
    // The same batch named by input, and the description as JSON.
    let named = write(
        &dir,
        "named.json",
        &serde_json::json!({ "inputs": { "input": record["input"] } }).to_string(),
    );
    let o = sous(&["model", "check", p(&model), "--input", p(&named), "--json"]);
    assert_eq!(o.status.code(), Some(0));
    let (out, err) = text(&o);
    assert!(err.is_empty(), "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        v["model"]["inputs"][0]["shape"],
        serde_json::json!(["batch", 20])
    );
    assert_eq!(v["outputs"]["probabilities"].as_array().unwrap().len(), 5);
}

#[test]
fn model_check_prints_the_metadata_of_a_sous_model() {
    let rows: Vec<[f32; 3]> = (0..40)
        .map(|i| [i as f32 % 2.0, 0.5, i as f32 / 40.0])
        .collect();
    let labels = (0..40).map(|i| i % 2).collect();
    let data = Dataset::new(
        Matrix::from_rows(&rows).unwrap(),
        Targets::Classes { labels, classes: 2 },
    )
    .unwrap();
    let config = TrainConfig {
        hidden: vec![4, 4],
        epochs: 2,
        seed: 5,
        ..TrainConfig::classifier()
    };
    let mlp = sous_learned::train(&config, &data, None, |_| ControlFlow::Continue(()))
        .unwrap()
        .mlp;
    let info = ModelInfo {
        feature_set: FeatureSet {
            name: "toy".into(),
            columns: Some(vec!["a".into(), "b".into(), "c".into()]),
            count: 3,
        },
        output_names: vec!["air".into(), "board".into()],
        training_data_hash: data.content_hash(),
        command: "sous train --seed 5".into(),
        seed: 5,
    };
    let dir = scratch();
    let file = dir.join("toy.onnx");
    std::fs::write(&file, onnx::export(&mlp, &info).unwrap()).unwrap();
    let o = sous(&["model", "check", p(&file), "--json"]);
    assert_eq!(o.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_str(&text(&o).0).unwrap();
    let meta = &v["model"]["metadata"];
    assert_eq!(meta["sous.kind"], "classifier");
    assert_eq!(meta["sous.class_names"], r#"["air","board"]"#);
    assert_eq!(
        meta["sous.feature_set"],
        r#"{"name":"toy","columns":["a","b","c"],"count":3}"#
    );
    assert_eq!(meta["sous.seed"], "5");
    assert_eq!(meta["sous.command"], "sous train --seed 5");
    assert!(
        meta["sous.training_data_hash"]
            .as_str()
            .unwrap()
            .starts_with("fnv1a64:")
    );
    assert_eq!(
        v["model"]["header"]["producer"],
        format!("sous {}", env!("CARGO_PKG_VERSION"))
    );
    let input = write(
        &dir,
        "in.json",
        r#"{"input": [[1, 0.5, 0.1], [0, 0.5, 0.9]]}"#,
    );
    let o = sous(&["model", "check", p(&file), "--input", p(&input)]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o).1);
    let v: serde_json::Value = serde_json::from_str(&text(&o).0).unwrap();
    let rows = v["outputs"]["probabilities"].as_array().unwrap();
    for row in rows {
        let sum: f64 = row
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .sum();
        assert!((sum - 1.0).abs() < 1e-5);
    }
}

#[test]
fn model_check_refuses_bad_models_and_inputs_with_exit_2_naming_the_file() {
    let dir = scratch();
    let refused = |args: &[&str], needle: &str| {
        let o = sous(args);
        let (out, err) = text(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {out}{err}");
        assert!(out.is_empty(), "nothing on stdout: {out}");
        assert!(
            err.contains(needle),
            "{args:?}: expected `{needle}` in: {err}"
        );
    };
    let junk = write(&dir, "junk.onnx", "this is not a model\u{ff}");
    refused(
        &["model", "check", p(&junk)],
        &format!("{}: not an ONNX model", p(&junk)),
    );
    let missing = dir.join("missing.onnx");
    refused(
        &["model", "check", p(&missing)],
        &format!("{}: cannot read", p(&missing)),
    );
    refused(&["model", "check", p(&dir)], "folder");

    let model = fixture("torch_mlp.onnx");
    let narrow = write(&dir, "narrow.json", r#"{"input": [[1, 2, 3]]}"#);
    refused(
        &["model", "check", p(&model), "--input", p(&narrow)],
        &format!(
            "{}: input `input` takes 20 features per row, 3 given",
            p(&narrow)
        ),
    );
    let broken = write(&dir, "broken.json", "{\"input\": [[1, 2,\n  ]]}");
    refused(
        &["model", "check", p(&model), "--input", p(&broken)],
        &format!("{}:2:", p(&broken)),
    );
    let ragged = write(&dir, "ragged.json", r#"{"input": [[1, 2], [3]]}"#);
    refused(
        &["model", "check", p(&model), "--input", p(&ragged)],
        "row 1 has 1 values",
    );
    let unknown = write(&dir, "unknown.json", r#"{"inputs": {"x": [[1]]}}"#);
    refused(
        &["model", "check", p(&model), "--input", p(&unknown)],
        "no input `x` (its inputs: input)",
    );
    let neither = write(&dir, "neither.json", r#"{"rows": [[1]]}"#);
    refused(
        &["model", "check", p(&model), "--input", p(&neither)],
        "unknown field `rows`",
    );
    let huge = write(&dir, "huge.json", r#"{"input": [[1e300]]}"#);
    refused(
        &["model", "check", p(&model), "--input", p(&huge)],
        "beyond the range of f32",
    );
}
