//! Tick overhead of the engine through the framework's full path (ids, start/halt bookkeeping,
//! transition records, blackboard reads), for the two shapes of sous's behavior-tree reference:
//! a 100-leaf sequence completing every tick, and a reactive sequence with one Running leaf.
//!
//! Run: `cargo bench -p sous-framework --bench tick`. Reported per tick; divide by 100 for per node
//! (`sous bench tree` prints the per-node figure directly).

use criterion::{Criterion, criterion_group, criterion_main};
use sous_framework::bench::{Bench, Shape};
use std::hint::black_box;

fn ticks(c: &mut Criterion) {
    for (name, shape) in [
        ("sequence_100", Shape::Sequence),
        ("reactive_100", Shape::Reactive),
    ] {
        let mut bench = Bench::new(shape, 100).expect("bench tree builds");
        c.bench_function(name, |b| b.iter(|| black_box(bench.tick())));
    }
}

criterion_group!(benches, ticks);
criterion_main!(benches);
