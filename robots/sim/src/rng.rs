//! The per-sample noise stream: a `rand_chacha::ChaCha8Rng` of its own, seeded from the episode's
//! ChaCha8 stream, so that a seed fixes every sample on every platform. The episode stream draws the
//! episode (food, bias, gains); each [`Noise`] feeds one sensor's or the microphones' noise sources
//! (44.1 kHz for the audio). ChaCha8 makes a 64-bit word in about a nanosecond, which the audio
//! engine's few draws per frame can afford; the distributions below are this module's own math on
//! top of its uniform draws, so they do not depend on `rand`'s distribution code.

use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A seeded noise generator: ChaCha8 with uniform, normal and exponential draws.
#[derive(Debug, Clone)]
pub struct Noise {
    rng: ChaCha8Rng,
}

impl Noise {
    /// Seeded from another generator (32 bytes of its stream make this one's seed).
    pub fn from_rng(rng: &mut impl RngCore) -> Noise {
        Noise {
            rng: ChaCha8Rng::from_rng(rng),
        }
    }

    /// The next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.rng.next_u64()
    }

    /// Uniform in [0, 1), with 53 random bits.
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        self.rng.random::<f64>()
    }

    /// Uniform in [-1, 1).
    #[inline]
    pub fn signed(&mut self) -> f64 {
        2.0 * self.uniform() - 1.0
    }

    /// Approximately standard normal (Irwin–Hall sum of four 16-bit uniforms from one 64-bit draw,
    /// scaled to unit variance): cheap and bounded (|x| ≤ 2√3).
    #[inline]
    pub fn normal(&mut self) -> f64 {
        let x = self.next_u64();
        let a = (x & 0xFFFF) as f64
            + ((x >> 16) & 0xFFFF) as f64
            + ((x >> 32) & 0xFFFF) as f64
            + (x >> 48) as f64;
        (a / 65535.0 - 2.0) * 1.732_050_807_568_877
    }

    /// Exponential with mean 1 (inversion of a uniform draw).
    #[inline]
    pub fn exponential(&mut self) -> f64 {
        -(1.0 - self.uniform()).ln()
    }
}

#[cfg(test)]
mod tests {
    use super::Noise;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn noise(seed: u64) -> Noise {
        Noise::from_rng(&mut ChaCha8Rng::seed_from_u64(seed))
    }

    #[test]
    fn same_seed_same_stream_other_seed_other_stream() {
        let draw = |seed| {
            let mut n = noise(seed);
            (0..64).map(|_| n.next_u64()).collect::<Vec<_>>()
        };
        assert_eq!(draw(1), draw(1));
        assert_ne!(draw(1), draw(2));
    }

    #[test]
    fn draws_have_their_ranges_and_moments() {
        let mut n = noise(7);
        let count = 200_000;
        let (mut su, mut ss, mut sn, mut sn2, mut se) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for _ in 0..count {
            let u = n.uniform();
            assert!((0.0..1.0).contains(&u));
            su += u;
            let s = n.signed();
            assert!((-1.0..1.0).contains(&s));
            ss += s;
            let g = n.normal();
            assert!(g.abs() <= 2.0 * 1.732_050_807_568_877 + 1e-12);
            sn += g;
            sn2 += g * g;
            let e = n.exponential();
            assert!(e >= 0.0 && e.is_finite());
            se += e;
        }
        let c = count as f64;
        assert!((su / c - 0.5).abs() < 0.005, "uniform mean {}", su / c);
        assert!((ss / c).abs() < 0.01, "signed mean {}", ss / c);
        assert!((sn / c).abs() < 0.01, "normal mean {}", sn / c);
        assert!((sn2 / c - 1.0).abs() < 0.02, "normal variance {}", sn2 / c);
        assert!((se / c - 1.0).abs() < 0.02, "exponential mean {}", se / c);
    }
}
