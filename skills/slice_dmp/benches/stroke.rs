//! Cost of one control cycle of the slicing skill (one `StrokeChain::step`), and of fitting the shipped
//! stroke from its ten demonstrations.
//!
//! `cargo bench -p sous-slice-dmp --bench stroke`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use sous_slice_dmp::teach::{SHIPPED_COUNT, SHIPPED_SEED};
use sous_slice_dmp::{FitOptions, Phi, StrokeChain, TeachingStyle, fit_slice_dmp, generate_demos};

fn bench(c: &mut Criterion) {
    let demos = generate_demos(&TeachingStyle::default(), SHIPPED_SEED, SHIPPED_COUNT);
    let opts = FitOptions::default();
    let dmp = fit_slice_dmp(&demos, &opts).expect("fit").dmp;
    let mut chain = StrokeChain::new(dmp, Phi { x: 3.0, z: 1.5 }, 0.001).expect("chain");
    c.bench_function("stroke_chain_step", |b| {
        b.iter(|| black_box(chain.step()));
    });
    c.bench_function("fit_ten_demonstrations", |b| {
        b.iter(|| black_box(fit_slice_dmp(black_box(&demos), &opts).expect("fit")));
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
