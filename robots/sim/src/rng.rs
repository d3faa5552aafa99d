//! The per-sample noise stream: xoshiro256++ from the maintained `rand_xoshiro` crate, seeded from
//! the episode's ChaCha8 stream, so that a seed fixes every sample on every platform. ChaCha8 draws
//! the episode (food, bias, gains); each [`Noise`] feeds one sensor's or the microphones' noise
//! sources at up to 44.1 kHz, where a generator of a few cycles a word keeps the simulator fast
//! (ChaCha8 here made the whole simulator about 10 % slower). The distributions below are this
//! module's own math on top of its 64-bit words, so they do not depend on `rand`'s distribution code.

use rand::{Rng, RngCore, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// A seeded noise generator: xoshiro256++ with uniform, normal and exponential draws.
#[derive(Debug, Clone)]
pub struct Noise {
    rng: Xoshiro256PlusPlus,
}

impl Noise {
    /// Seeded from another generator: four of its 64-bit words (each made odd, so the state is never
    /// zero) are the state.
    pub fn from_rng(rng: &mut impl RngCore) -> Noise {
        let mut seed = [0u8; 32];
        for chunk in seed.chunks_exact_mut(8) {
            chunk.copy_from_slice(&(rng.random::<u64>() | 1).to_le_bytes());
        }
        Noise {
            rng: Xoshiro256PlusPlus::from_seed(seed),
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
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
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

    /// xoshiro256++ as its authors publish it (Blackman & Vigna), seeded as `from_rng` seeds.
    fn reference(seed: u64, n: usize) -> Vec<u64> {
        use rand::Rng;
        let mut episode = ChaCha8Rng::seed_from_u64(seed);
        let mut s = [0u64; 4];
        for v in &mut s {
            *v = episode.random::<u64>() | 1;
        }
        (0..n)
            .map(|_| {
                let result = (s[0].wrapping_add(s[3])).rotate_left(23).wrapping_add(s[0]);
                let t = s[1] << 17;
                s[2] ^= s[0];
                s[3] ^= s[1];
                s[1] ^= s[2];
                s[0] ^= s[3];
                s[2] ^= t;
                s[3] = s[3].rotate_left(45);
                result
            })
            .collect()
    }

    #[test]
    fn the_stream_is_the_published_xoshiro256_plus_plus() {
        let mut n = noise(11);
        let ours: Vec<u64> = (0..1000).map(|_| n.next_u64()).collect();
        assert_eq!(ours, reference(11, 1000));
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
