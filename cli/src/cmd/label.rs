//! `sous label DIR`: (re)labels a collected dataset in place, as the paper did (the executing skill,
//! refined by changepoints and the force gradient) or from the simulator's truth, and reports how
//! the labels agree with the truth, per class, with the confusion matrix.

use crate::cmd::trial::{pool, progress_bar, write_json};
use crate::error::{CliError, CliResult};
use rayon::prelude::*;
use serde::Serialize;
use sous_api::ContactState;
use sous_dataset::label::{Agreement, LabelSource, label_episode};
use sous_dataset::store::{dataset_files, read_windows, write_windows};
use std::path::PathBuf;

/// Arguments of `sous label`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The collection's folder (or its `dataset/` folder, or a folder of Parquet files).
    dir: PathBuf,
    /// `paper`: the skill context refined by changepoints and the force gradient, the procedure a
    /// robot's data gets; `truth`: the simulator's contact state.
    #[arg(long, default_value = "paper")]
    labels: LabelSource,
    /// Report the agreement as JSON to FILE (also written to DIR/labels.json).
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Files labelled in parallel (1 to 1024); by default one per core.
    #[arg(long, value_parser = crate::values::threads)]
    threads: Option<usize>,
}

#[derive(Debug, Serialize)]
struct ClassReport {
    class: &'static str,
    truth_windows: usize,
    recall: f64,
    precision: f64,
}

#[derive(Debug, Serialize)]
struct Report {
    labels: &'static str,
    files: usize,
    windows: usize,
    agreement: f64,
    per_class: Vec<ClassReport>,
    /// `confusion[truth][label]`, classes in `classes` order.
    classes: Vec<&'static str>,
    confusion: Vec<Vec<usize>>,
}

/// Runs the command.
pub fn run(args: Args) -> CliResult {
    let files = dataset_files(&args.dir).map_err(|e| CliError::BadInput(e.to_string()))?;
    // Every file is read and checked before any is rewritten.
    for f in &files {
        read_windows(f).map_err(|e| CliError::BadInput(e.to_string()))?;
    }
    let pool = pool(args.threads)?;
    let bar = progress_bar(files.len() as u64, "files")?;
    let parts: Vec<Result<Agreement, CliError>> = pool.install(|| {
        files
            .par_iter()
            .map(|f| {
                let (mut meta, mut rows) =
                    read_windows(f).map_err(|e| CliError::BadInput(e.to_string()))?;
                label_episode(&mut rows, args.labels);
                meta.insert("sous.labels".into(), args.labels.name().into());
                write_windows(f, &meta, &rows).map_err(|e| CliError::Failed(e.to_string()))?;
                let mut a = Agreement::default();
                a.add(&rows);
                bar.inc(1);
                Ok(a)
            })
            .collect()
    });
    bar.finish_and_clear();
    let mut all = Agreement::default();
    for p in parts {
        let p = p?;
        for (row, add) in all.counts.iter_mut().zip(p.counts) {
            for (c, n) in row.iter_mut().zip(add) {
                *c += n;
            }
        }
    }
    let report = Report {
        labels: args.labels.name(),
        files: files.len(),
        windows: all.total(),
        agreement: all.accuracy(),
        per_class: all
            .per_class()
            .into_iter()
            .map(|(c, n, recall, precision)| ClassReport {
                class: c.name(),
                truth_windows: n,
                recall,
                precision,
            })
            .collect(),
        classes: ContactState::ALL.iter().map(|c| c.name()).collect(),
        confusion: all.counts.iter().map(|r| r.to_vec()).collect(),
    };
    print_report(&report);
    let dir = if args.dir.join("dataset").is_dir() {
        args.dir.clone()
    } else {
        args.dir.parent().map(PathBuf::from).unwrap_or_default()
    };
    write_json(&dir.join("labels.json"), &report)?;
    if let Some(f) = &args.json {
        write_json(f, &report)?;
    }
    Ok(())
}

fn print_report(r: &Report) {
    println!(
        "{} files, {} windows with truth: labels ({}) agree with the truth on {:.1} %",
        r.files,
        r.windows,
        r.labels,
        100.0 * r.agreement
    );
    println!();
    println!(
        "{:<16} {:>9} {:>8} {:>10}",
        "class", "windows", "recall", "precision"
    );
    for c in &r.per_class {
        println!(
            "{:<16} {:>9} {:>7.1}% {:>9.1}%",
            c.class,
            c.truth_windows,
            100.0 * c.recall,
            100.0 * c.precision
        );
    }
    println!();
    println!("confusion (rows: truth, columns: label)");
    let short: Vec<String> = r.classes.iter().map(|c| abbreviate(c)).collect();
    println!(
        "{:<16} {}",
        "",
        short.iter().map(|s| format!("{s:>9}")).collect::<String>()
    );
    for (name, row) in r.classes.iter().zip(&r.confusion) {
        println!(
            "{name:<16} {}",
            row.iter().map(|n| format!("{n:>9}")).collect::<String>()
        );
    }
}

/// `hitting_board` → `hit_brd`: a column heading.
fn abbreviate(class: &str) -> String {
    match class {
        "in_air" => "air".into(),
        "hitting_board" => "hit_brd".into(),
        "hitting_object" => "hit_obj".into(),
        "scraping_object" => "scr_obj".into(),
        "slicing_object" => "slice".into(),
        "scraping_board" => "scr_brd".into(),
        other => other.into(),
    }
}
