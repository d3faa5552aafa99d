//! The learned monitors' models: the paper's MLP and its trainer, ONNX export, and ONNX models run
//! by tract.
//!
//! The paper (Zhang, Sharma, Veloso, Kroemer, Humanoids 2019) detects contact events with a learned
//! classifier (SliceNet: in air, hitting the board, hitting the food, scraping the food, slicing,
//! scraping the board), recognises the food with another (FoodNet), and in a variant regresses the
//! slicing DMP's φ directly. All three are the same small fully connected network. This crate
//! trains it ([`train()`]), writes it as ONNX ([`onnx::export`]), and loads and runs any ONNX model,
//! its own or a PyTorch export, through tract-onnx ([`Model`]). The monitor nodes that run a model
//! during a cut will live here too.
//!
//! # The network
//!
//! ```text
//! features ─ (x − mean) / std ─ [Dense(100) ─ σ] ─ [Dense(100) ─ σ] ─ Dropout ─ [Dense(100) ─ σ] ─ Dense(C) ─ softmax
//! ```
//!
//! * **Standardisation** per feature, its mean and (population) standard deviation fitted on the
//!   training rows; a feature whose standard deviation is below 1e-6 is divided by 1, not by a tiny
//!   number ([`Standardizer::STD_FLOOR`]). It is part of the exported graph, so a caller passes raw
//!   features.
//! * **Hidden layers** 3 × 100 by default (the paper's), configurable.
//! * **Activation**: sigmoid for the classifiers, ReLU for the φ regression (the paper's).
//! * **Dropout**: one layer, before the last hidden layer (the paper's placement), rate 0.2 by
//!   default. The paper gives no rate. 0.2 is the usual rate for dense layers in Keras's examples. It
//!   regularises a little without slowing a 50-epoch run of a net this small. (0.5, Srivastava et
//!   al.'s rate for hidden units, works for nets much wider than 100 units.) It is Keras's inverted
//!   dropout: kept units are scaled by 1/(1 − rate) while training and nothing happens at
//!   inference, so the exported graph has no Dropout node.
//! * **Head**: softmax with categorical cross-entropy for a classifier; linear with mean squared
//!   error for the regression.
//!
//! # Training, with Keras's defaults where the paper is silent
//!
//! The paper names Adam, cross-entropy and 50 epochs and no framework. The rest are Keras's defaults:
//! Glorot-uniform weights and zero biases; Adam with learning rate 1e-3, β₁ 0.9, β₂ 0.999, ε 1e-7 (in
//! Keras's update form, ε added to the uncorrected √v); batches of 32, the last one of an epoch
//! smaller; a fresh shuffle every epoch. The cross-entropy reported clips probabilities at 1e-7 as
//! Keras does. [`TrainConfig::classifier`] and [`TrainConfig::regression`] hold these values.
//!
//! A validation set is optional ([`Dataset::split_validation`] takes a seeded random fraction).
//! With it, the history has validation loss and accuracy (or MAE) per epoch, and
//! [`EarlyStopping`] can end the run when the validation loss stops improving and restore the best
//! epoch's weights (Keras's `restore_best_weights=True`). A progress callback sees every epoch and
//! can stop the run. [`training_curves_png`] draws the history.
//!
//! Training is **deterministic for a seed**: the same seed and data give the same weights bit for bit,
//! and so the same ONNX bytes, on one machine. The trainer is hand-written on single-threaded
//! `matrixmultiply` GEMM and draws its initial weights, its shuffles and its dropout masks from three
//! xoshiro256++ streams of the seed. A different CPU may choose a different GEMM kernel (AVX-512,
//! AVX2 with FMA or without), whose rounding differs in the last bits.
//!
//! # The ONNX layout
//!
//! IR 8, opset 13, producer `sous`. One input `features` `[N, F]` (`float`, `N` symbolic), one output:
//! `probabilities` `[N, C]` for a classifier, `phi` `[N, K]` for the regression. Nodes:
//! `Sub(mean)`, `Div(std)`, then `Gemm(transB=1)` and `Sigmoid` or `Relu` per hidden layer, a last
//! `Gemm`, and `Softmax(axis=-1)` for a classifier. Weights are initializers in PyTorch's `[out, in]`
//! layout. `metadata_props`:
//!
//! | key | value |
//! |---|---|
//! | `sous.kind` | `classifier` or `regression` |
//! | `sous.feature_set` | JSON `{"name": …, "columns": [...], "count": F}` (columns when known) |
//! | `sous.class_names` | a classifier's class names, JSON list in output order |
//! | `sous.output_names` | a regression's output names, JSON list |
//! | `sous.training_data_hash` | the caller's fingerprint of the data, e.g. [`Dataset::content_hash`] (FNV-1a 64) |
//! | `sous.command` | the command that trained it |
//! | `sous.seed` | the training seed |
//!
//! # Example
//!
//! ```
//! use sous_learned::{Dataset, Matrix, Model, TrainConfig, Targets, onnx, train};
//!
//! // Two classes told apart by the sign of the first feature.
//! let rows: Vec<[f32; 2]> = (0..64).map(|i| [if i % 2 == 0 { 1.0 } else { -1.0 }, i as f32 / 64.0]).collect();
//! let labels = (0..64).map(|i| i % 2).collect();
//! let data = Dataset::new(Matrix::from_rows(&rows)?, Targets::Classes { labels, classes: 2 })?;
//! let config = TrainConfig { hidden: vec![8], epochs: 5, seed: 7, ..TrainConfig::classifier() };
//! let trained = train(&config, &data, None, |_| std::ops::ControlFlow::Continue(()))?;
//! let info = onnx::ModelInfo {
//!     feature_set: onnx::FeatureSet { name: "demo".into(), columns: None, count: 2 },
//!     output_names: vec!["negative".into(), "positive".into()],
//!     training_data_hash: data.content_hash(),
//!     command: "doctest".into(),
//!     seed: 7,
//! };
//! let model = Model::from_bytes(&onnx::export(&trained.mlp, &info)?)?;
//! model.expect_inputs(2)?;
//! model.expect_classes(&["negative", "positive"])?;
//! let p = model.predict(&Matrix::from_rows(&[[1.0f32, 0.5]])?)?;
//! assert_eq!(p.cols(), 2);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # Limitations
//!
//! * [`Model`] runs models whose inputs are `float` tensors of rank 2 (`[N, F]`); models with other
//!   inputs load for inspection only if tract can compile them, and are refused otherwise.
//! * Tensors stored outside the model file (ONNX external data) are refused.
//! * Bit-for-bit determinism holds on one machine, not across CPUs with different SIMD.

mod curves;
mod gemm;
mod matrix;
pub mod mlp;
pub mod model;
pub mod onnx;
pub mod train;

pub use curves::{PlotError, training_curves_png};
pub use matrix::{Matrix, MatrixError};
pub use mlp::{Activation, Dense, Kind, Mlp, ShapeError, Standardizer};
pub use model::{Dim, Header, MAX_MODEL_BYTES, Model, ModelError, Output, TensorInfo};
pub use train::{
    ConfigError, DataError, Dataset, EarlyStopping, EpochStats, History, Metric, Stop, Targets,
    TrainConfig, TrainError, Trained, Trainer, train,
};
