//! `sous model check`: what an ONNX model takes and gives, and what it computes for an input, with
//! the same loader the learned monitors use (tract-onnx).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use serde_json::{Value, json};
use sous_learned::{Matrix, Model, Output, TensorInfo};

use crate::error::{CliError, CliResult};

/// Arguments of `sous model`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// Load an ONNX model as the learned monitors do, print its inputs, outputs and metadata, and
    /// run it on an input. Exit 2 when the model or the input is refused.
    Check(CheckArgs),
}

#[derive(Debug, clap::Args)]
struct CheckArgs {
    /// The model file.
    #[arg(value_name = "FILE.onnx")]
    file: PathBuf,
    /// Run the model on this JSON input: `{"input": [[...], ...]}` (rows of features) for a model
    /// of one input, or `{"inputs": {"NAME": [[...]], ...}}` naming each input. The results go to
    /// stdout as JSON, `{"outputs": {"NAME": [[...]]}, "model": {...}}`; the description goes to
    /// stderr unless --json puts it in that object only.
    #[arg(long, value_name = "IN.json")]
    input: Option<PathBuf>,
    /// Print the description as JSON: {"file", "model": {"header", "inputs", "outputs", "metadata"}}.
    #[arg(long)]
    json: bool,
}

/// Runs the command.
pub fn run(args: Args) -> CliResult {
    match args.command {
        Command::Check(a) => check(a),
    }
}

fn check(args: CheckArgs) -> CliResult {
    let name = args.file.display().to_string();
    let model = Model::load(&args.file).map_err(|e| match e {
        // The read error names the file already.
        e @ sous_learned::ModelError::Read { .. } => CliError::BadInput(e.to_string()),
        e => CliError::BadInput(format!("{name}: {e}")),
    })?;
    let description = describe_json(&model);
    let Some(input) = &args.input else {
        if args.json {
            println!("{}", json!({ "file": name, "model": description }));
        } else {
            print!("{}", describe(&name, &model));
        }
        return Ok(());
    };
    let batches = read_input(input, &model)?;
    let outputs = model
        .run_named(&batches)
        .map_err(|e| CliError::BadInput(format!("{}: {e}", input.display())))?;
    if !args.json {
        eprint!("{}", describe(&name, &model));
    }
    let outputs: serde_json::Map<String, Value> = outputs
        .iter()
        .map(|o| (o.name.clone(), nested(o)))
        .collect();
    println!("{}", json!({ "outputs": outputs, "model": description }));
    Ok(())
}

/// The human description: header, inputs, outputs, metadata.
fn describe(name: &str, model: &Model) -> String {
    let mut s = String::new();
    let h = model.header();
    let opset = h.opset.map_or("none".to_string(), |o| o.to_string());
    let _ = writeln!(s, "{name}: ONNX IR {}, opset {opset}", h.ir_version);
    if !h.producer.is_empty() {
        let _ = writeln!(s, "producer: {}", h.producer);
    }
    let line = |s: &mut String, t: &TensorInfo| {
        let _ = writeln!(s, "  {} {} {}", t.name, t.elem_type, t.shape_text());
    };
    let _ = writeln!(s, "inputs:");
    model.inputs().iter().for_each(|t| line(&mut s, t));
    let _ = writeln!(s, "outputs:");
    model.outputs().iter().for_each(|t| line(&mut s, t));
    if model.metadata().is_empty() {
        let _ = writeln!(s, "metadata: none");
    } else {
        let _ = writeln!(s, "metadata:");
        for (k, v) in model.metadata() {
            let _ = writeln!(s, "  {k}: {v}");
        }
    }
    s
}

fn describe_json(model: &Model) -> Value {
    json!({
        "header": model.header(),
        "inputs": model.inputs(),
        "outputs": model.outputs(),
        "metadata": model.metadata(),
    })
}

/// The input file: exactly one of `input` (a one-input model's rows) and `inputs` (rows by name).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct InputFile {
    input: Option<Vec<Vec<f64>>>,
    inputs: Option<BTreeMap<String, Vec<Vec<f64>>>>,
}

fn read_input(path: &Path, model: &Model) -> Result<BTreeMap<String, Matrix>, CliError> {
    let p = path.display();
    let bad = |m: String| CliError::BadInput(format!("{p}: {m}"));
    let text = sous_api::input::read_text(path).map_err(|e| bad(format!("cannot read: {e}")))?;
    let file: InputFile = serde_json::from_str(&text)
        .map_err(|e| CliError::BadInput(format!("{p}:{}:{}: {e}", e.line(), e.column())))?;
    let named: Vec<(String, Vec<Vec<f64>>)> = match (file.input, file.inputs) {
        (Some(rows), None) => match model.inputs() {
            [only] => vec![(only.name.clone(), rows)],
            several => {
                return Err(bad(format!(
                    "the model has {} inputs ({}); name each under \"inputs\"",
                    several.len(),
                    several
                        .iter()
                        .map(|i| i.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )));
            }
        },
        (None, Some(map)) => map.into_iter().collect(),
        (Some(_), Some(_)) => return Err(bad("give \"input\" or \"inputs\", not both".into())),
        (None, None) => {
            return Err(bad(
                "no \"input\" (rows for a one-input model) or \"inputs\" (rows by input name)"
                    .into(),
            ));
        }
    };
    named
        .into_iter()
        .map(|(name, rows)| Ok((name.clone(), to_matrix(&name, &rows).map_err(&bad)?)))
        .collect()
}

/// Rows of JSON numbers as an f32 matrix; a value beyond f32's range is refused rather than
/// silently becoming infinite.
fn to_matrix(name: &str, rows: &[Vec<f64>]) -> Result<Matrix, String> {
    let mut f32_rows = Vec::with_capacity(rows.len());
    for (r, row) in rows.iter().enumerate() {
        let mut out = Vec::with_capacity(row.len());
        for (c, &v) in row.iter().enumerate() {
            let x = v as f32;
            if !x.is_finite() {
                return Err(format!(
                    "input `{name}` row {r}, column {c}: {v} is beyond the range of f32"
                ));
            }
            out.push(x);
        }
        f32_rows.push(out);
    }
    Matrix::from_rows(&f32_rows).map_err(|e| format!("input `{name}`: {e}"))
}

/// An output as nested JSON arrays following its shape (a scalar for rank 0). f32 values are
/// widened to f64 exactly; NaN and infinities print as null.
fn nested(o: &Output) -> Value {
    fn level(shape: &[usize], data: &[f32]) -> Value {
        match shape.split_first() {
            None => data.first().map_or(Value::Null, |&v| json!(f64::from(v))),
            Some((&n, rest)) => {
                let stride: usize = rest.iter().product();
                Value::Array(
                    (0..n)
                        .map(|i| level(rest, data.get(i * stride..(i + 1) * stride).unwrap_or(&[])))
                        .collect(),
                )
            }
        }
    }
    level(&o.shape, &o.data)
}
