//! A fixed-capacity, lock-free, single-producer single-consumer ring of 32-bit words.
//!
//! The producer is the audio callback, which must never allocate, lock or block: it writes words
//! with relaxed stores and publishes them with one release store of `head`; the consumer reads up to
//! `head` (acquire), then frees the words with one release store of `tail`. Each side owns one
//! index, so neither ever waits for the other, and a full ring makes the producer drop rather than
//! wait. Words are `AtomicU32`, so no `unsafe` is needed: an f32 travels as its bits.

use std::sync::Arc;
use std::sync::atomic::{AtomicU32, AtomicUsize, Ordering};

/// An index on its own cache line, so that the two sides do not invalidate each other's line.
#[derive(Debug, Default)]
#[repr(align(64))]
struct Index(AtomicUsize);

#[derive(Debug)]
struct Shared {
    words: Box<[AtomicU32]>,
    mask: usize,
    /// Words ever written (wrapping); only the producer stores it.
    head: Index,
    /// Words ever read (wrapping); only the consumer stores it.
    tail: Index,
}

/// The writing end (one thread).
#[derive(Debug)]
pub(crate) struct RingWriter {
    shared: Arc<Shared>,
    head: usize,
}

/// The reading end (one thread).
#[derive(Debug)]
pub(crate) struct RingReader {
    shared: Arc<Shared>,
    tail: usize,
}

/// A ring of at least `min_words` words (rounded up to a power of two, at least 16).
pub(crate) fn ring(min_words: usize) -> (RingWriter, RingReader) {
    let capacity = min_words
        .max(16)
        .checked_next_power_of_two()
        .unwrap_or(1 << 30);
    let shared = Arc::new(Shared {
        words: (0..capacity).map(|_| AtomicU32::new(0)).collect(),
        mask: capacity - 1,
        head: Index::default(),
        tail: Index::default(),
    });
    (
        RingWriter {
            shared: Arc::clone(&shared),
            head: 0,
        },
        RingReader { shared, tail: 0 },
    )
}

impl RingWriter {
    /// The ring's capacity in words.
    pub(crate) fn capacity(&self) -> usize {
        self.shared.words.len()
    }

    /// Words that can be written now.
    pub(crate) fn free(&self) -> usize {
        let tail = self.shared.tail.0.load(Ordering::Acquire);
        self.capacity() - self.head.wrapping_sub(tail)
    }

    /// Writes `n` words produced by `word(i)` if they all fit, and publishes them at once; returns
    /// false (writing nothing) if they do not.
    pub(crate) fn write_with(&mut self, n: usize, mut word: impl FnMut(usize) -> u32) -> bool {
        if n > self.free() {
            return false;
        }
        let words = &self.shared.words;
        for i in 0..n {
            words[self.head.wrapping_add(i) & self.shared.mask].store(word(i), Ordering::Relaxed);
        }
        self.head = self.head.wrapping_add(n);
        self.shared.head.0.store(self.head, Ordering::Release);
        true
    }
}

impl RingReader {
    /// Words written and not yet read.
    pub(crate) fn available(&self) -> usize {
        self.shared
            .head
            .0
            .load(Ordering::Acquire)
            .wrapping_sub(self.tail)
    }

    /// The `i`-th unread word, if it has been published.
    pub(crate) fn peek(&self, i: usize) -> Option<u32> {
        (i < self.available()).then(|| {
            self.shared.words[self.tail.wrapping_add(i) & self.shared.mask].load(Ordering::Relaxed)
        })
    }

    /// Frees the next `n` words (at most those available) for the writer.
    pub(crate) fn consume(&mut self, n: usize) {
        let n = n.min(self.available());
        self.tail = self.tail.wrapping_add(n);
        self.shared.tail.0.store(self.tail, Ordering::Release);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn capacity_is_a_power_of_two_and_a_full_ring_refuses() {
        let (mut w, mut r) = ring(20);
        assert_eq!(w.capacity(), 32);
        assert!(w.write_with(30, |i| i as u32));
        assert!(!w.write_with(3, |_| 0), "only 2 words are free");
        assert_eq!(r.available(), 30);
        assert_eq!(r.peek(29), Some(29));
        assert_eq!(r.peek(30), None);
        r.consume(10);
        assert!(w.write_with(12, |i| 100 + i as u32), "wraps around");
        assert_eq!(r.peek(0), Some(10));
        assert_eq!(r.peek(20), Some(100));
        assert_eq!(r.peek(31), Some(111));
        r.consume(usize::MAX);
        assert_eq!(r.available(), 0);
        assert_eq!(w.free(), 32);
    }

    #[test]
    fn words_cross_threads_in_order() {
        let (mut w, mut r) = ring(64);
        const N: u32 = 200_000;
        let producer = std::thread::spawn(move || {
            let mut next = 0u32;
            while next < N {
                let n = (N - next).min(7) as usize;
                if w.write_with(n, |i| next + i as u32) {
                    next += n as u32;
                } else {
                    std::thread::yield_now();
                }
            }
        });
        let mut expect = 0u32;
        while expect < N {
            let n = r.available();
            for i in 0..n {
                assert_eq!(r.peek(i), Some(expect));
                expect += 1;
            }
            r.consume(n);
            if n == 0 {
                std::thread::yield_now();
            }
        }
        producer.join().unwrap();
    }
}
