//! Parity with librosa 0.11.0 on the golden signals (`tests/fixtures/librosa_golden.json`, made by
//! `tests/fixtures/make_golden.py`).

use std::collections::BTreeMap;

use serde_json::Value;
use sous_features::{CqtResampler, Extractor, Families, Family};

fn golden() -> Value {
    let text = include_str!("fixtures/librosa_golden.json");
    serde_json::from_str(text).expect("golden fixture parses")
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().expect("array").iter().map(floats).collect()
}

/// Largest error, absolute for |expected| <= 1 and relative above.
fn max_err(got: &[f64], want: &[f64]) -> f64 {
    assert_eq!(got.len(), want.len());
    got.iter()
        .zip(want)
        .map(|(g, w)| (g - w).abs() / w.abs().max(1.0))
        .fold(0.0, f64::max)
}

/// Largest error over the frames and the mean of one family.
fn family_err(f: &sous_features::ChannelFeatures, fam: Family, reference: &Value) -> f64 {
    let frames = matrix(&reference["frames"]);
    assert_eq!(f.frames_of(fam), frames.len(), "{} frames", fam.name());
    let e = frames
        .iter()
        .enumerate()
        .map(|(t, w)| max_err(f.frame(fam, t), w))
        .fold(0.0, f64::max);
    e.max(max_err(f.mean(fam), &floats(&reference["mean"])))
}

/// Mel, MFCC, chroma and contrast. The requirement is 1e-4; the port reaches 1e-10, and the tighter
/// bound catches regressions.
const TOL: f64 = 1e-9;
/// Tonnetz against default librosa (libsoxr in its CQT), with the default sinc resampler.
const TONNETZ_TOL_DEFAULT: f64 = 5e-4;
/// Tonnetz against librosa run with `res_type="polyphase"`, with the polyphase resampler.
const TONNETZ_TOL_POLYPHASE: f64 = 1e-6;
/// Tonnetz against default librosa with the polyphase resampler.
const TONNETZ_TOL_POLYPHASE_DEFAULT: f64 = 5e-3;

#[test]
fn every_golden_signal_matches_librosa() {
    let g = golden();
    let signals = g["signals"].as_object().expect("signals");
    assert_eq!(signals.len(), 3);
    // Both code paths: the AVX-512 front end where the CPU has it, and the portable one.
    let mut paths = [
        ("", Extractor::new(4410).expect("extractor")),
        (
            "portable ",
            Extractor::new(4410).expect("extractor").portable(),
        ),
    ];
    let mut ex_poly = Extractor::with_resampler(4410, CqtResampler::Polyphase).expect("extractor");
    let mut report = String::new();
    let mut worst = BTreeMap::<String, (&'static str, f64)>::new();
    let mut note = |report: &mut String, name: &str, path: &str, what: &'static str, e: f64| {
        let key = format!("{path}{what}");
        report.push_str(&format!("{name:22} {key:43} {e:.2e}\n"));
        let w = worst.entry(key).or_insert((what, 0.0));
        w.1 = w.1.max(e);
    };
    for (name, s) in signals {
        let y = floats(&s["signal"]);
        let direct = &s["direct"];
        let reference = |fam: Family| {
            let k = fam.name();
            serde_json::json!({"frames": direct["frames"][k], "mean": direct["mean"][k]})
        };
        for (path, ex) in &mut paths {
            let f = ex.compute(&y, Families::ALL).expect("features");
            for fam in Family::ALL {
                let e = family_err(f, fam, &reference(fam));
                note(&mut report, name, path, fam.name(), e);
            }
            let concat = max_err(f.means(), &floats(&direct["mean_concat_193"]));
            note(&mut report, name, path, "mean_concat_193", concat);
            let inter = &s["intermediates"];
            let want_chroma = inter["estimate_tuning_chroma_stft"].as_f64().unwrap_or(9.0);
            let want_cqt = inter["estimate_tuning_chroma_cqt_bpo36"]
                .as_f64()
                .unwrap_or(9.0);
            assert!(
                (f.tuning_chroma() - want_chroma).abs() < 1e-12,
                "{path}{name}"
            );
            assert!((f.tuning_cqt() - want_cqt).abs() < 1e-12, "{path}{name}");
        }

        let p = ex_poly
            .compute(&y, Families::only(Family::Tonnetz))
            .expect("features");
        let poly = &s["tonnetz_variants"]["cqt_polyphase"];
        let e = family_err(p, Family::Tonnetz, poly);
        note(
            &mut report,
            name,
            "",
            "polyphase: tonnetz vs librosa poly",
            e,
        );
        let e = family_err(p, Family::Tonnetz, &reference(Family::Tonnetz));
        note(&mut report, name, "", "polyphase: tonnetz vs default", e);
    }
    eprintln!("{report}");
    for (key, (what, e)) in &worst {
        let tol = match *what {
            "tonnetz" | "mean_concat_193" => TONNETZ_TOL_DEFAULT,
            "polyphase: tonnetz vs librosa poly" => TONNETZ_TOL_POLYPHASE,
            "polyphase: tonnetz vs default" => TONNETZ_TOL_POLYPHASE_DEFAULT,
            _ => TOL,
        };
        assert!(*e <= tol, "{key}: {e:.3e} > {tol:.0e}\n{report}");
    }
}

/// A signal so loud that its power overflows gives non-finite features on both code paths, as
/// librosa does (numpy's maximum propagates NaN), never finite values that look like silence.
#[test]
fn overflowing_input_is_not_silence() {
    let y: Vec<f64> = (0..4410)
        .map(|i| 1e160 * (((i * 7919) % 1000) as f64 / 500.0 - 1.0))
        .collect();
    for ex in [
        Extractor::new(4410).expect("extractor"),
        Extractor::new(4410).expect("extractor").portable(),
    ] {
        let mut ex = ex;
        let f = ex.compute(&y, Families::MFCC).expect("features");
        assert!(
            f.mean(Family::Mfcc).iter().all(|v| !v.is_finite()),
            "avx512 {}: {:?}",
            ex.uses_avx512(),
            &ex.features().mean(Family::Mfcc)[..4]
        );
    }
}
