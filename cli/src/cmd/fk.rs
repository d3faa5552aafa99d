//! `sous fk`: forward kinematics of one link of a URDF, printed as JSON.

use crate::error::{CliError, CliResult};
use std::path::PathBuf;

/// Arguments of `sous fk`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The URDF file.
    pub urdf: PathBuf,
    /// Joint values (rad or m), comma separated, base to tip: `--q 0,-0.785,0,-2.356,0,1.571,0.785`.
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        required = true,
        value_parser = crate::values::joint
    )]
    pub q: Vec<f64>,
    /// The link whose pose is printed; the last link of the URDF when left out.
    #[arg(long)]
    pub link: Option<String>,
    /// The link the pose is expressed in; the URDF's root link when left out.
    #[arg(long)]
    pub base: Option<String>,
}

/// Runs the command: prints `{"link":…, "xyz":[…], "R":[[…],[…],[…]]}`.
pub fn run(args: Args) -> CliResult {
    let bad = |e: sous_kinematics::KinError| CliError::BadInput(e.to_string());
    let model = sous_kinematics::RobotModel::from_urdf_file(&args.urdf).map_err(bad)?;
    let link = match args.link {
        Some(l) => l,
        None => model.links().last().cloned().ok_or_else(|| {
            CliError::BadInput(format!("{}: the URDF has no links", args.urdf.display()))
        })?,
    };
    let chain = match &args.base {
        Some(b) => model.chain(b, &link),
        None => model.chain_to(&link),
    }
    .map_err(bad)?;
    let pose = chain
        .fk(&args.q)
        .map_err(|e| CliError::BadInput(format!("--q: {e}")))?;
    let r = pose.rotation.to_rotation_matrix();
    let p = pose.translation.vector;
    #[derive(serde::Serialize)]
    struct Out<'a> {
        link: &'a str,
        xyz: [f64; 3],
        #[serde(rename = "R")]
        r: [[f64; 3]; 3],
    }
    let row = |i: usize| [r[(i, 0)], r[(i, 1)], r[(i, 2)]];
    let out = serde_json::to_string(&Out {
        link: &link,
        xyz: [p.x, p.y, p.z],
        r: [row(0), row(1), row(2)],
    })
    .map_err(|e| CliError::Failed(e.to_string()))?;
    println!("{out}");
    Ok(())
}
