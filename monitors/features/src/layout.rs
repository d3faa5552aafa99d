//! The paper's 832-feature vector and its named subsets.
//!
//! Layout (stable; index = position in the vector):
//!
//! | range | content |
//! |---|---|
//! | `193·m + 0 .. 193·m + 40` | microphone `m` (0..4): 40 MFCC means |
//! | `193·m + 40 .. +52` | 12 chroma means (C, C#, …, B) |
//! | `193·m + 52 .. +180` | 128 mel band means (power, not dB) |
//! | `193·m + 180 .. +187` | 7 spectral contrast means |
//! | `193·m + 187 .. +193` | 6 tonnetz means |
//! | `772 + 6·s + a` | wrench sample `s` of the last 10 (0 = oldest, 9 = newest), axis `a` = fx, fy, fz, tx, ty, tz |
//!
//! Each microphone block is librosa's `mean_concat_193` of that channel.

use crate::extractor::Family;

/// Features per microphone channel: 40 + 12 + 128 + 7 + 6.
pub const CHANNEL_LEN: usize = 193;
/// Contact microphones of the paper's rig.
pub const N_MICS: usize = 4;
/// Audio features of the four microphones.
pub const AUDIO_LEN: usize = CHANNEL_LEN * N_MICS;
/// Wrench samples kept (the most recent ones, at the wrench rate).
pub const WRENCH_SAMPLES: usize = 10;
/// Wrench axes: force x, y, z, torque x, y, z.
pub const WRENCH_AXES: usize = 6;
/// Wrench features.
pub const WRENCH_LEN: usize = WRENCH_SAMPLES * WRENCH_AXES;
/// Length of the paper's feature vector: 772 audio + 60 wrench.
pub const PAPER_LEN: usize = AUDIO_LEN + WRENCH_LEN;
/// Names of the wrench axes, in layout order.
pub const WRENCH_AXIS_NAMES: [&str; WRENCH_AXES] = ["fx", "fy", "fz", "tx", "ty", "tz"];

/// A named part of the 832-feature vector, for ablations.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Subset {
    /// All 832 features.
    All,
    /// The 772 audio features.
    Audio,
    /// The 60 wrench features.
    Forces,
    /// 4 × 40 MFCC.
    Mfcc,
    /// 4 × 40 MFCC and the 60 wrench features (220), the paper's choice after its ablation.
    MfccAndForces,
    /// One family on all four microphones.
    Family(Family),
    /// The 193 features of one microphone (0..4).
    Microphone(usize),
}

impl Subset {
    /// Every subset with a name, for listing.
    pub fn all_named() -> Vec<Subset> {
        let mut v = vec![
            Subset::All,
            Subset::Audio,
            Subset::Forces,
            Subset::Mfcc,
            Subset::MfccAndForces,
        ];
        v.extend(Family::ALL.iter().map(|&f| Subset::Family(f)));
        v.extend((0..N_MICS).map(Subset::Microphone));
        v
    }

    /// Stable name: `all`, `audio`, `forces`, `mfcc`, `mfcc+forces`, `chroma`, `mel`, `contrast`,
    /// `tonnetz`, `mic0` … `mic3`.
    pub fn name(&self) -> String {
        match self {
            Subset::All => "all".into(),
            Subset::Audio => "audio".into(),
            Subset::Forces => "forces".into(),
            Subset::Mfcc | Subset::Family(Family::Mfcc) => "mfcc".into(),
            Subset::MfccAndForces => "mfcc+forces".into(),
            Subset::Family(f) => f.name().into(),
            Subset::Microphone(m) => format!("mic{m}"),
        }
    }

    /// The subset of a name given by [`Subset::name`].
    pub fn parse(name: &str) -> Option<Subset> {
        Some(match name {
            "all" => Subset::All,
            "audio" => Subset::Audio,
            "forces" => Subset::Forces,
            "mfcc" => Subset::Mfcc,
            "mfcc+forces" => Subset::MfccAndForces,
            "chroma" => Subset::Family(Family::Chroma),
            "mel" => Subset::Family(Family::Mel),
            "contrast" => Subset::Family(Family::Contrast),
            "tonnetz" => Subset::Family(Family::Tonnetz),
            _ => {
                let m: usize = name.strip_prefix("mic")?.parse().ok()?;
                if m >= N_MICS {
                    return None;
                }
                Subset::Microphone(m)
            }
        })
    }

    /// Positions of the subset in the 832-feature vector, ascending.
    pub fn indices(&self) -> Vec<usize> {
        let family = |f: Family| -> Vec<usize> {
            (0..N_MICS)
                .flat_map(|m| {
                    let s = m * CHANNEL_LEN + f.offset();
                    s..s + f.width()
                })
                .collect()
        };
        match *self {
            Subset::All => (0..PAPER_LEN).collect(),
            Subset::Audio => (0..AUDIO_LEN).collect(),
            Subset::Forces => (AUDIO_LEN..PAPER_LEN).collect(),
            Subset::Mfcc => family(Family::Mfcc),
            Subset::MfccAndForces => {
                let mut v = family(Family::Mfcc);
                v.extend(AUDIO_LEN..PAPER_LEN);
                v
            }
            Subset::Family(f) => family(f),
            Subset::Microphone(m) if m < N_MICS => {
                (m * CHANNEL_LEN..(m + 1) * CHANNEL_LEN).collect()
            }
            Subset::Microphone(_) => Vec::new(),
        }
    }

    /// Number of features in the subset.
    pub fn len(&self) -> usize {
        self.indices().len()
    }

    /// Whether the subset is empty (only an out-of-range microphone).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Copies the subset of a full 832-feature vector into `out` (cleared first).
    pub fn select(&self, full: &[f64; PAPER_LEN], out: &mut Vec<f64>) {
        out.clear();
        out.extend(self.indices().into_iter().map(|i| full[i]));
    }
}

/// Name of position `index` of the 832-feature vector: `mic2.mfcc.0`, `mic0.mel.127`,
/// `wrench.t-9.fx` (t-9 the oldest of the ten samples, t-0 the newest). `None` past the end.
pub fn feature_name(index: usize) -> Option<String> {
    if index < AUDIO_LEN {
        let m = index / CHANNEL_LEN;
        let r = index % CHANNEL_LEN;
        let f = Family::ALL
            .iter()
            .copied()
            .find(|f| r >= f.offset() && r < f.offset() + f.width())?;
        Some(format!("mic{m}.{}.{}", f.name(), r - f.offset()))
    } else if index < PAPER_LEN {
        let r = index - AUDIO_LEN;
        let s = r / WRENCH_AXES;
        Some(format!(
            "wrench.t-{}.{}",
            WRENCH_SAMPLES - 1 - s,
            WRENCH_AXIS_NAMES[r % WRENCH_AXES]
        ))
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_of_the_paper() {
        assert_eq!(PAPER_LEN, 832);
        assert_eq!(Subset::Mfcc.len(), 160);
        assert_eq!(Subset::MfccAndForces.len(), 220);
        assert_eq!(Subset::Forces.len(), 60);
        assert_eq!(Subset::Microphone(3).indices()[0], 579);
        assert_eq!(Subset::Family(Family::Tonnetz).len(), 24);
        assert_eq!(feature_name(0).as_deref(), Some("mic0.mfcc.0"));
        assert_eq!(feature_name(193 + 52).as_deref(), Some("mic1.mel.0"));
        assert_eq!(feature_name(772).as_deref(), Some("wrench.t-9.fx"));
        assert_eq!(feature_name(831).as_deref(), Some("wrench.t-0.tz"));
        assert_eq!(feature_name(832), None);
        for s in Subset::all_named() {
            assert_eq!(
                Subset::parse(&s.name()).map(|p| p.indices()),
                Some(s.indices())
            );
        }
    }
}
