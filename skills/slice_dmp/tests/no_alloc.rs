//! Stepping a stroke chain must not allocate: the skill steps it in the 1 kHz control cycle.
#![expect(
    unsafe_code,
    reason = "a counting global allocator is the only way to observe allocations"
)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use sous_slice_dmp::{FitOptions, Phi, StrokeChain, TeachingStyle, fit_slice_dmp, generate_demos};

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

struct Counting;

// SAFETY: every call is forwarded unchanged to the system allocator; the thread-local counters are
// const-initialised cells, so touching them never allocates or re-enters the allocator.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

#[test]
fn stepping_a_chain_does_not_allocate() {
    let demos = generate_demos(&TeachingStyle::default(), 1, 3);
    let dmp = fit_slice_dmp(&demos, &FitOptions::default())
        .expect("fit")
        .dmp;
    let mut chain = StrokeChain::new(dmp, Phi { x: 3.0, z: 1.5 }, 0.001).expect("chain");
    let steps = 3 * chain.steps_per_stroke();
    let mut sum = 0.0;
    COUNTING.with(|c| c.set(true));
    for k in 0..steps {
        if k == steps / 2 {
            chain.set_phi(Phi { x: 2.0, z: 1.0 }).expect("finite");
        }
        sum += chain.step().offset[2];
    }
    COUNTING.with(|c| c.set(false));
    assert!(sum.is_finite());
    assert_eq!(COUNT.with(Cell::get), 0, "allocations while stepping");
}
