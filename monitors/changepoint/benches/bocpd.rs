//! Updates per second of the bounded detector (run lengths ≤ 500) over a 10 000-sample signal: the
//! setting for labelling long force and feature recordings.
//!
//! `cargo bench -p sous-changepoint --bench bocpd`

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use sous_changepoint::{Bocpd, ConstantHazard, NormalGamma};

const SAMPLES: usize = 10_000;
const MAX_RUN_LENGTH: usize = 500;

/// Segments of 400 samples with means cycling through 0, 3, −1, and uniform noise from xorshift64:
/// deterministic, with changes often enough that the posterior is not a single spike.
fn signal() -> Vec<f64> {
    let mut s: u64 = 0x2545_f491_4f6c_dd1d;
    (0..SAMPLES)
        .map(|i| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let noise = 2.0 * (s >> 11) as f64 / (1u64 << 53) as f64 - 1.0;
            [0.0, 3.0, -1.0][(i / 400) % 3] + noise
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let x = signal();
    let prior = NormalGamma {
        mu0: 0.0,
        kappa0: 1.0,
        alpha0: 1.0,
        beta0: 1.0,
    };
    let mut model = Bocpd::new(prior, ConstantHazard { lambda: 250.0 })
        .and_then(|b| b.with_max_run_length(MAX_RUN_LENGTH))
        .expect("valid parameters");
    let mut group = c.benchmark_group("bocpd");
    group.throughput(Throughput::Elements(SAMPLES as u64));
    group.sample_size(20);
    group.bench_function("update_window_500_x10000", |b| {
        b.iter(|| {
            model.reset();
            for &v in &x {
                black_box(model.update(black_box(v)).expect("finite sample"));
            }
            model.map_run_length()
        });
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
