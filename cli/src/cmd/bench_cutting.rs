//! `sous bench cutting`: the paper's Table II on the simulator. Per food, the mean time per slice
//! with the slicing DMP's own φ ("without adaptation") and with the food's φ from its food file
//! (tuned by `sous tune`, or the file's estimate), on seeds that no tuning saw, beside the paper's
//! figures; the mean change and the worst food; as a table, JSON, Markdown and a PNG bar chart.

use crate::cmd::trial::{self, TrialSpec};
use crate::error::{CliError, CliResult};
use rayon::prelude::*;
use serde::Serialize;
use std::path::PathBuf;

/// One food of the paper's Table II: its time per slice (s) without adaptation and with FoodNet's
/// φ, and whether it was held out of FoodNet's training (novel).
#[derive(Debug, Clone, Copy)]
struct PaperRow {
    food: &'static str,
    without: f64,
    foodnet: f64,
    novel: bool,
}

/// Table II of the paper (`paper/robust-cutting-paper.tex`): 7 trained and 3 novel foods.
const TABLE_II: &[PaperRow] = &[
    PaperRow {
        food: "banana",
        without: 3.92,
        foodnet: 4.02,
        novel: false,
    },
    PaperRow {
        food: "broccoli",
        without: 11.47,
        foodnet: 9.42,
        novel: false,
    },
    PaperRow {
        food: "carrot",
        without: 3.98,
        foodnet: 2.03,
        novel: false,
    },
    PaperRow {
        food: "cucumber",
        without: 5.95,
        foodnet: 2.01,
        novel: false,
    },
    PaperRow {
        food: "cucumber_old",
        without: 3.99,
        foodnet: 3.97,
        novel: false,
    },
    PaperRow {
        food: "jalapeno",
        without: 2.83,
        foodnet: 2.07,
        novel: true,
    },
    PaperRow {
        food: "kiwi",
        without: 5.61,
        foodnet: 3.94,
        novel: false,
    },
    PaperRow {
        food: "peach",
        without: 7.90,
        foodnet: 5.56,
        novel: true,
    },
    PaperRow {
        food: "pear",
        without: 6.37,
        foodnet: 5.16,
        novel: true,
    },
    PaperRow {
        food: "tomato",
        without: 7.89,
        foodnet: 5.57,
        novel: false,
    },
];

/// A way of choosing what the trials run: one column of measurements. The first is the baseline
/// that the others' changes are relative to. A column is tree parameter overrides, so a new one
/// (learned monitors, another tree's parameters) is a new entry here.
#[derive(Debug, Clone, Copy)]
struct Column {
    /// Its key in the JSON.
    id: &'static str,
    /// Its heading.
    title: &'static str,
    /// Tree parameter overrides.
    set: &'static [(&'static str, &'static str)],
}

const COLUMNS: &[Column] = &[
    Column {
        id: "unadapted",
        title: "without adaptation",
        // An empty food file: the slicing DMP keeps its fitted φ.
        set: &[("phi_from", "")],
    },
    Column {
        id: "tuned",
        title: "food's φ",
        set: &[],
    },
];

/// Arguments of `sous bench cutting`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The cutting tree; it must have the parameters `food`, `slices`, `thickness` and `phi_from`.
    #[arg(long, default_value = "trees/cut.ron")]
    tree: PathBuf,
    /// The simulator's setup file.
    #[arg(long, default_value = crate::robot::DEFAULT_SETUP)]
    robot: PathBuf,
    /// Trials per food and column (1 to 1000), on seeds 1001, 1002, … (tuning uses seeds up to
    /// 1000 only, so no trial here is one a search saw).
    #[arg(long, default_value_t = 5, value_parser = crate::values::bench_runs)]
    trials: u64,
    /// Slices per trial (1 to 100).
    #[arg(long, default_value_t = 3, value_parser = crate::values::bench_slices)]
    slices: u32,
    /// Only these foods (comma-separated); by default the foods of Table II.
    #[arg(long, value_delimiter = ',', value_parser = crate::values::food)]
    foods: Vec<String>,
    /// Trials run in parallel (1 to 1024); by default one per core. The table does not depend on it.
    #[arg(long, value_parser = crate::values::threads)]
    threads: Option<usize>,
    /// Write the table as JSON.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Write the table as Markdown.
    #[arg(long, value_name = "FILE")]
    markdown: Option<PathBuf>,
    /// Draw the table as a PNG bar chart.
    #[arg(long, value_name = "FILE.png")]
    plot: Option<PathBuf>,
}

/// The measurements of one food in one column.
#[derive(Debug, Clone, Default, Serialize)]
struct Cell {
    /// Mean time per slice (s, robot time) over every slice of every trial; `None` when no slice
    /// was cut.
    mean_s_per_slice: Option<f64>,
    /// Slices timed.
    slices: usize,
    /// Trials run.
    trials: u64,
    /// Trials that did not succeed (the tree failed, a safety stop, the time limit).
    failed_trials: u64,
    /// The first failure, for people.
    #[serde(skip_serializing_if = "Option::is_none")]
    first_failure: Option<String>,
}

/// The paper's figures for one food.
#[derive(Debug, Clone, Serialize)]
struct Paper {
    without_adaptation: f64,
    foodnet: f64,
    change_pct: f64,
}

/// One row of the table.
#[derive(Debug, Clone, Serialize)]
struct Row {
    food: String,
    /// Held out of FoodNet's training in the paper.
    novel: Option<bool>,
    /// φ (cm) per column.
    phi: std::collections::BTreeMap<&'static str, [f64; 2]>,
    /// Whether the food file's φ was found by `sous tune`.
    tuned_by_search: bool,
    /// The paper's figures, for its foods.
    paper: Option<Paper>,
    /// Per column.
    results: std::collections::BTreeMap<&'static str, Cell>,
    /// Per column after the first: its mean time per slice relative to the first's (%).
    change_pct: std::collections::BTreeMap<&'static str, Option<f64>>,
}

/// One column's result over all foods.
#[derive(Debug, Clone, Serialize)]
struct ColumnSummary {
    /// Mean of the foods' changes (%), over the foods both columns timed.
    mean_change_pct: Option<f64>,
    /// Change of the mean time per slice over those foods (%).
    change_of_means_pct: Option<f64>,
    /// The food with the largest change (the least gain).
    worst: Option<Worst>,
    /// Foods this column cut slower than the baseline.
    slower: Vec<String>,
    /// Foods this column or the baseline timed no slice of.
    untimed: Vec<String>,
    /// Trials that did not succeed, all foods together.
    failed_trials: u64,
}

#[derive(Debug, Clone, Serialize)]
struct Worst {
    food: String,
    change_pct: f64,
}

#[derive(Debug, Clone, Serialize)]
struct ColumnInfo {
    id: &'static str,
    title: &'static str,
    set: Vec<String>,
}

/// The whole table, as written to JSON.
#[derive(Debug, Clone, Serialize)]
struct Table {
    tree: String,
    robot: String,
    trials: u64,
    slices: u32,
    seeds: Vec<u64>,
    columns: Vec<ColumnInfo>,
    rows: Vec<Row>,
    /// Per column after the first.
    summary: std::collections::BTreeMap<&'static str, ColumnSummary>,
    /// The paper's mean change (FoodNet against without adaptation) over the same foods (%).
    paper_mean_change_pct: Option<f64>,
}

/// Runs the command.
pub fn run(args: Args) -> CliResult {
    let seeds: Vec<u64> = (0..args.trials)
        .map(|i| sous_tune::BENCH_FIRST_SEED + i)
        .collect();
    let foods: Vec<String> = if args.foods.is_empty() {
        TABLE_II.iter().map(|r| r.food.to_string()).collect()
    } else {
        args.foods.clone()
    };
    let (dmp_phi, files) = food_files(&args, &foods, seeds[0])?;
    let sets: Vec<Vec<(String, String)>> = COLUMNS
        .iter()
        .map(|c| {
            c.set
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect()
        })
        .collect();
    let cells = measure(&args, &foods, &seeds, &sets)?;
    let rows: Vec<Row> = foods
        .iter()
        .zip(&files)
        .zip(cells)
        .map(|((food, file), results)| row(food, file, dmp_phi, results))
        .collect();
    let summary = COLUMNS[1..]
        .iter()
        .map(|c| (c.id, summarise(&rows, c.id)))
        .collect();
    let paper_changes: Vec<f64> = rows
        .iter()
        .filter_map(|r| r.paper.as_ref().map(|p| p.change_pct))
        .collect();
    let table = Table {
        tree: args.tree.display().to_string(),
        robot: args.robot.display().to_string(),
        trials: args.trials,
        slices: args.slices,
        seeds,
        columns: COLUMNS
            .iter()
            .zip(&sets)
            .map(|(c, s)| ColumnInfo {
                id: c.id,
                title: c.title,
                set: s.iter().map(|(k, v)| format!("{k}={v}")).collect(),
            })
            .collect(),
        rows,
        summary,
        paper_mean_change_pct: mean(&paper_changes),
    };
    print!("{}", text_table(&table));
    write_outputs(&args, &table)
}

/// The DMP's own φ and each food's file (where the tree reads φ from), checked before any trial.
fn food_files(
    args: &Args,
    foods: &[String],
    seed: u64,
) -> Result<([f64; 2], Vec<sous_food::FoodFile>), CliError> {
    let mut dmp_phi = None;
    let mut files = Vec::new();
    for food in foods {
        let f = trial::facts(&trial_spec(args, food, seed))?;
        if dmp_phi.is_none() {
            dmp_phi = Some(trial::dmp_phi(&f.root)?);
        }
        let Some(phi_from) = f.phi_from else {
            return Err(CliError::BadInput(format!(
                "{}: the tree's `phi_from` names no food file for {food}",
                args.tree.display()
            )));
        };
        let path = f.root.join(phi_from);
        let file = sous_food::FoodFile::from_file(&path)
            .map_err(|e| CliError::BadInput(format!("unknown food `{food}`: {e}")))?;
        files.push(file);
    }
    let dmp_phi = dmp_phi.ok_or_else(|| CliError::BadInput("--foods: no food named".into()))?;
    Ok((dmp_phi, files))
}

/// Runs every trial (food × column × seed) on a rayon pool and collects them in that order, so the
/// table does not depend on the number of threads; returns each food's cell per column.
fn measure(
    args: &Args,
    foods: &[String],
    seeds: &[u64],
    sets: &[Vec<(String, String)>],
) -> Result<Vec<std::collections::BTreeMap<&'static str, Cell>>, CliError> {
    let jobs: Vec<(usize, usize, usize)> = (0..foods.len())
        .flat_map(|f| {
            (0..COLUMNS.len()).flat_map(move |c| (0..seeds.len()).map(move |t| (f, c, t)))
        })
        .collect();
    let bar = trial::progress_bar(jobs.len() as u64, "trials")?;
    let pool = trial::pool(args.threads)?;
    let trials: Vec<trial::Trial> = pool.install(|| {
        jobs.par_iter()
            .map(|&(f, c, t)| {
                let spec = TrialSpec {
                    set: &sets[c],
                    ..trial_spec(args, &foods[f], seeds[t])
                };
                let r = trial::run(&spec);
                bar.inc(1);
                r
            })
            .collect::<Result<_, _>>()
    })?;
    bar.finish_and_clear();
    // The jobs are food-major, then column, then seed: each (food, column) is one run of trials.
    let mut chunks = trials.chunks(seeds.len().max(1));
    let mut out = Vec::new();
    for _ in foods {
        let mut results = std::collections::BTreeMap::new();
        for column in COLUMNS {
            let trials = chunks.next().unwrap_or_default();
            results.insert(column.id, cell(trials));
        }
        out.push(results);
    }
    Ok(out)
}

/// One food's trials in one column.
fn cell(trials: &[trial::Trial]) -> Cell {
    let mut cell = Cell {
        trials: trials.len() as u64,
        ..Cell::default()
    };
    let mut sum = 0.0;
    for t in trials {
        sum += t.episode.slice_times.iter().sum::<f64>();
        cell.slices += t.episode.slice_times.len();
        if !t.episode.succeeded {
            cell.failed_trials += 1;
            if cell.first_failure.is_none() {
                cell.first_failure = t.failure.clone();
            }
        }
    }
    cell.mean_s_per_slice = (cell.slices > 0).then(|| sum / cell.slices as f64);
    cell
}

/// A food's row: its cells, their changes against the first column, the paper's figures.
fn row(
    food: &str,
    file: &sous_food::FoodFile,
    dmp_phi: [f64; 2],
    results: std::collections::BTreeMap<&'static str, Cell>,
) -> Row {
    let paper = TABLE_II.iter().find(|r| r.food == food);
    let base = results[COLUMNS[0].id].mean_s_per_slice;
    let change_pct = COLUMNS[1..]
        .iter()
        .map(|c| (c.id, change(base, results[c.id].mean_s_per_slice)))
        .collect();
    Row {
        food: food.to_string(),
        novel: paper.map(|p| p.novel),
        phi: [
            ("unadapted", dmp_phi),
            ("tuned", [file.dmp.phi_x, file.dmp.phi_z]),
        ]
        .into_iter()
        .collect(),
        tuned_by_search: file.dmp.tuned.is_some(),
        paper: paper.map(|p| Paper {
            without_adaptation: p.without,
            foodnet: p.foodnet,
            change_pct: 100.0 * (p.foodnet - p.without) / p.without,
        }),
        results,
        change_pct,
    }
}

/// `--json`, `--markdown`, `--plot`.
fn write_outputs(args: &Args, table: &Table) -> CliResult {
    if let Some(path) = &args.json {
        trial::write_json(path, table)?;
    }
    if let Some(path) = &args.markdown {
        trial::write_file(path, markdown(table))?;
    }
    if let Some(path) = &args.plot {
        let png = chart(table).map_err(|e| CliError::Failed(format!("{}: {e}", path.display())))?;
        trial::write_file(path, png)?;
    }
    Ok(())
}

/// A trial of `food` on `seed` with the tree as it is.
fn trial_spec<'a>(args: &'a Args, food: &'a str, seed: u64) -> TrialSpec<'a> {
    TrialSpec {
        tree: &args.tree,
        robot: &args.robot,
        food,
        slices: args.slices,
        thickness: None,
        seed,
        set: &[],
        phi: None,
    }
}

/// The change from `base` to `value` (%).
fn change(base: Option<f64>, value: Option<f64>) -> Option<f64> {
    match (base, value) {
        (Some(b), Some(v)) if b > 0.0 => Some(100.0 * (v - b) / b),
        _ => None,
    }
}

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

fn summarise(rows: &[Row], id: &'static str) -> ColumnSummary {
    let base = COLUMNS[0].id;
    let mut changes = Vec::new();
    let (mut sum_base, mut sum_col) = (0.0, 0.0);
    let mut worst: Option<Worst> = None;
    let mut slower = Vec::new();
    let mut untimed = Vec::new();
    for r in rows {
        let (b, c) = (
            r.results[base].mean_s_per_slice,
            r.results[id].mean_s_per_slice,
        );
        match (r.change_pct[id], b, c) {
            (Some(ch), Some(b), Some(c)) => {
                changes.push(ch);
                sum_base += b;
                sum_col += c;
                if ch > 0.0 {
                    slower.push(r.food.clone());
                }
                if worst.as_ref().is_none_or(|w| ch > w.change_pct) {
                    worst = Some(Worst {
                        food: r.food.clone(),
                        change_pct: ch,
                    });
                }
            }
            _ => untimed.push(r.food.clone()),
        }
    }
    ColumnSummary {
        mean_change_pct: mean(&changes),
        change_of_means_pct: change((sum_base > 0.0).then_some(sum_base), Some(sum_col)),
        worst,
        slower,
        untimed,
        failed_trials: rows.iter().map(|r| r.results[id].failed_trials).sum(),
    }
}

fn num(v: Option<f64>, decimals: usize) -> String {
    v.map(|v| format!("{v:.decimals$}"))
        .unwrap_or_else(|| "–".into())
}

fn signed(v: Option<f64>) -> String {
    v.map(|v| format!("{v:+.1}")).unwrap_or_else(|| "–".into())
}

/// The cells of one row, as strings, in the order of [`headings`].
fn cells(table: &Table, r: &Row) -> Vec<String> {
    let mut out = vec![
        r.food.clone(),
        match r.novel {
            Some(true) => "novel".into(),
            Some(false) => "trained".into(),
            None => "–".into(),
        },
        num(r.paper.as_ref().map(|p| p.without_adaptation), 2),
        num(r.paper.as_ref().map(|p| p.foodnet), 2),
        signed(r.paper.as_ref().map(|p| p.change_pct)),
    ];
    for (i, c) in COLUMNS.iter().enumerate() {
        out.push(num(r.results[c.id].mean_s_per_slice, 2));
        if i > 0 {
            out.push(signed(r.change_pct[c.id]));
        }
    }
    let tuned = r.phi["tuned"];
    out.push(format!(
        "({:.2}, {:.2}){}",
        tuned[0],
        tuned[1],
        if r.tuned_by_search { " tuned" } else { "" }
    ));
    let failed: u64 = COLUMNS.iter().map(|c| r.results[c.id].failed_trials).sum();
    out.push(format!(
        "{failed} / {}",
        table.trials * COLUMNS.len() as u64
    ));
    out
}

fn headings() -> Vec<String> {
    let mut h: Vec<String> = [
        "food",
        "paper set",
        "paper w/o",
        "paper FoodNet",
        "paper Δ%",
    ]
    .map(String::from)
    .to_vec();
    for (i, c) in COLUMNS.iter().enumerate() {
        h.push(format!("sim {}", c.title));
        if i > 0 {
            h.push("Δ%".into());
        }
    }
    h.push("food's φ (cm)".into());
    h.push("failed trials".into());
    h
}

fn summary_lines(table: &Table) -> Vec<String> {
    let mut out = Vec::new();
    for c in &COLUMNS[1..] {
        let s = &table.summary[c.id];
        out.push(format!(
            "{} against {}: mean change {}%, change of the mean time {}%, worst {}, slower: {}{}",
            c.title,
            COLUMNS[0].title,
            signed(s.mean_change_pct),
            signed(s.change_of_means_pct),
            s.worst
                .as_ref()
                .map(|w| format!("{} ({:+.1}%)", w.food, w.change_pct))
                .unwrap_or_else(|| "–".into()),
            if s.slower.is_empty() {
                "none".into()
            } else {
                s.slower.join(", ")
            },
            if s.untimed.is_empty() {
                String::new()
            } else {
                format!("; no slice timed: {}", s.untimed.join(", "))
            }
        ));
    }
    out.push(format!(
        "paper (FoodNet against without adaptation): mean change {}%",
        signed(table.paper_mean_change_pct)
    ));
    out
}

fn intro(table: &Table) -> String {
    format!(
        "mean time per slice (s, robot time), {} trials × {} slices per food and column, seeds {}..={}",
        table.trials,
        table.slices,
        table.seeds.first().copied().unwrap_or(0),
        table.seeds.last().copied().unwrap_or(0)
    )
}

fn text_table(table: &Table) -> String {
    let h = headings();
    let rows: Vec<Vec<String>> = table.rows.iter().map(|r| cells(table, r)).collect();
    let widths: Vec<usize> = (0..h.len())
        .map(|i| {
            rows.iter()
                .map(|r| r[i].chars().count())
                .chain([h[i].chars().count()])
                .max()
                .unwrap_or(0)
        })
        .collect();
    let line = |cells: &[String]| {
        let parts: Vec<String> = cells
            .iter()
            .zip(&widths)
            .enumerate()
            .map(|(i, (c, w))| {
                let pad = w - c.chars().count();
                if i == 0 {
                    format!("{c}{}", " ".repeat(pad))
                } else {
                    format!("{}{c}", " ".repeat(pad))
                }
            })
            .collect();
        parts.join("  ") + "\n"
    };
    let mut out = intro(table) + "\n";
    out += &line(&h);
    for r in &rows {
        out += &line(r);
    }
    for s in summary_lines(table) {
        out += &s;
        out += "\n";
    }
    out
}

fn markdown(table: &Table) -> String {
    let h = headings();
    let mut out = format!("{}\n\n", intro(table));
    out += &format!("| {} |\n", h.join(" | "));
    out += &format!(
        "|{}\n",
        h.iter()
            .enumerate()
            .map(|(i, _)| if i == 0 { " --- |" } else { " ---: |" })
            .collect::<String>()
    );
    for r in &table.rows {
        out += &format!("| {} |\n", cells(table, r).join(" | "));
    }
    out += "\n";
    for s in summary_lines(table) {
        out += &format!("- {s}\n");
    }
    out
}

/// The table as a PNG bar chart: per food, the paper's two figures and each column's time.
fn chart(table: &Table) -> Result<Vec<u8>, String> {
    use plotters::prelude::*;
    const W: u32 = 1400;
    const H: u32 = 700;
    let family = sous_chart::font_family()?;
    let font = |size: f64| (family, size).into_font();
    let paper = |name: &str, color, value: fn(&Paper) -> f64| {
        let values = table.rows.iter().map(|r| r.paper.as_ref().map(value));
        (name.to_string(), color, values.collect())
    };
    let series: Vec<(String, RGBColor, Vec<Option<f64>>)> = [
        paper("paper: without adaptation", RGBColor(190, 190, 190), |p| {
            p.without_adaptation
        }),
        paper("paper: FoodNet", RGBColor(110, 110, 110), |p| p.foodnet),
    ]
    .into_iter()
    .chain(COLUMNS.iter().enumerate().map(|(i, c)| {
        let palette = [
            RGBColor(120, 170, 225),
            RGBColor(25, 90, 170),
            RGBColor(230, 140, 40),
            RGBColor(60, 150, 60),
        ];
        (
            format!("sim: {}", c.title),
            palette[i % palette.len()],
            table
                .rows
                .iter()
                .map(|r| r.results[c.id].mean_s_per_slice)
                .collect(),
        )
    }))
    .collect();
    let top = series
        .iter()
        .flat_map(|(_, _, v)| v.iter().flatten().copied())
        .fold(1.0, f64::max)
        * 1.15;
    let n = table.rows.len().max(1) as f64;
    let mut buf = vec![255u8; (W * H * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (W, H)).into_drawing_area();
        let e = |e: DrawingAreaErrorKind<_>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "Time per slice (s): the paper's Table II and the simulator, {} trials × {} slices",
                    table.trials, table.slices
                ),
                font(24.0),
            )
            .margin(16)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0f64..n, 0f64..top)
            .map_err(e)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .y_desc("s per slice")
            .label_style(font(15.0))
            .axis_desc_style(font(16.0))
            .draw()
            .map_err(e)?;
        let k = series.len() as f64;
        let width = 0.8 / k;
        for (s, (name, color, values)) in series.iter().enumerate() {
            let color = *color;
            let bars = values.iter().enumerate().filter_map(move |(i, v)| {
                v.map(|v| {
                    let x0 = i as f64 + 0.1 + s as f64 * width;
                    Rectangle::new([(x0, 0.0), (x0 + width * 0.92, v)], color.filled())
                })
            });
            chart
                .draw_series(bars)
                .map_err(e)?
                .label(name.as_str())
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 14, y + 6)], color.filled())
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font(font(15.0))
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .draw()
            .map_err(e)?;
        for (i, r) in table.rows.iter().enumerate() {
            let (x, y) = chart.backend_coord(&(i as f64 + 0.5, 0.0));
            let label = match r.novel {
                Some(true) => format!("{} (novel)", r.food),
                _ => r.food.clone(),
            };
            let style = font(15.0)
                .color(&BLACK)
                .pos(plotters::style::text_anchor::Pos::new(
                    plotters::style::text_anchor::HPos::Center,
                    plotters::style::text_anchor::VPos::Top,
                ));
            root.draw(&Text::new(label, (x, y + 8), style)).map_err(e)?;
        }
        root.present().map_err(e)?;
    }
    sous_chart::encode_png(&buf, W, H)
}
