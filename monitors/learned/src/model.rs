//! Any ONNX model, loaded and run by tract: its inputs, outputs and metadata read from the protobuf,
//! its graph compiled once by tract, then run on `[N, F]` batches of `f32`.
//!
//! Loading checks what tract would otherwise discover late or not at all: a file that is not ONNX,
//! a graph with an operator tract does not know (tract would build a placeholder that fails at
//! optimisation with a less direct message), a tensor stored outside the file, an input that is not
//! `float`. Running checks the batch against the declared shapes. Every failure is a
//! [`ModelError`] that names what was wrong; tract's own failures are kept with their context, and a
//! panic inside tract, should a hostile file provoke one, becomes [`ModelError::Panicked`].

use std::collections::BTreeMap;
use std::fmt;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use prost::Message;
use serde::Serialize;
use thiserror::Error;
use tract_onnx::pb;
use tract_onnx::prelude::{
    DatumExt, Framework, InferenceModelExt, IntoRunnable, IntoTValue, TValue, TVec, Tensor,
    TractResult, TypedRunnableModel, TypedSimpleState, tvec,
};

use crate::matrix::Matrix;
use crate::mlp::Kind;
use crate::onnx::keys;

/// The largest model file sous reads: 256 MiB. A 832-100-100-100-6 MLP is about 400 KiB; a file
/// larger than this is not one of the monitors' models.
pub const MAX_MODEL_BYTES: u64 = 256 * 1024 * 1024;

/// Why a model cannot be loaded, checked or run.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ModelError {
    /// The file cannot be read (missing, a folder, larger than [`MAX_MODEL_BYTES`]).
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The reason.
        source: std::io::Error,
    },
    /// The bytes are not an ONNX protobuf message.
    #[error("not an ONNX model: the protobuf does not decode ({0})")]
    Decode(#[from] prost::DecodeError),
    /// The message has no graph.
    #[error("not an ONNX model: there is no graph")]
    NoGraph,
    /// The graph has no input or no output.
    #[error("the graph has no {0}")]
    Empty(&'static str),
    /// A node's operator is not one tract implements.
    #[error("node `{node}`: the operator `{op}`{} is not supported by tract", domain_note(.domain))]
    UnsupportedOp {
        /// The node's name (or its first output's, when it has none).
        node: String,
        /// The operator.
        op: String,
        /// The operator's domain (empty for the standard one).
        domain: String,
    },
    /// An initializer keeps its data in another file, which sous does not read.
    #[error(
        "tensor `{0}` keeps its data outside the model file; sous reads self-contained models only"
    )]
    ExternalData(String),
    /// An input is not a tensor of `float`.
    #[error("input `{name}` is {found}; sous runs models on float (f32) inputs only")]
    InputType {
        /// The input.
        name: String,
        /// Its declared type.
        found: String,
    },
    /// tract refused the graph (a shape it cannot infer, an attribute it does not accept, …).
    #[error("tract cannot build the model: {0}")]
    Build(String),
    /// tract panicked while building or running the model.
    #[error("tract failed on the model while {during}: {message}")]
    Panicked {
        /// `building` or `running`.
        during: &'static str,
        /// The panic's message.
        message: String,
    },
    /// The number of input batches differs from the model's inputs.
    #[error("the model has {expected} input(s), {found} given")]
    InputCount {
        /// The model's inputs.
        expected: usize,
        /// The batches given.
        found: usize,
    },
    /// A named batch is for an input the model does not have.
    #[error("the model has no input `{name}` (its inputs: {known})")]
    UnknownInput {
        /// The name given.
        name: String,
        /// The model's input names, comma-separated.
        known: String,
    },
    /// A model input got no batch.
    #[error("no data for input `{0}`")]
    MissingInput(String),
    /// The input is not of rank 2, so it cannot take an `[N, F]` batch.
    #[error("input `{name}` has shape {shape}; sous runs [N, F] inputs only")]
    InputRank {
        /// The input.
        name: String,
        /// Its declared shape.
        shape: String,
    },
    /// The batch's width differs from the input's.
    #[error("input `{name}` takes {expected} features per row, {found} given")]
    InputWidth {
        /// The input.
        name: String,
        /// Its declared width.
        expected: String,
        /// The width given.
        found: usize,
    },
    /// The model's input is not as wide as its user expects ([`Model::expect_inputs`]).
    #[error("input `{name}` takes {model} features per row, {expected} expected")]
    WrongWidth {
        /// The input.
        name: String,
        /// Its declared width.
        model: String,
        /// The width expected.
        expected: usize,
    },
    /// The batch's row count differs from a fixed batch dimension.
    #[error("input `{name}` takes batches of exactly {expected} row(s), {found} given")]
    BatchSize {
        /// The input.
        name: String,
        /// Its fixed batch size.
        expected: u64,
        /// The rows given.
        found: usize,
    },
    /// A batch of no rows.
    #[error("input `{0}`: the batch has no rows")]
    EmptyBatch(String),
    /// tract failed while running.
    #[error("running the model failed: {0}")]
    Run(String),
    /// An output that cannot be read as `f32` (a string or boolean tensor).
    #[error("output `{name}` is of type {found}, which sous cannot read as numbers")]
    OutputType {
        /// The output.
        name: String,
        /// Its type.
        found: String,
    },
    /// A metadata value that is missing or not of the expected form.
    #[error("metadata `{key}`: {reason}")]
    Metadata {
        /// The key.
        key: String,
        /// What is wrong.
        reason: String,
    },
    /// The model's classes differ from those expected.
    #[error("the model's classes are {found:?}, expected {expected:?}")]
    Classes {
        /// The classes asked for.
        expected: Vec<String>,
        /// The model's `sous.class_names`.
        found: Vec<String>,
    },
    /// The model's output width differs from its class names.
    #[error("output `{name}` has shape {shape}, but the model names {classes} classes")]
    OutputWidth {
        /// The output.
        name: String,
        /// Its declared shape.
        shape: String,
        /// The number of class names.
        classes: usize,
    },
}

fn domain_note(domain: &str) -> String {
    if domain.is_empty() || domain == "ai.onnx" {
        String::new()
    } else {
        format!(" (domain `{domain}`)")
    }
}

/// One dimension of a declared shape.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(untagged)]
pub enum Dim {
    /// A fixed size.
    Fixed(u64),
    /// A named symbol, such as the batch dimension `N`.
    Symbolic(String),
    /// Neither (an unnamed dynamic dimension).
    #[serde(serialize_with = "unknown_dim")]
    Unknown,
}

fn unknown_dim<S: serde::Serializer>(s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str("?")
}

impl fmt::Display for Dim {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Dim::Fixed(n) => write!(f, "{n}"),
            Dim::Symbolic(s) => write!(f, "{s}"),
            Dim::Unknown => write!(f, "?"),
        }
    }
}

/// A graph input or output as the file declares it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct TensorInfo {
    /// The name.
    pub name: String,
    /// The element type in ONNX's lower-case spelling (`float`, `int64`, …).
    pub elem_type: String,
    /// The dimensions; `None` when the file declares no shape.
    pub shape: Option<Vec<Dim>>,
}

impl TensorInfo {
    /// The shape as text: `[N, 832]`, or `unknown`.
    pub fn shape_text(&self) -> String {
        match &self.shape {
            Some(dims) => format!(
                "[{}]",
                dims.iter()
                    .map(Dim::to_string)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            None => "unknown".into(),
        }
    }

    /// The declared width of a rank-2 tensor, when fixed.
    fn width(&self) -> Option<&Dim> {
        match self.shape.as_deref() {
            Some([_, w]) => Some(w),
            _ => None,
        }
    }
}

/// One output of a run: its name, shape and values (row-major, cast to `f32`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Output {
    /// The output's name.
    pub name: String,
    /// Its shape.
    pub shape: Vec<usize>,
    /// Its values, row-major.
    pub data: Vec<f32>,
}

impl Output {
    /// The output as a matrix, when it is of rank 2 (a rank-1 output becomes one column).
    pub fn to_matrix(&self) -> Option<Matrix> {
        match self.shape.as_slice() {
            [r, c] => Matrix::new(*r, *c, self.data.clone()).ok(),
            [r] => Matrix::new(*r, 1, self.data.clone()).ok(),
            _ => None,
        }
    }
}

/// What a model file says about itself: the header fields of the protobuf.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Header {
    /// The ONNX IR version.
    pub ir_version: i64,
    /// The version of the standard operator set.
    pub opset: Option<i64>,
    /// The producer (`sous`, `pytorch`, …) and its version.
    pub producer: String,
    /// The graph's name.
    pub graph_name: String,
}

/// An ONNX model ready to run.
pub struct Model {
    header: Header,
    inputs: Vec<TensorInfo>,
    outputs: Vec<TensorInfo>,
    metadata: BTreeMap<String, String>,
    plan: Arc<TypedRunnableModel>,
    /// The same graph compiled for batches of one row, when the batch dimension is symbolic: the
    /// monitors run one window at a time, and a plan with every shape known runs it about 15 %
    /// faster (14 against 16.5 µs for the paper's 832-100-100-100-6 network).
    plan_one: Option<Arc<TypedRunnableModel>>,
    /// A run's state kept for the next run of each plan: spawning one costs about as much as a
    /// fifth of a batch-1 run. A second thread that finds it busy spawns its own.
    state: Mutex<Option<TypedSimpleState>>,
    state_one: Mutex<Option<TypedSimpleState>>,
}

impl fmt::Debug for Model {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Model")
            .field("header", &self.header)
            .field("inputs", &self.inputs)
            .field("outputs", &self.outputs)
            .field("metadata", &self.metadata)
            .finish_non_exhaustive()
    }
}

impl Model {
    /// Reads and compiles a model file (at most [`MAX_MODEL_BYTES`]).
    pub fn load(path: &Path) -> Result<Model, ModelError> {
        let bytes =
            sous_api::input::read_bytes_capped(path, MAX_MODEL_BYTES).map_err(|source| {
                ModelError::Read {
                    path: path.to_path_buf(),
                    source,
                }
            })?;
        Model::from_bytes(&bytes)
    }

    /// Compiles a model from its bytes.
    pub fn from_bytes(bytes: &[u8]) -> Result<Model, ModelError> {
        Model::from_proto(pb::ModelProto::decode(bytes)?)
    }

    /// Compiles a model from a decoded message (for example [`crate::onnx::to_proto`]'s).
    pub fn from_proto(proto: pb::ModelProto) -> Result<Model, ModelError> {
        let graph = proto.graph.as_ref().ok_or(ModelError::NoGraph)?;
        let onnx = tract_onnx::onnx();
        check_graph(graph, &onnx)?;
        let initialized: Vec<&str> = graph.initializer.iter().map(|t| t.name.as_str()).collect();
        // Old exporters list initializers among the inputs; they are weights, not inputs.
        let inputs: Vec<TensorInfo> = graph
            .input
            .iter()
            .filter(|i| !initialized.contains(&i.name.as_str()))
            .map(tensor_info)
            .collect();
        let outputs: Vec<TensorInfo> = graph.output.iter().map(tensor_info).collect();
        if inputs.is_empty() {
            return Err(ModelError::Empty("inputs"));
        }
        if outputs.is_empty() {
            return Err(ModelError::Empty("outputs"));
        }
        if let Some(i) = inputs.iter().find(|i| i.elem_type != "float") {
            return Err(ModelError::InputType {
                name: i.name.clone(),
                found: if i.elem_type == "none" {
                    "not a tensor".into()
                } else {
                    format!("of type {}", i.elem_type)
                },
            });
        }
        let header = Header {
            ir_version: proto.ir_version,
            opset: proto
                .opset_import
                .iter()
                .find(|o| o.domain.is_empty() || o.domain == "ai.onnx")
                .map(|o| o.version),
            producer: format!("{} {}", proto.producer_name, proto.producer_version)
                .trim()
                .to_string(),
            graph_name: graph.name.clone(),
        };
        let metadata = proto
            .metadata_props
            .iter()
            .map(|e| (e.key.clone(), e.value.clone()))
            .collect();
        let plan = guarded("building", || {
            onnx.model_for_proto_model(&proto)
                .and_then(|m| m.into_optimized())
                .and_then(|m| m.into_runnable())
        })?
        .map_err(|e| ModelError::Build(format!("{e:#}")))?;
        let plan_one = batch_one_plan(&onnx, &proto, &inputs);
        Ok(Model {
            header,
            inputs,
            outputs,
            metadata,
            plan,
            plan_one,
            state: Mutex::new(None),
            state_one: Mutex::new(None),
        })
    }

    /// The file's header fields.
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// The graph inputs (without initializers), in order.
    pub fn inputs(&self) -> &[TensorInfo] {
        &self.inputs
    }

    /// The graph outputs, in order.
    pub fn outputs(&self) -> &[TensorInfo] {
        &self.outputs
    }

    /// `metadata_props`, by key.
    pub fn metadata(&self) -> &BTreeMap<String, String> {
        &self.metadata
    }

    /// `sous.kind`, when the model has it and it is `classifier` or `regression`.
    pub fn kind(&self) -> Option<Kind> {
        match self.metadata.get(keys::KIND).map(String::as_str) {
            Some("classifier") => Some(Kind::Classifier),
            Some("regression") => Some(Kind::Regression),
            _ => None,
        }
    }

    /// `sous.class_names`, decoded; `None` when the model has none.
    pub fn class_names(&self) -> Result<Option<Vec<String>>, ModelError> {
        let Some(text) = self.metadata.get(keys::CLASS_NAMES) else {
            return Ok(None);
        };
        serde_json::from_str(text)
            .map(Some)
            .map_err(|e| ModelError::Metadata {
                key: keys::CLASS_NAMES.into(),
                reason: format!("not a JSON list of strings ({e})"),
            })
    }

    /// Checks that the model takes one `[N, width]` input (a later monitor's feature vector).
    pub fn expect_inputs(&self, width: usize) -> Result<(), ModelError> {
        let [input] = self.inputs.as_slice() else {
            return Err(ModelError::InputCount {
                expected: 1,
                found: self.inputs.len(),
            });
        };
        match input.width() {
            None => Err(ModelError::InputRank {
                name: input.name.clone(),
                shape: input.shape_text(),
            }),
            Some(Dim::Fixed(w)) if *w == width as u64 => Ok(()),
            Some(w) => Err(ModelError::WrongWidth {
                name: input.name.clone(),
                model: w.to_string(),
                expected: width,
            }),
        }
    }

    /// Checks that the model's `sous.class_names` are exactly `classes`, in order, and that its one
    /// output is that wide where its shape says.
    pub fn expect_classes(&self, classes: &[&str]) -> Result<(), ModelError> {
        let found = self.class_names()?.ok_or_else(|| ModelError::Metadata {
            key: keys::CLASS_NAMES.into(),
            reason: "missing: the model does not name its classes".into(),
        })?;
        if found.iter().map(String::as_str).ne(classes.iter().copied()) {
            return Err(ModelError::Classes {
                expected: classes.iter().map(|s| s.to_string()).collect(),
                found,
            });
        }
        for out in &self.outputs {
            if let Some(Dim::Fixed(w)) = out.width()
                && *w != classes.len() as u64
            {
                return Err(ModelError::OutputWidth {
                    name: out.name.clone(),
                    shape: out.shape_text(),
                    classes: classes.len(),
                });
            }
        }
        Ok(())
    }

    /// Runs the model on one batch per input, in the model's input order.
    pub fn run(&self, batches: &[&Matrix]) -> Result<Vec<Output>, ModelError> {
        if batches.len() != self.inputs.len() {
            return Err(ModelError::InputCount {
                expected: self.inputs.len(),
                found: batches.len(),
            });
        }
        let mut values = tvec![];
        for (info, batch) in self.inputs.iter().zip(batches) {
            check_batch(info, batch)?;
            let tensor = Tensor::from_shape(&[batch.rows(), batch.cols()], batch.as_slice())
                .map_err(|e| ModelError::Run(format!("{e:#}")))?;
            values.push(tensor.into_tvalue());
        }
        let (plan, state) = match &self.plan_one {
            Some(one) if batches.iter().all(|b| b.rows() == 1) => (one, &self.state_one),
            _ => (&self.plan, &self.state),
        };
        let results = guarded("running", || run_plan(plan, state, values))?
            .map_err(|e| ModelError::Run(format!("{e:#}")))?;
        results
            .iter()
            .enumerate()
            .map(|(i, value)| {
                let name = self
                    .outputs
                    .get(i)
                    .map_or_else(|| format!("output{i}"), |o| o.name.clone());
                let as_f32 = value.cast_to::<f32>().map_err(|_| ModelError::OutputType {
                    name: name.clone(),
                    found: format!("{:?}", value.datum_type()),
                })?;
                let view = as_f32
                    .to_plain_array_view::<f32>()
                    .map_err(|e| ModelError::Run(format!("{e:#}")))?;
                Ok(Output {
                    name,
                    shape: value.shape().to_vec(),
                    data: view.iter().copied().collect(),
                })
            })
            .collect()
    }

    /// Runs the model on batches named by input (every input needs one).
    pub fn run_named(&self, batches: &BTreeMap<String, Matrix>) -> Result<Vec<Output>, ModelError> {
        if let Some(name) = batches
            .keys()
            .find(|n| !self.inputs.iter().any(|i| &i.name == *n))
        {
            return Err(ModelError::UnknownInput {
                name: name.clone(),
                known: self
                    .inputs
                    .iter()
                    .map(|i| i.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
        let ordered = self
            .inputs
            .iter()
            .map(|i| {
                batches
                    .get(&i.name)
                    .ok_or_else(|| ModelError::MissingInput(i.name.clone()))
            })
            .collect::<Result<Vec<_>, _>>()?;
        self.run(&ordered)
    }

    /// Runs a one-input, one-output model on `x` and gives the output as a matrix (class
    /// probabilities or values, one row per row of `x`).
    pub fn predict(&self, x: &Matrix) -> Result<Matrix, ModelError> {
        let outputs = self.run(&[x])?;
        let first = outputs.first().ok_or(ModelError::Empty("outputs"))?;
        first.to_matrix().ok_or_else(|| ModelError::OutputType {
            name: first.name.clone(),
            found: format!("a tensor of shape {:?}, not a matrix", first.shape),
        })
    }
}

/// The graph compiled with every input fixed to `[1, F]`, when the inputs are `[batch, F]` with a
/// batch dimension that is not fixed; `None` when there is no such dimension or tract cannot compile
/// it that way (the general plan then runs every batch).
fn batch_one_plan(
    onnx: &tract_onnx::model::Onnx,
    proto: &pb::ModelProto,
    inputs: &[TensorInfo],
) -> Option<Arc<TypedRunnableModel>> {
    let mut symbolic = false;
    let mut widths = Vec::with_capacity(inputs.len());
    for i in inputs {
        match i.shape.as_deref() {
            Some([Dim::Fixed(1), Dim::Fixed(w)]) => widths.push(*w as usize),
            Some([_, Dim::Fixed(w)]) => {
                symbolic = true;
                widths.push(*w as usize);
            }
            _ => return None,
        }
    }
    if !symbolic {
        return None;
    }
    guarded("building", || -> TractResult<_> {
        let mut model = onnx.model_for_proto_model(proto)?;
        for (i, w) in widths.iter().enumerate() {
            model.set_input_fact(i, f32::fact([1, *w]).into())?;
        }
        model.into_optimized()?.into_runnable()
    })
    .ok()?
    .ok()
}

/// Runs `plan` in the kept state when it is free (spawning it the first time), else in a new one.
/// A state whose run failed is dropped rather than trusted again.
fn run_plan(
    plan: &Arc<TypedRunnableModel>,
    slot: &Mutex<Option<TypedSimpleState>>,
    values: TVec<TValue>,
) -> TractResult<TVec<TValue>> {
    let Ok(mut kept) = slot.try_lock() else {
        // Busy in another thread, or poisoned by a panic caught in `guarded`.
        return plan.run(values);
    };
    let state = match kept.as_mut() {
        Some(state) => state,
        None => kept.insert(plan.spawn()?),
    };
    let result = state.run(values);
    if result.is_err() {
        *kept = None;
    }
    result
}

/// Calls into tract, turning a panic into an error.
fn guarded<T>(during: &'static str, f: impl FnOnce() -> T) -> Result<T, ModelError> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|payload| {
        let message = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic without a message".into());
        ModelError::Panicked { during, message }
    })
}

/// Operators tract knows, and no external tensor data.
fn check_graph(graph: &pb::GraphProto, onnx: &tract_onnx::model::Onnx) -> Result<(), ModelError> {
    for node in &graph.node {
        if !onnx.op_register.0.contains_key(&node.op_type) {
            let name = if node.name.is_empty() {
                node.output.first().cloned().unwrap_or_default()
            } else {
                node.name.clone()
            };
            return Err(ModelError::UnsupportedOp {
                node: name,
                op: node.op_type.clone(),
                domain: node.domain.clone(),
            });
        }
    }
    let external = pb::tensor_proto::DataLocation::External as i32;
    if let Some(t) = graph
        .initializer
        .iter()
        .find(|t| t.data_location == Some(external) || !t.external_data.is_empty())
    {
        return Err(ModelError::ExternalData(t.name.clone()));
    }
    Ok(())
}

fn tensor_info(v: &pb::ValueInfoProto) -> TensorInfo {
    use pb::tensor_shape_proto::dimension::Value;
    // A tensor is the only kind of type tract's proto knows.
    let tensor = v
        .r#type
        .as_ref()
        .and_then(|t| t.value.as_ref())
        .map(|pb::type_proto::Value::TensorType(t)| t);
    let elem_type = tensor.map_or_else(
        || "none".to_string(),
        |t| match pb::tensor_proto::DataType::try_from(t.elem_type) {
            Ok(d) => d.as_str_name().to_lowercase(),
            Err(_) => format!("unknown type {}", t.elem_type),
        },
    );
    let shape = tensor.and_then(|t| t.shape.as_ref()).map(|s| {
        s.dim
            .iter()
            .map(|d| match &d.value {
                Some(Value::DimValue(n)) if *n >= 0 => Dim::Fixed(*n as u64),
                Some(Value::DimParam(p)) if !p.is_empty() => Dim::Symbolic(p.clone()),
                _ => Dim::Unknown,
            })
            .collect()
    });
    TensorInfo {
        name: v.name.clone(),
        elem_type,
        shape,
    }
}

fn check_batch(info: &TensorInfo, batch: &Matrix) -> Result<(), ModelError> {
    let Some([rows, width]) = info.shape.as_deref() else {
        return Err(ModelError::InputRank {
            name: info.name.clone(),
            shape: info.shape_text(),
        });
    };
    if let Dim::Fixed(w) = width
        && *w != batch.cols() as u64
    {
        return Err(ModelError::InputWidth {
            name: info.name.clone(),
            expected: w.to_string(),
            found: batch.cols(),
        });
    }
    if batch.rows() == 0 {
        return Err(ModelError::EmptyBatch(info.name.clone()));
    }
    if let Dim::Fixed(n) = rows
        && *n != batch.rows() as u64
    {
        return Err(ModelError::BatchSize {
            name: info.name.clone(),
            expected: *n,
            found: batch.rows(),
        });
    }
    Ok(())
}
