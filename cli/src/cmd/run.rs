//! `sous run`: runs a tree on a robot, printing progress, and ends with a summary table.

use crate::cmd::common::{TreeArgs, load_and_build};
use crate::error::{CliError, CliResult};
use signal_hook::consts::{SIGINT, SIGTERM};
use sous_framework::engine::TransitionKind;
use sous_framework::executor::{Executor, Progress, RunOptions, RunStatus};
use sous_framework::recorder::{Recorder, RecorderOptions};
use sous_framework::summary::summarize;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Prints a line of progress. A closed stdout (the output piped into `head`) must not stop a run
/// that is moving a robot, so write errors are ignored.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

/// Arguments of `sous run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    tree: TreeArgs,
    /// Record the run (observations, commands, tree status, blackboard, events) to an MCAP file.
    #[arg(long, value_name = "FILE.mcap")]
    record: Option<PathBuf>,
    /// Rotate the recording: when a file would pass this many megabytes (10⁶ bytes), it is finished and
    /// the recording goes on in `FILE-001.mcap`, `FILE-002.mcap`, … Every file is complete on its own.
    #[arg(long, value_name = "MB", requires = "record", value_parser = crate::values::record_max_mb)]
    record_max_mb: Option<u64>,
    /// Write the run summary as JSON.
    #[arg(long, value_name = "FILE.json")]
    summary: Option<PathBuf>,
    /// Stop the run after this many seconds of robot time (above 0, at most a day).
    #[arg(long, default_value_t = 300.0, value_parser = crate::values::max_time)]
    max_time: f64,
    /// Print only the summary.
    #[arg(long, short)]
    quiet: bool,
}

/// Runs the command.
pub fn run(args: Args) -> CliResult {
    let loaded = load_and_build(&args.tree, false)?;
    let backend = loaded.open_robot(&args.tree)?;
    let tree_name = loaded.tree.file.display().to_string();
    let info = loaded.description.info.clone();
    let paths: Vec<String> = loaded.tree.leaves.iter().map(|l| l.path.clone()).collect();
    // SIGINT and SIGTERM halt the tree and hold every arm; a second one ends sous at once.
    let interrupt = Arc::new(AtomicBool::new(false));
    for signal in [SIGINT, SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(signal, 1, Arc::clone(&interrupt))
            .and_then(|_| signal_hook::flag::register(signal, Arc::clone(&interrupt)))
            .map_err(|e| CliError::Failed(format!("cannot handle signals: {e}")))?;
    }
    let mut options = RunOptions::new(args.max_time, loaded.description.safety.clone());
    options.interrupt = Some(interrupt);
    let food_key = loaded.built.blackboard.key("food");
    let mut executor =
        Executor::new(backend, loaded.built, paths.clone(), options).map_err(CliError::BadInput)?;
    if let Some(path) = &args.record {
        let options = RecorderOptions {
            max_bytes: args.record_max_mb.map(|mb| mb * 1_000_000),
            ..Default::default()
        };
        let rec = Recorder::create_with(path, paths, options)
            .map_err(|e| CliError::BadInput(e.to_string()))?;
        executor = executor.with_recorder(rec);
    }
    let quiet = args.quiet;
    let executor = executor.with_observer(move |p| {
        if !quiet {
            print_progress(p);
        }
    });
    if !quiet {
        say!(
            "running {tree_name} on {} ({} arms)",
            info.name,
            info.arms.len()
        );
    }
    let wall = Instant::now();
    let mut executor = executor;
    while executor.step().is_none() {}
    let food_predicted = food_key.and_then(|k| executor.blackboard().text(k).map(str::to_string));
    let (report, backend) = executor.into_report();
    let mut summary = summarize(
        &tree_name,
        &info,
        &report,
        wall.elapsed().as_secs_f64(),
        food_predicted,
    );
    summary.backend_figures = backend.figures().into_iter().collect();
    drop(backend);
    print_table(&summary);
    if let Some(path) = &args.summary {
        let text =
            serde_json::to_string_pretty(&summary).map_err(|e| CliError::Failed(e.to_string()))?;
        std::fs::write(path, text)
            .map_err(|e| CliError::Failed(format!("{}: {e}", path.display())))?;
    }
    if let Some(e) = &report.recording_error {
        eprintln!("warning: the recording is incomplete: {e}");
    }
    match report.status {
        RunStatus::Success => Ok(()),
        RunStatus::Failure => Err(CliError::Failed(failure_reason(
            &summary,
            "the tree failed",
        ))),
        RunStatus::SafetyStop => Err(CliError::Failed(failure_reason(&summary, "safety stop"))),
        RunStatus::TimeLimit => Err(CliError::Failed(format!(
            "the run reached its time limit of {} s",
            args.max_time
        ))),
        RunStatus::Interrupted => Err(CliError::Failed(failure_reason(&summary, "interrupted"))),
    }
}

fn failure_reason(s: &sous_framework::summary::RunSummary, default: &str) -> String {
    if let Some(stop) = s.safety_stops.first() {
        let kind = if s.status == RunStatus::Interrupted {
            "interrupted"
        } else {
            "safety stop"
        };
        return format!("{kind} at {:.3} s: {}", stop.t, stop.reason);
    }
    match s.errors.last() {
        Some((path, err)) => format!("{default}; last error in {path}: {err}"),
        None => default.to_string(),
    }
}

/// A leaf's path as a person reads it: the subtrees it is in, then the leaf
/// (`slice › slice_to_board › slice_dmp`). Composites and decorators are left out; the recording and
/// the summary keep the full path.
fn short_path(path: &str) -> String {
    const STRUCTURE: &[&str] = &[
        "root",
        "Until",
        "Until.condition",
        "Repeat",
        "Retry",
        "Timeout",
        "Invert",
        "ForceSuccess",
        "ForceFailure",
    ];
    let Some((within, leaf)) = path.rsplit_once('/') else {
        return path.to_string();
    };
    let mut parts: Vec<&str> = within
        .split('/')
        .filter(|s| !s.is_empty() && !s.contains(['[', '(']) && !STRUCTURE.contains(s))
        .collect();
    parts.push(leaf);
    parts.join(" › ")
}

fn print_progress(p: &Progress<'_>) {
    match p {
        Progress::Leaf {
            transition,
            path,
            error,
        } => {
            let path = short_path(path);
            let t = transition.t;
            match transition.kind {
                TransitionKind::Started => say!("[{t:8.3} s] ▶ {path}"),
                TransitionKind::Succeeded => say!("[{t:8.3} s] ✔ {path}"),
                TransitionKind::Failed => say!("[{t:8.3} s] ✘ {path}"),
                TransitionKind::Halted => say!("[{t:8.3} s] ■ {path} (halted)"),
                TransitionKind::Error => {
                    say!("[{t:8.3} s] ✘ {path}: {}", error.unwrap_or("error"))
                }
            }
        }
        Progress::Event { t, kind, source } => say!("[{t:8.3} s] ● event {kind} from {source}"),
        Progress::Safety(stop) => say!("[{:8.3} s] ⚠ safety stop: {}", stop.t, stop.reason),
    }
}

fn print_table(s: &sous_framework::summary::RunSummary) {
    say!();
    say!(
        "{:<22} {}",
        "status",
        format!("{:?}", s.status).to_lowercase()
    );
    say!(
        "{:<22} {:.3} s robot time, {:.3} s wall time",
        "duration",
        s.sim_time_s,
        s.wall_time_s
    );
    say!("{:<22} {}", "cycles", s.cycles);
    for (arm, f) in &s.peak_force_n {
        say!("{:<22} {f:.1} N", format!("peak force ({arm})"));
    }
    say!("{:<22} {}", "events", s.events.len());
    say!("{:<22} {}", "halts", s.halts);
    let reshaped = envelope_counts(&s.envelope);
    if !reshaped.is_empty() {
        say!("{:<22} {reshaped}", "envelope reshaped");
    }
    for (name, v) in &s.backend_figures {
        say!("{:<22} {}", name, sous_api::format_float(*v));
    }
    if let Some(f) = &s.food_true {
        say!("{:<22} {f}", "food");
    }
    if let Some(f) = &s.food_predicted {
        say!("{:<22} {f}", "food recognised");
    }
    if !s.slices.is_empty() {
        say!(
            "\n{:>5}  {:>9}  {:>14}",
            "slice",
            "time (s)",
            "thickness (mm)"
        );
        for (i, sl) in s.slices.iter().enumerate() {
            say!(
                "{:>5}  {:>9.3}  {:>14.2}",
                i + 1,
                sl.t,
                sl.thickness_m * 1e3
            );
        }
    }
    let kind = if s.status == RunStatus::Interrupted {
        "interrupted"
    } else {
        "safety stop"
    };
    for stop in &s.safety_stops {
        say!("{:<22} at {:.3} s: {}", kind, stop.t, stop.reason);
    }
}

/// The envelope's non-zero adjustment counts, `name count` pairs: what it had to change.
fn envelope_counts(a: &sous_framework::safety::Adjustments) -> String {
    let counts = [
        ("workspace", a.workspace),
        ("motion", a.motion),
        ("cone", a.cone),
        ("separation", a.separation),
        ("tracking", a.tracking),
        ("effort", a.effort),
        ("breakthrough", a.breakthrough),
        ("force", a.force),
        ("joints", a.joints),
        ("torque rate", a.torque_rate),
    ];
    counts
        .iter()
        .filter(|(_, n)| *n > 0)
        .map(|(name, n)| format!("{name} {n}"))
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::short_path;

    #[test]
    fn progress_names_a_leaf_by_its_subtrees() {
        let p = "root/Parallel(Race)[1]/Sequence[2]/Repeat/slice/Sequence[1]/Fallback[0]/slice_to_board/Until/Parallel(Race)[0]/slice_dmp";
        assert_eq!(short_path(p), "slice › slice_to_board › slice_dmp");
        assert_eq!(
            short_path("root/Sequence[1]/Fail(\"too soft\")"),
            "Fail(\"too soft\")"
        );
        assert_eq!(short_path("root/move_to"), "move_to");
    }
}
