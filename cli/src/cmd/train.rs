//! `sous train NET --data DIR --seed S --out FILE.onnx`: trains one of the paper's networks on a
//! collected dataset and writes it as ONNX, with a report (`FILE.json`: the rows, classes, history
//! and validation figures) and its training curves (`FILE.png`).
//!
//! | net | rows | output |
//! |---|---|---|
//! | `slicenet` | every labelled window | the six contact events |
//! | `hitting` | the board- and food-hit protocols | in air, hitting the board, hitting the food |
//! | `slicing` | slicing, slicing in air, the scrapes | in air, hitting the board, scraping the food, slicing, scraping the board |
//! | `foodnet` | the food hits' windows labelled hitting the food | the food (novel foods left out) |
//! | `regression` | the same windows | the food's φ_x, φ_z (cm) |
//!
//! The input is a named subset of the 832 features (`--features`, the paper's `mfcc+forces` by
//! default). Validation is on held-out seeds (`--validation-seeds`, new food instances) or on a
//! seeded random fraction of the rows.

use crate::cmd::trial::{write_file, write_json};
use crate::error::{CliError, CliResult};
use serde::Serialize;
use sous_api::ContactState;
use sous_dataset::WindowRow;
use sous_dataset::store::{dataset_files, read_windows};
use sous_features::Subset;
use sous_features::layout::feature_name;
use sous_learned::onnx::{FeatureSet, ModelInfo};
use sous_learned::{Dataset, EarlyStopping, Matrix, Targets, TrainConfig, train};
use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

/// The networks `sous train` makes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Net {
    /// The six contact events.
    Slicenet,
    /// Contact events while moving onto the board or the food.
    Hitting,
    /// Contact events while slicing and scraping.
    Slicing,
    /// The food, from the first touch.
    Foodnet,
    /// The food's slicing φ, from the first touch.
    Regression,
}

impl Net {
    fn name(self) -> &'static str {
        match self {
            Net::Slicenet => "slicenet",
            Net::Hitting => "hitting",
            Net::Slicing => "slicing",
            Net::Foodnet => "foodnet",
            Net::Regression => "regression",
        }
    }

    /// The contact classes of an event net.
    fn events(self) -> Option<Vec<ContactState>> {
        use ContactState::*;
        match self {
            Net::Slicenet => Some(ContactState::ALL.to_vec()),
            Net::Hitting => Some(vec![InAir, HittingBoard, HittingObject]),
            Net::Slicing => Some(vec![
                InAir,
                HittingBoard,
                ScrapingObject,
                SlicingObject,
                ScrapingBoard,
            ]),
            Net::Foodnet | Net::Regression => None,
        }
    }

    /// Whether a row of this protocol feeds the net.
    fn takes(self, protocol: &str) -> bool {
        match self {
            Net::Slicenet => true,
            Net::Hitting => matches!(protocol, "board_hits" | "food_hits"),
            Net::Slicing => matches!(
                protocol,
                "slicing" | "air_slicing" | "food_scrapes" | "board_scrapes"
            ),
            Net::Foodnet | Net::Regression => protocol == "food_hits",
        }
    }
}

/// Arguments of `sous train`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The network.
    #[arg(value_enum)]
    net: Net,
    /// The dataset: a `sous collect` folder (or its `dataset/` folder).
    #[arg(long, value_name = "DIR")]
    data: PathBuf,
    /// The training seed: the initial weights, the shuffles, the dropout masks, the validation rows.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The ONNX file to write (its report goes beside it as .json, its curves as .png).
    #[arg(long, value_name = "FILE.onnx")]
    out: PathBuf,
    /// The input features: a named subset of the 832 (`all`, `audio`, `forces`, `mfcc`,
    /// `mfcc+forces`, `chroma`, `mel`, `contrast`, `tonnetz`, `mic0`…`mic3`).
    #[arg(long, default_value = "mfcc+forces")]
    features: String,
    /// The food catalog whose novel foods (`novel: true`) FoodNet and the regression never train on.
    #[arg(long, value_name = "DIR", default_value = "foods")]
    catalog: PathBuf,
    /// Train on the simulator's truth instead of the `label` column (which `sous label` fills).
    #[arg(long)]
    truth: bool,
    /// Passes over the data (1 to 10 000); the paper's 50.
    #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    epochs: u32,
    /// Validate on the rows of these seeds (`A-B`, or `S` for one), new food instances, and train on
    /// the others.
    #[arg(long, value_parser = crate::values::held_out_seeds)]
    validation_seeds: Option<std::ops::RangeInclusive<u64>>,
    /// Otherwise validate on this fraction of the rows, chosen by the seed (0 for none).
    #[arg(long, default_value_t = 0.2, value_parser = crate::values::validation_fraction)]
    validation: f32,
    /// Stop when the validation loss has not improved for this many epochs, keeping the best
    /// epoch's weights.
    #[arg(long, value_name = "EPOCHS", value_parser = clap::value_parser!(u32).range(1..=10_000))]
    patience: Option<u32>,
    /// At most this many windows labelled in air per episode for the event nets (the data are
    /// mostly free motion); 0 keeps them all.
    #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u32).range(0..=10_000_000))]
    max_in_air: u32,
}

/// The training rows of one net: features, target, and the seed they came from.
struct Rows {
    x: Vec<f32>,
    classes: Vec<usize>,
    values: Vec<f32>,
    seeds: Vec<u64>,
}

#[derive(Debug, Serialize)]
struct Report {
    net: &'static str,
    command: String,
    features: String,
    inputs: usize,
    outputs: Vec<String>,
    training_rows: usize,
    validation_rows: usize,
    rows_per_output: BTreeMap<String, usize>,
    validation: Option<Validation>,
    history: sous_learned::History,
}

#[derive(Debug, Serialize)]
struct Validation {
    /// How the validation rows were chosen.
    rows: String,
    /// Classifiers: weighted F1, accuracy and per-class figures.
    #[serde(skip_serializing_if = "Option::is_none")]
    weighted_f1: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    accuracy: Option<f64>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    per_class: Vec<ClassFigures>,
    /// Regression: mean absolute error per output (cm).
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    mae: BTreeMap<String, f64>,
}

#[derive(Debug, Serialize)]
struct ClassFigures {
    class: String,
    support: usize,
    precision: f64,
    recall: f64,
    f1: f64,
}

/// Runs the command.
pub fn run(args: Args) -> CliResult {
    let subset = Subset::parse(&args.features).ok_or_else(|| {
        let names: Vec<String> = Subset::all_named().iter().map(|s| s.name()).collect();
        CliError::BadInput(format!(
            "--features {}: no such feature set; the sets are: {}",
            args.features,
            names.join(", ")
        ))
    })?;
    let columns = subset.indices();
    let files = dataset_files(&args.data).map_err(|e| CliError::BadInput(e.to_string()))?;
    let novel = match args.net {
        Net::Foodnet | Net::Regression => novel_foods(&args.catalog)?,
        _ => Vec::new(),
    };
    let outputs: Vec<String> = match args.net.events() {
        Some(events) => events.iter().map(|c| c.name().to_string()).collect(),
        None if args.net == Net::Regression => vec!["phi_x_cm".into(), "phi_z_cm".into()],
        None => foods_in(&files, &novel)?,
    };
    let mut rows = Rows {
        x: Vec::new(),
        classes: Vec::new(),
        values: Vec::new(),
        seeds: Vec::new(),
    };
    for f in &files {
        let (_, windows) = read_windows(f).map_err(|e| CliError::BadInput(e.to_string()))?;
        // In-air windows are kept evenly over the episode, every `stride`-th of them.
        let label_of = |w: &WindowRow| {
            if args.truth {
                w.truth.clone()
            } else {
                w.label.clone()
            }
        };
        let air_total = windows
            .iter()
            .filter(|w| args.net.takes(&w.protocol) && label_of(w) == "in_air")
            .count();
        let stride = match args.max_in_air as usize {
            0 => 1,
            max => air_total.div_ceil(max).max(1),
        };
        let mut in_air = 0;
        for w in &windows {
            if !args.net.takes(&w.protocol) {
                continue;
            }
            let label = if args.truth { &w.truth } else { &w.label };
            if label.is_empty() {
                return Err(CliError::BadInput(format!(
                    "{}: window {} has no {}; label the dataset first (`sous label {}`)",
                    f.display(),
                    w.index,
                    if args.truth { "truth" } else { "label" },
                    args.data.display()
                )));
            }
            if label == "in_air" && args.net.events().is_some() {
                in_air += 1;
                if (in_air - 1) % stride != 0 {
                    continue;
                }
            }
            let target = match args.net {
                Net::Foodnet | Net::Regression => {
                    if label != "hitting_object" || novel.contains(&w.food) {
                        continue;
                    }
                    outputs.iter().position(|c| *c == w.food)
                }
                _ => outputs.iter().position(|c| c == label),
            };
            let Some(target) = target.or((args.net == Net::Regression).then_some(0)) else {
                continue;
            };
            push_row(&mut rows, w, &columns, target, args.net);
        }
    }
    let n = rows.seeds.len();
    if n == 0 {
        return Err(CliError::BadInput(format!(
            "{}: no windows for {} (it takes the protocols' windows listed in `sous train --help`)",
            args.data.display(),
            args.net.name()
        )));
    }
    let x = Matrix::new(n, columns.len(), std::mem::take(&mut rows.x))
        .map_err(|e| CliError::Failed(e.to_string()))?;
    let targets = if args.net == Net::Regression {
        Targets::Values(
            Matrix::new(n, 2, std::mem::take(&mut rows.values))
                .map_err(|e| CliError::Failed(e.to_string()))?,
        )
    } else {
        Targets::Classes {
            labels: rows.classes.clone(),
            classes: outputs.len(),
        }
    };
    let all = Dataset::new(x, targets).map_err(|e| CliError::BadInput(e.to_string()))?;
    let (training, validation, how) = split(&args, &all, &rows)?;
    let mut config = if args.net == Net::Regression {
        TrainConfig::regression()
    } else {
        TrainConfig::classifier()
    };
    config.seed = args.seed;
    config.epochs = args.epochs as usize;
    config.early_stopping = args.patience.map(|patience| EarlyStopping {
        patience: patience as usize,
        min_delta: 0.0,
    });
    let bar = crate::cmd::trial::progress_bar(config.epochs as u64, "epochs")?;
    let trained = train(&config, &training, validation.as_ref(), |e| {
        bar.set_position(e.epoch as u64);
        ControlFlow::Continue(())
    })
    .map_err(|e| CliError::BadInput(e.to_string()))?;
    bar.finish_and_clear();
    let command = format!(
        "sous train {} --data {} --seed {} --features {} --epochs {}{}{} --max-in-air {}",
        args.net.name(),
        args.data.display(),
        args.seed,
        args.features,
        args.epochs,
        if args.truth { " --truth" } else { "" },
        match &args.validation_seeds {
            Some(r) => format!(" --validation-seeds {}-{}", r.start(), r.end()),
            None => format!(" --validation {}", args.validation),
        },
        args.max_in_air
    );
    let info = ModelInfo {
        feature_set: FeatureSet {
            name: subset.name(),
            columns: Some(columns.iter().filter_map(|&i| feature_name(i)).collect()),
            count: columns.len(),
        },
        output_names: outputs.clone(),
        training_data_hash: training.content_hash(),
        command: command.clone(),
        seed: args.seed,
    };
    let bytes = sous_learned::onnx::export(&trained.mlp, &info)
        .map_err(|e| CliError::Failed(e.to_string()))?;
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| CliError::BadInput(format!("{}: cannot create: {e}", dir.display())))?;
    }
    write_file(&args.out, &bytes)?;
    let figures = match &validation {
        Some(v) => Some(validate(&trained.mlp, v, &outputs, how)?),
        None => None,
    };
    let mut rows_per_output = BTreeMap::new();
    if args.net == Net::Regression {
        rows_per_output.insert("rows".into(), n);
    } else {
        for &c in &rows.classes {
            *rows_per_output.entry(outputs[c].clone()).or_insert(0) += 1;
        }
    }
    let report = Report {
        net: args.net.name(),
        command,
        features: subset.name(),
        inputs: columns.len(),
        outputs,
        training_rows: training.len(),
        validation_rows: validation.as_ref().map_or(0, |v| v.len()),
        rows_per_output,
        validation: figures,
        history: trained.history.clone(),
    };
    print_report(&report);
    write_json(&args.out.with_extension("json"), &report)?;
    let title = format!("sous train {}", args.net.name());
    match sous_learned::training_curves_png(&trained.history, &title) {
        Ok(png) => write_file(&args.out.with_extension("png"), png)?,
        Err(e) => eprintln!("no training curves: {e}"),
    }
    println!("model: {}", args.out.display());
    Ok(())
}

fn push_row(rows: &mut Rows, w: &WindowRow, columns: &[usize], target: usize, net: Net) {
    rows.x.extend(
        columns
            .iter()
            .map(|&i| w.features.get(i).copied().unwrap_or(0.0)),
    );
    rows.seeds.push(w.seed);
    if net == Net::Regression {
        rows.values.extend([w.phi_x_cm, w.phi_z_cm]);
    } else {
        rows.classes.push(target);
    }
}

/// The training and validation sets, and how the validation rows were chosen.
fn split(
    args: &Args,
    all: &Dataset,
    rows: &Rows,
) -> Result<(Dataset, Option<Dataset>, String), CliError> {
    if let Some(range) = &args.validation_seeds {
        let (val, train): (Vec<usize>, Vec<usize>) =
            (0..rows.seeds.len()).partition(|&i| range.contains(&rows.seeds[i]));
        if val.is_empty() || train.is_empty() {
            return Err(CliError::BadInput(format!(
                "--validation-seeds {}-{}: the dataset must hold rows of those seeds and of others",
                range.start(),
                range.end()
            )));
        }
        return Ok((
            all.select_rows(&train),
            Some(all.select_rows(&val)),
            format!("seeds {}-{} held out", range.start(), range.end()),
        ));
    }
    if args.validation > 0.0 {
        let (t, v) = all
            .split_validation(args.validation, args.seed)
            .map_err(|e| CliError::BadInput(format!("--validation {}: {e}", args.validation)))?;
        return Ok((
            t,
            Some(v),
            format!("{} of the rows, by seed {}", args.validation, args.seed),
        ));
    }
    Ok((all.clone(), None, String::new()))
}

/// The validation figures of a trained net.
fn validate(
    mlp: &sous_learned::Mlp,
    v: &Dataset,
    outputs: &[String],
    how: String,
) -> Result<Validation, CliError> {
    let pred = mlp
        .predict(v.features())
        .map_err(|e| CliError::Failed(e.to_string()))?;
    let mut out = Validation {
        rows: how,
        weighted_f1: None,
        accuracy: None,
        per_class: Vec::new(),
        mae: BTreeMap::new(),
    };
    match v.targets() {
        Targets::Values(t) => {
            for (j, name) in outputs.iter().enumerate() {
                let mae = (0..t.rows())
                    .map(|i| f64::from((pred.row(i)[j] - t.row(i)[j]).abs()))
                    .sum::<f64>()
                    / t.rows().max(1) as f64;
                out.mae.insert(name.clone(), mae);
            }
        }
        Targets::Classes { labels, classes } => {
            let k = *classes;
            let mut confusion = vec![vec![0usize; k]; k];
            for (i, &l) in labels.iter().enumerate() {
                let row = pred.row(i);
                let p = (0..k)
                    .max_by(|&a, &b| row[a].total_cmp(&row[b]))
                    .unwrap_or(0);
                confusion[l][p] += 1;
            }
            let total: usize = labels.len();
            let mut weighted = 0.0;
            for c in 0..k {
                let support: usize = confusion[c].iter().sum();
                let predicted: usize = (0..k).map(|t| confusion[t][c]).sum();
                let tp = confusion[c][c] as f64;
                let precision = tp / predicted.max(1) as f64;
                let recall = tp / support.max(1) as f64;
                let f1 = if precision + recall > 0.0 {
                    2.0 * precision * recall / (precision + recall)
                } else {
                    0.0
                };
                weighted += f1 * support as f64 / total.max(1) as f64;
                if support > 0 {
                    out.per_class.push(ClassFigures {
                        class: outputs[c].clone(),
                        support,
                        precision,
                        recall,
                        f1,
                    });
                }
            }
            out.weighted_f1 = Some(weighted);
            out.accuracy =
                Some((0..k).map(|c| confusion[c][c]).sum::<usize>() as f64 / total.max(1) as f64);
        }
    }
    Ok(out)
}

fn print_report(r: &Report) {
    println!(
        "{}: {} inputs ({}), {} outputs, {} training rows, {} validation rows",
        r.net,
        r.inputs,
        r.features,
        r.outputs.len(),
        r.training_rows,
        r.validation_rows
    );
    if let Some(v) = &r.validation {
        if let (Some(f1), Some(acc)) = (v.weighted_f1, v.accuracy) {
            println!(
                "validation ({}): weighted F1 {f1:.4}, accuracy {acc:.4}",
                v.rows
            );
            for c in &v.per_class {
                println!(
                    "  {:<18} {:>6} rows  precision {:.3}  recall {:.3}  F1 {:.3}",
                    c.class, c.support, c.precision, c.recall, c.f1
                );
            }
        }
        for (name, mae) in &v.mae {
            println!("validation ({}): MAE {name} {mae:.4} cm", v.rows);
        }
    }
}

/// The foods the catalog marks novel (never trained on: the paper's peach, pear and jalapeño).
fn novel_foods(dir: &Path) -> Result<Vec<String>, CliError> {
    let catalog = crate::cmd::common::food_catalog(dir)
        .map_err(|e| CliError::BadInput(format!("--catalog: {e}")))?;
    Ok(catalog
        .into_iter()
        .filter(|f| f.novel)
        .map(|f| f.name)
        .collect())
}

/// FoodNet's classes: the foods of the food-hit episodes, novel ones left out, sorted.
fn foods_in(files: &[PathBuf], novel: &[String]) -> Result<Vec<String>, CliError> {
    let mut foods: Vec<String> = Vec::new();
    for f in files {
        let name = f.file_name().and_then(|n| n.to_str()).unwrap_or("");
        // `food_hits__<food>__s<seed>.parquet`, as `sous collect` names them.
        if let Some(rest) = name.strip_prefix("food_hits__")
            && let Some((food, _)) = rest.split_once("__")
            && !novel.iter().any(|n| n == food)
            && !foods.iter().any(|x| x == food)
        {
            foods.push(food.to_string());
        }
    }
    foods.sort();
    if foods.is_empty() {
        return Err(CliError::BadInput(
            "no food-hit episodes (food_hits__FOOD__sSEED.parquet) in the dataset".into(),
        ));
    }
    Ok(foods)
}
