//! WAV input and the per-window report behind `sous features`.

use std::path::{Path, PathBuf};

use sous_features::wav::{self, Audio};
use sous_features::{Extractor, Families, Family, FeatureError};

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sous-features-tests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(name)
}

fn write_i16(path: &Path, rate: u32, channels: &[Vec<f64>]) {
    let spec = hound::WavSpec {
        channels: channels.len() as u16,
        sample_rate: rate,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut w = hound::WavWriter::create(path, spec).expect("create");
    for i in 0..channels[0].len() {
        for ch in channels {
            w.write_sample((ch[i] * 32768.0).round().clamp(-32768.0, 32767.0) as i16)
                .expect("write");
        }
    }
    w.finalize().expect("finalize");
}

fn write_f32(path: &Path, rate: u32, channels: &[Vec<f64>]) {
    let audio = Audio {
        sample_rate: rate,
        channels: channels.to_vec(),
    };
    wav::write_wav_f32(path, &audio).expect("write f32");
}

fn tone(n: usize, f: f64, a: f64) -> Vec<f64> {
    (0..n)
        .map(|i| a * (2.0 * std::f64::consts::PI * f * i as f64 / 44100.0).sin())
        .collect()
}

#[test]
fn one_window_file_gives_one_window_per_channel() {
    let p = tmp("one_window.wav");
    let chans = vec![tone(4410, 440.0, 0.5), tone(4410, 1000.0, 0.1)];
    write_f32(&p, 44100, &chans);
    let audio = wav::read_wav(&p).expect("read");
    assert_eq!(audio.channels.len(), 2);
    let r = wav::analyse(&audio, 4410, 4410).expect("analyse");
    assert_eq!(r.sample_rate, 44100);
    assert_eq!(r.windows.len(), 1);
    assert_eq!(r.windows[0].t, 0.0);
    assert_eq!(r.windows[0].channels.len(), 2);
    // Each channel is computed on its own: the same as one extractor call on that channel's samples
    // (as stored in float32).
    let mut ex = Extractor::new(4410).expect("extractor");
    for (c, ch) in chans.iter().enumerate() {
        let y: Vec<f64> = ch.iter().map(|v| *v as f32 as f64).collect();
        let f = ex.compute(&y, Families::ALL).expect("features");
        let got = &r.windows[0].channels[c];
        assert_eq!(got.mfcc, f.mean(Family::Mfcc));
        assert_eq!(got.tonnetz, f.mean(Family::Tonnetz));
        assert_eq!(got.mel.len(), 128);
        assert_eq!(got.chroma.len(), 12);
        assert_eq!(got.contrast.len(), 7);
    }
    let json = serde_json::to_value(&r).expect("json");
    assert!(json["windows"][0]["channels"][1]["mfcc"].is_array());
}

#[test]
fn sixteen_bit_integers_are_scaled_like_soundfile() {
    let p = tmp("int16.wav");
    write_i16(&p, 44100, &[vec![0.5, -0.25, 0.0, -1.0]]);
    let a = wav::read_wav(&p).expect("read");
    assert_eq!(a.channels[0], vec![0.5, -0.25, 0.0, -1.0]);
}

#[test]
fn windows_slide_by_the_hop_and_the_tail_is_dropped() {
    let p = tmp("hop.wav");
    write_i16(&p, 44100, &[tone(4410 + 3 * 441 + 100, 300.0, 0.3)]);
    let a = wav::read_wav(&p).expect("read");
    let r = wav::analyse(&a, 4410, 441).expect("analyse");
    assert_eq!(r.windows.len(), 4);
    assert!((r.windows[3].t - 3.0 * 441.0 / 44100.0).abs() < 1e-15);
}

fn err_of(path: &Path) -> FeatureError {
    match wav::read_wav(path).and_then(|a| wav::analyse(&a, 4410, 4410)) {
        Ok(_) => panic!("{} was accepted", path.display()),
        Err(e) => e,
    }
}

#[test]
fn bad_files_are_refused_with_a_reason() {
    let p = tmp("rate.wav");
    write_f32(&p, 48000, &[tone(4800, 440.0, 0.5)]);
    assert!(matches!(
        err_of(&p),
        FeatureError::SampleRate {
            expected: 44100,
            got: 48000
        }
    ));

    let p = tmp("nan.wav");
    let mut y = tone(4410, 440.0, 0.5);
    y[1234] = f64::NAN;
    write_f32(&p, 44100, &[tone(4410, 440.0, 0.5), y]);
    assert!(matches!(
        err_of(&p),
        FeatureError::NonFinite {
            channel: 1,
            index: 1234,
            ..
        }
    ));

    let p = tmp("inf.wav");
    let mut y = tone(4410, 440.0, 0.5);
    y[7] = f64::INFINITY;
    write_f32(&p, 44100, &[y]);
    assert!(matches!(
        err_of(&p),
        FeatureError::NonFinite { index: 7, .. }
    ));

    let p = tmp("zero_bytes.wav");
    std::fs::write(&p, b"").expect("write");
    assert!(matches!(err_of(&p), FeatureError::Wav(_)));

    let p = tmp("no_samples.wav");
    write_f32(&p, 44100, &[Vec::new()]);
    assert!(matches!(err_of(&p), FeatureError::Empty));

    let p = tmp("short.wav");
    write_f32(&p, 44100, &[tone(4000, 440.0, 0.5)]);
    assert!(matches!(
        err_of(&p),
        FeatureError::ShorterThanWindow {
            samples: 4000,
            window: 4410
        }
    ));

    let p = tmp("truncated.wav");
    write_f32(&p, 44100, &[tone(8820, 440.0, 0.5)]);
    let len = std::fs::metadata(&p).expect("meta").len();
    let f = std::fs::OpenOptions::new()
        .write(true)
        .open(&p)
        .expect("open");
    f.set_len(len - 1001).expect("truncate");
    assert!(matches!(err_of(&p), FeatureError::Wav(_)));

    let p = tmp("garbage.wav");
    std::fs::write(&p, b"RIFF\x10\x00\x00\x00WAVEnot really").expect("write");
    assert!(matches!(err_of(&p), FeatureError::Wav(_)));

    let p = tmp("does_not_exist.wav");
    assert!(matches!(err_of(&p), FeatureError::Io(_)));
}

#[test]
fn durations_are_checked() {
    assert_eq!(wav::seconds_to_samples("window", 0.1).ok(), Some(4410));
    assert_eq!(wav::seconds_to_samples("hop", 0.01).ok(), Some(441));
    for bad in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        assert!(wav::seconds_to_samples("window", bad).is_err());
    }
    assert!(wav::seconds_to_samples("window", 1e-6).is_err());
}

/// A PCM WAV header: `fmt_len` is the fmt chunk's stated size, `data_len` the data chunk's.
fn header(channels: u16, rate: u32, bits: u16, block_align: u16, data_len: u32) -> Vec<u8> {
    let mut h = Vec::new();
    h.extend_from_slice(b"RIFF");
    h.extend_from_slice(&(36u32.wrapping_add(data_len)).to_le_bytes());
    h.extend_from_slice(b"WAVEfmt ");
    h.extend_from_slice(&16u32.to_le_bytes());
    h.extend_from_slice(&1u16.to_le_bytes());
    h.extend_from_slice(&channels.to_le_bytes());
    h.extend_from_slice(&rate.to_le_bytes());
    h.extend_from_slice(&(rate.wrapping_mul(u32::from(block_align))).to_le_bytes());
    h.extend_from_slice(&block_align.to_le_bytes());
    h.extend_from_slice(&bits.to_le_bytes());
    h.extend_from_slice(b"data");
    h.extend_from_slice(&data_len.to_le_bytes());
    h
}

/// Hostile headers and sizes are refused with an error, never a panic or an allocation the file
/// does not back; windows, hops and the amount of analysis are bounded.
#[test]
fn hostile_wavs_are_refused_without_allocating() {
    let samples = vec![0u8; 4410 * 2];
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("many_channels.wav", header(100, 44100, 16, 200, 8800)),
        ("zero_channels.wav", header(0, 44100, 16, 0, 8820)),
        ("zero_bits.wav", header(1, 44100, 0, 0, 8820)),
        ("zero_rate.wav", header(1, 0, 16, 2, 8820)),
        ("huge_data.wav", header(1, 44100, 16, 2, u32::MAX)),
        ("odd_bits.wav", header(1, 44100, 12, 2, 8820)),
    ];
    for (name, mut bytes) in cases {
        bytes.extend_from_slice(&samples);
        let p = tmp(name);
        std::fs::write(&p, &bytes).expect("write");
        let e = err_of(&p);
        assert!(!e.to_string().is_empty(), "{name}");
        if name == "many_channels.wav" {
            assert!(
                e.to_string().contains("100 channels; sous reads 1 to 64"),
                "{name}: {e}"
            );
        }
    }
    // Larger than the cap: refused from its size (a sparse file takes no disk space).
    let p = tmp("huge.wav");
    let f = std::fs::File::create(&p).expect("create");
    f.set_len(sous_api::input::MAX_WAV_BYTES + 1)
        .expect("sparse");
    let e = err_of(&p);
    assert!(e.to_string().contains("up to 67108864 bytes"), "{e}");
    std::fs::remove_file(&p).expect("remove");
    // Windows and hops longer than a minute, and an analysis of too many windows.
    assert!(matches!(
        wav::seconds_to_samples("window", 1e6),
        Err(FeatureError::TooLong { .. })
    ));
    let audio = Audio {
        sample_rate: 44100,
        channels: vec![vec![0.0; 44100 * 3]],
    };
    assert!(matches!(
        wav::analyse(&audio, 4410, 1),
        Err(FeatureError::TooManyWindows { .. })
    ));
}
