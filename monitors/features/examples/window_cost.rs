//! Quick cost check of one 0.1 s four-channel window: the best and median of many timed batches
//! (the best batch is the least disturbed by other load on the machine).
//!
//! `cargo run --release -p sous-features --example window_cost`

use std::time::Instant;

use sous_features::{CqtResampler, Extractor, Families};

fn main() {
    let mut state = 0x853c_49e6_748f_ea9b_u64;
    let mut uniform = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    let x: Vec<Vec<f64>> = (0..4)
        .map(|_| {
            (0..4410)
                .map(|_| {
                    let (u, v) = (uniform(), uniform());
                    0.1 * (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
                })
                .collect()
        })
        .collect();
    let only = std::env::args().nth(1);
    let resampler = if std::env::var_os("POLYPHASE").is_some() {
        CqtResampler::Polyphase
    } else {
        CqtResampler::Sinc
    };
    let Ok(mut ex) = Extractor::with_resampler(4410, resampler) else {
        return;
    };
    if only.as_deref() == Some("prepare") {
        let t = Instant::now();
        ex.prepare_all_tunings();
        println!(
            "prepare_all_tunings: {:.0} ms",
            t.elapsed().as_secs_f64() * 1e3
        );
        return;
    }
    for (name, fam) in [("all_772", Families::ALL), ("mfcc_160", Families::MFCC)] {
        if only.as_deref().is_some_and(|o| o != name) {
            continue;
        }
        let batch = 20;
        let mut times = Vec::new();
        for _ in 0..200 {
            let t = Instant::now();
            for _ in 0..batch {
                for ch in &x {
                    let _ = ex.compute(ch, fam);
                }
            }
            times.push(t.elapsed().as_secs_f64() / batch as f64);
        }
        times.sort_by(f64::total_cmp);
        println!(
            "{name}: best {:.1} us, median {:.1} us per 4-channel window",
            times[0] * 1e6,
            times[times.len() / 2] * 1e6
        );
    }
}
