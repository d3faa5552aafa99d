//! The episode's random streams.
//!
//! **Draws** (the food instance, the sensors' biases and gains, the knife's sharpness) come from
//! ChaCha8 streams, one per [`Purpose`], each keyed by the episode's seed, its food's name and the
//! purpose's name ([`stream`]): adding a field to a food file or a draw to one purpose changes that
//! purpose's values only, and two foods on one seed draw independent instances and nuisances.
//!
//! **Per-sample noise** is xoshiro256++ from the maintained `rand_xoshiro` crate ([`Noise`]),
//! seeded from the noise purposes' ChaCha8 streams, so that a seed fixes every sample on every
//! platform. Each [`Noise`] feeds one sensor's or the microphones' noise sources at up to 44.1 kHz,
//! where a generator of a few cycles a word keeps the simulator fast (ChaCha8 here made the whole
//! simulator about 10 % slower). The distributions below are this module's own math on top of its
//! 64-bit words, so they do not depend on `rand`'s distribution code.

use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// What an episode draws random numbers for; each purpose has a stream of its own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Purpose {
    /// The food instance: size, material numbers, stone, hollow wall and so on.
    Food,
    /// The knife's sharpness (BSI).
    Knife,
    /// Each arm's wrench-estimate bias (a constant and a Fourier series in q) and payload error, in
    /// arm order.
    WrenchBias,
    /// The microphones' gain offsets, in channel order.
    MicGains,
    /// The ego-noise levels of the knife and tong arms.
    EgoNoise,
    /// The per-sample noise generators of the wrench estimates, one per arm in arm order.
    WrenchNoise,
    /// The per-sample noise generator of the microphones.
    AudioNoise,
    /// Where the food lies on the board: its shift and yaw.
    Pose,
    /// The kitchen: which board, the background noise's level, the board's mode frequencies.
    Kitchen,
    /// The per-sample noise generator of the kitchen's background.
    BackgroundNoise,
}

impl Purpose {
    /// Every purpose.
    pub const ALL: [Purpose; 10] = [
        Purpose::Food,
        Purpose::Knife,
        Purpose::WrenchBias,
        Purpose::MicGains,
        Purpose::EgoNoise,
        Purpose::WrenchNoise,
        Purpose::AudioNoise,
        Purpose::Pose,
        Purpose::Kitchen,
        Purpose::BackgroundNoise,
    ];

    /// The name that keys the purpose's stream. Renaming one changes that purpose's draws.
    pub fn name(self) -> &'static str {
        match self {
            Purpose::Food => "food",
            Purpose::Knife => "knife",
            Purpose::WrenchBias => "sensors.wrench_bias",
            Purpose::MicGains => "sensors.mic_gains",
            Purpose::EgoNoise => "sensors.ego_noise",
            Purpose::WrenchNoise => "noise.wrench",
            Purpose::AudioNoise => "noise.audio",
            Purpose::Pose => "food.pose",
            Purpose::Kitchen => "kitchen",
            Purpose::BackgroundNoise => "noise.background",
        }
    }
}

/// FNV-1a, 64-bit (Fowler, Noll & Vo: offset basis `0xcbf29ce484222325`, prime `0x100000001b3`).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// SplitMix64's output for the state `x` (Steele, Lea & Flood 2014, with Vigna's constants): the
/// golden-ratio increment, then the bijective finaliser that spreads every input bit.
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The domain word of every key: the bytes of `sous-sim`.
const DOMAIN: u64 = u64::from_le_bytes(*b"sous-sim");

/// The 32-byte ChaCha8 key of `purpose` in the episode of `seed` with the food called `food` (`""`
/// for an empty board): four little-endian 64-bit words, `splitmix64(seed)`,
/// `splitmix64(fnv1a64(food))`, `splitmix64(fnv1a64(purpose name))` and the bytes of `sous-sim`.
/// Two keys agree only where the seeds agree and the names' hashes do.
pub fn stream_key(seed: u64, food: &str, purpose: Purpose) -> [u8; 32] {
    let words = [
        splitmix64(seed),
        splitmix64(fnv1a64(food.as_bytes())),
        splitmix64(fnv1a64(purpose.name().as_bytes())),
        DOMAIN,
    ];
    let mut key = [0u8; 32];
    for (chunk, w) in key.chunks_exact_mut(8).zip(words) {
        chunk.copy_from_slice(&w.to_le_bytes());
    }
    key
}

/// The ChaCha8 stream of `purpose` in the episode of `seed` with the food called `food` (`""` for an
/// empty board), keyed by [`stream_key`].
pub fn stream(seed: u64, food: &str, purpose: Purpose) -> ChaCha8Rng {
    ChaCha8Rng::from_seed(stream_key(seed, food, purpose))
}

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
    use super::{Noise, Purpose, fnv1a64, splitmix64, stream, stream_key};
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

    #[test]
    fn the_key_is_built_from_the_published_hash_and_mixer() {
        // FNV-1a's published values.
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
        // SplitMix64's first output from the state 0.
        assert_eq!(splitmix64(0), 0xe220_a839_7b1d_cdaf);
        let key = stream_key(7, "carrot", Purpose::Knife);
        let word =
            |i: usize| u64::from_le_bytes(key[8 * i..8 * i + 8].try_into().expect("8 bytes"));
        assert_eq!(word(0), splitmix64(7));
        assert_eq!(word(1), splitmix64(fnv1a64(b"carrot")));
        assert_eq!(word(2), splitmix64(fnv1a64(b"knife")));
        assert_eq!(&key[24..], b"sous-sim");
    }

    #[test]
    fn every_seed_food_and_purpose_has_its_own_stream() {
        use rand::Rng;
        let first = |seed, food, p| stream(seed, food, p).random::<u64>();
        let mut seen = std::collections::HashSet::new();
        for seed in [0, 1, 2, u64::MAX] {
            for food in ["", "carrot", "cucumber", "tomato"] {
                for p in Purpose::ALL {
                    assert!(seen.insert(first(seed, food, p)), "{seed} {food} {p:?}");
                }
            }
        }
        assert_eq!(
            first(3, "carrot", Purpose::Food),
            first(3, "carrot", Purpose::Food)
        );
    }
}
