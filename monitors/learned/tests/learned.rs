//! sous-learned end to end: training, determinism, export → tract → the Rust forward pass, a
//! PyTorch export, early stopping, and the models and inputs that must be refused.

#![allow(
    clippy::unwrap_used,
    reason = "a test fails loudly, with its location, on an unexpected error"
)]

use std::collections::BTreeMap;
use std::ops::ControlFlow;

use prost::Message;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use sous_learned::onnx::{self, FeatureSet, ModelInfo};
use sous_learned::{
    Activation, ConfigError, DataError, Dataset, Dense, EarlyStopping, Kind, Matrix, Mlp, Model,
    ModelError, Standardizer, Stop, Targets, TrainConfig, TrainError, train,
};
use tract_onnx::pb;

fn go(_: &sous_learned::EpochStats) -> ControlFlow<()> {
    ControlFlow::Continue(())
}

/// `n` rows of `f` features in `k` well-separated Gaussian clusters (unit spread, centres 6 apart
/// on their own axis), each feature also shifted and scaled so that standardisation matters.
fn clusters(n: usize, f: usize, k: usize, seed: u64) -> Dataset {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut x = Vec::with_capacity(n * f);
    let mut labels = Vec::with_capacity(n);
    for i in 0..n {
        let c = i % k;
        labels.push(c);
        for j in 0..f {
            let centre = if j % k == c { 6.0 } else { 0.0 };
            x.push((centre + gauss(&mut rng)) * (1.0 + j as f32) + 100.0 * j as f32);
        }
    }
    Dataset::new(
        Matrix::new(n, f, x).unwrap(),
        Targets::Classes { labels, classes: k },
    )
    .unwrap()
}

fn gauss(rng: &mut Xoshiro256PlusPlus) -> f32 {
    // Box–Muller; 1 − u keeps the logarithm's argument in (0, 1].
    let u: f32 = 1.0 - rng.random::<f32>();
    let v: f32 = rng.random();
    (-2.0 * u.ln()).sqrt() * (std::f32::consts::TAU * v).cos()
}

fn info(mlp: &Mlp, names: &[&str]) -> ModelInfo {
    ModelInfo {
        feature_set: FeatureSet {
            name: "test".into(),
            columns: None,
            count: mlp.inputs(),
        },
        output_names: names.iter().map(|s| s.to_string()).collect(),
        training_data_hash: "fnv1a64:0000000000000000".into(),
        command: "cargo test".into(),
        seed: 1,
    }
}

fn accuracy(p: &Matrix, labels: &[usize]) -> f32 {
    let right = (0..p.rows())
        .filter(|&r| {
            let row = p.row(r);
            let best = (0..row.len()).fold(0, |b, i| if row[i] > row[b] { i } else { b });
            best == labels[r]
        })
        .count();
    right as f32 / p.rows() as f32
}

fn labels(d: &Dataset) -> &[usize] {
    match d.targets() {
        Targets::Classes { labels, .. } => labels,
        Targets::Values(_) => panic!("a classifier's data"),
    }
}

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

#[test]
fn one_seed_gives_identical_onnx_bytes_and_another_seed_does_not() {
    let data = clusters(300, 12, 3, 5);
    let config = TrainConfig {
        hidden: vec![24, 24, 24],
        epochs: 3,
        seed: 42,
        ..TrainConfig::classifier()
    };
    let bytes = |config: &TrainConfig| {
        let t = train(config, &data, None, go).unwrap();
        onnx::export(&t.mlp, &info(&t.mlp, &["a", "b", "c"])).unwrap()
    };
    let first = bytes(&config);
    assert_eq!(first, bytes(&config), "same seed, same data: the same file");
    let other = bytes(&TrainConfig { seed: 43, ..config });
    assert_ne!(first, other, "another seed: other weights");
}

#[test]
fn the_paper_classifier_learns_separable_clusters() {
    let all = clusters(900, 10, 3, 11);
    let (train_set, test_set) = all.split_validation(0.25, 3).unwrap();
    let config = TrainConfig {
        epochs: 15,
        seed: 7,
        ..TrainConfig::classifier()
    };
    let t = train(&config, &train_set, Some(&test_set), go).unwrap();
    let p = t.mlp.predict(test_set.features()).unwrap();
    let acc = accuracy(&p, labels(&test_set));
    // Chance is 1/3; a broken gradient or update stays near it.
    assert!(acc >= 0.97, "held-out accuracy {acc}");
    let last = t.history.epochs.last().unwrap();
    assert!(
        last.train_loss < t.history.epochs[0].train_loss / 4.0,
        "{:?}",
        t.history.epochs
    );
    assert!(
        (last.val_metric.unwrap() - acc).abs() < 1e-6,
        "the history's accuracy is the model's"
    );
}

#[test]
fn the_regression_net_fits_a_linear_map() {
    // y = A x + b, 2 outputs of 6 inputs, inputs uniform in [−1, 1): targets of spread ≈ 1.
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(21);
    let a = [
        [0.8f32, -0.5, 0.3, 0.0, 0.2, -0.1],
        [-0.2, 0.4, 0.1, 0.6, -0.3, 0.5],
    ];
    let b = [0.25f32, -0.5];
    let n = 2000;
    let x: Vec<f32> = (0..n * 6)
        .map(|_| 2.0 * rng.random::<f32>() - 1.0)
        .collect();
    let y: Vec<f32> = (0..n)
        .flat_map(|r| {
            let row = &x[r * 6..(r + 1) * 6];
            (0..2).map(move |o| b[o] + a[o].iter().zip(row).map(|(w, v)| w * v).sum::<f32>())
        })
        .collect();
    let all = Dataset::new(
        Matrix::new(n, 6, x).unwrap(),
        Targets::Values(Matrix::new(n, 2, y).unwrap()),
    )
    .unwrap();
    let (train_set, test_set) = all.split_validation(0.2, 1).unwrap();
    // Predicting the targets' mean gives an MAE of ≈ 0.45 here; a broken trainer stays near it.
    // The paper's network as configured (dropout 0.2): dropout before a ReLU layer shifts the
    // activations between training and inference, so the held-out error of a regression wanders
    // from epoch to epoch (0.03 to 0.08 on this problem) instead of settling.
    let paper = TrainConfig {
        seed: 3,
        ..TrainConfig::regression()
    };
    assert_eq!(paper.activation, Activation::Relu);
    let t = train(&paper, &train_set, Some(&test_set), go).unwrap();
    let mae = t.history.epochs.last().unwrap().val_metric.unwrap();
    assert!(mae < 0.1, "held-out MAE with dropout {mae}");
    // Without dropout the fit itself shows: 0.014 after 50 epochs.
    let config = TrainConfig {
        dropout: 0.0,
        ..paper
    };
    let t = train(&config, &train_set, Some(&test_set), go).unwrap();
    let mae = t.history.epochs.last().unwrap().val_metric.unwrap();
    assert!(mae < 0.02, "held-out MAE {mae}");
    let Targets::Values(truth) = test_set.targets() else {
        unreachable!()
    };
    let p = t.mlp.predict(test_set.features()).unwrap();
    let own = p
        .as_slice()
        .iter()
        .zip(truth.as_slice())
        .map(|(p, t)| (p - t).abs())
        .sum::<f32>()
        / p.as_slice().len() as f32;
    assert!(
        (own - mae).abs() < 1e-5,
        "the history's MAE {mae} is the model's {own}"
    );
}

#[test]
fn the_exported_graph_run_by_tract_equals_the_rust_forward_pass() {
    let data = clusters(200, 9, 4, 2);
    for kind in [Kind::Classifier, Kind::Regression] {
        let (data, names): (Dataset, &[&str]) = match kind {
            Kind::Classifier => (data.clone(), &["a", "b", "c", "d"]),
            Kind::Regression => {
                let x = data.features().clone();
                let y: Vec<f32> = (0..x.rows())
                    .flat_map(|r| [x.row(r)[0] * 1e-3, x.row(r)[3] * 1e-3])
                    .collect();
                let y = Matrix::new(x.rows(), 2, y).unwrap();
                (
                    Dataset::new(x, Targets::Values(y)).unwrap(),
                    &["phi_x", "phi_z"],
                )
            }
        };
        let config = TrainConfig {
            kind,
            activation: kind.paper_activation(),
            hidden: vec![32, 16, 8],
            epochs: 4,
            ..TrainConfig::classifier()
        };
        let t = train(&config, &data, None, go).unwrap();
        let bytes = onnx::export(&t.mlp, &info(&t.mlp, names)).unwrap();
        let model = Model::from_bytes(&bytes).unwrap();
        let ours = t.mlp.predict(data.features()).unwrap();
        let theirs = model.predict(data.features()).unwrap();
        assert_eq!((theirs.rows(), theirs.cols()), (ours.rows(), ours.cols()));
        let d = max_abs_diff(ours.as_slice(), theirs.as_slice());
        assert!(d <= 1e-5, "{kind:?}: tract and Rust differ by {d}");
        // And one row at a time, the monitors' case.
        let one = model.predict(&data.features().select_rows(&[7])).unwrap();
        assert!(max_abs_diff(one.as_slice(), ours.row(7)) <= 1e-5);
        // What the file says about itself.
        assert_eq!(model.kind(), Some(kind));
        assert_eq!(model.inputs()[0].name, "features");
        assert_eq!(model.inputs()[0].shape_text(), "[N, 9]");
        assert_eq!(model.outputs()[0].name, kind.output_name());
        assert_eq!(model.header().ir_version, 8);
        assert_eq!(model.header().opset, Some(13));
        assert_eq!(model.metadata()["sous.seed"], "1");
        assert_eq!(
            model.metadata()["sous.feature_set"],
            r#"{"name":"test","count":9}"#
        );
        model.expect_inputs(9).unwrap();
        match kind {
            Kind::Classifier => {
                model.expect_classes(names).unwrap();
                assert!(matches!(
                    model.expect_classes(&["a", "b", "d", "c"]),
                    Err(ModelError::Classes { .. })
                ));
            }
            Kind::Regression => {
                assert_eq!(
                    model.metadata()["sous.output_names"],
                    r#"["phi_x","phi_z"]"#
                );
                assert!(matches!(
                    model.expect_classes(names),
                    Err(ModelError::Metadata { .. })
                ));
            }
        }
        assert!(matches!(
            model.expect_inputs(8),
            Err(ModelError::WrongWidth { expected: 8, .. })
        ));
    }
}

#[test]
fn the_pytorch_export_matches_torch() {
    let bytes = include_bytes!("fixtures/torch_mlp.onnx");
    let record: serde_json::Value =
        serde_json::from_str(include_str!("fixtures/torch_mlp.json")).unwrap();
    let rows = |key: &str| -> Matrix {
        let rows: Vec<Vec<f32>> = serde_json::from_value(record[key].clone()).unwrap();
        Matrix::from_rows(&rows).unwrap()
    };
    let model = Model::from_bytes(bytes).unwrap();
    assert_eq!(model.header().opset, Some(17));
    assert_eq!(model.inputs()[0].shape_text(), "[batch, 20]");
    model.expect_inputs(20).unwrap();
    let p = model.predict(&rows("input")).unwrap();
    let d = max_abs_diff(p.as_slice(), rows("probabilities").as_slice());
    assert!(d <= 1e-5, "tract and torch differ by {d}");
}

#[test]
fn early_stopping_keeps_the_epoch_of_least_validation_loss() {
    // Labels of pure noise: the training loss falls, the validation loss soon rises.
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(8);
    let n = 240;
    let x: Vec<f32> = (0..n * 10).map(|_| rng.random::<f32>()).collect();
    let noise: Vec<usize> = (0..n).map(|_| rng.random_range(0..3)).collect();
    let all = Dataset::new(
        Matrix::new(n, 10, x).unwrap(),
        Targets::Classes {
            labels: noise,
            classes: 3,
        },
    )
    .unwrap();
    let (train_set, val) = all.split_validation(0.5, 2).unwrap();
    let config = TrainConfig {
        activation: Activation::Relu,
        hidden: vec![64, 64],
        dropout: 0.0,
        learning_rate: 1e-2,
        epochs: 200,
        early_stopping: Some(EarlyStopping {
            patience: 4,
            min_delta: 0.0,
        }),
        ..TrainConfig::classifier()
    };
    let t = train(&config, &train_set, Some(&val), go).unwrap();
    let h = &t.history;
    assert_eq!(h.stop, Stop::EarlyStopping, "{} epochs ran", h.epochs.len());
    let best = h.best_epoch.unwrap();
    let losses: Vec<f32> = h.epochs.iter().map(|e| e.val_loss.unwrap()).collect();
    let least = losses.iter().copied().fold(f32::INFINITY, f32::min);
    assert_eq!(losses[best - 1], least);
    assert_eq!(
        h.epochs.len(),
        best + 4,
        "stopped after `patience` epochs without improvement"
    );
    // The network returned is the best epoch's: its validation loss is that epoch's, not the last's.
    let p = t.mlp.predict(val.features()).unwrap();
    let own = labels(&val)
        .iter()
        .enumerate()
        .map(|(r, &l)| -p.row(r)[l].max(1e-7).ln())
        .sum::<f32>()
        / val.len() as f32;
    assert!(
        (own - least).abs() < 1e-5,
        "restored loss {own}, best {least}"
    );
    assert!((own - losses.last().unwrap()).abs() > 1e-4);
}

#[test]
fn the_progress_callback_sees_each_epoch_and_can_stop_the_run() {
    let data = clusters(100, 4, 2, 1);
    let config = TrainConfig {
        hidden: vec![8],
        epochs: 10,
        ..TrainConfig::classifier()
    };
    let mut seen = Vec::new();
    let t = train(&config, &data, None, |s| {
        seen.push((s.epoch, s.epochs));
        if s.epoch == 3 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })
    .unwrap();
    assert_eq!(seen, [(1, 10), (2, 10), (3, 10)]);
    assert_eq!(t.history.stop, Stop::Interrupted);
    assert_eq!(t.history.epochs.len(), 3);
    let png = sous_learned::training_curves_png(&t.history, "test").unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

#[test]
fn bad_data_and_settings_are_refused_with_their_reason() {
    let x = Matrix::new(3, 2, vec![0.0; 6]).unwrap();
    let classes = |labels: Vec<usize>, classes| Targets::Classes { labels, classes };
    assert!(matches!(
        Dataset::new(x.clone(), classes(vec![0, 1, 2], 2)),
        Err(DataError::Label {
            row: 2,
            label: 2,
            classes: 2
        })
    ));
    assert!(matches!(
        Dataset::new(x.clone(), classes(vec![0, 1], 2)),
        Err(DataError::TargetCount { .. })
    ));
    assert!(matches!(
        Dataset::new(x.clone(), classes(vec![0, 0, 0], 1)),
        Err(DataError::Outputs(1))
    ));
    let nan = Matrix::new(1, 2, vec![0.0, f32::NAN]).unwrap();
    assert!(matches!(
        Dataset::new(nan, classes(vec![0], 2)),
        Err(DataError::NonFinite {
            what: "features",
            row: 0,
            col: 1
        })
    ));
    let data = Dataset::new(x, classes(vec![0, 1, 0], 2)).unwrap();
    let err = |c: TrainConfig| train(&c, &data, None, go).unwrap_err();
    assert!(matches!(
        err(TrainConfig {
            dropout: 1.0,
            ..TrainConfig::classifier()
        }),
        TrainError::Config(ConfigError::Dropout(_))
    ));
    assert!(matches!(
        err(TrainConfig {
            hidden: vec![],
            ..TrainConfig::classifier()
        }),
        TrainError::Config(ConfigError::NoHiddenLayer)
    ));
    assert!(matches!(
        err(TrainConfig {
            early_stopping: Some(EarlyStopping {
                patience: 1,
                min_delta: 0.0
            }),
            ..TrainConfig::classifier()
        }),
        TrainError::Config(ConfigError::EarlyStoppingWithoutValidation)
    ));
    assert!(matches!(
        err(TrainConfig::regression()),
        TrainError::Config(ConfigError::KindMismatch { .. })
    ));
    // A constant feature (both are here) is divided by 1, not by a zero std.
    let t = train(
        &TrainConfig {
            epochs: 1,
            ..TrainConfig::classifier()
        },
        &data,
        None,
        go,
    )
    .unwrap();
    assert_eq!(t.mlp.standardizer().std, [1.0, 1.0]);
}

/// A one-node model `y = Relu(x)` with an input of the given element type and an op of our choice.
fn tiny_model(elem_type: pb::tensor_proto::DataType, op: &str) -> Vec<u8> {
    use pb::tensor_shape_proto::{Dimension, dimension::Value};
    let info = |name: &str, elem: pb::tensor_proto::DataType| pb::ValueInfoProto {
        name: name.into(),
        r#type: Some(pb::TypeProto {
            value: Some(pb::type_proto::Value::TensorType(pb::type_proto::Tensor {
                elem_type: elem as i32,
                shape: Some(pb::TensorShapeProto {
                    dim: vec![
                        Dimension {
                            value: Some(Value::DimParam("N".into())),
                            ..Default::default()
                        },
                        Dimension {
                            value: Some(Value::DimValue(3)),
                            ..Default::default()
                        },
                    ],
                }),
            })),
            ..Default::default()
        }),
        ..Default::default()
    };
    pb::ModelProto {
        ir_version: 8,
        opset_import: vec![pb::OperatorSetIdProto {
            domain: String::new(),
            version: 13,
        }],
        graph: Some(pb::GraphProto {
            node: vec![pb::NodeProto {
                op_type: op.into(),
                input: vec!["x".into()],
                output: vec!["y".into()],
                ..Default::default()
            }],
            input: vec![info("x", elem_type)],
            output: vec![info("y", elem_type)],
            ..Default::default()
        }),
        ..Default::default()
    }
    .encode_to_vec()
}

#[test]
fn bad_models_and_batches_are_refused_with_their_reason() {
    use pb::tensor_proto::DataType;
    let good = tiny_model(DataType::Float, "Relu");
    let model = Model::from_bytes(&good).unwrap();
    let out = model
        .predict(&Matrix::from_rows(&[[-1.0f32, 0.0, 2.0]]).unwrap())
        .unwrap();
    assert_eq!(out.as_slice(), [0.0, 0.0, 2.0]);

    let e = |bytes: &[u8]| Model::from_bytes(bytes).unwrap_err();
    assert!(matches!(
        e(b"this is not a protobuf at all \xff\xff\xff"),
        ModelError::Decode(_)
    ));
    assert!(matches!(e(&good[..good.len() / 2]), ModelError::Decode(_)));
    assert!(matches!(e(b""), ModelError::NoGraph));
    match e(&tiny_model(DataType::Float, "FrobnicateV2")) {
        ModelError::UnsupportedOp { op, node, .. } => {
            assert_eq!((op.as_str(), node.as_str()), ("FrobnicateV2", "y"))
        }
        other => panic!("{other}"),
    }
    match e(&tiny_model(DataType::Int64, "Relu")) {
        err @ ModelError::InputType { .. } => assert_eq!(
            err.to_string(),
            "input `x` is of type int64; sous runs models on float (f32) inputs only"
        ),
        other => panic!("{other}"),
    }
    // A Gemm whose weight does not fit its input: decodes, names known ops, and tract refuses it.
    let mut mismatched = pb::ModelProto::decode(good.as_slice()).unwrap();
    let graph = mismatched.graph.as_mut().unwrap();
    graph.node[0] = pb::NodeProto {
        op_type: "Gemm".into(),
        input: vec!["x".into(), "w".into()],
        output: vec!["y".into()],
        ..Default::default()
    };
    graph.initializer.push(pb::TensorProto {
        name: "w".into(),
        dims: vec![5, 4],
        data_type: DataType::Float as i32,
        float_data: vec![0.5; 20],
        ..Default::default()
    });
    assert!(
        matches!(e(&mismatched.encode_to_vec()), ModelError::Build(_)),
        "{}",
        e(&mismatched.encode_to_vec())
    );
    // An initializer that claims 10¹⁰ values and holds one: refused, not allocated.
    let mut claims = mismatched.clone();
    let w = &mut claims.graph.as_mut().unwrap().initializer[0];
    w.dims = vec![100_000, 100_000];
    w.float_data = vec![0.5];
    assert!(matches!(e(&claims.encode_to_vec()), ModelError::Build(_)));
    // External data is refused before tract would look for the file.
    let mut external = mismatched.clone();
    let w = &mut external.graph.as_mut().unwrap().initializer[0];
    w.float_data.clear();
    w.data_location = Some(pb::tensor_proto::DataLocation::External as i32);
    w.external_data = vec![pb::StringStringEntryProto {
        key: "location".into(),
        value: "../../etc/passwd".into(),
    }];
    assert!(matches!(e(&external.encode_to_vec()), ModelError::ExternalData(name) if name == "w"));
    // A missing file names itself.
    let missing = std::path::Path::new("/nonexistent/model.onnx");
    assert!(
        Model::load(missing)
            .unwrap_err()
            .to_string()
            .starts_with("/nonexistent/model.onnx: cannot read")
    );

    // Batches that do not fit.
    let wide = Matrix::from_rows(&[[1.0f32, 2.0, 3.0, 4.0]]).unwrap();
    match model.run(&[&wide]).unwrap_err() {
        err @ ModelError::InputWidth { .. } => assert_eq!(
            err.to_string(),
            "input `x` takes 3 features per row, 4 given"
        ),
        other => panic!("{other}"),
    }
    assert!(matches!(
        model.run(&[]),
        Err(ModelError::InputCount {
            expected: 1,
            found: 0
        })
    ));
    assert!(matches!(
        model.run(&[&Matrix::zeros(0, 3)]),
        Err(ModelError::EmptyBatch(_))
    ));
    let mut named = BTreeMap::new();
    named.insert("z".to_string(), Matrix::zeros(1, 3));
    assert!(matches!(
        model.run_named(&named),
        Err(ModelError::UnknownInput { .. })
    ));
    assert!(matches!(
        model.run_named(&BTreeMap::new()),
        Err(ModelError::MissingInput(_))
    ));
}

#[test]
fn a_network_from_parts_is_checked() {
    let std = Standardizer {
        mean: vec![0.0; 2],
        std: vec![1.0; 2],
    };
    let dense = |i: usize, o: usize| Dense {
        inputs: i,
        outputs: o,
        weight: vec![0.1; i * o],
        bias: vec![0.0; o],
    };
    assert!(
        Mlp::from_parts(
            Kind::Classifier,
            Activation::Sigmoid,
            std.clone(),
            vec![dense(2, 3), dense(3, 2)]
        )
        .is_ok()
    );
    assert!(
        Mlp::from_parts(
            Kind::Classifier,
            Activation::Sigmoid,
            std.clone(),
            vec![dense(2, 3), dense(4, 2)]
        )
        .is_err()
    );
    assert!(
        Mlp::from_parts(
            Kind::Classifier,
            Activation::Sigmoid,
            std.clone(),
            vec![dense(2, 3), dense(3, 1)]
        )
        .is_err()
    );
    let mut nan = dense(3, 2);
    nan.bias[1] = f32::NAN;
    assert!(
        Mlp::from_parts(
            Kind::Regression,
            Activation::Relu,
            std,
            vec![dense(2, 3), nan]
        )
        .is_err()
    );
}

#[test]
fn a_model_can_be_shared_between_threads_and_gives_the_same_answer_each_run() {
    fn send_sync<T: Send + Sync>() {}
    send_sync::<Model>();
    let model =
        std::sync::Arc::new(Model::from_bytes(include_bytes!("fixtures/torch_mlp.onnx")).unwrap());
    let x = Matrix::new(1, 20, (0..20).map(|i| i as f32 / 10.0).collect()).unwrap();
    let first = model.predict(&x).unwrap();
    let handles: Vec<_> = (0..4)
        .map(|_| {
            let (model, x) = (model.clone(), x.clone());
            std::thread::spawn(move || {
                (0..50)
                    .map(|_| model.predict(&x).unwrap())
                    .collect::<Vec<_>>()
            })
        })
        .collect();
    for h in handles {
        assert!(h.join().unwrap().iter().all(|p| *p == first));
    }
    // A failed run (a wrong width) leaves the model usable.
    assert!(model.predict(&Matrix::zeros(1, 3)).is_err());
    assert_eq!(model.predict(&x).unwrap(), first);
}
