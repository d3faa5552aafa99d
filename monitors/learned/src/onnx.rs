//! ONNX export of a trained [`Mlp`], written through tract-onnx's generated protobuf types
//! (`tract_onnx::pb`) and encoded with prost.
//!
//! The graph computes everything a caller needs from raw features (IR 8, opset 13):
//!
//! ```text
//! features [N, F] ─ Sub(mean) ─ Div(std) ─ Gemm(W₁, b₁, transB=1) ─ Sigmoid|Relu ─ … ─ Gemm(W_out, b_out)
//!                                                        classifier: ─ Softmax(axis=−1) → probabilities [N, C]
//!                                                        regression:                    → phi [N, K]
//! ```
//!
//! `N` is the symbolic batch dimension. Weights are `float_data` initializers in PyTorch's
//! `[out, in]` layout. Dropout is absent: it only acts in training. The bytes are a function of the
//! network and the [`ModelInfo`] alone (prost encodes fields in tag order and every list here is
//! built in a fixed order), so one network written twice gives the same file.

use prost::Message;
use serde::Serialize;
use thiserror::Error;
use tract_onnx::pb;

use crate::mlp::{Kind, Mlp};

/// The IR version written: 8, the version of tract-onnx's bundled `onnx.proto3`.
pub const IR_VERSION: i64 = 8;
/// The opset written: 13, the first whose `Softmax` normalises over one axis (here the last).
pub const OPSET: i64 = 13;
/// The name of the graph input.
pub const INPUT_NAME: &str = "features";
/// The symbol of the batch dimension.
pub const BATCH_DIM: &str = "N";

/// Metadata keys written to `metadata_props`.
pub mod keys {
    /// `{"name": …, "columns": [...]}` or `{"name": …, "count": F}` (JSON).
    pub const FEATURE_SET: &str = "sous.feature_set";
    /// The classifier's class names, in output order (JSON list of strings).
    pub const CLASS_NAMES: &str = "sous.class_names";
    /// The regression's output names, in output order (JSON list of strings).
    pub const OUTPUT_NAMES: &str = "sous.output_names";
    /// A fingerprint of the training data, as the caller computed it.
    pub const TRAINING_DATA_HASH: &str = "sous.training_data_hash";
    /// The command that made the model.
    pub const COMMAND: &str = "sous.command";
    /// `classifier` or `regression`.
    pub const KIND: &str = "sous.kind";
    /// The training seed (decimal).
    pub const SEED: &str = "sous.seed";
}

/// Which features the model takes: a name (`mfcc+force`, say) and either the column names or only
/// their count.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct FeatureSet {
    /// The feature set's name.
    pub name: String,
    /// The column names in input order, when the caller has them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub columns: Option<Vec<String>>,
    /// The number of columns.
    pub count: usize,
}

/// What the export writes beside the weights.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModelInfo {
    /// The input's features.
    pub feature_set: FeatureSet,
    /// A classifier's class names, or a regression's output names, in output order.
    pub output_names: Vec<String>,
    /// A fingerprint of the training data (for example [`crate::Dataset::content_hash`]).
    pub training_data_hash: String,
    /// The command line that trained the model.
    pub command: String,
    /// The training seed.
    pub seed: u64,
}

/// A network and its [`ModelInfo`] that disagree.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum ExportError {
    /// The feature set's count or columns differ from the network's input width.
    #[error("the feature set `{name}` has {found} columns, the network takes {expected}")]
    FeatureCount {
        /// The feature set's name.
        name: String,
        /// The network's input width.
        expected: usize,
        /// The feature set's count (or number of column names).
        found: usize,
    },
    /// The output names are not one per output.
    #[error("{found} output names for a network of {expected} outputs")]
    OutputNames {
        /// The network's output width.
        expected: usize,
        /// The names given.
        found: usize,
    },
    /// Two output names are equal.
    #[error("the output name `{0}` appears twice")]
    DuplicateName(String),
}

/// The model as ONNX bytes.
pub fn export(mlp: &Mlp, info: &ModelInfo) -> Result<Vec<u8>, ExportError> {
    Ok(to_proto(mlp, info)?.encode_to_vec())
}

/// The model as an ONNX protobuf message (what [`export`] encodes).
pub fn to_proto(mlp: &Mlp, info: &ModelInfo) -> Result<pb::ModelProto, ExportError> {
    check(mlp, info)?;
    let mut g = Graph::default();
    let std = mlp.standardizer();
    let f = mlp.inputs();
    g.initializer("mean", vec![f], std.mean.clone());
    g.initializer("std", vec![f], std.std.clone());
    g.node(
        "Sub",
        "standardize_sub",
        &[INPUT_NAME, "mean"],
        "centred",
        vec![],
    );
    g.node("Div", "standardize_div", &["centred", "std"], "x0", vec![]);
    let last = mlp.layers().len() - 1;
    let mut x = "x0".to_string();
    for (i, layer) in mlp.layers().iter().enumerate() {
        let (w, b) = (format!("layer{i}.weight"), format!("layer{i}.bias"));
        g.initializer(&w, vec![layer.outputs, layer.inputs], layer.weight.clone());
        g.initializer(&b, vec![layer.outputs], layer.bias.clone());
        let z = if i == last && mlp.kind() == Kind::Regression {
            Kind::Regression.output_name().to_string()
        } else if i == last {
            "logits".to_string()
        } else {
            format!("z{i}")
        };
        g.node(
            "Gemm",
            &format!("layer{i}"),
            &[&x, &w, &b],
            &z,
            vec![int_attr("transB", 1)],
        );
        x = if i < last {
            let a = format!("h{i}");
            let op = mlp.activation().onnx_op();
            g.node(
                op,
                &format!("layer{i}.{}", op.to_lowercase()),
                &[&z],
                &a,
                vec![],
            );
            a
        } else {
            z
        };
    }
    if mlp.kind() == Kind::Classifier {
        let out = Kind::Classifier.output_name();
        g.node("Softmax", "softmax", &[&x], out, vec![int_attr("axis", -1)]);
    }
    let graph = pb::GraphProto {
        name: format!("sous_{}", mlp.kind().as_str()),
        doc_string: format!(
            "sous MLP {}: standardisation, {} hidden layers {:?} ({:?}), {}",
            mlp.kind().as_str(),
            mlp.hidden().len(),
            mlp.hidden(),
            mlp.activation(),
            match mlp.kind() {
                Kind::Classifier => "softmax head",
                Kind::Regression => "linear head",
            }
        ),
        node: g.nodes,
        initializer: g.initializers,
        input: vec![value_info(INPUT_NAME, f)],
        output: vec![value_info(mlp.kind().output_name(), mlp.outputs())],
        ..Default::default()
    };
    Ok(pb::ModelProto {
        ir_version: IR_VERSION,
        opset_import: vec![pb::OperatorSetIdProto {
            domain: String::new(),
            version: OPSET,
        }],
        producer_name: "sous".into(),
        producer_version: env!("CARGO_PKG_VERSION").into(),
        graph: Some(graph),
        metadata_props: metadata(mlp, info),
        ..Default::default()
    })
}

fn check(mlp: &Mlp, info: &ModelInfo) -> Result<(), ExportError> {
    let fs = &info.feature_set;
    let columns = fs.columns.as_ref().map_or(fs.count, Vec::len);
    for found in [fs.count, columns] {
        if found != mlp.inputs() {
            return Err(ExportError::FeatureCount {
                name: fs.name.clone(),
                expected: mlp.inputs(),
                found,
            });
        }
    }
    if info.output_names.len() != mlp.outputs() {
        return Err(ExportError::OutputNames {
            expected: mlp.outputs(),
            found: info.output_names.len(),
        });
    }
    for (i, a) in info.output_names.iter().enumerate() {
        if info.output_names[..i].contains(a) {
            return Err(ExportError::DuplicateName(a.clone()));
        }
    }
    Ok(())
}

fn metadata(mlp: &Mlp, info: &ModelInfo) -> Vec<pb::StringStringEntryProto> {
    let names_key = match mlp.kind() {
        Kind::Classifier => keys::CLASS_NAMES,
        Kind::Regression => keys::OUTPUT_NAMES,
    };
    [
        (keys::KIND, mlp.kind().as_str().to_string()),
        (keys::FEATURE_SET, json(&info.feature_set)),
        (names_key, json(&info.output_names)),
        (keys::TRAINING_DATA_HASH, info.training_data_hash.clone()),
        (keys::COMMAND, info.command.clone()),
        (keys::SEED, info.seed.to_string()),
    ]
    .into_iter()
    .map(|(key, value)| pb::StringStringEntryProto {
        key: key.into(),
        value,
    })
    .collect()
}

/// JSON text of a metadata value. Serialising strings, integers and lists of strings cannot fail.
fn json<T: Serialize + ?Sized>(value: &T) -> String {
    serde_json::to_string(value).unwrap_or_default()
}

#[derive(Default)]
struct Graph {
    nodes: Vec<pb::NodeProto>,
    initializers: Vec<pb::TensorProto>,
}

impl Graph {
    fn initializer(&mut self, name: &str, dims: Vec<usize>, data: Vec<f32>) {
        self.initializers.push(pb::TensorProto {
            name: name.into(),
            dims: dims.into_iter().map(|d| d as i64).collect(),
            data_type: pb::tensor_proto::DataType::Float as i32,
            float_data: data,
            ..Default::default()
        });
    }

    fn node(
        &mut self,
        op: &str,
        name: &str,
        inputs: &[&str],
        output: &str,
        attribute: Vec<pb::AttributeProto>,
    ) {
        self.nodes.push(pb::NodeProto {
            op_type: op.into(),
            name: name.into(),
            input: inputs.iter().map(|s| s.to_string()).collect(),
            output: vec![output.into()],
            attribute,
            ..Default::default()
        });
    }
}

fn int_attr(name: &str, value: i64) -> pb::AttributeProto {
    pb::AttributeProto {
        name: name.into(),
        r#type: pb::attribute_proto::AttributeType::Int as i32,
        i: value,
        ..Default::default()
    }
}

/// A float tensor `[N, width]` with a symbolic batch dimension.
fn value_info(name: &str, width: usize) -> pb::ValueInfoProto {
    use pb::tensor_shape_proto::{Dimension, dimension::Value};
    let dim = |value| Dimension {
        value: Some(value),
        ..Default::default()
    };
    pb::ValueInfoProto {
        name: name.into(),
        r#type: Some(pb::TypeProto {
            value: Some(pb::type_proto::Value::TensorType(pb::type_proto::Tensor {
                elem_type: pb::tensor_proto::DataType::Float as i32,
                shape: Some(pb::TensorShapeProto {
                    dim: vec![
                        dim(Value::DimParam(BATCH_DIM.into())),
                        dim(Value::DimValue(width as i64)),
                    ],
                }),
            })),
            ..Default::default()
        }),
        ..Default::default()
    }
}
