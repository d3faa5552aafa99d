//! Trains the paper's classifier (832-100-100-100-6, sigmoid, dropout before the last hidden
//! layer, Adam, batch 32) on a dataset from a file and prints how long the epochs took, for
//! `bench/train_side_by_side.py`, which trains the same network on the same data in PyTorch.
//!
//! ```text
//! cargo run --release -p sous-learned --example train_bench -- DATA.bin EPOCHS [DROPOUT] [SEED] [OUT.onnx]
//! ```
//!
//! With `OUT.onnx` the trained network is also written as ONNX (what
//! `monitors/learned/tests/fixtures/check_sous_model.py` checks with onnx and onnxruntime).
//!
//! `DATA.bin`: little-endian u32 rows, u32 features, u32 classes, then rows × features f32
//! features (row-major), then rows u32 labels. Prints one JSON line:
//! `{"seconds": …, "epochs": …, "steps": …, "step_us": …, "final_loss": …}`. The time covers the
//! epochs only (not reading the file or fitting the standardisation), as the Python side's does.

use std::time::Instant;

use sous_learned::onnx::{self, FeatureSet, ModelInfo};
use sous_learned::{Dataset, Matrix, Targets, TrainConfig, Trainer};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [path, epochs, rest @ ..] = args.as_slice() else {
        return Err("usage: train_bench DATA.bin EPOCHS [DROPOUT] [SEED] [OUT.onnx]".into());
    };
    let epochs: usize = epochs.parse()?;
    let dropout: f32 = rest.first().map_or(Ok(0.2), |s| s.parse())?;
    let seed: u64 = rest.get(1).map_or(Ok(0), |s| s.parse())?;
    let bytes = std::fs::read(path)?;
    let word = |i: usize| -> Result<u32, Box<dyn std::error::Error>> {
        let b = bytes
            .get(4 * i..4 * i + 4)
            .ok_or("the data file is truncated")?;
        Ok(u32::from_le_bytes(b.try_into()?))
    };
    let (rows, features, classes) = (word(0)? as usize, word(1)? as usize, word(2)? as usize);
    let x = (0..rows * features)
        .map(|i| word(3 + i).map(f32::from_bits))
        .collect::<Result<Vec<_>, _>>()?;
    let labels = (0..rows)
        .map(|i| word(3 + rows * features + i).map(|l| l as usize))
        .collect::<Result<Vec<_>, _>>()?;
    let data = Dataset::new(
        Matrix::new(rows, features, x)?,
        Targets::Classes { labels, classes },
    )?;
    let config = TrainConfig {
        epochs,
        dropout,
        seed,
        ..TrainConfig::classifier()
    };
    let mut trainer = Trainer::new(&config, &data)?;
    let start = Instant::now();
    let mut loss = f32::NAN;
    for _ in 0..epochs {
        loss = trainer.epoch().0;
    }
    let seconds = start.elapsed().as_secs_f64();
    let steps = epochs * rows.div_ceil(config.batch_size);
    println!(
        "{{\"seconds\": {seconds:.4}, \"epochs\": {epochs}, \"steps\": {steps}, \"step_us\": {:.1}, \"final_loss\": {loss}}}",
        seconds * 1e6 / steps as f64
    );
    if let Some(out) = rest.get(2) {
        let mlp = trainer.into_mlp();
        let info = ModelInfo {
            feature_set: FeatureSet {
                name: "random".into(),
                columns: None,
                count: features,
            },
            output_names: (0..classes).map(|c| format!("class{c}")).collect(),
            training_data_hash: data.content_hash(),
            command: format!("train_bench {}", args.join(" ")),
            seed,
        };
        std::fs::write(out, onnx::export(&mlp, &info)?)?;
    }
    Ok(())
}
