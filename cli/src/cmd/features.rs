//! `sous features`: librosa-compatible audio features of a WAV file, per window and channel.

use std::path::PathBuf;

use sous_features::wav::{self, Report};

use crate::error::{CliError, CliResult};

/// Arguments of `sous features`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// WAV file at 44.1 kHz: 16-bit integer or 32-bit float (8/24/32-bit integer also read), any
    /// number of channels.
    pub file: PathBuf,
    /// Window length in seconds (rounded to whole samples; two samples to 60 s).
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true, value_parser = crate::values::window)]
    pub window: f64,
    /// Hop between window starts in seconds (one sample to 60 s).
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true, value_parser = crate::values::hop)]
    pub hop: f64,
    /// Print JSON: {"sample_rate", "windows": [{"t", "channels": [{"mfcc", "chroma", "mel",
    /// "contrast", "tonnetz"}]}]}, each family the mean over the window's frames.
    #[arg(long)]
    pub json: bool,
}

/// Runs the command.
pub fn run(args: Args) -> CliResult {
    let name = args.file.display().to_string();
    let bad = |e: sous_features::FeatureError| CliError::BadInput(format!("{name}: {e}"));
    let window = wav::seconds_to_samples("window", args.window).map_err(bad)?;
    let hop = wav::seconds_to_samples("hop", args.hop).map_err(bad)?;
    let audio = wav::read_wav(&args.file).map_err(bad)?;
    let report = wav::analyse(&audio, window, hop).map_err(bad)?;
    let text = if args.json {
        serde_json::to_string(&report).map_err(|e| CliError::Failed(format!("{name}: {e}")))?
    } else {
        summary(&name, &report)
    };
    println!("{text}");
    Ok(())
}

/// Human-readable listing: one line per window, channel and family.
fn summary(name: &str, r: &Report) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let channels = r.windows.first().map_or(0, |w| w.channels.len());
    let _ = writeln!(
        s,
        "{name}: {} Hz, {channels} channel(s), {} window(s) of {} samples, hop {}",
        r.sample_rate,
        r.windows.len(),
        r.window_samples,
        r.hop_samples
    );
    for w in &r.windows {
        for (c, ch) in w.channels.iter().enumerate() {
            for (fam, v) in [
                ("mfcc", &ch.mfcc),
                ("chroma", &ch.chroma),
                ("mel", &ch.mel),
                ("contrast", &ch.contrast),
                ("tonnetz", &ch.tonnetz),
            ] {
                let vals: Vec<String> = v.iter().map(|x| format!("{x:.4}")).collect();
                let _ = writeln!(s, "t={:.3} ch{c} {fam:8} {}", w.t, vals.join(" "));
            }
        }
    }
    s.truncate(s.trim_end().len());
    s
}
