//! The trainer: mini-batch Adam on the paper's MLP, deterministic for a seed.
//!
//! One run is fixed by its [`TrainConfig`] (including the seed) and its data: the weights'
//! initialisation, each epoch's shuffle and each dropout mask come from three xoshiro256++ streams
//! of that seed, the matrix products from single-threaded `matrixmultiply`, and every sum runs in
//! a fixed order, so two runs on one machine give the same weights bit for bit. (Another CPU may
//! pick another GEMM kernel, with FMA or without, and round differently.)

use std::ops::ControlFlow;

use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::gemm::{self, View};
use crate::matrix::Matrix;
use crate::mlp::{Activation, Dense, Kind, Mlp, Standardizer, softmax_rows};

/// How to train. [`TrainConfig::classifier`] and [`TrainConfig::regression`] give the paper's
/// network with Keras's defaults where the paper is silent (see the crate's documentation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Classifier (softmax, cross-entropy) or regression (linear, mean squared error).
    pub kind: Kind,
    /// Hidden layer widths, first to last (the paper: 3 × 100).
    pub hidden: Vec<usize>,
    /// The hidden layers' activation (the paper: sigmoid for the classifiers, ReLU for φ).
    pub activation: Activation,
    /// The rate of the one dropout layer before the last hidden layer, in [0, 1); 0 disables it.
    pub dropout: f32,
    /// Adam's learning rate.
    pub learning_rate: f32,
    /// Adam's first-moment decay.
    pub beta1: f32,
    /// Adam's second-moment decay.
    pub beta2: f32,
    /// Adam's ε (Keras's 1e-7; PyTorch's default is 1e-8).
    pub epsilon: f32,
    /// Rows per mini-batch; the last batch of an epoch may be smaller.
    pub batch_size: usize,
    /// Passes over the training data (fewer when early stopping ends the run).
    pub epochs: usize,
    /// The seed of the initialisation, the shuffles and the dropout masks.
    pub seed: u64,
    /// Stop when the validation loss has not improved for a while, and keep the best epoch's
    /// weights. Needs validation data.
    pub early_stopping: Option<EarlyStopping>,
}

/// Keras's `EarlyStopping(monitor="val_loss", restore_best_weights=True)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EarlyStopping {
    /// Epochs without an improvement of the validation loss after which training stops.
    pub patience: usize,
    /// The least decrease of the validation loss that counts as an improvement.
    pub min_delta: f32,
}

impl TrainConfig {
    /// The paper's classifier (SliceNet, FoodNet): 3 × 100 sigmoid units, dropout 0.2 before the
    /// last hidden layer, softmax, cross-entropy, Adam (1e-3, 0.9, 0.999, 1e-7), batch 32, 50 epochs.
    pub fn classifier() -> Self {
        Self::paper(Kind::Classifier)
    }

    /// The paper's φ regression: as [`TrainConfig::classifier`] with ReLU units, a linear head and
    /// mean squared error.
    pub fn regression() -> Self {
        Self::paper(Kind::Regression)
    }

    fn paper(kind: Kind) -> Self {
        TrainConfig {
            kind,
            hidden: vec![100, 100, 100],
            activation: kind.paper_activation(),
            dropout: 0.2,
            learning_rate: 1e-3,
            beta1: 0.9,
            beta2: 0.999,
            epsilon: 1e-7,
            batch_size: 32,
            epochs: 50,
            seed: 0,
            early_stopping: None,
        }
    }

    fn check(&self) -> Result<(), ConfigError> {
        if self.hidden.is_empty() {
            return Err(ConfigError::NoHiddenLayer);
        }
        if let Some(i) = self.hidden.iter().position(|&w| w == 0) {
            return Err(ConfigError::ZeroWidth(i));
        }
        if !(0.0..1.0).contains(&self.dropout) {
            return Err(ConfigError::Dropout(self.dropout));
        }
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0) {
            return Err(ConfigError::LearningRate(self.learning_rate));
        }
        for (name, b) in [("beta1", self.beta1), ("beta2", self.beta2)] {
            if !(0.0..1.0).contains(&b) {
                return Err(ConfigError::Beta(name, b));
            }
        }
        if !(self.epsilon.is_finite() && self.epsilon > 0.0) {
            return Err(ConfigError::Epsilon(self.epsilon));
        }
        if self.batch_size == 0 {
            return Err(ConfigError::BatchSize);
        }
        if self.epochs == 0 {
            return Err(ConfigError::Epochs);
        }
        if let Some(es) = self.early_stopping
            && !(es.min_delta.is_finite() && es.min_delta >= 0.0)
        {
            return Err(ConfigError::MinDelta(es.min_delta));
        }
        Ok(())
    }
}

/// A setting of [`TrainConfig`] out of its range.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// `hidden` is empty.
    #[error("the network needs at least one hidden layer")]
    NoHiddenLayer,
    /// A hidden width is 0.
    #[error("hidden layer {0} has width 0")]
    ZeroWidth(usize),
    /// The dropout rate is outside [0, 1).
    #[error("the dropout rate must be in [0, 1), not {0}")]
    Dropout(f32),
    /// The learning rate is not a positive number.
    #[error("the learning rate must be positive, not {0}")]
    LearningRate(f32),
    /// β₁ or β₂ outside [0, 1).
    #[error("{0} must be in [0, 1), not {1}")]
    Beta(&'static str, f32),
    /// ε is not a positive number.
    #[error("Adam's epsilon must be positive, not {0}")]
    Epsilon(f32),
    /// The batch size is 0.
    #[error("the batch size must be at least 1")]
    BatchSize,
    /// The number of epochs is 0.
    #[error("the number of epochs must be at least 1")]
    Epochs,
    /// Early stopping's `min_delta` is negative or not finite.
    #[error("early stopping's min_delta must be a number ≥ 0, not {0}")]
    MinDelta(f32),
    /// Early stopping was asked for without validation data to watch.
    #[error("early stopping watches the validation loss: give validation data")]
    EarlyStoppingWithoutValidation,
    /// The targets are for the other kind of network.
    #[error("a {config} is configured, but the targets are for a {targets}")]
    KindMismatch {
        /// The configured kind.
        config: &'static str,
        /// The kind the targets suit.
        targets: &'static str,
    },
}

/// What a network is trained to output for each row.
#[derive(Debug, Clone, PartialEq)]
pub enum Targets {
    /// A class index per row, for a classifier.
    Classes {
        /// One label per row, each below `classes`.
        labels: Vec<usize>,
        /// The number of classes (the softmax's width); a class may have no row.
        classes: usize,
    },
    /// Target values per row, for a regression: one row per row of the features.
    Values(Matrix),
}

impl Targets {
    fn kind(&self) -> Kind {
        match self {
            Targets::Classes { .. } => Kind::Classifier,
            Targets::Values(_) => Kind::Regression,
        }
    }

    /// The output width the network needs.
    pub fn width(&self) -> usize {
        match self {
            Targets::Classes { classes, .. } => *classes,
            Targets::Values(v) => v.cols(),
        }
    }

    fn select(&self, rows: &[usize]) -> Targets {
        match self {
            Targets::Classes { labels, classes } => Targets::Classes {
                labels: rows.iter().map(|&r| labels[r]).collect(),
                classes: *classes,
            },
            Targets::Values(v) => Targets::Values(v.select_rows(rows)),
        }
    }
}

/// Data that cannot be trained on.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum DataError {
    /// No rows, or rows of no features.
    #[error("the data has {rows} rows of {cols} features; training needs at least one of each")]
    Empty {
        /// Rows.
        rows: usize,
        /// Features.
        cols: usize,
    },
    /// The number of targets differs from the number of rows.
    #[error("{rows} rows of features but {targets} targets")]
    TargetCount {
        /// Feature rows.
        rows: usize,
        /// Target rows.
        targets: usize,
    },
    /// A label is not below the number of classes.
    #[error("row {row}: label {label} is not below the number of classes, {classes}")]
    Label {
        /// The row.
        row: usize,
        /// Its label.
        label: usize,
        /// The number of classes.
        classes: usize,
    },
    /// Fewer than two classes, or regression targets of no columns.
    #[error(
        "the targets have {0} outputs; a classifier needs 2 classes or more, a regression 1 value or more"
    )]
    Outputs(usize),
    /// A feature or target is NaN or infinite.
    #[error("{what} row {row}, column {col} is not a finite number")]
    NonFinite {
        /// `features` or `targets`.
        what: &'static str,
        /// The row.
        row: usize,
        /// The column.
        col: usize,
    },
    /// The validation fraction is outside (0, 1) or leaves one side empty.
    #[error(
        "a validation fraction of {fraction} of {rows} rows leaves no training or no validation row"
    )]
    Split {
        /// The fraction asked for.
        fraction: f32,
        /// The rows there are.
        rows: usize,
    },
    /// Validation data whose width differs from the training data's.
    #[error(
        "the validation data has {found} features and {found_outputs} outputs, the training data {expected} and {expected_outputs}"
    )]
    ValidationShape {
        /// Training features.
        expected: usize,
        /// Validation features.
        found: usize,
        /// Training outputs.
        expected_outputs: usize,
        /// Validation outputs.
        found_outputs: usize,
    },
}

/// Features and their targets, checked: sizes agree, values finite, labels in range.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    x: Matrix,
    y: Targets,
}

impl Dataset {
    /// Checks and pairs features with targets.
    pub fn new(x: Matrix, y: Targets) -> Result<Self, DataError> {
        if x.rows() == 0 || x.cols() == 0 {
            return Err(DataError::Empty {
                rows: x.rows(),
                cols: x.cols(),
            });
        }
        if let Some((row, col)) = x.first_non_finite() {
            return Err(DataError::NonFinite {
                what: "features",
                row,
                col,
            });
        }
        match &y {
            Targets::Classes { labels, classes } => {
                if labels.len() != x.rows() {
                    return Err(DataError::TargetCount {
                        rows: x.rows(),
                        targets: labels.len(),
                    });
                }
                if *classes < 2 {
                    return Err(DataError::Outputs(*classes));
                }
                if let Some(row) = labels.iter().position(|l| l >= classes) {
                    return Err(DataError::Label {
                        row,
                        label: labels[row],
                        classes: *classes,
                    });
                }
            }
            Targets::Values(v) => {
                if v.rows() != x.rows() {
                    return Err(DataError::TargetCount {
                        rows: x.rows(),
                        targets: v.rows(),
                    });
                }
                if v.cols() == 0 {
                    return Err(DataError::Outputs(0));
                }
                if let Some((row, col)) = v.first_non_finite() {
                    return Err(DataError::NonFinite {
                        what: "targets",
                        row,
                        col,
                    });
                }
            }
        }
        Ok(Dataset { x, y })
    }

    /// The features.
    pub fn features(&self) -> &Matrix {
        &self.x
    }

    /// The targets.
    pub fn targets(&self) -> &Targets {
        &self.y
    }

    /// Rows.
    pub fn len(&self) -> usize {
        self.x.rows()
    }

    /// Never true: a dataset has at least one row.
    pub fn is_empty(&self) -> bool {
        self.x.rows() == 0
    }

    /// Splits off `fraction` of the rows, chosen by a seeded shuffle, as validation data:
    /// `(training, validation)`. (Keras's `validation_split` takes the last rows unshuffled, which
    /// for data stored recording by recording would validate on the last foods only.)
    pub fn split_validation(
        &self,
        fraction: f32,
        seed: u64,
    ) -> Result<(Dataset, Dataset), DataError> {
        let n = self.len();
        let bad = DataError::Split { fraction, rows: n };
        if !(fraction > 0.0 && fraction < 1.0) {
            return Err(bad);
        }
        let val = ((n as f64) * f64::from(fraction)).round() as usize;
        if val == 0 || val >= n {
            return Err(bad);
        }
        let mut order: Vec<usize> = (0..n).collect();
        shuffle(&mut order, &mut Xoshiro256PlusPlus::seed_from_u64(seed));
        let (train, valid) = order.split_at(n - val);
        Ok((self.select_rows(train), self.select_rows(valid)))
    }

    /// The rows `rows` (indices below [`Dataset::len`], in that order), features and targets
    /// together: a validation set chosen by the caller (held-out seeds, say).
    pub fn select_rows(&self, rows: &[usize]) -> Dataset {
        Dataset {
            x: self.x.select_rows(rows),
            y: self.y.select(rows),
        }
    }

    /// A fingerprint of the data for `sous.training_data_hash`: 64-bit FNV-1a over the shape and
    /// the little-endian bytes of the features and targets, as `fnv1a64:` and 16 hex digits. (No
    /// cryptographic hash is among sous's dependencies; this one tells datasets apart, it does not
    /// resist forgery.)
    pub fn content_hash(&self) -> String {
        let mut h = Fnv1a64::new();
        h.u64(self.x.rows() as u64);
        h.u64(self.x.cols() as u64);
        self.x
            .as_slice()
            .iter()
            .for_each(|v| h.bytes(&v.to_le_bytes()));
        match &self.y {
            Targets::Classes { labels, classes } => {
                h.bytes(b"classes");
                h.u64(*classes as u64);
                labels.iter().for_each(|&l| h.u64(l as u64));
            }
            Targets::Values(v) => {
                h.bytes(b"values");
                h.u64(v.cols() as u64);
                v.as_slice().iter().for_each(|x| h.bytes(&x.to_le_bytes()));
            }
        }
        format!("fnv1a64:{:016x}", h.0)
    }
}

/// 64-bit FNV-1a (Fowler, Noll, Vo): offset basis 0xcbf29ce484222325, prime 0x100000001b3.
struct Fnv1a64(u64);

impl Fnv1a64 {
    fn new() -> Self {
        Fnv1a64(0xcbf2_9ce4_8422_2325)
    }

    fn bytes(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    fn u64(&mut self, v: u64) {
        self.bytes(&v.to_le_bytes());
    }
}

/// Fisher–Yates, from the last position down, each swap partner drawn uniformly.
fn shuffle(order: &mut [usize], rng: &mut Xoshiro256PlusPlus) {
    for i in (1..order.len()).rev() {
        let j = rng.random_range(0..=i);
        order.swap(i, j);
    }
}

/// Why training stopped or did not start.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum TrainError {
    /// A setting out of range.
    #[error("training settings: {0}")]
    Config(#[from] ConfigError),
    /// Data that cannot be trained on.
    #[error("training data: {0}")]
    Data(#[from] DataError),
    /// The loss became NaN or infinite (a learning rate too high for the data, for example).
    #[error("training diverged in epoch {epoch}: the loss is {loss}")]
    Diverged {
        /// The epoch, from 1.
        epoch: usize,
        /// The loss reached.
        loss: f32,
    },
}

/// The figure reported next to the loss: accuracy for a classifier, mean absolute error for a
/// regression.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Metric {
    /// The fraction of rows whose most probable class is their label.
    Accuracy,
    /// The mean absolute difference between prediction and target, over rows and outputs.
    Mae,
}

impl Metric {
    /// `accuracy` or `MAE`.
    pub fn label(self) -> &'static str {
        match self {
            Metric::Accuracy => "accuracy",
            Metric::Mae => "MAE",
        }
    }
}

/// One epoch's figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpochStats {
    /// The epoch, from 1.
    pub epoch: usize,
    /// The epochs configured.
    pub epochs: usize,
    /// The mean loss over the epoch's batches, as Keras reports it: in training mode, dropout on,
    /// while the weights move.
    pub train_loss: f32,
    /// The [`Metric`] over the same batches.
    pub train_metric: f32,
    /// The loss on the validation data after the epoch (inference mode).
    pub val_loss: Option<f32>,
    /// The [`Metric`] on the validation data.
    pub val_metric: Option<f32>,
}

/// Why a run ended before its last epoch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stop {
    /// Every configured epoch ran.
    Completed,
    /// Early stopping: the validation loss stopped improving.
    EarlyStopping,
    /// The progress callback asked to stop.
    Interrupted,
}

/// The figures of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct History {
    /// What `train_metric` and `val_metric` measure.
    pub metric: Metric,
    /// One entry per epoch run.
    pub epochs: Vec<EpochStats>,
    /// With early stopping: the epoch (from 1) whose weights the network has, the one of least
    /// validation loss.
    pub best_epoch: Option<usize>,
    /// Why the run ended.
    pub stop: Stop,
}

/// A trained network and how its training went.
#[derive(Debug, Clone, PartialEq)]
pub struct Trained {
    /// The network.
    pub mlp: Mlp,
    /// Per-epoch figures.
    pub history: History,
}

/// Trains a network on `data`, watching `validation` if given; `progress` is called after every
/// epoch and may stop the run by returning [`ControlFlow::Break`].
pub fn train(
    config: &TrainConfig,
    data: &Dataset,
    validation: Option<&Dataset>,
    mut progress: impl FnMut(&EpochStats) -> ControlFlow<()>,
) -> Result<Trained, TrainError> {
    let mut trainer = Trainer::new(config, data)?;
    let validation = match validation {
        Some(v) => {
            let (f, o) = (data.x.cols(), data.y.width());
            if v.x.cols() != f || v.y.width() != o || v.y.kind() != data.y.kind() {
                return Err(DataError::ValidationShape {
                    expected: f,
                    found: v.x.cols(),
                    expected_outputs: o,
                    found_outputs: v.y.width(),
                }
                .into());
            }
            Some((trainer.mlp.standardizer().apply(&v.x), &v.y))
        }
        None if config.early_stopping.is_some() => {
            return Err(ConfigError::EarlyStoppingWithoutValidation.into());
        }
        None => None,
    };
    let mut history = History {
        metric: metric_of(config.kind),
        epochs: Vec::with_capacity(config.epochs),
        best_epoch: None,
        stop: Stop::Completed,
    };
    let mut best: Option<(f32, Vec<Dense>)> = None;
    let mut waited = 0;
    for epoch in 1..=config.epochs {
        let (train_loss, train_metric) = trainer.epoch();
        if !train_loss.is_finite() {
            return Err(TrainError::Diverged {
                epoch,
                loss: train_loss,
            });
        }
        let (val_loss, val_metric) = match &validation {
            Some((x, y)) => {
                let (l, m) = evaluate(&trainer.mlp, x, y);
                (Some(l), Some(m))
            }
            None => (None, None),
        };
        let stats = EpochStats {
            epoch,
            epochs: config.epochs,
            train_loss,
            train_metric,
            val_loss,
            val_metric,
        };
        history.epochs.push(stats);
        let mut stop = None;
        if let (Some(es), Some(loss)) = (config.early_stopping, val_loss) {
            // Keras: the first epoch always improves on +∞; later ones must beat the best by
            // min_delta. A NaN validation loss never improves.
            let improved =
                !loss.is_nan() && best.as_ref().is_none_or(|(b, _)| loss < b - es.min_delta);
            if improved {
                best = Some((loss, trainer.mlp.layers().to_vec()));
                history.best_epoch = Some(epoch);
                waited = 0;
            } else {
                waited += 1;
                if waited >= es.patience {
                    stop = Some(Stop::EarlyStopping);
                }
            }
        }
        if progress(&stats).is_break() {
            stop = stop.or(Some(Stop::Interrupted));
        }
        if let Some(s) = stop {
            history.stop = s;
            break;
        }
    }
    let mut mlp = trainer.into_mlp();
    if let Some((_, layers)) = best {
        mlp.set_layers(layers);
    }
    Ok(Trained { mlp, history })
}

fn metric_of(kind: Kind) -> Metric {
    match kind {
        Kind::Classifier => Metric::Accuracy,
        Kind::Regression => Metric::Mae,
    }
}

/// Loss and metric of `mlp` on standardised features `x`, in inference mode, in chunks so that a
/// large validation set needs no large buffers.
fn evaluate(mlp: &Mlp, x: &Matrix, y: &Targets) -> (f32, f32) {
    const CHUNK: usize = 1024;
    let mut ws = Workspace::new(mlp, CHUNK.min(x.rows()), 0.0);
    let (mut loss, mut metric) = (0f64, 0f64);
    let mut rows: Vec<usize> = Vec::with_capacity(CHUNK);
    for start in (0..x.rows()).step_by(CHUNK) {
        rows.clear();
        rows.extend(start..(start + CHUNK).min(x.rows()));
        ws.load(x, y, &rows);
        ws.forward(mlp, None);
        let (l, m) = ws.loss(mlp.kind());
        loss += f64::from(l);
        metric += f64::from(m);
    }
    let n = x.rows().max(1) as f64;
    let outputs = match mlp.kind() {
        Kind::Classifier => 1.0,
        Kind::Regression => mlp.outputs() as f64,
    };
    (
        (loss / (n * outputs)) as f32,
        (metric / (n * outputs)) as f32,
    )
}

/// The buffers of one batch: inputs, activations, dropout mask, targets and deltas.
#[derive(Debug)]
struct Workspace {
    rows: usize,
    outputs: usize,
    /// `acts[0]`: the batch's standardised features; `acts[l + 1]`: layer `l`'s output (hidden
    /// activations before dropout, then the probabilities or values).
    acts: Vec<Vec<f32>>,
    /// The input of the last hidden layer after dropout, and the mask that made it (0, or
    /// 1 / (1 − rate) for a kept unit).
    dropped: Vec<f32>,
    mask: Vec<f32>,
    /// The targets of the batch: one-hot rows for a classifier, values for a regression.
    target: Vec<f32>,
    labels: Vec<usize>,
    delta: Vec<f32>,
    delta_prev: Vec<f32>,
}

impl Workspace {
    fn new(mlp: &Mlp, batch: usize, dropout: f32) -> Self {
        let widths: Vec<usize> = std::iter::once(mlp.inputs())
            .chain(mlp.layers().iter().map(|l| l.outputs))
            .collect();
        let widest = widths.iter().copied().max().unwrap_or(0);
        let dropped_width = if dropout > 0.0 {
            widths[widths.len() - 3]
        } else {
            0
        };
        Workspace {
            rows: 0,
            outputs: mlp.outputs(),
            acts: widths.iter().map(|w| vec![0.0; batch * w]).collect(),
            dropped: vec![0.0; batch * dropped_width],
            mask: vec![0.0; batch * dropped_width],
            target: vec![0.0; batch * mlp.outputs()],
            labels: Vec::with_capacity(batch),
            delta: vec![0.0; batch * widest],
            delta_prev: vec![0.0; batch * widest],
        }
    }

    /// Copies the rows of `x` and their targets into the batch buffers.
    fn load(&mut self, x: &Matrix, y: &Targets, rows: &[usize]) {
        let f = x.cols();
        self.rows = rows.len();
        for (dst, &r) in self.acts[0].chunks_mut(f).zip(rows) {
            dst.copy_from_slice(x.row(r));
        }
        self.labels.clear();
        match y {
            Targets::Classes { labels, classes } => {
                self.target[..rows.len() * classes].fill(0.0);
                for (i, &r) in rows.iter().enumerate() {
                    self.target[i * classes + labels[r]] = 1.0;
                    self.labels.push(labels[r]);
                }
            }
            Targets::Values(v) => {
                let o = v.cols();
                for (dst, &r) in self.target.chunks_mut(o).zip(rows) {
                    dst.copy_from_slice(v.row(r));
                }
            }
        }
    }

    /// The index of the layer whose input is dropped out: the last hidden layer.
    fn dropout_layer(mlp: &Mlp) -> usize {
        mlp.layers().len() - 2
    }

    /// The forward pass; with `dropout` (rate and mask stream) in training mode.
    fn forward(&mut self, mlp: &Mlp, dropout: Option<(f32, &mut Xoshiro256PlusPlus)>) {
        let rows = self.rows;
        let layers = mlp.layers();
        let last = layers.len() - 1;
        let drop_at = Self::dropout_layer(mlp);
        let mut dropout = dropout;
        for (l, layer) in layers.iter().enumerate() {
            let (before, after) = self.acts.split_at_mut(l + 1);
            let mut input: &[f32] = &before[l];
            if l == drop_at
                && let Some((rate, rng)) = dropout.as_mut()
            {
                let n = rows * layer.inputs;
                let keep = 1.0 / (1.0 - *rate);
                for ((d, m), &a) in self.dropped[..n]
                    .iter_mut()
                    .zip(&mut self.mask[..n])
                    .zip(&input[..n])
                {
                    *m = if rng.random::<f32>() < *rate {
                        0.0
                    } else {
                        keep
                    };
                    *d = a * *m;
                }
                input = &self.dropped;
            }
            let out = &mut after[0];
            layer.forward(input, rows, out);
            let out = &mut out[..rows * layer.outputs];
            if l < last {
                mlp.activation().apply(out);
            } else if mlp.kind() == Kind::Classifier {
                softmax_rows(out, layer.outputs);
            }
        }
    }

    /// The batch's summed loss and summed metric (correct rows, or absolute errors), and the
    /// output layer's delta (∂ mean loss / ∂ pre-activation) in `delta`.
    fn loss(&mut self, kind: Kind) -> (f32, f32) {
        let rows = self.rows;
        let Some(out) = self.acts.last() else {
            return (0.0, 0.0);
        };
        let width = self.outputs;
        let n = rows * width;
        let (out, target) = (&out[..n], &self.target[..n]);
        let (mut loss, mut metric) = (0f32, 0f32);
        match kind {
            Kind::Classifier => {
                // Softmax with cross-entropy: the delta is (p − y) / batch. The loss clips p at
                // 1e-7 as Keras does, so a confident mistake costs at most −ln 1e-7 ≈ 16.
                let scale = 1.0 / rows as f32;
                for (i, ((p, t), d)) in out
                    .chunks(width)
                    .zip(target.chunks(width))
                    .zip(self.delta.chunks_mut(width))
                    .enumerate()
                {
                    let label = self.labels[i];
                    loss -= p[label].max(1e-7).ln();
                    let best = argmax(p);
                    if best == label {
                        metric += 1.0;
                    }
                    for ((d, &p), &t) in d.iter_mut().zip(p).zip(t) {
                        *d = (p - t) * scale;
                    }
                }
            }
            Kind::Regression => {
                // Mean squared error over rows and outputs: the delta is 2 (ŷ − y) / (batch · outputs).
                let scale = 2.0 / n as f32;
                for ((&p, &t), d) in out.iter().zip(target).zip(&mut self.delta[..n]) {
                    let e = p - t;
                    loss += e * e;
                    metric += e.abs();
                    *d = e * scale;
                }
            }
        }
        (loss, metric)
    }
}

fn argmax(v: &[f32]) -> usize {
    let mut best = 0;
    for (i, &x) in v.iter().enumerate() {
        if x > v[best] {
            best = i;
        }
    }
    best
}

/// Adam's moments of one layer's weight and bias.
#[derive(Debug, Clone)]
struct Moments {
    m_w: Vec<f32>,
    v_w: Vec<f32>,
    m_b: Vec<f32>,
    v_b: Vec<f32>,
}

/// One layer's gradients.
#[derive(Debug, Clone)]
struct Grads {
    w: Vec<f32>,
    b: Vec<f32>,
}

/// A training run in progress: the network, the standardised data, the optimiser's state and the
/// random streams. [`train`] drives it epoch by epoch; [`Trainer::step`] is one mini-batch (the
/// benchmark's unit).
#[derive(Debug)]
pub struct Trainer<'a> {
    config: TrainConfig,
    mlp: Mlp,
    x: Matrix,
    y: &'a Targets,
    ws: Workspace,
    grads: Vec<Grads>,
    moments: Vec<Moments>,
    /// Adam's step count.
    t: i32,
    order: Vec<usize>,
    shuffle_rng: Xoshiro256PlusPlus,
    dropout_rng: Xoshiro256PlusPlus,
}

impl<'a> Trainer<'a> {
    /// Checks the settings and data, fits the standardisation on the data, and initialises the
    /// weights (Glorot-uniform, zero biases) from the seed.
    pub fn new(config: &TrainConfig, data: &'a Dataset) -> Result<Self, TrainError> {
        config.check()?;
        if data.y.kind() != config.kind {
            return Err(ConfigError::KindMismatch {
                config: config.kind.as_str(),
                targets: data.y.kind().as_str(),
            }
            .into());
        }
        // Three independent streams of one seed: changing the dropout rate or the number of
        // epochs leaves the initial weights and the batch order as they were.
        let mut init_rng = Xoshiro256PlusPlus::seed_from_u64(config.seed);
        let mut shuffle_rng = init_rng.clone();
        shuffle_rng.jump();
        let mut dropout_rng = shuffle_rng.clone();
        dropout_rng.jump();

        let standardizer = Standardizer::fit(&data.x);
        let widths: Vec<usize> = std::iter::once(data.x.cols())
            .chain(config.hidden.iter().copied())
            .chain(std::iter::once(data.y.width()))
            .collect();
        let layers = widths
            .windows(2)
            .map(|w| glorot_uniform(w[0], w[1], &mut init_rng))
            .collect();
        let mlp = Mlp::from_parts(config.kind, config.activation, standardizer, layers)
            .map_err(|_| DataError::Outputs(data.y.width()))?;
        let x = mlp.standardizer().apply(&data.x);
        let batch = config.batch_size.min(x.rows());
        let ws = Workspace::new(&mlp, batch, config.dropout);
        let zeros = |n: usize| vec![0.0f32; n];
        let grads = mlp
            .layers()
            .iter()
            .map(|l| Grads {
                w: zeros(l.weight.len()),
                b: zeros(l.bias.len()),
            })
            .collect();
        let moments = mlp
            .layers()
            .iter()
            .map(|l| Moments {
                m_w: zeros(l.weight.len()),
                v_w: zeros(l.weight.len()),
                m_b: zeros(l.bias.len()),
                v_b: zeros(l.bias.len()),
            })
            .collect();
        Ok(Trainer {
            config: config.clone(),
            order: (0..x.rows()).collect(),
            mlp,
            x,
            y: &data.y,
            ws,
            grads,
            moments,
            t: 0,
            shuffle_rng,
            dropout_rng,
        })
    }

    /// The network as it is now.
    pub fn mlp(&self) -> &Mlp {
        &self.mlp
    }

    /// The network, ending the run.
    pub fn into_mlp(self) -> Mlp {
        self.mlp
    }

    /// One epoch: a fresh shuffle, then every mini-batch in turn. Returns the mean training loss
    /// and metric over the epoch's rows.
    pub fn epoch(&mut self) -> (f32, f32) {
        shuffle(&mut self.order, &mut self.shuffle_rng);
        let order = std::mem::take(&mut self.order);
        let (mut loss, mut metric) = (0f64, 0f64);
        for batch in order.chunks(self.config.batch_size) {
            let (l, m) = self.step(batch);
            loss += f64::from(l);
            metric += f64::from(m);
        }
        self.order = order;
        let outputs = match self.config.kind {
            Kind::Classifier => 1.0,
            Kind::Regression => self.mlp.outputs() as f64,
        };
        let n = self.x.rows() as f64 * outputs;
        ((loss / n) as f32, (metric / n) as f32)
    }

    /// One mini-batch of the training rows `rows` (at most the batch size): forward with dropout,
    /// backward, one Adam update. Returns the batch's summed loss and metric (over rows, and over
    /// outputs for a regression).
    ///
    /// # Panics
    /// If `rows` is longer than the batch size or names a row past the data.
    pub fn step(&mut self, rows: &[usize]) -> (f32, f32) {
        assert!(
            rows.len() <= self.ws.acts[0].len() / self.x.cols(),
            "a batch larger than the batch size"
        );
        self.ws.load(&self.x, self.y, rows);
        let dropout =
            (self.config.dropout > 0.0).then_some((self.config.dropout, &mut self.dropout_rng));
        self.ws.forward(&self.mlp, dropout);
        let result = self.ws.loss(self.config.kind);
        self.backward();
        self.adam();
        result
    }

    /// Gradients of the batch's mean loss, from the output layer's delta down to the first layer.
    fn backward(&mut self) {
        let ws = &mut self.ws;
        let rows = ws.rows;
        let layers = self.mlp.layers();
        let drop_at = (self.config.dropout > 0.0).then(|| Workspace::dropout_layer(&self.mlp));
        for l in (0..layers.len()).rev() {
            let layer = &layers[l];
            let input: &[f32] = if Some(l) == drop_at {
                &ws.dropped
            } else {
                &ws.acts[l]
            };
            let delta = &ws.delta[..rows * layer.outputs];
            let g = &mut self.grads[l];
            gemm::at_b(
                View {
                    data: delta,
                    rows,
                    cols: layer.outputs,
                },
                View {
                    data: input,
                    rows,
                    cols: layer.inputs,
                },
                0.0,
                &mut g.w,
            );
            g.b.fill(0.0);
            for row in delta.chunks(layer.outputs) {
                g.b.iter_mut().zip(row).for_each(|(b, d)| *b += d);
            }
            if l == 0 {
                break;
            }
            // δ_{l−1} = (δ_l · W_l) ⊙ mask ⊙ σ'(a_{l−1}).
            let prev = &mut ws.delta_prev[..rows * layer.inputs];
            gemm::a_b(
                View {
                    data: delta,
                    rows,
                    cols: layer.outputs,
                },
                View {
                    data: &layer.weight,
                    rows: layer.outputs,
                    cols: layer.inputs,
                },
                0.0,
                prev,
            );
            if Some(l) == drop_at {
                prev.iter_mut().zip(&ws.mask).for_each(|(p, m)| *p *= m);
            }
            self.mlp
                .activation()
                .backprop(&ws.acts[l][..rows * layer.inputs], prev);
            std::mem::swap(&mut ws.delta, &mut ws.delta_prev);
        }
    }

    /// One Adam step in Keras's form: α_t = lr · √(1 − β₂ᵗ) / (1 − β₁ᵗ),
    /// θ ← θ − α_t · m / (√v + ε), the ε added to the uncorrected √v (PyTorch adds it to √v̂).
    fn adam(&mut self) {
        self.t += 1;
        let c = &self.config;
        let (b1, b2) = (f64::from(c.beta1), f64::from(c.beta2));
        let alpha = (f64::from(c.learning_rate) * (1.0 - b2.powi(self.t)).sqrt()
            / (1.0 - b1.powi(self.t))) as f32;
        let (b1, b2, eps) = (c.beta1, c.beta2, c.epsilon);
        for ((layer, g), m) in self
            .mlp
            .layers_mut()
            .iter_mut()
            .zip(&self.grads)
            .zip(&mut self.moments)
        {
            adam_update(
                &mut layer.weight,
                &g.w,
                &mut m.m_w,
                &mut m.v_w,
                alpha,
                b1,
                b2,
                eps,
            );
            adam_update(
                &mut layer.bias,
                &g.b,
                &mut m.m_b,
                &mut m.v_b,
                alpha,
                b1,
                b2,
                eps,
            );
        }
    }
}

#[expect(
    clippy::too_many_arguments,
    reason = "one fused loop over the four arrays of a parameter"
)]
fn adam_update(
    p: &mut [f32],
    g: &[f32],
    m: &mut [f32],
    v: &mut [f32],
    alpha: f32,
    b1: f32,
    b2: f32,
    eps: f32,
) {
    for (((p, &g), m), v) in p.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
        *m += (g - *m) * (1.0 - b1);
        *v += (g * g - *v) * (1.0 - b2);
        *p -= alpha * *m / (v.sqrt() + eps);
    }
}

/// A layer of Glorot-uniform weights, U(−l, l) with l = √(6 / (fan_in + fan_out)), and zero
/// biases (Keras's `Dense` defaults).
fn glorot_uniform(inputs: usize, outputs: usize, rng: &mut Xoshiro256PlusPlus) -> Dense {
    let limit = (6.0 / (inputs + outputs) as f64).sqrt() as f32;
    let weight = (0..inputs * outputs)
        .map(|_| (2.0 * rng.random::<f32>() - 1.0) * limit)
        .collect();
    Dense {
        inputs,
        outputs,
        weight,
        bias: vec![0.0; outputs],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn blobs(n: usize, seed: u64) -> Dataset {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut x = Vec::new();
        let mut labels = Vec::new();
        for i in 0..n {
            let c = i % 3;
            labels.push(c);
            for f in 0..4 {
                let centre = if f == c { 3.0 } else { 0.0 };
                x.push(centre + rng.random::<f32>() - 0.5);
            }
        }
        Dataset::new(
            Matrix::new(n, 4, x).unwrap(),
            Targets::Classes { labels, classes: 3 },
        )
        .unwrap()
    }

    /// The analytic gradient of one batch against central differences of the loss, in f64-ish
    /// precision terms (f32 with a step of 1e-2 on a smooth sigmoid net).
    #[test]
    fn backward_matches_finite_differences() {
        let data = blobs(12, 3);
        let config = TrainConfig {
            hidden: vec![5, 4],
            dropout: 0.0,
            batch_size: 12,
            ..TrainConfig::classifier()
        };
        let mut t = Trainer::new(&config, &data).unwrap();
        let rows: Vec<usize> = (0..12).collect();
        let loss_of = |t: &mut Trainer<'_>| {
            t.ws.load(&t.x, t.y, &rows);
            t.ws.forward(&t.mlp, None);
            t.ws.loss(Kind::Classifier).0 / 12.0
        };
        loss_of(&mut t);
        t.backward();
        for l in 0..3 {
            for i in [0, 3, 7] {
                let analytic = t.grads[l].w[i];
                let h = 1e-2;
                t.mlp.layers_mut()[l].weight[i] += h;
                let up = loss_of(&mut t);
                t.mlp.layers_mut()[l].weight[i] -= 2.0 * h;
                let down = loss_of(&mut t);
                t.mlp.layers_mut()[l].weight[i] += h;
                let numeric = (up - down) / (2.0 * h);
                assert!(
                    (analytic - numeric).abs() < 2e-3 + 0.02 * numeric.abs(),
                    "layer {l} weight {i}: analytic {analytic}, numeric {numeric}"
                );
            }
        }
    }

    /// The same with dropout on: each evaluation draws the same mask (a clone of the stream), so
    /// the loss is a smooth function of the weights and its gradient must flow through the mask.
    #[test]
    fn backward_through_dropout_matches_finite_differences() {
        let data = blobs(12, 4);
        let config = TrainConfig {
            hidden: vec![6, 5, 4],
            activation: Activation::Sigmoid,
            dropout: 0.4,
            batch_size: 12,
            ..TrainConfig::classifier()
        };
        let mut t = Trainer::new(&config, &data).unwrap();
        let rows: Vec<usize> = (0..12).collect();
        let stream = t.dropout_rng.clone();
        let loss_of = |t: &mut Trainer<'_>| {
            let mut rng = stream.clone();
            t.ws.load(&t.x, t.y, &rows);
            t.ws.forward(&t.mlp, Some((0.4, &mut rng)));
            t.ws.loss(Kind::Classifier).0 / 12.0
        };
        loss_of(&mut t);
        assert!(t.ws.mask.contains(&0.0), "some units are dropped");
        t.backward();
        for l in 0..4 {
            for i in [0, 2, 5, 9] {
                let analytic = t.grads[l].w[i];
                let h = 1e-2;
                t.mlp.layers_mut()[l].weight[i] += h;
                let up = loss_of(&mut t);
                t.mlp.layers_mut()[l].weight[i] -= 2.0 * h;
                let down = loss_of(&mut t);
                t.mlp.layers_mut()[l].weight[i] += h;
                let numeric = (up - down) / (2.0 * h);
                assert!(
                    (analytic - numeric).abs() < 2e-3 + 0.02 * numeric.abs(),
                    "layer {l} weight {i}: analytic {analytic}, numeric {numeric}"
                );
            }
        }
    }

    #[test]
    fn split_is_seeded_and_disjoint() {
        let data = blobs(50, 1);
        let (a, b) = data.split_validation(0.2, 9).unwrap();
        assert_eq!((a.len(), b.len()), (40, 10));
        assert_eq!(data.split_validation(0.2, 9).unwrap().1, b);
        assert!(data.split_validation(0.0, 9).is_err());
        assert!(data.split_validation(0.999, 9).is_err());
    }

    #[test]
    fn fnv1a64_matches_the_published_vectors() {
        let mut h = Fnv1a64::new();
        h.bytes(b"");
        assert_eq!(h.0, 0xcbf2_9ce4_8422_2325);
        let mut h = Fnv1a64::new();
        h.bytes(b"a");
        assert_eq!(h.0, 0xaf63_dc4c_8601_ec8c);
        let mut h = Fnv1a64::new();
        h.bytes(b"foobar");
        assert_eq!(h.0, 0x8594_4171_f739_67e8);
    }
}
