//! Per-channel features of one window: the five librosa families per frame and their means.

use realfft::RealFftPlanner;

use crate::FeatureError;
use crate::cqt::{self, CqtBasis, CqtResampler, CqtScratch};
use crate::spectral::{
    self, ContrastBand, MelBank, N_BINS, N_CHROMA, N_CONTRAST, N_MELS, N_MFCC, N_TONNETZ, Stft,
    TUNING_BINS, TuningScratch,
};

/// The five librosa feature families of the paper, in the order of the 193-value channel block.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Family {
    /// 40 MFCC (`librosa.feature.mfcc(n_mfcc=40)`).
    Mfcc,
    /// 12 chroma classes from the power STFT (`chroma_stft`).
    Chroma,
    /// 128 mel bands of the power spectrum (`melspectrogram`).
    Mel,
    /// 7 spectral contrast values (`spectral_contrast`).
    Contrast,
    /// 6 tonnetz dimensions (`tonnetz`, from a constant-Q chroma).
    Tonnetz,
}

impl Family {
    /// All families in block order.
    pub const ALL: [Family; 5] = [
        Family::Mfcc,
        Family::Chroma,
        Family::Mel,
        Family::Contrast,
        Family::Tonnetz,
    ];

    /// Values per frame (and in the window mean).
    pub const fn width(self) -> usize {
        match self {
            Family::Mfcc => N_MFCC,
            Family::Chroma => N_CHROMA,
            Family::Mel => N_MELS,
            Family::Contrast => N_CONTRAST,
            Family::Tonnetz => N_TONNETZ,
        }
    }

    /// Offset of the family in the 193-value channel block.
    pub const fn offset(self) -> usize {
        match self {
            Family::Mfcc => 0,
            Family::Chroma => N_MFCC,
            Family::Mel => N_MFCC + N_CHROMA,
            Family::Contrast => N_MFCC + N_CHROMA + N_MELS,
            Family::Tonnetz => N_MFCC + N_CHROMA + N_MELS + N_CONTRAST,
        }
    }

    /// Lower-case name, as in the JSON output.
    pub const fn name(self) -> &'static str {
        match self {
            Family::Mfcc => "mfcc",
            Family::Chroma => "chroma",
            Family::Mel => "mel",
            Family::Contrast => "contrast",
            Family::Tonnetz => "tonnetz",
        }
    }
}

/// Which families to compute. Leaving some out skips their work (MFCC alone needs only the STFT, the
/// mel bank and the DCT).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Families {
    /// Compute the MFCC.
    pub mfcc: bool,
    /// Compute the STFT chroma.
    pub chroma: bool,
    /// Keep the mel bands.
    pub mel: bool,
    /// Compute spectral contrast.
    pub contrast: bool,
    /// Compute tonnetz (the constant-Q transform, most of the cost).
    pub tonnetz: bool,
}

impl Families {
    /// All five families.
    pub const ALL: Families = Families {
        mfcc: true,
        chroma: true,
        mel: true,
        contrast: true,
        tonnetz: true,
    };
    /// MFCC only, what the paper's best monitors use.
    pub const MFCC: Families = Families {
        mfcc: true,
        chroma: false,
        mel: false,
        contrast: false,
        tonnetz: false,
    };

    /// Whether `f` is selected.
    pub const fn contains(self, f: Family) -> bool {
        match f {
            Family::Mfcc => self.mfcc,
            Family::Chroma => self.chroma,
            Family::Mel => self.mel,
            Family::Contrast => self.contrast,
            Family::Tonnetz => self.tonnetz,
        }
    }

    /// Only `f`.
    pub const fn only(f: Family) -> Families {
        Families {
            mfcc: matches!(f, Family::Mfcc),
            chroma: matches!(f, Family::Chroma),
            mel: matches!(f, Family::Mel),
            contrast: matches!(f, Family::Contrast),
            tonnetz: matches!(f, Family::Tonnetz),
        }
    }
}

/// The features of one channel over one window: every frame, and the mean over the frames.
///
/// Frame matrices are frame-major: `mfcc()[t * 40 + k]` is coefficient `k` of frame `t`, as the
/// transpose of librosa's `(n_features, n_frames)` arrays. Families that were not computed keep their
/// previous contents.
#[derive(Debug, Clone)]
pub struct ChannelFeatures {
    n_frames: usize,
    n_cqt_frames: usize,
    mfcc: Vec<f64>,
    chroma: Vec<f64>,
    mel: Vec<f64>,
    contrast: Vec<f64>,
    tonnetz: Vec<f64>,
    means: [f64; crate::CHANNEL_LEN],
    /// Histogram bin of the chroma_stft tuning estimate (None: no pitch, tuning 0).
    tuning_chroma: Option<usize>,
    /// Histogram bin of the CQT tuning estimate.
    tuning_cqt: Option<usize>,
}

impl ChannelFeatures {
    fn new(n_frames: usize, n_cqt_frames: usize) -> Self {
        Self {
            n_frames,
            n_cqt_frames,
            mfcc: vec![0.0; n_frames * N_MFCC],
            chroma: vec![0.0; n_frames * N_CHROMA],
            mel: vec![0.0; n_frames * N_MELS],
            contrast: vec![0.0; n_frames * N_CONTRAST],
            tonnetz: vec![0.0; n_cqt_frames * N_TONNETZ],
            means: [0.0; crate::CHANNEL_LEN],
            tuning_chroma: None,
            tuning_cqt: None,
        }
    }

    /// STFT frames of the window (`1 + len / 512`).
    pub fn n_frames(&self) -> usize {
        self.n_frames
    }

    /// Frames of `family`. Tonnetz frames come from the constant-Q transform, trimmed as librosa trims
    /// them to the shortest octave; for a 0.1 s window both counts are 9.
    pub fn frames_of(&self, family: Family) -> usize {
        match family {
            Family::Tonnetz => self.n_cqt_frames,
            _ => self.n_frames,
        }
    }

    /// Frame-major matrix of `family`.
    pub fn frames(&self, family: Family) -> &[f64] {
        match family {
            Family::Mfcc => &self.mfcc,
            Family::Chroma => &self.chroma,
            Family::Mel => &self.mel,
            Family::Contrast => &self.contrast,
            Family::Tonnetz => &self.tonnetz,
        }
    }

    /// Frame `t` of `family`.
    pub fn frame(&self, family: Family, t: usize) -> &[f64] {
        let n = family.width();
        &self.frames(family)[t * n..(t + 1) * n]
    }

    /// Mean over the frames of `family`.
    pub fn mean(&self, family: Family) -> &[f64] {
        &self.means[family.offset()..family.offset() + family.width()]
    }

    /// The 193 means in block order `mfcc | chroma | mel | contrast | tonnetz` (librosa's
    /// `mean_concat_193`).
    pub fn means(&self) -> &[f64; crate::CHANNEL_LEN] {
        &self.means
    }

    /// Tuning of `chroma_stft` (fractions of a semitone), as `estimate_tuning` returns it.
    pub fn tuning_chroma(&self) -> f64 {
        self.tuning_chroma.map_or(0.0, spectral::tuning_of_bin)
    }

    /// Tuning of the constant-Q transform (fractions of a 36-per-octave bin).
    pub fn tuning_cqt(&self) -> f64 {
        self.tuning_cqt.map_or(0.0, spectral::tuning_of_bin)
    }
}

/// Index of a tuning estimate in the filter-bank caches: the histogram bin, or one past the last for
/// "no pitch found" (librosa's 0.0).
fn cache_slot(bin: Option<usize>) -> usize {
    bin.unwrap_or(TUNING_BINS)
}

fn slot_tuning(slot: usize) -> f64 {
    if slot == TUNING_BINS {
        0.0
    } else {
        spectral::tuning_of_bin(slot)
    }
}

/// Computes the features of one channel of one window, the way one librosa call per feature does.
///
/// Built once for a window length: the FFT plans, filter banks and every buffer are made here, so
/// [`Extractor::compute`] does not allocate, except the first time a window has a tuning estimate not
/// seen before, when the chroma bank and constant-Q basis of that tuning are built and kept (100
/// possible values each; [`Extractor::prepare_all_tunings`] builds them all in advance).
pub struct Extractor {
    window: usize,
    planner: RealFftPlanner<f64>,
    stft: Stft,
    /// The AVX-512 front end, where the CPU has it.
    #[cfg(target_arch = "x86_64")]
    fast: Option<crate::avx512::Avx512FrontEnd>,
    mel_bank: MelBank,
    dct: spectral::Dct,
    contrast_bands: [ContrastBand; N_CONTRAST],
    chroma_banks: Vec<Option<Box<[f64]>>>,
    cqt_bases: Vec<Option<Box<CqtBasis>>>,
    phi: [[f64; N_CHROMA]; N_TONNETZ],
    power: Vec<f64>,
    pairs: Vec<[f64; 2]>,
    band: Vec<f64>,
    db: Vec<f64>,
    peak: Vec<f64>,
    valley: Vec<f64>,
    tuning: TuningScratch,
    cqt: CqtScratch,
    out: ChannelFeatures,
}

impl std::fmt::Debug for Extractor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Extractor")
            .field("window", &self.window)
            .field(
                "chroma_banks",
                &self.chroma_banks.iter().filter(|b| b.is_some()).count(),
            )
            .field(
                "cqt_bases",
                &self.cqt_bases.iter().filter(|b| b.is_some()).count(),
            )
            .finish_non_exhaustive()
    }
}

/// The shortest window [`Extractor`] accepts (the constant-Q transform halves it first).
pub const MIN_WINDOW: usize = 2;

impl Extractor {
    /// An extractor for windows of `window` samples at 44.1 kHz, with the default constant-Q
    /// resampler ([`CqtResampler::Sinc`]).
    pub fn new(window: usize) -> Result<Self, FeatureError> {
        Self::with_resampler(window, CqtResampler::default())
    }

    /// An extractor whose tonnetz uses `resampler` in its constant-Q transform.
    pub fn with_resampler(window: usize, resampler: CqtResampler) -> Result<Self, FeatureError> {
        if window < MIN_WINDOW {
            return Err(FeatureError::WindowTooShort {
                min: MIN_WINDOW,
                got: window,
            });
        }
        let mut planner = RealFftPlanner::new();
        let stft = Stft::new(&mut planner);
        let mel_bank = MelBank::new();
        let frames = spectral::stft_frames(window);
        let cqt_frames = cqt::cqt_frames(window);
        #[cfg(target_arch = "x86_64")]
        let fast = crate::avx512::Avx512::detect().map(|token| {
            crate::avx512::Avx512FrontEnd::new(
                token,
                &spectral::hann_periodic(spectral::N_FFT),
                &mel_bank,
                window,
            )
        });
        // The portable STFT's buffer, only where that STFT runs.
        #[cfg(target_arch = "x86_64")]
        let pairs_len = if fast.is_some() {
            0
        } else {
            frames.div_ceil(2) * N_BINS
        };
        #[cfg(not(target_arch = "x86_64"))]
        let pairs_len = frames.div_ceil(2) * N_BINS;
        Ok(Self {
            window,
            #[cfg(target_arch = "x86_64")]
            fast,
            stft,
            mel_bank,
            dct: spectral::Dct::new(frames),
            contrast_bands: spectral::contrast_bands(),
            chroma_banks: (0..=TUNING_BINS).map(|_| None).collect(),
            cqt_bases: (0..=TUNING_BINS).map(|_| None).collect(),
            phi: cqt::tonnetz_matrix(),
            power: vec![0.0; frames * N_BINS],
            pairs: vec![[0.0; 2]; pairs_len],
            band: Vec::with_capacity(N_BINS),
            db: vec![0.0; frames * N_MELS],
            peak: vec![0.0; frames * N_CONTRAST],
            valley: vec![0.0; frames * N_CONTRAST],
            tuning: TuningScratch::with_capacity(frames * N_BINS / 2),
            cqt: CqtScratch::new(window, resampler, &mut planner),
            out: ChannelFeatures::new(frames, cqt_frames),
            planner,
        })
    }

    /// The same extractor on the portable code path, even where the CPU has AVX-512, to compare the
    /// two. The powers and mel bands agree to the rounding of a different FFT (1e-15 of the
    /// largest); chroma and tonnetz can differ by much more where that rounding tips the tuning
    /// estimate into another bin, which happens only for nearly flat spectra (an impulse), whose
    /// tuning is ill-defined.
    pub fn portable(self) -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            let mut ex = self;
            if ex.fast.take().is_some() {
                ex.pairs = vec![[0.0; 2]; spectral::stft_frames(ex.window).div_ceil(2) * N_BINS];
            }
            ex
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            self
        }
    }

    /// Whether this extractor runs the AVX-512 kernels (the STFT, the mel and chroma banks and
    /// `power_to_db`; the rest is the portable code on every CPU).
    pub fn uses_avx512(&self) -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            self.fast.is_some()
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    }

    /// Samples per window.
    pub fn window(&self) -> usize {
        self.window
    }

    /// Builds the chroma bank and constant-Q basis of every possible tuning estimate, so that no later
    /// window allocates (about 0.7 s of work on one core; the chroma banks alone take 10 MB).
    pub fn prepare_all_tunings(&mut self) {
        for slot in 0..=TUNING_BINS {
            self.chroma_bank(slot);
            self.cqt_basis(slot);
        }
    }

    fn chroma_bank(&mut self, slot: usize) -> &[f64] {
        self.chroma_banks[slot]
            .get_or_insert_with(|| spectral::chroma_bank(slot_tuning(slot)).into_boxed_slice())
    }

    fn cqt_basis(&mut self, slot: usize) {
        if self.cqt_bases[slot].is_none() {
            let b = CqtBasis::new(slot_tuning(slot), &mut self.planner);
            self.cqt_bases[slot] = Some(Box::new(b));
        }
    }

    /// Features of one channel of one window of `window` samples (float64, at 44.1 kHz).
    pub fn compute(
        &mut self,
        samples: &[f64],
        families: Families,
    ) -> Result<&ChannelFeatures, FeatureError> {
        if samples.len() != self.window {
            return Err(FeatureError::WindowLength {
                expected: self.window,
                got: samples.len(),
            });
        }
        // The whole-slice test vectorizes; the search for the culprit runs only when it fails.
        if !self.all_finite(samples)
            && let Some((index, &value)) = samples.iter().enumerate().find(|(_, v)| !v.is_finite())
        {
            return Err(FeatureError::NonFinite {
                channel: 0,
                index,
                value,
            });
        }
        let frames = self.out.n_frames;
        let need_power = families.chroma || families.contrast || families.tonnetz;
        let need_mel = families.mfcc || families.mel;
        self.power_and_mel(samples, need_power, need_mel);

        if need_mel {
            if families.mel {
                mean_into(
                    &self.out.mel,
                    N_MELS,
                    &mut self.out.means[Family::Mel.offset()..][..N_MELS],
                );
            }
            if families.mfcc {
                // power_to_db sees the whole (128 × frames) matrix of this channel: one floor for all.
                self.db.copy_from_slice(&self.out.mel);
                self.power_to_db_of_db();
                self.dct.apply(&self.db, &mut self.out.mfcc);
                mean_into(
                    &self.out.mfcc,
                    N_MFCC,
                    &mut self.out.means[Family::Mfcc.offset()..][..N_MFCC],
                );
            }
        }

        if families.chroma {
            let bin = spectral::estimate_tuning_bin(&self.power, false, 12.0, &mut self.tuning);
            self.out.tuning_chroma = bin;
            let slot = cache_slot(bin);
            self.chroma_bank(slot);
            let bank = self.chroma_banks[slot].as_deref().unwrap_or(&[]);
            for t in 0..frames {
                let s = &self.power[t * N_BINS..(t + 1) * N_BINS];
                let c = &mut self.out.chroma[t * N_CHROMA..(t + 1) * N_CHROMA];
                #[cfg(target_arch = "x86_64")]
                if let Some(fast) = &self.fast {
                    crate::avx512::chroma_apply(fast.token(), bank, s, c);
                } else {
                    spectral::chroma_apply(bank, s, c);
                }
                #[cfg(not(target_arch = "x86_64"))]
                spectral::chroma_apply(bank, s, c);
                cqt::normalize_max(c);
            }
            mean_into(
                &self.out.chroma,
                N_CHROMA,
                &mut self.out.means[Family::Chroma.offset()..][..N_CHROMA],
            );
        }

        if families.contrast {
            for t in 0..frames {
                let s = &self.power[t * N_BINS..(t + 1) * N_BINS];
                for (k, b) in self.contrast_bands.iter().enumerate() {
                    let (v, p) =
                        spectral::valley_peak_sqrt(&s[b.start..b.end], b.n, &mut self.band);
                    self.valley[t * N_CONTRAST + k] = v;
                    self.peak[t * N_CONTRAST + k] = p;
                }
            }
            spectral::power_to_db(&mut self.peak);
            spectral::power_to_db(&mut self.valley);
            for ((c, p), v) in self
                .out
                .contrast
                .iter_mut()
                .zip(&self.peak)
                .zip(&self.valley)
            {
                *c = p - v;
            }
            mean_into(
                &self.out.contrast,
                N_CONTRAST,
                &mut self.out.means[Family::Contrast.offset()..][..N_CONTRAST],
            );
        }

        if families.tonnetz {
            // estimate_tuning(y=...) inside cqt works on the magnitude STFT, 36 bins per octave.
            let bin = spectral::estimate_tuning_bin(&self.power, true, 36.0, &mut self.tuning);
            self.out.tuning_cqt = bin;
            let slot = cache_slot(bin);
            self.cqt_basis(slot);
            if let Some(basis) = self.cqt_bases[slot].as_deref() {
                let n = cqt::cqt_magnitude(samples, basis, &mut self.cqt);
                let mut chroma = [0.0; N_CHROMA];
                for t in 0..n.min(self.out.n_cqt_frames) {
                    let c = &self.cqt.cqt_frame(t);
                    cqt::chroma_from_cqt(c, &mut chroma);
                    cqt::tonnetz(
                        &self.phi,
                        &chroma,
                        &mut self.out.tonnetz[t * N_TONNETZ..(t + 1) * N_TONNETZ],
                    );
                }
            }
            mean_into(
                &self.out.tonnetz,
                N_TONNETZ,
                &mut self.out.means[Family::Tonnetz.offset()..][..N_TONNETZ],
            );
        }
        Ok(&self.out)
    }

    /// The power STFT of `samples`, into `self.power` (frame-major) if `power`, and its mel bands
    /// into `self.out.mel` if `mel`; on the AVX-512 path where there is one.
    fn power_and_mel(&mut self, samples: &[f64], power: bool, mel: bool) {
        #[cfg(target_arch = "x86_64")]
        if let Some(fast) = &mut self.fast {
            fast.stft(samples);
            if power {
                fast.power(&mut self.power);
            }
            if mel {
                fast.mel(&mut self.out.mel);
            }
            return;
        }
        self.stft.run_pairs(samples, &mut self.pairs);
        // The other families read the power frame by frame.
        if power {
            spectral::deinterleave_pairs(&self.pairs, &mut self.power);
        }
        if mel {
            let mut spare = [0.0; N_MELS];
            for (pair, mel) in self
                .pairs
                .chunks_exact(N_BINS)
                .zip(self.out.mel.chunks_mut(2 * N_MELS))
            {
                let (a, b) = mel.split_at_mut(N_MELS);
                // An odd last frame has no partner: its second lane goes to `spare`.
                let b = if b.is_empty() { &mut spare[..] } else { b };
                self.mel_bank.apply_pair(pair, a, b);
            }
        }
    }

    /// Whether every sample is finite.
    fn all_finite(&self, samples: &[f64]) -> bool {
        #[cfg(target_arch = "x86_64")]
        if let Some(fast) = &self.fast {
            return crate::avx512::all_finite(fast.token(), samples);
        }
        samples.iter().fold(true, |ok, v| ok & v.is_finite())
    }

    /// `power_to_db` of one channel's mel matrix in `self.db`, on the AVX-512 path where there is
    /// one.
    fn power_to_db_of_db(&mut self) {
        #[cfg(target_arch = "x86_64")]
        if let Some(fast) = &self.fast {
            crate::avx512::power_to_db(fast.token(), &mut self.db);
            return;
        }
        spectral::power_to_db(&mut self.db);
    }

    /// The features of the last [`Extractor::compute`].
    pub fn features(&self) -> &ChannelFeatures {
        &self.out
    }
}

/// Mean over frames of a frame-major matrix with `n` values per frame.
fn mean_into(m: &[f64], n: usize, out: &mut [f64]) {
    let frames = m.len() / n;
    out.iter_mut().for_each(|v| *v = 0.0);
    for f in m.chunks_exact(n) {
        for (o, v) in out.iter_mut().zip(f) {
            *o += v;
        }
    }
    out.iter_mut().for_each(|v| *v /= frames as f64);
}
