//! A small, fast generator for per-sample noise (xoshiro256++), seeded from the episode's ChaCha stream
//! so that a seed fixes every sample. ChaCha draws the episode (food, bias, gains); this one feeds the
//! 44.1 kHz noise sources, where speed matters.

use rand::Rng;

/// xoshiro256++.
#[derive(Debug, Clone)]
pub struct Fast {
    s: [u64; 4],
}

impl Fast {
    /// Seeded from another generator.
    pub fn from_rng(rng: &mut impl Rng) -> Fast {
        let mut s = [0u64; 4];
        for v in &mut s {
            *v = rng.random::<u64>() | 1;
        }
        Fast { s }
    }

    /// The next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = (s[0].wrapping_add(s[3])).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1).
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [-1, 1).
    #[inline]
    pub fn signed(&mut self) -> f64 {
        2.0 * self.uniform() - 1.0
    }

    /// Approximately standard normal (Irwin–Hall sum of four uniforms, scaled): cheap and bounded.
    #[inline]
    pub fn normal(&mut self) -> f64 {
        let x = self.next_u64();
        let a = (x & 0xFFFF) as f64
            + ((x >> 16) & 0xFFFF) as f64
            + ((x >> 32) & 0xFFFF) as f64
            + (x >> 48) as f64;
        (a / 65535.0 - 2.0) * 1.732_050_807_568_877
    }

    /// Exponential with mean 1.
    #[inline]
    pub fn exponential(&mut self) -> f64 {
        -(1.0 - self.uniform()).ln()
    }
}
