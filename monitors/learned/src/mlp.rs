//! The network: input standardisation, dense hidden layers with one activation, and a softmax
//! (classifier) or linear (regression) head. [`Mlp::predict`] is the forward pass in Rust, the
//! reference the exported ONNX graph is tested against.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::gemm::{self, View};
use crate::matrix::Matrix;

/// What a network predicts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// Class probabilities: a softmax head trained with categorical cross-entropy (SliceNet, FoodNet).
    Classifier,
    /// Real values: a linear head trained with mean squared error (the φ regression).
    Regression,
}

impl Kind {
    /// The name written to `sous.kind`: `classifier` or `regression`.
    pub fn as_str(self) -> &'static str {
        match self {
            Kind::Classifier => "classifier",
            Kind::Regression => "regression",
        }
    }

    /// The activation the paper uses for this kind: sigmoid for the classifiers, ReLU for the φ
    /// regression.
    pub fn paper_activation(self) -> Activation {
        match self {
            Kind::Classifier => Activation::Sigmoid,
            Kind::Regression => Activation::Relu,
        }
    }

    /// The name of the model's output in ONNX: `probabilities` or `phi`.
    pub fn output_name(self) -> &'static str {
        match self {
            Kind::Classifier => "probabilities",
            Kind::Regression => "phi",
        }
    }
}

/// The activation of every hidden layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Activation {
    /// The logistic function 1 / (1 + e^−x).
    Sigmoid,
    /// max(x, 0).
    Relu,
}

impl Activation {
    /// The ONNX operator that computes it.
    pub fn onnx_op(self) -> &'static str {
        match self {
            Activation::Sigmoid => "Sigmoid",
            Activation::Relu => "Relu",
        }
    }

    /// Applies the activation in place.
    pub(crate) fn apply(self, z: &mut [f32]) {
        match self {
            Activation::Sigmoid => z.iter_mut().for_each(|v| *v = sigmoid(*v)),
            Activation::Relu => z.iter_mut().for_each(|v| *v = v.max(0.0)),
        }
    }

    /// Multiplies `grad` by the activation's derivative, given its output `a`.
    pub(crate) fn backprop(self, a: &[f32], grad: &mut [f32]) {
        match self {
            Activation::Sigmoid => grad
                .iter_mut()
                .zip(a)
                .for_each(|(g, &a)| *g *= a * (1.0 - a)),
            Activation::Relu => grad.iter_mut().zip(a).for_each(|(g, &a)| {
                if a <= 0.0 {
                    *g = 0.0;
                }
            }),
        }
    }
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

/// Per-feature standardisation `(x − mean) / std`, fitted on the training rows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Standardizer {
    /// Per-feature mean.
    pub mean: Vec<f32>,
    /// Per-feature divisor: the standard deviation, or 1 for a feature whose standard deviation is
    /// below [`Standardizer::STD_FLOOR`].
    pub std: Vec<f32>,
}

impl Standardizer {
    /// Below this standard deviation a feature counts as constant and is divided by 1, as
    /// scikit-learn's `StandardScaler` does: dividing by a tiny number would turn the slightest
    /// difference at run time (a microphone that was silent in every training window) into a huge
    /// input the network never saw.
    pub const STD_FLOOR: f32 = 1e-6;

    /// Fits the mean and (population) standard deviation of each column, summed in f64 so that a
    /// long column does not lose precision.
    pub fn fit(x: &Matrix) -> Self {
        let (n, f) = (x.rows(), x.cols());
        let mut mean = vec![0f64; f];
        for r in 0..n {
            for (m, &v) in mean.iter_mut().zip(x.row(r)) {
                *m += f64::from(v);
            }
        }
        let count = n.max(1) as f64;
        mean.iter_mut().for_each(|m| *m /= count);
        let mut var = vec![0f64; f];
        for r in 0..n {
            for ((s, &v), m) in var.iter_mut().zip(x.row(r)).zip(&mean) {
                let d = f64::from(v) - m;
                *s += d * d;
            }
        }
        let std = var
            .iter()
            .map(|s| {
                let sd = (s / count).sqrt() as f32;
                if sd < Self::STD_FLOOR { 1.0 } else { sd }
            })
            .collect();
        Standardizer {
            mean: mean.iter().map(|&m| m as f32).collect(),
            std,
        }
    }

    /// The standardised copy of `x` (the same `(x − mean) / std` in f32 as the ONNX `Sub` and
    /// `Div`, so that Rust and the exported graph agree).
    pub fn apply(&self, x: &Matrix) -> Matrix {
        let mut out = x.clone();
        let f = x.cols();
        if f > 0 {
            for row in out.as_mut_slice().chunks_mut(f) {
                for ((v, m), s) in row.iter_mut().zip(&self.mean).zip(&self.std) {
                    *v = (*v - m) / s;
                }
            }
        }
        out
    }
}

/// One fully connected layer: `y = x · Wᵀ + b`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Dense {
    /// Input width.
    pub inputs: usize,
    /// Output width.
    pub outputs: usize,
    /// The weight, `[outputs, inputs]` row-major (PyTorch's layout, and ONNX `Gemm` with `transB=1`).
    pub weight: Vec<f32>,
    /// The bias, `[outputs]`.
    pub bias: Vec<f32>,
}

impl Dense {
    /// `out = x · Wᵀ + b` for a batch `x` of `rows × inputs`; `out` holds `rows × outputs`.
    pub(crate) fn forward(&self, x: &[f32], rows: usize, out: &mut [f32]) {
        for row in out[..rows * self.outputs].chunks_mut(self.outputs) {
            row.copy_from_slice(&self.bias);
        }
        gemm::a_bt(
            View {
                data: x,
                rows,
                cols: self.inputs,
            },
            View {
                data: &self.weight,
                rows: self.outputs,
                cols: self.inputs,
            },
            1.0,
            out,
        );
    }
}

/// A network's parts that do not fit together.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ShapeError {
    /// There is no layer at all.
    #[error("a network needs at least one hidden layer and an output layer")]
    TooFewLayers,
    /// A layer's weight or bias length differs from its widths.
    #[error("layer {layer}: {what} has {len} values, its shape needs {expected}")]
    LayerSize {
        /// The layer, from 0 (the first hidden layer).
        layer: usize,
        /// `weight` or `bias`.
        what: &'static str,
        /// Values present.
        len: usize,
        /// Values needed.
        expected: usize,
    },
    /// A layer's input width differs from the previous layer's output width (or the features').
    #[error("layer {layer} takes {inputs} inputs, the layer before gives {previous}")]
    Chain {
        /// The layer, from 0.
        layer: usize,
        /// Its input width.
        inputs: usize,
        /// The width before it.
        previous: usize,
    },
    /// The batch given to [`Mlp::predict`] has the wrong width.
    #[error("the network takes {expected} features, the batch has {found}")]
    Width {
        /// The network's input width.
        expected: usize,
        /// The batch's width.
        found: usize,
    },
    /// A classifier needs at least two classes.
    #[error("a classifier needs at least 2 outputs, this one has {0}")]
    Classes(usize),
    /// A weight, bias, mean or std is NaN or infinite, or a std is not positive.
    #[error("{0} holds a value that is not finite (or a std that is not positive)")]
    NonFinite(&'static str),
}

/// The paper's network: standardisation, hidden layers with one activation, and a head.
///
/// Dropout exists only in training (inverted dropout, Keras's: kept units are scaled by 1/(1 − rate)
/// while training, so inference is the identity) and so is not part of the network.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mlp {
    kind: Kind,
    activation: Activation,
    standardizer: Standardizer,
    /// Hidden layers, then the output layer.
    layers: Vec<Dense>,
}

impl Mlp {
    /// A network from its parts, checked: widths chain, lengths match, values are finite.
    pub fn from_parts(
        kind: Kind,
        activation: Activation,
        standardizer: Standardizer,
        layers: Vec<Dense>,
    ) -> Result<Self, ShapeError> {
        if layers.len() < 2 {
            return Err(ShapeError::TooFewLayers);
        }
        let features = standardizer.mean.len();
        if standardizer.std.len() != features {
            return Err(ShapeError::LayerSize {
                layer: 0,
                what: "std",
                len: standardizer.std.len(),
                expected: features,
            });
        }
        if standardizer.mean.iter().any(|v| !v.is_finite()) {
            return Err(ShapeError::NonFinite("mean"));
        }
        if standardizer.std.iter().any(|v| !v.is_finite() || *v <= 0.0) {
            return Err(ShapeError::NonFinite("std"));
        }
        let mut previous = features;
        for (i, l) in layers.iter().enumerate() {
            if l.inputs != previous {
                return Err(ShapeError::Chain {
                    layer: i,
                    inputs: l.inputs,
                    previous,
                });
            }
            let expected = l.inputs * l.outputs;
            if l.weight.len() != expected {
                return Err(ShapeError::LayerSize {
                    layer: i,
                    what: "weight",
                    len: l.weight.len(),
                    expected,
                });
            }
            if l.bias.len() != l.outputs {
                return Err(ShapeError::LayerSize {
                    layer: i,
                    what: "bias",
                    len: l.bias.len(),
                    expected: l.outputs,
                });
            }
            if l.weight.iter().chain(&l.bias).any(|v| !v.is_finite()) {
                return Err(ShapeError::NonFinite("a layer"));
            }
            previous = l.outputs;
        }
        if kind == Kind::Classifier && previous < 2 {
            return Err(ShapeError::Classes(previous));
        }
        Ok(Mlp {
            kind,
            activation,
            standardizer,
            layers,
        })
    }

    /// Classifier or regression.
    pub fn kind(&self) -> Kind {
        self.kind
    }

    /// The hidden layers' activation.
    pub fn activation(&self) -> Activation {
        self.activation
    }

    /// The input standardisation.
    pub fn standardizer(&self) -> &Standardizer {
        &self.standardizer
    }

    /// The hidden layers, then the output layer.
    pub fn layers(&self) -> &[Dense] {
        &self.layers
    }

    /// Input width (features).
    pub fn inputs(&self) -> usize {
        self.standardizer.mean.len()
    }

    /// Output width (classes or regressed values).
    pub fn outputs(&self) -> usize {
        self.layers.last().map_or(0, |l| l.outputs)
    }

    /// The hidden widths, first to last.
    pub fn hidden(&self) -> Vec<usize> {
        self.layers[..self.layers.len() - 1]
            .iter()
            .map(|l| l.outputs)
            .collect()
    }

    /// The forward pass in inference mode (no dropout): probabilities for a classifier, values for
    /// a regression; one row per row of `x`.
    pub fn predict(&self, x: &Matrix) -> Result<Matrix, ShapeError> {
        if x.cols() != self.inputs() {
            return Err(ShapeError::Width {
                expected: self.inputs(),
                found: x.cols(),
            });
        }
        let rows = x.rows();
        let mut input = self.standardizer.apply(x).into_vec();
        let last = self.layers.len() - 1;
        for (i, layer) in self.layers.iter().enumerate() {
            let mut out = vec![0.0; rows * layer.outputs];
            layer.forward(&input, rows, &mut out);
            if i < last {
                self.activation.apply(&mut out);
            } else if self.kind == Kind::Classifier {
                softmax_rows(&mut out, layer.outputs);
            }
            input = out;
        }
        Matrix::new(rows, self.outputs(), input).map_err(|_| ShapeError::TooFewLayers)
    }

    /// Replaces the layers (the trainer restores its best epoch's weights this way).
    pub(crate) fn set_layers(&mut self, layers: Vec<Dense>) {
        self.layers = layers;
    }

    /// The layers, mutable (the trainer's updates).
    pub(crate) fn layers_mut(&mut self) -> &mut [Dense] {
        &mut self.layers
    }
}

/// Softmax of each row of `z` (`width` columns) in place, shifted by the row's maximum so that no
/// exponential overflows.
pub(crate) fn softmax_rows(z: &mut [f32], width: usize) {
    for row in z.chunks_mut(width) {
        let max = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let mut sum = 0.0;
        for v in row.iter_mut() {
            *v = (*v - max).exp();
            sum += *v;
        }
        row.iter_mut().for_each(|v| *v /= sum);
    }
}
