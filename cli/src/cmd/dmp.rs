//! `sous dmp`: fit the slicing DMP to demonstrations, roll it out, generate demonstrations.

use std::path::PathBuf;

use sous_slice_dmp::{
    Error, FitOptions, Phi, Scheme, SliceDmp, TeachingStyle, Trajectory, fit_slice_dmp,
    generate_demos, rollout, teach,
};

use crate::error::{CliError, CliResult};

/// Arguments of `sous dmp`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// Fit the slicing DMP (X and Z, Y held) to demonstration CSVs (`t,x,y,z`) by ridge regression.
    Fit(FitArgs),
    /// Roll a DMP file out to a trajectory CSV (`t,x,y,z`).
    Rollout(RolloutArgs),
    /// Write demonstrations of a slicing stroke that imitate kinesthetic teaching.
    Demo(DemoArgs),
}

#[derive(Debug, clap::Args)]
struct FitArgs {
    /// Demonstration CSV files: header `t,x,y,z`, seconds and metres in the knife frame.
    #[arg(required = true)]
    demos: Vec<PathBuf>,
    /// The DMP file to write (RON).
    #[arg(long)]
    out: PathBuf,
    /// Ridge regularisation λ (0 to 1e6).
    #[arg(long, default_value_t = 1e-3, value_parser = crate::values::lambda)]
    lambda: f64,
    /// Number of Gaussian basis functions, 2 to 100 (the minimum-jerk basis comes on top).
    #[arg(long, default_value_t = 19, value_parser = crate::values::gaussians)]
    gaussians: usize,
    /// Derivative scheme: central differences with the exact phase, or the golden data's forward
    /// differences with an Euler phase.
    #[arg(long, value_enum, default_value_t = SchemeArg::Central)]
    scheme: SchemeArg,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum SchemeArg {
    Central,
    Forward,
}

#[derive(Debug, clap::Args)]
struct RolloutArgs {
    /// The DMP file (RON).
    file: PathBuf,
    /// Lateral amplitude feature φ1ˣ, cm, -10 to 10 (default: the value the demonstrations were
    /// fitted at).
    #[arg(long, allow_negative_numbers = true, value_parser = crate::values::phi_cm)]
    phi_x: Option<f64>,
    /// Height displacement feature φ1ᶻ, cm, -10 to 10 (default: the value the demonstrations were
    /// fitted at).
    #[arg(long, allow_negative_numbers = true, value_parser = crate::values::phi_cm)]
    phi_z: Option<f64>,
    /// Integration step, seconds (1e-5 to 0.1).
    #[arg(long, default_value_t = 0.001, allow_negative_numbers = true, value_parser = crate::values::dt)]
    dt: f64,
    /// Number of chained strokes (1 to 1000).
    #[arg(long, default_value_t = 1, value_parser = crate::values::strokes)]
    strokes: u32,
    /// The trajectory CSV to write.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Debug, clap::Args)]
struct DemoArgs {
    /// Folder to write `demo_00.csv`, `demo_01.csv`, … into (created if missing).
    #[arg(long)]
    out_dir: PathBuf,
    /// Number of demonstrations (1 to 100).
    #[arg(long, default_value_t = teach::SHIPPED_COUNT, value_parser = crate::values::demos)]
    count: usize,
    /// Seed of the generator (the shipped demonstrations use the default).
    #[arg(long, default_value_t = teach::SHIPPED_SEED)]
    seed: u64,
}

/// The most demonstration files `dmp fit` reads.
const MAX_DEMOS: usize = crate::values::DEMOS.1;

/// Runs the command.
pub fn run(args: Args) -> CliResult {
    match args.command {
        Command::Fit(a) => fit(a),
        Command::Rollout(a) => roll(a),
        Command::Demo(a) => demo(a),
    }
}

/// Refused input is exit 2; a failure after the inputs were accepted (a singular fit, a file that
/// cannot be written) is exit 1.
fn input(e: Error) -> CliError {
    match e {
        Error::Fit(_) => CliError::Failed(e.to_string()),
        _ => CliError::BadInput(e.to_string()),
    }
}

fn output(e: Error) -> CliError {
    CliError::Failed(e.to_string())
}

fn fit(a: FitArgs) -> CliResult {
    if a.demos.len() > MAX_DEMOS {
        return Err(CliError::BadInput(format!(
            "{} demonstrations; a fit reads at most {MAX_DEMOS}",
            a.demos.len()
        )));
    }
    let demos = a
        .demos
        .iter()
        .map(|p| Trajectory::read_csv(p))
        .collect::<Result<Vec<_>, _>>()
        .map_err(input)?;
    let opts = FitOptions {
        gaussians: a.gaussians,
        lambda: a.lambda,
        scheme: match a.scheme {
            SchemeArg::Central => Scheme::Central,
            SchemeArg::Forward => Scheme::Forward,
        },
        ..FitOptions::default()
    };
    let fitted = fit_slice_dmp(&demos, &opts).map_err(input)?;
    fitted.dmp.save(&a.out).map_err(output)?;

    println!(
        "{:<32} {:>8} {:>9} {:>9} {:>10} {:>10}",
        "demonstration", "T (s)", "phi_x", "phi_z", "RMSE x mm", "RMSE z mm"
    );
    for (path, d) in a.demos.iter().zip(&fitted.demos) {
        let name = path.file_name().map_or_else(
            || path.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        println!(
            "{:<32} {:>8.3} {:>9.3} {:>9.3} {:>10.3} {:>10.3}",
            name,
            d.duration,
            d.phi.x,
            d.phi.z,
            d.rmse_x * 1e3,
            d.rmse_z * 1e3
        );
    }
    let dmp = &fitted.dmp;
    if let Some(info) = &dmp.fit {
        println!(
            "{:<32} {:>8.3} {:>9.3} {:>9.3} {:>10.3} {:>10.3}",
            "mean",
            dmp.duration(),
            dmp.phi.x,
            dmp.phi.z,
            info.rmse_x * 1e3,
            info.rmse_z * 1e3
        );
    }
    for w in &fitted.warnings {
        eprintln!("warning: {w}");
    }
    println!("wrote {}", a.out.display());
    Ok(())
}

fn roll(a: RolloutArgs) -> CliResult {
    let dmp = SliceDmp::load(&a.file).map_err(input)?;
    let phi = Phi {
        x: a.phi_x.unwrap_or(dmp.phi.x),
        z: a.phi_z.unwrap_or(dmp.phi.z),
    };
    let traj = rollout(&dmp, phi, a.dt, a.strokes).map_err(input)?;
    traj.write_csv(&a.out).map_err(output)?;
    println!(
        "{} stroke(s) of {:.3} s at phi_x = {:.3} cm, phi_z = {:.3} cm, dt = {} s: {} samples written to {}",
        a.strokes,
        dmp.duration(),
        phi.x,
        phi.z,
        a.dt,
        traj.len(),
        a.out.display()
    );
    Ok(())
}

fn demo(a: DemoArgs) -> CliResult {
    if a.count == 0 {
        return Err(CliError::BadInput("--count must be at least 1".into()));
    }
    std::fs::create_dir_all(&a.out_dir)
        .map_err(|e| CliError::Failed(format!("{}: {e}", a.out_dir.display())))?;
    let demos = generate_demos(&TeachingStyle::default(), a.seed, a.count);
    for (i, d) in demos.iter().enumerate() {
        let path = a.out_dir.join(format!("demo_{i:02}.csv"));
        d.write_csv(&path).map_err(output)?;
        println!(
            "{} ({} samples, {:.2} s)",
            path.display(),
            d.len(),
            d.t[d.len() - 1]
        );
    }
    Ok(())
}
