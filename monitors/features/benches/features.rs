//! Cost of the features of one 0.1 s window of four 44.1 kHz channels, on one core.
//!
//! `cargo bench -p sous-features --bench features`; `bench/side_by_side.py` runs this and librosa 0.11
//! on the same input shape and prints both.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use sous_features::{CqtResampler, Extractor, Families};

/// Four channels of Gaussian noise at 0.1 (the librosa timing uses `0.1 * standard_normal((4, 4410))`).
fn noise(channels: usize, n: usize) -> Vec<Vec<f64>> {
    let mut state = 0x853c_49e6_748f_ea9b_u64;
    let mut uniform = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    (0..channels)
        .map(|_| {
            (0..n)
                .map(|_| {
                    let (u, v) = (uniform(), uniform());
                    // Rounded to f32 as librosa.load would give them.
                    (0.1 * (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()) as f32
                        as f64
                })
                .collect()
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let x = noise(4, 4410);
    let mut group = c.benchmark_group("window_0.1s_4ch");
    for (name, fam, resampler, portable) in [
        ("all_772", Families::ALL, CqtResampler::Sinc, false),
        ("mfcc_160", Families::MFCC, CqtResampler::Sinc, false),
        (
            "all_772_polyphase",
            Families::ALL,
            CqtResampler::Polyphase,
            false,
        ),
        // The portable code path on the same input, for the ratio on CPUs with AVX-512.
        ("all_772_portable", Families::ALL, CqtResampler::Sinc, true),
        (
            "mfcc_160_portable",
            Families::MFCC,
            CqtResampler::Sinc,
            true,
        ),
    ] {
        let mut ex = Extractor::with_resampler(4410, resampler).expect("extractor");
        if portable {
            ex = ex.portable();
        }
        // Warm the tuning caches for this input, as a monitor is warm after its first windows.
        for ch in &x {
            let _ = ex.compute(ch, fam);
        }
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut acc = 0.0;
                for ch in &x {
                    let f = ex.compute(black_box(ch), fam).expect("features");
                    acc += f.means()[0];
                }
                black_box(acc)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
