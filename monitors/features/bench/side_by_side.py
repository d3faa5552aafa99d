#!/usr/bin/env python3
"""librosa 0.11 and sous-features side by side, on one core, in one run.

Times one 0.1 s window of four 44.1 kHz channels (float32 `0.1 * default_rng(0).standard_normal((4, 4410))`,
as the reference measurement) for
  * all 772 audio features: per channel mfcc(40), chroma_stft, melspectrogram, spectral_contrast, tonnetz,
    each averaged over the frames;
  * MFCC only (4 x 40).
librosa: 1 BLAS/OpenMP thread, pinned to one core, 3 warm-up calls, median of n timed calls (each call
rebuilds librosa's filter banks, as librosa does by default). sous: the criterion bench
`monitors/features/benches/features.rs`, pinned to the same core, median of criterion's samples.

Run from the workspace root:
    python3 monitors/features/bench/side_by_side.py [--runs-all 100] [--runs-mfcc 200] [--core 0]
Needs librosa 0.11 (pip install 'librosa==0.11.*'), cargo, and Linux (sched_setaffinity / taskset).
"""
import argparse, json, os, platform, subprocess, sys, time

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[var] = "1"

import numpy as np  # noqa: E402  (after the thread settings)
import librosa      # noqa: E402

SR = 44100


def librosa_all(y):
    out = []
    for ch in y:
        f = (librosa.feature.mfcc(y=ch, sr=SR, n_mfcc=40),
             librosa.feature.chroma_stft(y=ch, sr=SR),
             librosa.feature.melspectrogram(y=ch, sr=SR),
             librosa.feature.spectral_contrast(y=ch, sr=SR),
             librosa.feature.tonnetz(y=ch, sr=SR))
        out.append(np.concatenate([m.mean(axis=-1) for m in f]))
    return np.concatenate(out)


def librosa_mfcc(y):
    return np.concatenate([librosa.feature.mfcc(y=ch, sr=SR, n_mfcc=40).mean(axis=-1) for ch in y])


def time_median(fn, y, runs):
    for _ in range(3):
        fn(y)
    t = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn(y)
        t.append(time.perf_counter() - t0)
    t = np.array(t) * 1e3
    return float(np.median(t)), float(np.percentile(t, 5)), float(np.percentile(t, 95))


def criterion_median(name):
    path = os.path.join("target", "criterion", "window_0.1s_4ch", name, "new", "estimates.json")
    with open(path) as fh:
        est = json.load(fh)
    return est["median"]["point_estimate"] / 1e6, est["median_abs_dev"]["point_estimate"] / 1e6


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs-all", type=int, default=100)
    ap.add_argument("--runs-mfcc", type=int, default=200)
    ap.add_argument("--core", type=int, default=0)
    ap.add_argument("--skip-cargo", action="store_true", help="reuse the last criterion results")
    a = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {a.core})
    y = (0.1 * np.random.default_rng(0).standard_normal((4, 4410))).astype(np.float32)
    lib_all = time_median(librosa_all, y, a.runs_all)
    lib_mfcc = time_median(librosa_mfcc, y, a.runs_mfcc)
    if not a.skip_cargo:
        cmd = ["taskset", "-c", str(a.core), "cargo", "bench", "-p", "sous-features", "--bench", "features"]
        subprocess.run(cmd, check=True, stdout=sys.stderr)
    rs_all = criterion_median("all_772")
    rs_mfcc = criterion_median("mfcc_160")
    rs_poly = criterion_median("all_772_polyphase")
    rs_all_portable = criterion_median("all_772_portable")
    rs_mfcc_portable = criterion_median("mfcc_160_portable")
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next(l.split(":", 1)[1].strip() for l in fh if l.startswith("model name"))
    except (OSError, StopIteration):
        pass
    print(f"machine: {cpu}, {os.cpu_count()} logical CPUs; one core ({a.core}) for both")
    print(f"librosa {librosa.__version__}, numpy {np.__version__}; sous-features criterion bench")
    print(f"{'0.1 s window, 4 channels':28} {'librosa median [p5, p95]':>30} {'sous median (MAD)':>22} {'speed-up':>9}")
    for label, lib, (rs, mad), runs in (("all 772 audio features", lib_all, rs_all, a.runs_all),
                                       ("MFCC only (160)", lib_mfcc, rs_mfcc, a.runs_mfcc)):
        print(f"{label:28} {lib[0]:9.2f} ms [{lib[1]:.2f}, {lib[2]:.2f}] (n={runs}) "
              f"{rs:9.4f} ms ({mad:.4f}) {lib[0] / rs:8.0f}x")
    print(f"{'(tonnetz with polyphase CQT)':28} {'':>30} {rs_poly[0]:9.4f} ms ({rs_poly[1]:.4f}) "
          f"{lib_all[0] / rs_poly[0]:8.0f}x")
    # The portable code path on the same input (the AVX-512 front end off), for CPUs without it.
    for label, (rs, mad), lib in (("(all 772, portable path)", rs_all_portable, lib_all),
                                  ("(MFCC only, portable path)", rs_mfcc_portable, lib_mfcc)):
        print(f"{label:28} {'':>30} {rs:9.4f} ms ({mad:.4f}) {lib[0] / rs:8.0f}x")
    avx512 = all(f in open("/proc/cpuinfo").read() for f in ("avx512f", "avx512dq"))
    print(f"AVX-512 F and DQ on this CPU: {'yes (the first rows use them)' if avx512 else 'no'}")


if __name__ == "__main__":
    main()
