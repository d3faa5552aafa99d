//! `sous demo record`: hand-guided demonstrations on a real robot, written as the CSVs that
//! `sous dmp fit` reads.

use crate::error::{CliError, CliResult};
use std::path::PathBuf;

/// Arguments of `sous demo`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// Put an arm in guiding mode and record the strokes a person moves it through. A stroke
    /// starts when the tool moves and ends when it rests; each becomes `demo_00.csv`, … (`t,x,y,z`:
    /// seconds, and metres from where the stroke started, in the tool's frame there).
    Record(RecordArgs),
}

#[derive(Debug, clap::Args)]
struct RecordArgs {
    /// The robot's setup file.
    #[arg(long, value_name = "SETUP.ron")]
    robot: PathBuf,
    /// The arm to guide.
    #[arg(long, default_value = "knife")]
    arm: String,
    /// Folder for the CSV files (created if missing).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Stop after this many strokes (1 to 100).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u16).range(1..=100))]
    strokes: u16,
    /// Stop after this many seconds (1 to 3600).
    #[arg(long, default_value_t = 120.0, value_parser = crate::values::max_time)]
    max_time: f64,
    /// Samples per second written (10 to 1000).
    #[arg(long, default_value_t = 100.0)]
    rate: f64,
}

/// Runs the command.
pub fn run(args: Args) -> CliResult {
    let Command::Record(a) = args.command;
    if !(10.0..=1000.0).contains(&a.rate) {
        return Err(CliError::BadInput(format!(
            "--rate must be between 10 and 1000 samples per second, found {}",
            a.rate
        )));
    }
    if a.max_time > 3600.0 {
        return Err(CliError::BadInput(
            "--max-time must be at most 3600 s".into(),
        ));
    }
    let registry = crate::packages::registry(&[])?;
    let entry = registry
        .backend_for(&a.robot)
        .map_err(|e| CliError::BadInput(e.message))?;
    // The setup and the arm before anything else: both are bad input.
    let description = entry
        .backend
        .describe(&a.robot)
        .map_err(|e| CliError::BadInput(e.message))?;
    if description.info.arm_index(&a.arm).is_none() {
        let arms: Vec<&str> = description
            .info
            .arms
            .iter()
            .map(|x| x.name.as_str())
            .collect();
        return Err(CliError::BadInput(format!(
            "{}: no arm named `{}` (the setup has {})",
            a.robot.display(),
            a.arm,
            arms.join(", ")
        )));
    }
    // The output folder before the robot: a path that cannot be written is bad input.
    std::fs::create_dir_all(&a.out)
        .map_err(|e| CliError::BadInput(format!("{}: {e}", a.out.display())))?;
    let request = sous_api::DemoRequest {
        arm: a.arm.clone(),
        strokes: usize::from(a.strokes),
        max_time: a.max_time,
        rate: a.rate,
        start_speed: 0.02,
        still_time: 0.5,
    };
    println!(
        "arm `{}` is in guiding mode: move it through {} strokes, resting between them",
        a.arm, a.strokes
    );
    let strokes = entry
        .backend
        .record_demonstrations(&a.robot, &request)
        .map_err(super::robot::maintenance_error)?;
    for (i, s) in strokes.iter().enumerate() {
        let trajectory = sous_slice_dmp::Trajectory {
            t: s.t.clone(),
            x: s.xyz.iter().map(|p| p[0]).collect(),
            y: s.xyz.iter().map(|p| p[1]).collect(),
            z: s.xyz.iter().map(|p| p[2]).collect(),
        };
        let path = a.out.join(format!("demo_{i:02}.csv"));
        trajectory
            .write_csv(&path)
            .map_err(|e| CliError::Failed(format!("{}: {e}", path.display())))?;
        println!(
            "{} ({} samples, {:.2} s)",
            path.display(),
            s.t.len(),
            s.t.last().copied().unwrap_or(0.0)
        );
    }
    if strokes.len() < usize::from(a.strokes) {
        return Err(CliError::Failed(format!(
            "recorded {} of {} strokes before --max-time ({} s)",
            strokes.len(),
            a.strokes,
            a.max_time
        )));
    }
    Ok(())
}
