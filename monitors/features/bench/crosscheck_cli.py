#!/usr/bin/env python3
"""Cross-check `sous features --json` against librosa 0.11 on WAV files no test has seen.

Writes WAV files (16-bit integer and 32-bit float, 1 to 4 channels, several lengths, window and hop
settings) to a temporary folder, runs the sous binary on each and compares every window and channel
with librosa computed per channel on exactly the samples in the file (float64). Prints the largest
error per family (absolute, or relative above 1). Needs librosa 0.11, soundfile, numpy.

    python3 monitors/features/bench/crosscheck_cli.py target/release/sous
"""
import json, subprocess, sys, tempfile, os, warnings
import numpy as np, soundfile as sf, librosa

SR = 44100
FAM = ("mfcc", "chroma", "mel", "contrast", "tonnetz")

def librosa_means(y):
    f = dict(mfcc=librosa.feature.mfcc(y=y, sr=SR, n_mfcc=40),
             chroma=librosa.feature.chroma_stft(y=y, sr=SR),
             mel=librosa.feature.melspectrogram(y=y, sr=SR),
             contrast=librosa.feature.spectral_contrast(y=y, sr=SR),
             tonnetz=librosa.feature.tonnetz(y=y, sr=SR))
    return {k: v.mean(axis=-1) for k, v in f.items()}

def err(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1.0)))

def signals(rng):
    n = np.arange(int(0.35 * SR))
    # (each signal is 0.35 s long)
    chirp = 0.3 * np.sin(2 * np.pi * (200 + 3000 * n / len(n)) * n / SR)
    knock = np.zeros(len(n)); knock[5000:5400] = 0.6 * np.exp(-np.arange(400) / 60.0) * np.sin(np.arange(400) * 0.9)
    return {
        "chirp_noise": chirp + 0.01 * rng.standard_normal(len(n)),
        "knock": knock + 1e-4 * rng.standard_normal(len(n)),
        "quiet_noise": 1e-3 * rng.standard_normal(len(n)),
        "silence": np.zeros(len(n)),
        "silence_then_hit": np.where(n < 6000, 0.0, 0.5 * np.exp(-(n - 6000) / 300.0) * np.sin(0.3 * n)),
        "a_minor": sum(0.2 * np.sin(2 * np.pi * f * n / SR) for f in (220.0, 261.63, 329.63)),
    }

def main(sous):
    warnings.simplefilter("ignore")
    rng = np.random.default_rng(7)
    sigs = signals(rng)
    cases = [  # (name, subtype, channel signal names, seconds, window, hop)
        ("int16_1ch_one_window", "PCM_16", ["chirp_noise"], 0.1, 0.1, 0.1),
        ("float_2ch", "FLOAT", ["knock", "a_minor"], 0.35, 0.1, 0.1),
        ("int16_4ch_hop_10ms", "PCM_16", ["chirp_noise", "knock", "quiet_noise", "a_minor"], 0.15, 0.1, 0.01),
        ("float_3ch_window_50ms", "FLOAT", ["quiet_noise", "a_minor", "knock"], 0.2, 0.05, 0.05),
        ("int16_5ch_window_10ms", "PCM_16", ["knock", "a_minor", "chirp_noise", "quiet_noise", "knock"], 0.13, 0.01, 0.02),
        ("float_1ch_window_1s", "FLOAT", ["chirp_noise"], 0.35, 0.3, 0.3),
        ("float_2ch_silence", "FLOAT", ["silence", "silence_then_hit"], 0.3, 0.1, 0.05),
        ("float_1ch_chirp_10ms", "FLOAT", ["chirp_noise"], 0.35, 0.01, 0.01),
    ]
    worst = {k: 0.0 for k in FAM}
    with tempfile.TemporaryDirectory() as d:
        for name, subtype, chans, secs, win, hop in cases:
            n = int(round(secs * SR))
            y = np.stack([sigs[c][:n] for c in chans], axis=1)
            path = os.path.join(d, name + ".wav")
            sf.write(path, y, SR, subtype=subtype)
            data, _ = sf.read(path, dtype="float64", always_2d=True)
            out = subprocess.run([sous, "features", path, "--window", str(win), "--hop", str(hop), "--json"],
                                 capture_output=True, text=True, check=True).stdout
            rep = json.loads(out)
            W, H = int(round(win * SR)), int(round(hop * SR))
            count = 1 + (len(data) - W) // H
            assert len(rep["windows"]) == count, (name, len(rep["windows"]), count)
            case_worst = {k: 0.0 for k in FAM}
            for w, wr in enumerate(rep["windows"]):
                for c, cr in enumerate(wr["channels"]):
                    ref = librosa_means(data[w * H:w * H + W, c])
                    for k in FAM:
                        case_worst[k] = max(case_worst[k], err(cr[k], ref[k]))
            print(f"{name:24} windows {count:3}  " + "  ".join(f"{k} {v:.1e}" for k, v in case_worst.items()))
            for k in FAM:
                worst[k] = max(worst[k], case_worst[k])
    print("worst: " + "  ".join(f"{k} {v:.1e}" for k, v in worst.items()))

if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "target/release/sous")
