//! Two short scripted episodes against numbers recorded from the simulator before its audio synthesis
//! and kinematics were rewritten for speed (`fixtures/reference_episode.txt`): the audio of every
//! microphone (RMS per window and runs of raw samples), both tool poses and both wrench estimates. A
//! faster simulator must reproduce them up to floating-point noise; the tolerances are stated with
//! each comparison. (The rewrite keeps every operation and its order, so today they agree exactly.)
//!
//! To record the fixture again, on purpose only (after a change that is meant to alter the output):
//! `SOUS_BLESS_REFERENCE=1 cargo test -p sous-sim --test reference_episode`.

mod common;

use sous_api::{Backend, ContactState};
use sous_sim::scripted::{CutPlan, run_plan};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;

/// Most simulated seconds of an episode: approach, one slice through to the board, lift.
const SECONDS: f64 = 12.0;
/// Audio RMS windows (frames).
const RMS_WINDOW: usize = 4410;
/// A run of raw samples is kept every this many frames...
const RUN_EVERY: usize = 11_025;
/// ...this long (frames).
const RUN_LEN: usize = 32;
/// Poses are kept every this many control periods.
const POSE_EVERY: usize = 100;
/// Wrench samples are kept every this many samples (of each arm).
const WRENCH_EVERY: usize = 5;

/// The recorded numbers, by name.
type Record = BTreeMap<String, Vec<f64>>;

fn fixture_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/reference_episode.txt")
}

/// Records one episode of cutting a slice of `food` into `rec`, its names prefixed with `food`.
fn record_into(rec: &mut Record, food: &str, seed: u64) {
    let mut sim = common::sim(food, seed, true);
    let nch = sim.info().mics.len();
    let plan = CutPlan {
        slices: 1,
        ..CutPlan::default()
    };
    let mut audio: Vec<Vec<f32>> = vec![Vec::new(); nch];
    let mut poses = Vec::new();
    let mut wrench = Vec::new();
    let mut last_wrench_t = [f64::NEG_INFINITY; 2];
    let mut wrench_count = [0usize; 2];
    let mut period = 0usize;
    let mut states = [0.0; ContactState::ALL.len()];
    run_plan(&mut sim, plan, SECONDS, |sim, obs| {
        if let Some(gt) = sim.ground_truth() {
            states[gt.contact as usize] += 1.0;
        }
        for frame in obs.audio.samples.chunks(nch) {
            for (ch, v) in frame.iter().enumerate() {
                audio[ch].push(*v);
            }
        }
        if period.is_multiple_of(POSE_EVERY) {
            for a in &obs.arms {
                let p = a.pose.translation.vector;
                let r = a.pose.rotation.coords;
                poses.extend([p.x, p.y, p.z, r.x, r.y, r.z, r.w]);
            }
        }
        for (i, a) in obs.arms.iter().enumerate().take(2) {
            if a.wrench_t > last_wrench_t[i] {
                last_wrench_t[i] = a.wrench_t;
                if wrench_count[i].is_multiple_of(WRENCH_EVERY) {
                    wrench.push(a.wrench_t);
                    wrench.extend(a.wrench.to_vector().iter().copied());
                }
                wrench_count[i] += 1;
            }
        }
        period += 1;
    })
    .expect("the episode runs");
    let name = |what: &str| format!("{food}_{what}");
    for (ch, x) in audio.iter().enumerate() {
        let rms: Vec<f64> = x
            .chunks(RMS_WINDOW)
            .map(|w| (w.iter().map(|v| f64::from(*v).powi(2)).sum::<f64>() / w.len() as f64).sqrt())
            .collect();
        rec.insert(name(&format!("rms_{ch}")), rms);
        let mut runs = Vec::new();
        let mut start = RUN_EVERY / 2;
        while start + RUN_LEN <= x.len() {
            runs.extend(x[start..start + RUN_LEN].iter().map(|v| f64::from(*v)));
            start += RUN_EVERY;
        }
        rec.insert(name(&format!("samples_{ch}")), runs);
    }
    rec.insert(name("poses"), poses);
    rec.insert(name("wrench"), wrench);
    rec.insert(name("states"), states.to_vec());
    let gt = sim.ground_truth().expect("ground truth");
    let mut summary = vec![sim.now(), gt.peak_force, audio[0].len() as f64];
    summary.extend(gt.slices.iter().copied());
    rec.insert(name("summary"), summary);
}

/// The episodes: a cucumber (soft skin, moderate crackle) and a carrot (the crispest food).
fn record() -> Record {
    let mut rec = Record::new();
    record_into(&mut rec, "cucumber", 5);
    record_into(&mut rec, "carrot", 2);
    rec
}

/// Whether `name` holds audio samples, which are f32 and written as such.
fn is_f32(name: &str) -> bool {
    name.contains("_samples")
}

fn write(rec: &Record) -> String {
    let mut s = String::from(
        "# Reference episode of robots/sim/tests/reference_episode.rs: name, then its numbers.\n",
    );
    for (k, v) in rec {
        let _ = write!(s, "{k}");
        for x in v {
            // `{:?}` prints the shortest text that reads back as the same number.
            if is_f32(k) {
                let _ = write!(s, " {:?}", *x as f32);
            } else {
                let _ = write!(s, " {x:?}");
            }
        }
        s.push('\n');
    }
    s
}

fn read(text: &str) -> Record {
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let mut it = l.split_whitespace();
            let name = it.next().unwrap_or_default().to_string();
            let f32s = is_f32(&name);
            let values = it
                .map(|v| {
                    if f32s {
                        v.parse::<f32>().map(f64::from)
                    } else {
                        v.parse::<f64>()
                    }
                    .expect("a number in the fixture")
                })
                .collect();
            (name, values)
        })
        .collect()
}

/// Largest difference of `got` from `want` in units of `tol(want)`, with where it is.
fn worst(got: &[f64], want: &[f64], tol: impl Fn(f64) -> f64) -> (f64, usize, f64) {
    let mut worst = (0.0, 0, 0.0);
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        let d = (g - w).abs();
        let r = if d == 0.0 { 0.0 } else { d / tol(*w) };
        if r > worst.0 || r.is_nan() {
            worst = (r, i, d);
        }
    }
    worst
}

#[test]
fn a_short_episode_reproduces_the_reference_numbers() {
    let rec = record();
    if std::env::var_os("SOUS_BLESS_REFERENCE").is_some() {
        let path = fixture_path();
        std::fs::create_dir_all(path.parent().expect("fixture folder")).expect("fixture folder");
        std::fs::write(&path, write(&rec)).expect("fixture written");
        return;
    }
    let want = read(&std::fs::read_to_string(fixture_path()).expect("the fixture is there"));
    assert_eq!(
        rec.keys().collect::<Vec<_>>(),
        want.keys().collect::<Vec<_>>(),
        "the same quantities"
    );
    let mut failures = Vec::new();
    for (k, w) in &want {
        let g = &rec[k];
        if g.len() != w.len() {
            failures.push(format!(
                "{k}: {} values, the reference has {}",
                g.len(),
                w.len()
            ));
            continue;
        }
        // Tolerances of floating-point noise. Audio is 16-bit quantised f32: relative 1e-6, less than
        // one step (1/32767) at any level, so every sample keeps its code and the RMS its digits.
        // Poses in m and quaternion units: 1e-12 absolute.
        // Wrench (N, Nm), the summary (s, N, frames, m) and the periods per contact state: 1e-9
        // absolute plus 1e-12 relative.
        let tol = |w: f64| -> f64 {
            if k.contains("_rms") || k.contains("_samples") {
                1e-6 * w.abs().max(1e-30)
            } else if k.ends_with("_poses") {
                1e-12
            } else {
                1e-9 + 1e-12 * w.abs()
            }
        };
        let (r, i, d) = worst(g, w, tol);
        println!("{k}: {} values, largest difference {d:e} (at {i})", w.len());
        if r > 1.0 || r.is_nan() {
            failures.push(format!(
                "{k}[{i}]: got {}, reference {} (difference {d:e}, {r:.1}× the tolerance)",
                g[i], w[i]
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
