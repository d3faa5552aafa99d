//! The learned monitors' costs: one window through an 832-100-100-100-6 classifier in tract (the
//! monitor's per-tick work, batch 1), and one training step of that network (batch 32).

#![allow(
    clippy::unwrap_used,
    reason = "a benchmark's setup fails loudly on an unexpected error"
)]

use criterion::{Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use sous_learned::onnx::{self, FeatureSet, ModelInfo};
use sous_learned::{Dataset, Matrix, Model, Targets, TrainConfig, Trainer};

const FEATURES: usize = 832;
const CLASSES: usize = 6;

fn random_data(rows: usize, seed: u64) -> Dataset {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let x = (0..rows * FEATURES).map(|_| rng.random::<f32>()).collect();
    let labels = (0..rows).map(|_| rng.random_range(0..CLASSES)).collect();
    Dataset::new(
        Matrix::new(rows, FEATURES, x).unwrap(),
        Targets::Classes {
            labels,
            classes: CLASSES,
        },
    )
    .unwrap()
}

fn slicenet() -> Vec<u8> {
    // Weights as initialised (one epoch on a few rows): inference costs the same for any values.
    let data = random_data(64, 1);
    let config = TrainConfig {
        epochs: 1,
        ..TrainConfig::classifier()
    };
    let mlp = sous_learned::train(
        &config,
        &data,
        None,
        |_| std::ops::ControlFlow::Continue(()),
    )
    .unwrap()
    .mlp;
    let info = ModelInfo {
        feature_set: FeatureSet {
            name: "bench".into(),
            columns: None,
            count: FEATURES,
        },
        output_names: (0..CLASSES).map(|c| format!("class{c}")).collect(),
        training_data_hash: data.content_hash(),
        command: "cargo bench".into(),
        seed: 0,
    };
    onnx::export(&mlp, &info).unwrap()
}

fn inference(c: &mut Criterion) {
    let model = Model::from_bytes(&slicenet()).unwrap();
    let window = random_data(1, 2).features().clone();
    c.bench_function("tract 832-100-100-100-6 batch 1", |b| {
        b.iter(|| model.run(&[std::hint::black_box(&window)]).unwrap())
    });
}

fn training_step(c: &mut Criterion) {
    let data = random_data(1024, 3);
    let config = TrainConfig::classifier();
    let mut trainer = Trainer::new(&config, &data).unwrap();
    let mut start = 0;
    c.bench_function("train step 832-100-100-100-6 batch 32", |b| {
        b.iter(|| {
            let rows: Vec<usize> = (start..start + 32).collect();
            start = (start + 32) % (1024 - 32);
            trainer.step(&rows)
        })
    });
}

criterion_group!(benches, inference, training_step);
criterion_main!(benches);
