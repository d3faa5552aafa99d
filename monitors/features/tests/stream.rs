//! The streaming extractor: same numbers as one extractor call per window, wrench layout, and no
//! allocation once warm.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use sous_features::{Extractor, Families, StreamConfig, StreamingExtractor};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

#[expect(
    unsafe_code,
    reason = "counting allocations needs a global allocator, which is an unsafe trait"
)]
// SAFETY: every call is forwarded unchanged to the system allocator.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Four channels, each one period of 441 samples (100 Hz) repeated, so every window has the same
/// content and the same tuning estimates.
fn periodic(samples: usize) -> Vec<f64> {
    let period: Vec<Vec<f64>> = (0..4)
        .map(|c| {
            (0..441)
                .map(|i| {
                    let ph = 2.0 * std::f64::consts::PI * i as f64 / 441.0;
                    0.3 * ((c + 2) as f64 * ph).sin() + 0.1 * ((3 * c + 7) as f64 * ph).cos()
                })
                .collect()
        })
        .collect();
    let mut out = Vec::with_capacity(samples * 4);
    for i in 0..samples {
        for ch in &period {
            out.push(ch[i % 441]);
        }
    }
    out
}

#[test]
fn streaming_matches_per_window_calls_and_does_not_allocate_when_warm() {
    let cfg = StreamConfig::PAPER_100HZ;
    let mut stream = StreamingExtractor::new(cfg).expect("stream");
    assert_eq!(stream.feature_len(), 832);
    let audio = periodic(4410 + 441 * 30);
    let mut first = Vec::new();
    let mut ends = Vec::new();
    // Warm-up: the first window (and its tuning caches).
    let warm = 4410 + 441;
    for k in 0..12 {
        stream.push_wrench([k as f64, 0.0, 0.0, 0.0, 0.0, -(k as f64)]);
    }
    stream
        .push_audio(&audio[..warm * 4], |w| {
            ends.push(w.end_sample);
            if first.is_empty() {
                first = w.features.to_vec();
            }
        })
        .expect("push");
    assert_eq!(ends, vec![4410, 4851]);

    // The first window equals the extractor on the first 4410 samples of each channel.
    let mut ex = Extractor::new(4410).expect("extractor");
    for c in 0..4 {
        let y: Vec<f64> = audio
            .iter()
            .skip(c)
            .step_by(4)
            .take(4410)
            .copied()
            .collect();
        let f = ex.compute(&y, Families::ALL).expect("features");
        assert_eq!(&first[c * 193..(c + 1) * 193], f.means().as_slice());
    }
    // Wrench: the last ten samples (k = 2..=11), oldest first.
    assert_eq!(first[772], 2.0);
    assert_eq!(first[772 + 5], -2.0);
    assert_eq!(first[831], -11.0);

    // Warm: pushing sample by sample and hop by hop allocates nothing.
    let mut windows = 0;
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for chunk in audio[warm * 4..].chunks(4 * 147) {
        stream.push_wrench([1.0; 6]);
        stream
            .push_audio(chunk, |w| {
                windows += 1;
                assert_eq!(w.features.len(), 832);
            })
            .expect("push");
    }
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    assert_eq!(windows, 29);
    assert_eq!(after - before, 0, "allocations while warm");
}

#[test]
fn streaming_rejects_ragged_and_non_finite_audio() {
    let mut cfg = StreamConfig::PAPER_100HZ;
    cfg.families = Families::MFCC;
    let mut s = StreamingExtractor::new(cfg).expect("stream");
    assert!(s.push_audio(&[0.0; 5], |_| {}).is_err());
    assert!(s.push_audio(&[0.0, 0.0, f64::NAN, 0.0], |_| {}).is_err());
    assert!(StreamingExtractor::new(StreamConfig { hop: 0, ..cfg }).is_err());
    assert!(StreamingExtractor::new(StreamConfig { window: 1, ..cfg }).is_err());
}
