//! The learning data path on the command line: `sous collect` (deterministic, parallel, sharded and
//! merged), `sous label` (the paper's procedure and the truth), `sous train` (same bytes for a seed,
//! a model tract runs), and the inputs each refuses with exit 2.

use crate::support::{scratch, write};
use sous_dataset::store::{dataset_files, read_windows};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn sous(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sous"))
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
        .args(args)
        .output()
        .expect("sous runs")
}

fn ok(o: &Output) -> String {
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// The food-hit protocol on two foods, one seed, the paper's non-overlapping windows.
fn collect(out: &Path, extra: &[&str]) -> String {
    let mut args = vec![
        "collect",
        "--foods",
        "kiwi,apple",
        "--protocols",
        "food_hits",
        "--seeds",
        "4-4",
        "--hop",
        "0.1",
        "--out",
        p(out),
    ];
    args.extend_from_slice(extra);
    ok(&sous(&args))
}

fn files_bytes(dir: &Path) -> Vec<(String, Vec<u8>)> {
    dataset_files(dir)
        .unwrap()
        .into_iter()
        .map(|f| {
            (
                f.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&f).unwrap(),
            )
        })
        .collect()
}

#[test]
fn collect_label_and_train_make_the_same_files_for_the_same_arguments() {
    let dir = scratch();
    let (one, two, sharded) = (dir.join("one"), dir.join("two"), dir.join("sharded"));
    let table = collect(&one, &["--threads", "1"]);
    assert!(table.contains("food_hits"), "{table}");
    assert!(table.contains("hitting_object"), "{table}");
    collect(&two, &["--threads", "2"]);
    let reference = files_bytes(&one);
    assert_eq!(reference.len(), 2);
    assert_eq!(
        reference,
        files_bytes(&two),
        "the data do not depend on the threads"
    );

    // Two shards into one folder, then their summaries merged: the same data as one run.
    collect(&sharded, &["--shard", "1/2"]);
    collect(&sharded, &["--shard", "2/2"]);
    let merged = ok(&sous(&[
        "collect",
        "--merge",
        p(&sharded),
        "--out",
        p(&sharded),
    ]));
    assert!(merged.contains("food_hits"), "{merged}");
    assert_eq!(reference, files_bytes(&sharded));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(sharded.join("collect.json")).unwrap())
            .unwrap();
    assert_eq!(summary["episodes"].as_array().unwrap().len(), 2);

    // The rows: the paper's 832 features, the simulator's truth, the paper's labels.
    let (meta, rows) = read_windows(&dataset_files(&one).unwrap()[0]).unwrap();
    assert_eq!(meta.get("sous.labels").map(String::as_str), Some("paper"));
    assert!(rows.len() > 100, "{} windows", rows.len());
    assert!(rows.iter().all(|r| r.features.len() == 832));
    assert!(
        rows.iter()
            .all(|r| (r.t_end - r.t_start - 0.1).abs() < 1e-6)
    );
    for class in ["in_air", "hitting_object"] {
        assert!(rows.iter().any(|r| r.truth == class), "no {class} truth");
        assert!(rows.iter().any(|r| r.label == class), "no {class} label");
    }

    // Relabelled from the truth, every label is its truth; the paper's labels agree mostly.
    let report = ok(&sous(&["label", p(&one), "--labels", "truth"]));
    assert!(
        report.contains("agree with the truth on 100.0 %"),
        "{report}"
    );
    let report = ok(&sous(&["label", p(&one), "--labels", "paper"]));
    let labels: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(one.join("labels.json")).unwrap()).unwrap();
    let agreement = labels["agreement"].as_f64().unwrap();
    assert!(agreement > 0.9 && agreement < 1.0, "{report}");

    // Training twice with one seed writes the same model; tract runs it.
    let model = |name: &str| dir.join(name);
    for name in ["a.onnx", "b.onnx"] {
        ok(&sous(&[
            "train",
            "slicenet",
            "--data",
            p(&one),
            "--seed",
            "3",
            "--epochs",
            "3",
            "--out",
            p(&model(name)),
        ]));
    }
    let a = std::fs::read(model("a.onnx")).unwrap();
    assert_eq!(a, std::fs::read(model("b.onnx")).unwrap());
    assert!(model("a.json").is_file() && model("a.png").is_file());
    let row: Vec<f32> = sous_features::Subset::MfccAndForces
        .indices()
        .into_iter()
        .map(|i| rows[0].features[i])
        .collect();
    let input = serde_json::json!({ "input": [row] });
    let input = write(&dir, "row.json", &input.to_string());
    let checked = ok(&sous(&[
        "model",
        "check",
        p(&model("a.onnx")),
        "--input",
        p(&input),
        "--json",
    ]));
    let out: serde_json::Value = serde_json::from_str(&checked).unwrap();
    let probs: Vec<f64> = out["outputs"]["probabilities"][0]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(probs.len(), 6);
    assert!((probs.iter().sum::<f64>() - 1.0).abs() < 1e-4, "{probs:?}");

    // FoodNet's classes are the foods of the food hits.
    let food = ok(&sous(&[
        "train",
        "foodnet",
        "--data",
        p(&one),
        "--epochs",
        "2",
        "--out",
        p(&model("food.onnx")),
    ]));
    assert!(food.contains("2 outputs"), "{food}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(model("food.json")).unwrap()).unwrap();
    assert_eq!(report["outputs"], serde_json::json!(["apple", "kiwi"]));
}

#[test]
fn collect_label_and_train_refuse_bad_input_with_exit_2() {
    let dir = scratch();
    let out = dir.join("out");
    for args in [
        vec!["collect", "--foods", "durian", "--out", p(&out)],
        vec!["collect", "--protocols", "juggling", "--out", p(&out)],
        vec!["collect", "--seeds", "5-3", "--out", p(&out)],
        vec!["collect", "--hop", "0", "--out", p(&out)],
        vec!["collect", "--hop", "0.2", "--out", p(&out)],
        vec!["collect", "--merge", p(&dir), "--out", p(&out)],
        // A device is refused by the capped reader, not read for ever.
        vec!["collect", "--merge", "/dev/zero", "--out", p(&out)],
        vec!["label", p(&dir)],
        vec!["train", "slicenet", "--data", p(&dir), "--out", p(&out)],
    ] {
        let o = sous(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {o:?}");
        assert!(!o.stderr.is_empty(), "{args:?}: says why");
    }
    // A file in the dataset that is not Parquet: refused by name, and nothing is rewritten.
    let data = dir.join("bad");
    std::fs::create_dir_all(data.join("dataset")).unwrap();
    let bogus: PathBuf = write(&data.join("dataset"), "x.parquet", "not parquet");
    let o = sous(&["label", p(&data)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("x.parquet"),
        "{o:?}"
    );
    assert_eq!(std::fs::read_to_string(&bogus).unwrap(), "not parquet");
    let o = sous(&[
        "train",
        "slicenet",
        "--data",
        p(&data),
        "--features",
        "smell",
        "--out",
        p(&out),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("--features smell"),
        "{o:?}"
    );
}

#[test]
fn the_shipped_models_load_and_name_the_classes_the_trees_post() {
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    // The event nets take the paper's 220 inputs; FoodNet and the regression the 160 MFCC
    // (models/README.md says why).
    for (name, outputs, features, width) in [
        ("slicenet", 6, "mfcc+forces", 220),
        ("hitting", 3, "mfcc+forces", 220),
        ("slicing", 5, "mfcc+forces", 220),
        ("foodnet", 25, "mfcc", 160),
        ("regression", 2, "mfcc", 160),
    ] {
        let model = sous_learned::Model::load(&models.join(format!("{name}.onnx")))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        model.expect_inputs(width).unwrap();
        let meta = model.metadata();
        assert!(
            meta["sous.feature_set"].contains(&format!("\"name\":\"{features}\"")),
            "{name}"
        );
        assert!(
            meta["sous.command"].starts_with(&format!("sous train {name} ")),
            "{name}"
        );
        let rows = sous_learned::Matrix::zeros(2, width);
        let out = model.predict(&rows).unwrap();
        assert_eq!(out.cols(), outputs, "{name}");
    }
    let events = sous_learned::Model::load(&models.join("slicenet.onnx")).unwrap();
    let names: Vec<&str> = sous_api::ContactState::ALL
        .iter()
        .map(|c| c.name())
        .collect();
    events.expect_classes(&names).unwrap();
}
