//! The MFCC front end in AVX-512: the STFT, the mel bank and `power_to_db`, and the chroma bank
//! product, for CPUs that have it (checked at run time by [`Avx512::detect`]; elsewhere the portable
//! path runs).
//!
//! On the portable path (`rustfft`, which uses AVX2, plus plain loops) two thirds of the MFCC of a
//! four-channel 0.1 s window go to its 36 STFT frames. Here the transform is this crate's own,
//! written for the one size librosa uses:
//!
//! * Two real frames `a`, `b` make one complex input `z = (a + i b) w` of 2048 points (`w` the
//!   window). A radix-2 step splits its transform into the even bins, the 1024-point transform of
//!   `z[p] + z[p + 1024]`, and the odd bins, that of `(z[p] - z[p + 1024]) W_2048^p`. Windowing,
//!   packing, that step and the first radix-4 stage of both halves are one pass.
//! * Each half is a Stockham radix-4 transform (self-sorting, so the bins come out in order) on
//!   eight complex values per vector, real and imaginary parts apart, whose two 16 KB buffers stay
//!   in the L1 cache; a 2048-point Stockham transform needs 64 KB and runs at the speed of L2.
//! * The powers of both frames come from `Z[k]` and `Z[2048 - k]` in one last pass, into 64-byte
//!   aligned blocks that the mel bank reads a cache line at a time. A window's odd last frame takes
//!   one real transform (its even and odd samples as a 1024-point complex input) instead of a pair.
//! * The mel bank runs eight neighbouring bands side by side, and the chroma product four sets of
//!   partial sums, to keep eight chains of multiply-adds in flight.
//!
//! The transform and the two banks use fused multiply-adds, so their last bits differ from the
//! portable path's; the tests hold both to 1e-12 of the largest power. `power_to_db` is the
//! portable one operation for operation, bit for bit.
//!
//! Soundness: every function that uses AVX-512 carries `#[target_feature(enable = "avx512f", ...)]`
//! and is reached from other code only through an [`Avx512`] token, which [`Avx512::detect`] hands
//! out only where the CPU reports those features. The other `unsafe` blocks are loads and stores
//! of references to whole vectors, and one loop whose indices are checked before it starts.

use std::arch::x86_64::{
    __m256d, __m512d, __m512i, _CMP_GT_OQ, _mm256_add_pd, _mm256_fmadd_pd, _mm256_loadu_pd,
    _mm256_set1_pd, _mm256_setzero_pd, _mm256_storeu_pd, _mm512_add_epi64, _mm512_add_pd,
    _mm512_and_si512, _mm512_castpd_si512, _mm512_castpd512_pd256, _mm512_castsi512_pd,
    _mm512_cmp_pd_mask, _mm512_cvtepi64_pd, _mm512_div_pd, _mm512_extractf64x4_pd, _mm512_fmadd_pd,
    _mm512_fmsub_pd, _mm512_loadu_pd, _mm512_mask_blend_pd, _mm512_max_pd, _mm512_mul_pd,
    _mm512_or_si512, _mm512_permutex2var_pd, _mm512_permutexvar_pd, _mm512_reduce_max_pd,
    _mm512_set1_epi64, _mm512_set1_pd, _mm512_setr_epi64, _mm512_setzero_pd, _mm512_shuffle_f64x2,
    _mm512_slli_epi64, _mm512_srli_epi64, _mm512_storeu_pd, _mm512_sub_epi64, _mm512_sub_pd,
};
use std::f64::consts::PI;

use crate::spectral::{HOP, MelBank, N_BINS, N_CHROMA, N_FFT, N_MELS};

/// Proof that this CPU runs AVX-512 F and DQ; only [`Avx512::detect`] makes one.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Avx512 {
    _private: (),
}

impl Avx512 {
    /// A token when the CPU has AVX-512 F and DQ.
    pub(crate) fn detect() -> Option<Self> {
        (is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("avx512dq"))
            .then_some(Self { _private: () })
    }
}

/// Complex values per vector.
const W: usize = 8;
/// Complex points of the transform: the even and odd samples of a frame.
const N: usize = N_FFT / 2;
/// Vectors per array.
const NV: usize = N / W;

/// One vector of `f64`, on its own cache line: a 64-byte load or store that straddles two lines
/// costs several times one that does not.
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(64))]
struct Lanes([f64; W]);

#[target_feature(enable = "avx512f")]
#[inline]
fn load(v: &Lanes) -> __m512d {
    load_slice(&v.0)
}

#[target_feature(enable = "avx512f")]
#[inline]
fn store(v: &mut Lanes, x: __m512d) {
    store_slice(&mut v.0, x);
}

#[target_feature(enable = "avx512f")]
#[inline]
fn load_slice(v: &[f64; W]) -> __m512d {
    // SAFETY: `v` is eight readable `f64`; `loadu` has no alignment requirement.
    unsafe { _mm512_loadu_pd(v.as_ptr()) }
}

#[target_feature(enable = "avx512f")]
#[inline]
fn store_slice(v: &mut [f64; W], x: __m512d) {
    // SAFETY: `v` is eight writable `f64`; `storeu` has no alignment requirement.
    unsafe { _mm512_storeu_pd(v.as_mut_ptr(), x) }
}

#[target_feature(enable = "avx512f")]
#[inline]
fn store4(v: &mut [f64; 4], x: __m256d) {
    // SAFETY: `v` is four writable `f64`; `storeu` has no alignment requirement.
    unsafe { _mm256_storeu_pd(v.as_mut_ptr(), x) }
}

/// Eight complex values, split.
#[derive(Clone, Copy)]
struct Cv {
    re: __m512d,
    im: __m512d,
}

#[target_feature(enable = "avx512f")]
#[inline]
fn cadd(a: Cv, b: Cv) -> Cv {
    Cv {
        re: _mm512_add_pd(a.re, b.re),
        im: _mm512_add_pd(a.im, b.im),
    }
}

#[target_feature(enable = "avx512f")]
#[inline]
fn csub(a: Cv, b: Cv) -> Cv {
    Cv {
        re: _mm512_sub_pd(a.re, b.re),
        im: _mm512_sub_pd(a.im, b.im),
    }
}

/// `a * w`, with fused multiply-adds.
#[target_feature(enable = "avx512f")]
#[inline]
fn cmul(a: Cv, w: Cv) -> Cv {
    Cv {
        re: _mm512_fmsub_pd(a.re, w.re, _mm512_mul_pd(a.im, w.im)),
        im: _mm512_fmadd_pd(a.re, w.im, _mm512_mul_pd(a.im, w.re)),
    }
}

/// The radix-4 butterfly of a forward Stockham DIF stage: from `a, b, c, d` (the inputs `n / 4`
/// apart) the four outputs, the last three times their twiddles.
#[target_feature(enable = "avx512f")]
#[inline]
fn butterfly4(a: Cv, b: Cv, c: Cv, d: Cv, w: &[Cv; 3]) -> [Cv; 4] {
    let apc = cadd(a, c);
    let amc = csub(a, c);
    let bpd = cadd(b, d);
    let bmd = csub(b, d);
    // amc -/+ i (b - d), without forming -i (b - d).
    let minus = Cv {
        re: _mm512_add_pd(amc.re, bmd.im),
        im: _mm512_sub_pd(amc.im, bmd.re),
    };
    let plus = Cv {
        re: _mm512_sub_pd(amc.re, bmd.im),
        im: _mm512_add_pd(amc.im, bmd.re),
    };
    [
        cadd(apc, bpd),
        cmul(minus, w[0]),
        cmul(csub(apc, bpd), w[1]),
        cmul(plus, w[2]),
    ]
}

/// [`butterfly4`] with unit twiddles.
#[target_feature(enable = "avx512f")]
#[inline]
fn butterfly4_untwiddled(a: Cv, b: Cv, c: Cv, d: Cv) -> [Cv; 4] {
    let apc = cadd(a, c);
    let amc = csub(a, c);
    let bpd = cadd(b, d);
    let bmd = csub(b, d);
    [
        cadd(apc, bpd),
        Cv {
            re: _mm512_add_pd(amc.re, bmd.im),
            im: _mm512_sub_pd(amc.im, bmd.re),
        },
        csub(apc, bpd),
        Cv {
            re: _mm512_sub_pd(amc.re, bmd.im),
            im: _mm512_add_pd(amc.im, bmd.re),
        },
    ]
}

/// `W_n^k = exp(-2 pi i k / n)`, with the angle reduced to one turn first.
fn twiddle(k: usize, n: usize) -> (f64, f64) {
    let a = -2.0 * PI * (k % n) as f64 / n as f64;
    (a.cos(), a.sin())
}

/// Eight complex values in memory, real parts then imaginary parts, on two cache lines.
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(64))]
struct CLanes {
    re: [f64; W],
    im: [f64; W],
}

/// A complex array of `NV` vectors, plus one spare for the mirror read of the real split.
fn split_array() -> Vec<CLanes> {
    vec![CLanes::default(); NV + 1]
}

#[target_feature(enable = "avx512f")]
#[inline]
fn get(v: &CLanes) -> Cv {
    Cv {
        re: load_slice(&v.re),
        im: load_slice(&v.im),
    }
}

#[target_feature(enable = "avx512f")]
#[inline]
fn put(v: &mut CLanes, x: Cv) {
    store_slice(&mut v.re, x.re);
    store_slice(&mut v.im, x.im);
}

/// Twiddles of one vector of lanes, split: `[re; 8], [im; 8]` for each of the three outputs.
type LaneTwiddles = [[Lanes; 2]; 3];

/// `x` into the first vectors of `dst`, the rest of its last vector zero.
fn copy_signal(dst: &mut [Lanes], x: &[f64]) {
    let (chunks, tail) = x.as_chunks::<W>();
    for (c, v) in chunks.iter().zip(dst.iter_mut()) {
        v.0 = *c;
    }
    if let Some(v) = dst.get_mut(chunks.len()) {
        v.0 = [0.0; W];
        v.0[..tail.len()].copy_from_slice(tail);
    }
}

/// The STFT of librosa's front end in AVX-512. Two real frames `a`, `b` make one complex input `z =
/// a + i b` of 2048 points; a radix-2 step splits its transform into the even bins (`U`, the
/// 1024-point transform of `z[p] + z[p + 1024]`) and the odd bins (`V`, of `(z[p] - z[p + 1024])
/// W_2048^p`), each a Stockham transform whose two 16 KB buffers stay in the L1 cache.
pub(crate) struct Avx512FrontEnd {
    token: Avx512,
    /// The periodic Hann window.
    window: Vec<Lanes>,
    /// The signal with librosa's centre padding: `N_FFT / 2` zeros before, zeros after.
    padded: Vec<Lanes>,
    /// `W_2048^p` for `p = 0..1032`: the radix-2 step's twiddles, and those of the real split of a
    /// lone frame.
    tw_half: Vec<CLanes>,
    /// First stage (`n = 1024`): per lane `p`, `W_1024^p`, `^2p`, `^3p`.
    tw1: Vec<LaneTwiddles>,
    /// Second stage (`n = 256`), two `p` per vector: lanes 0..4 for `p = 2j`, 4..8 for `p = 2j + 1`.
    tw2: Vec<LaneTwiddles>,
    /// Later stages (`n` = 64, 16, 4): `(cos, sin)` of `W_n^p`, `^2p`, `^3p`, one row per `p`.
    tw_late: [Vec<[(f64, f64); 3]>; 3],
    /// `U` (even bins) ends here, `V` (odd bins) in `odd`; `scratch` is the other buffer of both.
    even: Vec<CLanes>,
    odd: Vec<CLanes>,
    scratch: Vec<CLanes>,
    /// The power spectra of the last window, a pair of frames per block of [`PAIR_VECTORS`]:
    /// `[a(k) b(k) a(k + 1) b(k + 1) …]`, bins `0..1028`, the last three zero.
    spectrum: Vec<Lanes>,
    /// Frames of a window of the length this front end was made for.
    frames: usize,
    /// The mel bank in groups of eight neighbouring bands, run side by side.
    mel_groups: Vec<MelGroup>,
    /// Mel weights of four bins per vector, each twice (`[w0 w0 w1 w1 …]`) for the pair layout;
    /// per group, step `i` of its eight bands one after the other, zero past a band's end.
    mel_weights: Vec<Lanes>,
}

/// Eight neighbouring mel bands: band `b` reads spectrum vectors `starts[b] + i` for `i <
/// steps`, runs starting at a multiple of four bins so that every load is one cache line.
#[derive(Debug, Clone, Copy)]
struct MelGroup {
    starts: [usize; 8],
    steps: usize,
    first: usize,
}

/// Vectors of one block of [`Avx512FrontEnd::spectrum`]: 1028 bins of two frames.
const PAIR_VECTORS: usize = N_BINS.div_ceil(4);

impl std::fmt::Debug for Avx512FrontEnd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Avx512FrontEnd")
            .field("n_fft", &N_FFT)
            .finish_non_exhaustive()
    }
}

fn lane_twiddles(n: usize, p_of_lane: impl Fn(usize) -> usize) -> LaneTwiddles {
    let mut t = [[Lanes::default(); 2]; 3];
    for (m, row) in t.iter_mut().enumerate() {
        for l in 0..W {
            let (c, s) = twiddle((m + 1) * p_of_lane(l), n);
            row[0].0[l] = c;
            row[1].0[l] = s;
        }
    }
    t
}

/// The lane permutations the transform's passes share, as index vectors of
/// `_mm512_permutex2var_pd` (two sources) and `_mm512_permutexvar_pd` (one).
#[derive(Clone, Copy)]
struct Perms {
    /// Lane pairs of two vectors: `(0, 8, 1, 9, …)` and `(4, 12, 5, 13, …)`.
    lo2: __m512i,
    hi2: __m512i,
    /// Pairs of pairs, for the 4 x 8 interleave.
    lo4: __m512i,
    hi4: __m512i,
    /// Even and odd lanes of two vectors.
    even: __m512i,
    odd: __m512i,
    /// Element `8 - l` of two vectors for lane `l`: a mirror read `Z[N - k]` one past a vector.
    mirror: __m512i,
    /// One vector reversed.
    reverse: __m512i,
}

impl Perms {
    #[target_feature(enable = "avx512f")]
    fn new() -> Self {
        Self {
            lo2: _mm512_setr_epi64(0, 8, 1, 9, 2, 10, 3, 11),
            hi2: _mm512_setr_epi64(4, 12, 5, 13, 6, 14, 7, 15),
            lo4: _mm512_setr_epi64(0, 1, 8, 9, 2, 3, 10, 11),
            hi4: _mm512_setr_epi64(4, 5, 12, 13, 6, 7, 14, 15),
            even: _mm512_setr_epi64(0, 2, 4, 6, 8, 10, 12, 14),
            odd: _mm512_setr_epi64(1, 3, 5, 7, 9, 11, 13, 15),
            mirror: _mm512_setr_epi64(8, 7, 6, 5, 4, 3, 2, 1),
            reverse: _mm512_setr_epi64(7, 6, 5, 4, 3, 2, 1, 0),
        }
    }

    /// `[a0 b0 c0 d0 a1 b1 c1 d1], [a2 …], [a4 …], [a6 …]`.
    #[target_feature(enable = "avx512f")]
    fn interleave4(self, a: __m512d, b: __m512d, c: __m512d, d: __m512d) -> [__m512d; 4] {
        let ab_lo = _mm512_permutex2var_pd(a, self.lo2, b);
        let ab_hi = _mm512_permutex2var_pd(a, self.hi2, b);
        let cd_lo = _mm512_permutex2var_pd(c, self.lo2, d);
        let cd_hi = _mm512_permutex2var_pd(c, self.hi2, d);
        [
            _mm512_permutex2var_pd(ab_lo, self.lo4, cd_lo),
            _mm512_permutex2var_pd(ab_lo, self.hi4, cd_lo),
            _mm512_permutex2var_pd(ab_hi, self.lo4, cd_hi),
            _mm512_permutex2var_pd(ab_hi, self.hi4, cd_hi),
        ]
    }
}

/// The first Stockham stage (`n = 1024, s = 1`) from its four inputs, out as `y[4p + k]`.
#[target_feature(enable = "avx512f")]
#[inline]
fn first_stage_vector(x: [Cv; 4], tw: &LaneTwiddles, perms: Perms, out: &mut [CLanes]) {
    let w = tw.map(|[re, im]| Cv {
        re: load(&re),
        im: load(&im),
    });
    let y = butterfly4(x[0], x[1], x[2], x[3], &w);
    let re = perms.interleave4(y[0].re, y[1].re, y[2].re, y[3].re);
    let im = perms.interleave4(y[0].im, y[1].im, y[2].im, y[3].im);
    for (j, o) in out.iter_mut().enumerate() {
        put(
            o,
            Cv {
                re: re[j],
                im: im[j],
            },
        );
    }
}

/// The stages after the first of one 1024-point half: the second, then the three later ones,
/// between `half` and `scratch`, ending in `half`.
#[target_feature(enable = "avx512f")]
fn later_stages(
    tw2: &[LaneTwiddles],
    tw_late: &[Vec<[(f64, f64); 3]>; 3],
    half: &mut [CLanes],
    scratch: &mut [CLanes],
) {
    second_stage(tw2, half, scratch);
    late_stage(&tw_late[0], scratch, half);
    late_stage(&tw_late[1], half, scratch);
    late_stage(&tw_late[2], scratch, half);
}

/// `n = 256, s = 4`: a vector holds `q = 0..4` of two consecutive `p`; each output vector takes
/// the halves of two butterfly outputs.
#[target_feature(enable = "avx512f")]
fn second_stage(tw2: &[LaneTwiddles], src: &[CLanes], dst: &mut [CLanes]) {
    const Q: usize = NV / 4;
    let (b0, rest) = src[..NV].split_at(Q);
    let (b1, rest) = rest.split_at(Q);
    let (b2, b3) = rest.split_at(Q);
    let low = |a: Cv, b: Cv| Cv {
        re: _mm512_shuffle_f64x2::<0x44>(a.re, b.re),
        im: _mm512_shuffle_f64x2::<0x44>(a.im, b.im),
    };
    let high = |a: Cv, b: Cv| Cv {
        re: _mm512_shuffle_f64x2::<0xEE>(a.re, b.re),
        im: _mm512_shuffle_f64x2::<0xEE>(a.im, b.im),
    };
    let rows = dst[..NV].chunks_exact_mut(4);
    for (j, (tw, out)) in tw2[..Q].iter().zip(rows).enumerate() {
        let w = tw.map(|[re, im]| Cv {
            re: load(&re),
            im: load(&im),
        });
        let y = butterfly4(get(&b0[j]), get(&b1[j]), get(&b2[j]), get(&b3[j]), &w);
        // Element q + 4 (4p + k): p = 2j in the low halves, p = 2j + 1 in the high halves.
        put(&mut out[0], low(y[0], y[1]));
        put(&mut out[1], low(y[2], y[3]));
        put(&mut out[2], high(y[0], y[1]));
        put(&mut out[3], high(y[2], y[3]));
    }
}

/// A radix-4 stage with `s >= 16` (`n` = 64, 16, 4), whole vectors of `q`: input `k` of butterfly
/// `(p, q)` is vector `q + sv (p + k n1)`, output `k` is `q + sv (4p + k)`.
#[target_feature(enable = "avx512f")]
fn late_stage(tw: &[[(f64, f64); 3]], src: &[CLanes], dst: &mut [CLanes]) {
    let n1 = tw.len();
    let sv = NV / (4 * n1);
    let len = n1 * sv;
    let (q0, rest) = src[..NV].split_at(len);
    let (q1, rest) = rest.split_at(len);
    let (q2, q3) = rest.split_at(len);
    let rows = dst[..NV].chunks_exact_mut(4 * sv);
    for (p, (tw, row)) in tw.iter().zip(rows).enumerate() {
        let w = tw.map(|(c, s)| Cv {
            re: _mm512_set1_pd(c),
            im: _mm512_set1_pd(s),
        });
        let at = p * sv;
        let ins = [
            &q0[at..at + sv],
            &q1[at..at + sv],
            &q2[at..at + sv],
            &q3[at..at + sv],
        ];
        let (o0, rest) = row.split_at_mut(sv);
        let (o1, rest) = rest.split_at_mut(sv);
        let (o2, o3) = rest.split_at_mut(sv);
        for qv in 0..sv {
            let x = [
                get(&ins[0][qv]),
                get(&ins[1][qv]),
                get(&ins[2][qv]),
                get(&ins[3][qv]),
            ];
            // Row p = 0 has unit twiddles: the whole last stage, a quarter of the one before.
            let y = if p == 0 {
                butterfly4_untwiddled(x[0], x[1], x[2], x[3])
            } else {
                butterfly4(x[0], x[1], x[2], x[3], &w)
            };
            put(&mut o0[qv], y[0]);
            put(&mut o1[qv], y[1]);
            put(&mut o2[qv], y[2]);
            put(&mut o3[qv], y[3]);
        }
    }
}

impl Avx512FrontEnd {
    /// Plans and buffers for windows of `len` samples.
    pub(crate) fn new(token: Avx512, window: &[f64], mel: &MelBank, len: usize) -> Self {
        // Each band's run from a multiple of four bins, as vectors of four duplicated weights.
        let bands: Vec<(usize, Vec<Lanes>)> = mel
            .rows()
            .map(|(start, w)| {
                let lead = start % 4;
                let padded: Vec<f64> = std::iter::repeat_n(0.0, lead)
                    .chain(w.iter().copied())
                    .collect();
                let vectors = padded
                    .chunks(4)
                    .map(|four| {
                        let mut v = Lanes::default();
                        for (i, w) in four.iter().enumerate() {
                            v.0[2 * i] = *w;
                            v.0[2 * i + 1] = *w;
                        }
                        v
                    })
                    .collect();
                (start / 4, vectors)
            })
            .collect();
        let mut mel_groups = Vec::new();
        let mut mel_weights = Vec::new();
        for group in bands.chunks_exact(8) {
            let steps = group.iter().map(|(_, v)| v.len()).max().unwrap_or(0);
            let first = mel_weights.len();
            for i in 0..steps {
                for (_, v) in group {
                    mel_weights.push(v.get(i).copied().unwrap_or_default());
                }
            }
            // A band shorter than the group reads past its end with zero weights. Every read stays
            // in the block (`mel_pair` checks it; the test of the two paths covers this bank).
            let starts = std::array::from_fn(|b| group[b].0);
            mel_groups.push(MelGroup {
                starts,
                steps,
                first,
            });
        }
        let mut window_lanes = vec![Lanes::default(); N_FFT / W];
        for (v, w) in window_lanes.iter_mut().zip(window.chunks(W)) {
            v.0[..w.len()].copy_from_slice(w);
        }
        let mut tw_half = split_array();
        for p in 0..(NV + 1) * W {
            let (c, s) = twiddle(p, N_FFT);
            tw_half[p / W].re[p % W] = c;
            tw_half[p / W].im[p % W] = s;
        }
        let frames = crate::spectral::stft_frames(len);
        // The last frame ends N_FFT / 2 past the signal's last sample at the latest.
        let padded_len = (frames - 1) * HOP + N_FFT;
        Self {
            token,
            window: window_lanes,
            padded: vec![Lanes::default(); padded_len.div_ceil(W)],
            tw_half,
            tw1: (0..N / 4 / W)
                .map(|v| lane_twiddles(N, |l| v * W + l))
                .collect(),
            tw2: (0..N / 16 / 2)
                .map(|j| lane_twiddles(N / 4, |l| 2 * j + l / 4))
                .collect(),
            tw_late: [N / 16, N / 64, N / 256].map(|n| {
                (0..n / 4)
                    .map(|p| [twiddle(p, n), twiddle(2 * p, n), twiddle(3 * p, n)])
                    .collect()
            }),
            even: split_array(),
            odd: split_array(),
            scratch: split_array(),
            spectrum: vec![Lanes::default(); frames.div_ceil(2) * PAIR_VECTORS],
            frames,
            mel_groups,
            mel_weights,
        }
    }

    /// The mel bands of every frame of the last [`Avx512FrontEnd::stft`], frame-major
    /// (`mel[t * 128 + m]`; `mel` holds exactly the frames).
    pub(crate) fn mel(&self, mel: &mut [f64]) {
        // SAFETY: `self` holds an `Avx512` token, made only where the CPU has these features.
        unsafe { self.mel_avx512(mel) }
    }

    #[target_feature(enable = "avx512f")]
    fn mel_avx512(&self, mel: &mut [f64]) {
        let mut spare = [0.0; N_MELS];
        for (block, two) in self
            .spectrum
            .chunks_exact(PAIR_VECTORS)
            .zip(mel.chunks_mut(2 * N_MELS))
        {
            let (a, b) = two.split_at_mut(N_MELS);
            // An odd last frame has no partner: its second lane goes to `spare`.
            let b = if b.is_empty() { &mut spare[..] } else { b };
            self.mel_pair(block, a, b);
        }
    }

    /// The mel bank over one block of two frames: `out_a[m] = sum_f W[m, f] a(f)`, `out_b[m]`
    /// likewise from `b(f)`.
    #[target_feature(enable = "avx512f")]
    fn mel_pair(&self, block: &[Lanes], out_a: &mut [f64], out_b: &mut [f64]) {
        // Each band is a short chain of dependent multiply-adds (four cycles each); eight bands at
        // a time keep eight chains in flight, enough for two multiply-adds a cycle.
        let (outs_a, _) = out_a.as_chunks_mut::<4>();
        let (outs_b, _) = out_b.as_chunks_mut::<4>();
        // Lane pairs [A B] of four sums to [A0 A1 A2 A3 B0 B1 B2 B3].
        let split = _mm512_setr_epi64(0, 2, 4, 6, 1, 3, 5, 7);
        let outs = outs_a.chunks_exact_mut(2).zip(outs_b.chunks_exact_mut(2));
        for (group, (oa, ob)) in self.mel_groups.iter().zip(outs) {
            let steps = group.steps;
            let weights = &self.mel_weights[group.first..group.first + 8 * steps];
            // Every band's run lies inside the block (`MelGroup`): checked once here, so that the
            // loop below, latency-bound on eight chains, carries no bounds checks.
            assert!(
                block.len() >= PAIR_VECTORS
                    && group.starts.iter().all(|s| s + steps <= PAIR_VECTORS)
            );
            let base = block.as_ptr();
            let mut acc = [_mm512_setzero_pd(); 8];
            for (i, w8) in weights.chunks_exact(8).enumerate() {
                for b in 0..8 {
                    // SAFETY: `starts[b] + i < starts[b] + steps <= PAIR_VECTORS <= block.len()`
                    // (asserted above), so the vector is inside `block`; `loadu` has no alignment
                    // requirement.
                    let v = unsafe { _mm512_loadu_pd(base.add(group.starts[b] + i).cast()) };
                    acc[b] = _mm512_fmadd_pd(load(&w8[b]), v, acc[b]);
                }
            }
            // Each accumulator is [a0 b0 a1 b1 a2 b2 a3 b3]: sum its four 128-bit lanes, four
            // accumulators at once.
            let fold = |x: __m512d, y: __m512d| {
                _mm512_add_pd(
                    _mm512_shuffle_f64x2::<0x44>(x, y),
                    _mm512_shuffle_f64x2::<0xEE>(x, y),
                )
            };
            for (h, (oa, ob)) in oa.iter_mut().zip(ob.iter_mut()).enumerate() {
                let acc = &acc[4 * h..4 * h + 4];
                let (t01, t23) = (fold(acc[0], acc[1]), fold(acc[2], acc[3]));
                let sums = _mm512_add_pd(
                    _mm512_shuffle_f64x2::<0x88>(t01, t23),
                    _mm512_shuffle_f64x2::<0xDD>(t01, t23),
                );
                let ab = _mm512_permutexvar_pd(split, sums);
                store4(oa, _mm512_castpd512_pd256(ab));
                store4(ob, _mm512_extractf64x4_pd::<1>(ab));
            }
        }
    }

    /// The token this front end was made with.
    pub(crate) fn token(&self) -> Avx512 {
        self.token
    }

    /// The power STFT of a window of the length this front end was made for (the extractor checks
    /// the length first), kept for [`Avx512FrontEnd::mel`] and [`Avx512FrontEnd::power`].
    pub(crate) fn stft(&mut self, x: &[f64]) {
        // SAFETY: `self` holds an `Avx512` token, made only where the CPU has these features.
        unsafe { self.stft_avx512(x) }
    }

    /// The power of every frame of the last [`Avx512FrontEnd::stft`], frame-major (`power[t *
    /// N_BINS + f]`; `power` holds exactly the frames).
    pub(crate) fn power(&self, power: &mut [f64]) {
        // SAFETY: `self` holds an `Avx512` token, made only where the CPU has these features.
        unsafe { self.power_avx512(power) }
    }

    #[target_feature(enable = "avx512f")]
    fn power_avx512(&self, power: &mut [f64]) {
        let perms = Perms::new();
        let mut spare = [0.0; N_BINS];
        for (block, two) in self
            .spectrum
            .chunks_exact(PAIR_VECTORS)
            .zip(power.chunks_mut(2 * N_BINS))
        {
            let (a, b) = two.split_at_mut(N_BINS);
            // An odd last frame has no partner: its lane goes to `spare`.
            let b = if b.is_empty() { &mut spare[..] } else { b };
            let (a8, a_tail) = a.as_chunks_mut::<W>();
            let (b8, b_tail) = b.as_chunks_mut::<W>();
            // Two vectors of [a b] pairs are eight bins of each frame.
            for ((v, a), b) in block.chunks_exact(2).zip(a8).zip(b8) {
                let (v0, v1) = (load(&v[0]), load(&v[1]));
                store_slice(a, _mm512_permutex2var_pd(v0, perms.even, v1));
                store_slice(b, _mm512_permutex2var_pd(v0, perms.odd, v1));
            }
            // Bin 1024, the first pair of the last vector.
            let last = &block[PAIR_VECTORS - 1].0;
            a_tail.copy_from_slice(&last[..1]);
            b_tail.copy_from_slice(&last[1..2]);
        }
    }

    #[target_feature(enable = "avx512f,avx512dq")]
    fn stft_avx512(&mut self, x: &[f64]) {
        let frames = self.frames;
        // The padding is zero from construction and never written: only the signal is copied.
        copy_signal(&mut self.padded[N_FFT / 2 / W..], x);
        let mut spectrum = std::mem::take(&mut self.spectrum);
        for (pair, out) in spectrum.chunks_exact_mut(PAIR_VECTORS).enumerate() {
            let t = 2 * pair;
            if t + 1 < frames {
                self.transform_pair(t);
                self.split_power(out);
            } else {
                // A lone last frame: half the work as one real transform.
                self.transform_single(t);
                self.single_power(out);
            }
        }
        self.spectrum = spectrum;
    }

    /// The transform of frames `t` (real part) and `t + 1` (imaginary part): even bins into
    /// `self.even`, odd bins into `self.odd`.
    #[target_feature(enable = "avx512f")]
    fn transform_pair(&mut self, t: usize) {
        self.first_stages(t);
        for half in [&mut self.even, &mut self.odd] {
            later_stages(&self.tw2, &self.tw_late, half, &mut self.scratch);
        }
    }

    /// The windowing, the packing of the two frames as `z = a + i b`, the radix-2 step and the first
    /// Stockham stage of both halves, in one pass.
    #[target_feature(enable = "avx512f")]
    fn first_stages(&mut self, t: usize) {
        const Q: usize = NV / 4;
        let hop = HOP / W;
        let fa = &self.padded[t * hop..][..N_FFT / W];
        let fb = &self.padded[(t + 1) * hop..][..N_FFT / W];
        let window = &self.window[..N_FFT / W];
        let tw_half = &self.tw_half[..NV];
        let perms = Perms::new();
        let rows = self.even[..NV]
            .chunks_exact_mut(4)
            .zip(self.odd[..NV].chunks_exact_mut(4));
        let zero = Cv {
            re: _mm512_setzero_pd(),
            im: _mm512_setzero_pd(),
        };
        for (v, (tw, (even, odd))) in self.tw1[..Q].iter().zip(rows).enumerate() {
            // Input k of lane p is element e = p + 256 k of the half-length sequences, p = 8v +
            // lane: z[e] + z[e + 1024] for U, (z[e] - z[e + 1024]) W_2048^e for V, with z = (a + i
            // b) w.
            let mut u = [zero; 4];
            let mut d = [zero; 4];
            for k in 0..4 {
                let (lo, hi) = (v + k * Q, v + k * Q + NV);
                let (wl, wh) = (load(&window[lo]), load(&window[hi]));
                let zl = Cv {
                    re: _mm512_mul_pd(load(&fa[lo]), wl),
                    im: _mm512_mul_pd(load(&fb[lo]), wl),
                };
                let zh = Cv {
                    re: _mm512_mul_pd(load(&fa[hi]), wh),
                    im: _mm512_mul_pd(load(&fb[hi]), wh),
                };
                u[k] = cadd(zl, zh);
                d[k] = cmul(csub(zl, zh), get(&tw_half[lo]));
            }
            first_stage_vector(u, tw, perms, even);
            first_stage_vector(d, tw, perms, odd);
        }
    }

    /// Powers of the two real frames into `out[k] = [|A[k]|^2, |B[k]|^2]`: with `Z` the transform of
    /// `a + i b` and `w = Z[2048 - k]`, `|A|^2 = ((zr + wr)^2 + (zi - wi)^2) / 4` and `|B|^2 = ((zr -
    /// wr)^2 + (zi + wi)^2) / 4`. Bin `2m` is `U[m]` with mirror `U[1024 - m]`, bin `2m + 1` is
    /// `V[m]` with mirror `V[1023 - m]`.
    #[target_feature(enable = "avx512f")]
    fn split_power(&mut self, out: &mut [Lanes]) {
        // U[1024] is U[0]: the spare vector holds it.
        self.even[NV] = self.even[0];
        let u = &self.even[..=NV];
        let v = &self.odd[..NV];
        // Lane l of U's mirror of vector j is element 1024 - 8j - l: lane 0 of vector NV - j, then
        // lanes 7..1 of vector NV - 1 - j. V's is element 1023 - 8j - l: vector NV - 1 - j reversed.
        let quarter = _mm512_set1_pd(0.25);
        let perms = Perms::new();
        let powers = |z: Cv, wr: __m512d, wi: __m512d| {
            let sq = |x: __m512d| _mm512_mul_pd(x, x);
            let a = _mm512_mul_pd(
                quarter,
                _mm512_add_pd(sq(_mm512_add_pd(z.re, wr)), sq(_mm512_sub_pd(z.im, wi))),
            );
            let b = _mm512_mul_pd(
                quarter,
                _mm512_add_pd(sq(_mm512_sub_pd(z.re, wr)), sq(_mm512_add_pd(z.im, wi))),
            );
            (a, b)
        };
        let (body, last) = out.split_at_mut(PAIR_VECTORS - 1);
        for (j, four) in body.chunks_exact_mut(4).enumerate() {
            let (lo, hi) = (get(&u[NV - 1 - j]), get(&u[NV - j]));
            let (ea, eb) = powers(
                get(&u[j]),
                _mm512_permutex2var_pd(lo.re, perms.mirror, hi.re),
                _mm512_permutex2var_pd(lo.im, perms.mirror, hi.im),
            );
            let m = get(&v[NV - 1 - j]);
            let (oa, ob) = powers(
                get(&v[j]),
                _mm512_permutexvar_pd(perms.reverse, m.re),
                _mm512_permutexvar_pd(perms.reverse, m.im),
            );
            for (o, x) in four.iter_mut().zip(perms.interleave4(ea, eb, oa, ob)) {
                store(o, x);
            }
        }
        // Bin 1024 = U[512], its own mirror: A = Re, B = Im.
        let z = u[NV / 2];
        let (re, im) = (z.re[0], z.im[0]);
        last[0] = Lanes([re * re, im * im, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    }

    /// Frame `t` alone: its even and odd samples, windowed, as one 1024-point complex transform into
    /// `self.even`.
    #[target_feature(enable = "avx512f")]
    fn transform_single(&mut self, t: usize) {
        const Q: usize = NV / 4;
        let frame = &self.padded[t * (HOP / W)..][..N_FFT / W];
        let window = &self.window[..N_FFT / W];
        let perms = Perms::new();
        // Complex element e is samples 2e (real) and 2e + 1 (imaginary): vector i from the real
        // vectors 2i and 2i + 1.
        let z = |i: usize| {
            let (x0, x1) = (load(&frame[2 * i]), load(&frame[2 * i + 1]));
            let (w0, w1) = (load(&window[2 * i]), load(&window[2 * i + 1]));
            let (x0, x1) = (_mm512_mul_pd(x0, w0), _mm512_mul_pd(x1, w1));
            Cv {
                re: _mm512_permutex2var_pd(x0, perms.even, x1),
                im: _mm512_permutex2var_pd(x0, perms.odd, x1),
            }
        };
        let rows = self.even[..NV].chunks_exact_mut(4);
        for (v, (tw, out)) in self.tw1[..Q].iter().zip(rows).enumerate() {
            let x = [z(v), z(v + Q), z(v + 2 * Q), z(v + 3 * Q)];
            first_stage_vector(x, tw, perms, out);
        }
        later_stages(&self.tw2, &self.tw_late, &mut self.even, &mut self.scratch);
    }

    /// Power of the lone frame from `Z = self.even`, the transform of its even and odd samples, into
    /// `out[k] = [|X[k]|^2, 0]`: with `m = Z[1024 - k]`, `E = (Z[k] + conj m) / 2`, `O = -i (Z[k] -
    /// conj m) / 2` and `X[k] = E + W_2048^k O`, for every `k = 0..=1024`.
    #[target_feature(enable = "avx512f")]
    fn single_power(&mut self, out: &mut [Lanes]) {
        // Z[1024] is Z[0]: the spare vector holds it.
        self.even[NV] = self.even[0];
        let z_all = &self.even[..=NV];
        // Lane l of the mirror of vector j is element 1024 - 8j - l: lane 0 of vector NV - j, then
        // lanes 7..1 of vector NV - 1 - j.
        let perms = Perms::new();
        let half = _mm512_set1_pd(0.5);
        let zero = _mm512_setzero_pd();
        let out = &mut out[..PAIR_VECTORS];
        let tw = &self.tw_half[..=NV];
        for j in 0..=NV {
            let z = get(&z_all[j % NV]);
            // For j = NV only lane 0 (k = 1024, mirror Z[0]) is used.
            let (lo, hi) = if j < NV {
                (get(&z_all[NV - 1 - j]), get(&z_all[NV - j]))
            } else {
                (z, z)
            };
            let mr = _mm512_permutex2var_pd(lo.re, perms.mirror, hi.re);
            let mi = _mm512_permutex2var_pd(lo.im, perms.mirror, hi.im);
            let e = Cv {
                re: _mm512_mul_pd(half, _mm512_add_pd(z.re, mr)),
                im: _mm512_mul_pd(half, _mm512_sub_pd(z.im, mi)),
            };
            let o = Cv {
                re: _mm512_mul_pd(half, _mm512_add_pd(z.im, mi)),
                im: _mm512_mul_pd(half, _mm512_sub_pd(mr, z.re)),
            };
            let x = cadd(e, cmul(o, get(&tw[j])));
            let p = _mm512_fmadd_pd(x.re, x.re, _mm512_mul_pd(x.im, x.im));
            let first = _mm512_permutex2var_pd(p, perms.lo2, zero);
            if j < NV {
                store(&mut out[2 * j], first);
                store(
                    &mut out[2 * j + 1],
                    _mm512_permutex2var_pd(p, perms.hi2, zero),
                );
            } else {
                // Bin 1024 alone; the three bins past it stay zero.
                let mut pair = Lanes::default();
                store(&mut pair, first);
                out[2 * j] = Lanes([pair.0[0], pair.0[1], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
            }
        }
    }
}

/// `chroma_stft`'s bank times one frame's power, as the portable `chroma_apply`: `bank` is
/// column-major (`[k * 12 + c]`), `out` the 12 classes.
pub(crate) fn chroma_apply(_token: Avx512, bank: &[f64], s: &[f64], out: &mut [f64]) {
    // SAFETY: the token proves the CPU has AVX-512 F (and so FMA).
    unsafe { chroma_apply_avx512(bank, s, out) }
}

#[target_feature(enable = "avx512f,fma")]
fn chroma_apply_avx512(bank: &[f64], s: &[f64], out: &mut [f64]) {
    let (cols, _) = bank.as_chunks::<N_CHROMA>();
    let n = cols.len().min(s.len());
    // Classes 0..8 in a 512-bit vector, 8..12 in a 256-bit one; four sets of sums (bin k mod 4)
    // keep eight chains of multiply-adds in flight.
    let mut lo = [_mm512_setzero_pd(); 4];
    let mut hi = [_mm256_setzero_pd(); 4];
    for (four_cols, four_s) in cols[..n].chunks_exact(4).zip(s[..n].chunks_exact(4)) {
        for j in 0..4 {
            let (c, sk) = (&four_cols[j], four_s[j]);
            // SAFETY: `c` is twelve readable `f64`: eight from 0 and four from 8; `loadu` has no
            // alignment requirement.
            let (c_lo, c_hi) = unsafe {
                (
                    _mm512_loadu_pd(c.as_ptr()),
                    _mm256_loadu_pd(c.as_ptr().add(8)),
                )
            };
            lo[j] = _mm512_fmadd_pd(c_lo, _mm512_set1_pd(sk), lo[j]);
            hi[j] = _mm256_fmadd_pd(c_hi, _mm256_set1_pd(sk), hi[j]);
        }
    }
    let mut lo_sum = _mm512_add_pd(_mm512_add_pd(lo[0], lo[1]), _mm512_add_pd(lo[2], lo[3]));
    let mut hi_sum = _mm256_add_pd(_mm256_add_pd(hi[0], hi[1]), _mm256_add_pd(hi[2], hi[3]));
    for k in n / 4 * 4..n {
        // SAFETY: as above.
        let (c_lo, c_hi) = unsafe {
            (
                _mm512_loadu_pd(cols[k].as_ptr()),
                _mm256_loadu_pd(cols[k].as_ptr().add(8)),
            )
        };
        lo_sum = _mm512_fmadd_pd(c_lo, _mm512_set1_pd(s[k]), lo_sum);
        hi_sum = _mm256_fmadd_pd(c_hi, _mm256_set1_pd(s[k]), hi_sum);
    }
    let mut all = [0.0; N_CHROMA];
    let (first, rest) = all.split_at_mut(W);
    if let (Ok(first), Ok(rest)) = (
        <&mut [f64; W]>::try_from(first),
        <&mut [f64; 4]>::try_from(rest),
    ) {
        store_slice(first, lo_sum);
        store4(rest, hi_sum);
    }
    for (o, v) in out.iter_mut().zip(all) {
        *o = v;
    }
}

/// Whether every sample is finite: the portable test, compiled for eight lanes.
pub(crate) fn all_finite(_token: Avx512, x: &[f64]) -> bool {
    // SAFETY: the token proves the CPU has AVX-512 F.
    unsafe { all_finite_avx512(x) }
}

#[target_feature(enable = "avx512f")]
fn all_finite_avx512(x: &[f64]) -> bool {
    x.iter().fold(true, |ok, v| ok & v.is_finite())
}

/// `power_to_db(s, ref=1, amin=1e-10, top_db=80)` in place, as the portable `power_to_db`, eight
/// values at a time (`ln_normal` lane by lane, the same operations).
pub(crate) fn power_to_db(_token: Avx512, s: &mut [f64]) {
    // SAFETY: the token proves the CPU has AVX-512 F and DQ.
    unsafe { power_to_db_avx512(s) }
}

#[target_feature(enable = "avx512f,avx512dq")]
fn power_to_db_avx512(s: &mut [f64]) {
    const DB_PER_NEPER: f64 = 10.0 / std::f64::consts::LN_10;
    // A fold, not `all`: it vectorizes.
    if !s.iter().fold(true, |ok, v| ok & (*v < f64::INFINITY)) {
        crate::spectral::power_to_db(s);
        return;
    }
    let amin = _mm512_set1_pd(1e-10);
    let scale = _mm512_set1_pd(DB_PER_NEPER);
    let (chunks, tail) = s.as_chunks_mut::<W>();
    let mut top_lanes = _mm512_set1_pd(f64::NEG_INFINITY);
    for c in chunks.iter_mut() {
        let v = load_slice(c);
        // max(amin, v), numpy's result for v < amin (no NaN reaches here).
        let v = _mm512_mask_blend_pd(_mm512_cmp_pd_mask::<_CMP_GT_OQ>(v, amin), amin, v);
        let db = _mm512_mul_pd(scale, ln_normal(v));
        top_lanes = _mm512_max_pd(top_lanes, db);
        store_slice(c, db);
    }
    let mut top = _mm512_reduce_max_pd(top_lanes);
    for v in tail.iter_mut() {
        *v = DB_PER_NEPER * crate::spectral::ln_normal(if *v > 1e-10 { *v } else { 1e-10 });
        top = top.max(*v);
    }
    let floor = top - 80.0;
    let f = _mm512_set1_pd(floor);
    for c in chunks.iter_mut() {
        let v = load_slice(c);
        // `v > floor ? v : floor`, as the portable loop.
        store_slice(
            c,
            _mm512_mask_blend_pd(_mm512_cmp_pd_mask::<_CMP_GT_OQ>(v, f), f, v),
        );
    }
    for v in tail.iter_mut() {
        *v = if *v > floor { *v } else { floor };
    }
}

/// [`crate::spectral::ln_normal`] in eight lanes: fdlibm's `e_log.c` for positive, normal, finite
/// input, operation for operation.
#[target_feature(enable = "avx512f,avx512dq")]
#[allow(
    clippy::excessive_precision,
    reason = "fdlibm's constants as it publishes them; they round to the intended doubles"
)]
#[inline]
fn ln_normal(x: __m512d) -> __m512d {
    const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-01;
    const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
    const LG: [f64; 7] = [
        6.666_666_666_666_735_130e-01,
        3.999_999_999_940_941_908e-01,
        2.857_142_874_366_239_149e-01,
        2.222_219_843_214_978_396e-01,
        1.818_357_216_161_805_012e-01,
        1.531_383_769_920_937_332e-01,
        1.479_819_860_511_658_591e-01,
    ];
    let c = _mm512_set1_pd;
    let bits: __m512i = _mm512_castpd_si512(x);
    // The high word as in the scalar code: hx = (bits >> 32) + (0x3ff00000 - 0x3fe6a09e), kept to
    // 32 bits.
    let mask32 = _mm512_set1_epi64(0xffff_ffff);
    let hx = _mm512_and_si512(
        _mm512_add_epi64(
            _mm512_srli_epi64::<32>(bits),
            _mm512_set1_epi64(0x3ff0_0000 - 0x3fe6_a09e),
        ),
        mask32,
    );
    let k = _mm512_sub_epi64(_mm512_srli_epi64::<20>(hx), _mm512_set1_epi64(0x3ff));
    let hx = _mm512_add_epi64(
        _mm512_and_si512(hx, _mm512_set1_epi64(0x000f_ffff)),
        _mm512_set1_epi64(0x3fe6_a09e),
    );
    let m = _mm512_castsi512_pd(_mm512_or_si512(
        _mm512_slli_epi64::<32>(hx),
        _mm512_and_si512(bits, mask32),
    ));
    let f = _mm512_sub_pd(m, c(1.0));
    let hfsq = _mm512_mul_pd(_mm512_mul_pd(c(0.5), f), f);
    let s = _mm512_div_pd(f, _mm512_add_pd(c(2.0), f));
    let z = _mm512_mul_pd(s, s);
    let w = _mm512_mul_pd(z, z);
    let mul = _mm512_mul_pd;
    let add = _mm512_add_pd;
    let t1 = mul(w, add(c(LG[1]), mul(w, add(c(LG[3]), mul(w, c(LG[5]))))));
    let t2 = mul(
        z,
        add(
            c(LG[0]),
            mul(w, add(c(LG[2]), mul(w, add(c(LG[4]), mul(w, c(LG[6])))))),
        ),
    );
    let r = add(t2, t1);
    let dk = _mm512_cvtepi64_pd(k);
    // s * (hfsq + r) + dk * LN2_LO - hfsq + f + dk * LN2_HI, left to right as in the scalar code.
    let v = add(mul(s, add(hfsq, r)), mul(dk, c(LN2_LO)));
    let v = _mm512_sub_pd(v, hfsq);
    let v = add(v, f);
    add(v, mul(dk, c(LN2_HI)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectral::{Stft, hann_periodic, stft_frames};
    use realfft::RealFftPlanner;

    fn signal(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| {
                let t = i as f64 / 44100.0;
                0.3 * (2.0 * PI * 440.0 * t).sin() + 0.01 * ((i * 7919 % 1000) as f64 / 500.0 - 1.0)
            })
            .collect()
    }

    /// The AVX-512 STFT and mel bank give the portable ones' powers and bands, to the rounding of
    /// a different FFT, for window lengths with odd and even frame counts, shorter than a frame and
    /// not a multiple of 8.
    #[test]
    fn stft_and_mel_match_the_portable_path() {
        let Some(token) = Avx512::detect() else {
            eprintln!("no AVX-512 on this CPU: nothing to compare");
            return;
        };
        let bank = MelBank::new();
        for len in [4410, 4096, 1000, 9, 2 * 44100 / 10 + 3] {
            let x = signal(len);
            let frames = stft_frames(len);
            let mut pairs = vec![[0.0; 2]; frames.div_ceil(2) * N_BINS];
            let mut want = vec![0.0; frames * N_BINS];
            Stft::new(&mut RealFftPlanner::new()).run(&x, &mut pairs, &mut want);
            let mut want_mel = vec![0.0; frames * N_MELS];
            let mut spare = [0.0; N_MELS];
            for (pair, mel) in pairs
                .chunks_exact(N_BINS)
                .zip(want_mel.chunks_mut(2 * N_MELS))
            {
                let (a, b) = mel.split_at_mut(N_MELS);
                let b = if b.is_empty() { &mut spare[..] } else { b };
                bank.apply_pair(pair, a, b);
            }

            let mut front = Avx512FrontEnd::new(token, &hann_periodic(N_FFT), &bank, len);
            front.stft(&x);
            let mut got = vec![1.0; frames * N_BINS];
            front.power(&mut got);
            let mut got_mel = vec![1.0; frames * N_MELS];
            front.mel(&mut got_mel);

            let peak = want.iter().fold(0.0f64, |m, v| m.max(*v));
            for (i, (w, g)) in want.iter().zip(&got).enumerate() {
                assert!(
                    (w - g).abs() <= 1e-12 * peak + 1e-9 * w.abs(),
                    "len {len}, power {i}: {g} instead of {w}"
                );
            }
            let peak = want_mel.iter().fold(0.0f64, |m, v| m.max(*v));
            for (i, (w, g)) in want_mel.iter().zip(&got_mel).enumerate() {
                assert!(
                    (w - g).abs() <= 1e-12 * peak + 1e-9 * w.abs(),
                    "len {len}, mel {i}: {g} instead of {w}"
                );
            }
        }
    }

    /// The AVX-512 chroma bank product is the portable one, to rounding.
    #[test]
    fn chroma_matches_the_portable_product() {
        let Some(token) = Avx512::detect() else {
            return;
        };
        let bank = crate::spectral::chroma_bank(0.03);
        let s: Vec<f64> = (0..N_BINS)
            .map(|k| 1e-3 * ((k * 7919) % 997) as f64)
            .collect();
        let (mut want, mut got) = ([0.0; N_CHROMA], [0.0; N_CHROMA]);
        crate::spectral::chroma_apply(&bank, &s, &mut want);
        chroma_apply(token, &bank, &s, &mut got);
        for (w, g) in want.iter().zip(&got) {
            assert!((w - g).abs() <= 1e-13 * w.abs(), "{g} instead of {w}");
        }
    }

    /// The eight-lane `power_to_db` is the scalar one, bit for bit.
    #[test]
    fn power_to_db_is_the_scalar_one() {
        let Some(token) = Avx512::detect() else {
            return;
        };
        let mut v: Vec<f64> = (0..1155)
            .map(|i| 10f64.powf((i % 300) as f64 / 10.0 - 20.0) * (1.0 + i as f64 * 1e-3))
            .collect();
        v[3] = 0.0;
        v[7] = 1e-300;
        let mut want = v.clone();
        crate::spectral::power_to_db(&mut want);
        power_to_db(token, &mut v);
        assert_eq!(v, want);
    }
}
