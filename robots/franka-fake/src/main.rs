//! `sous-franka-fake`: one fake Franka robot on loopback, until killed.
//!
//! Prints its address (`127.0.0.1:PORT`) as one line on stdout so that a script can connect to
//! it. A bad configuration file exits with status 2, any other failure with status 1.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use sous_franka_fake::{FakeConfig, FakeError, FakeRobot};

/// A fake Franka robot (FCI on 127.0.0.1) for dry runs of sous's real-robot backend.
#[derive(Debug, Parser)]
#[command(name = "sous-franka-fake", version)]
struct Args {
    /// The fake's configuration (`FakeRobot(...)` in RON); the defaults without one.
    #[arg(long, value_name = "FILE.ron")]
    config: Option<PathBuf>,
    /// The command port on 127.0.0.1; 0 picks a free one.
    #[arg(long, default_value_t = 0)]
    port: u16,
}

fn main() -> ExitCode {
    let args = Args::parse();
    let config = match &args.config {
        Some(path) => match FakeConfig::load(path) {
            Ok(config) => config,
            Err(e) => {
                eprintln!("{e}");
                return ExitCode::from(2);
            }
        },
        None => FakeConfig::default(),
    };
    let fake = match FakeRobot::start_on_port(config, args.port) {
        Ok(fake) => fake,
        Err(e @ FakeError::Config(_)) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
        Err(e) => {
            eprintln!("sous-franka-fake: {e}");
            return ExitCode::from(1);
        }
    };
    let mut stdout = std::io::stdout();
    if writeln!(stdout, "{}", fake.address())
        .and_then(|()| stdout.flush())
        .is_err()
    {
        return ExitCode::from(1);
    }
    // The fake's threads do the work; this one only keeps the process (and the fake) alive.
    loop {
        std::thread::park();
    }
}
