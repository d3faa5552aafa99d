#!/usr/bin/env python3
"""Trains the paper's classifier (832-100-100-100-6, sigmoid, dropout before the last hidden layer,
softmax + cross-entropy, Adam lr 1e-3 / 0.9 / 0.999 / eps 1e-7, batch 32, shuffled each epoch) on the
same random 20,000 x 832 data in PyTorch (one thread) and in sous's trainer, and prints both times
and their ratio.

  python3 bench/train_side_by_side.py [--epochs N] [--rows R] [--dropout P] [--seed S]

The Rust side is the example `cargo run --release -p sous-learned --example train_bench`, built
first (its build time is not counted); both time the epochs only. Needs numpy and torch.
"""

import argparse
import json
import os
import pathlib
import platform
import struct
import subprocess
import sys
import tempfile
import time

import numpy as np
import torch

ROOT = pathlib.Path(__file__).resolve().parent.parent
FEATURES, CLASSES, HIDDEN = 832, 6, 100


def cpu_name():
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name:"):
                return line.split(":", 1)[1].strip()
    except (OSError, subprocess.CalledProcessError):
        pass
    return platform.processor() or "unknown CPU"


def torch_train(x, y, epochs, dropout, seed):
    torch.set_num_threads(1)
    torch.manual_seed(seed)
    layers = []
    width = FEATURES
    for i in range(3):
        if i == 2 and dropout > 0:
            layers.append(torch.nn.Dropout(dropout))
        lin = torch.nn.Linear(width, HIDDEN)
        torch.nn.init.xavier_uniform_(lin.weight)
        torch.nn.init.zeros_(lin.bias)
        layers += [lin, torch.nn.Sigmoid()]
        width = HIDDEN
    out = torch.nn.Linear(width, CLASSES)
    torch.nn.init.xavier_uniform_(out.weight)
    torch.nn.init.zeros_(out.bias)
    model = torch.nn.Sequential(*layers, out)  # CrossEntropyLoss applies the softmax
    opt = torch.optim.Adam(model.parameters(), lr=1e-3, betas=(0.9, 0.999), eps=1e-7)
    loss_fn = torch.nn.CrossEntropyLoss()
    # Standardised once, as the Rust trainer does before its epochs.
    xt = torch.from_numpy((x - x.mean(0)) / np.maximum(x.std(0), 1e-6)).float()
    yt = torch.from_numpy(y.astype(np.int64))
    n = xt.shape[0]
    model.train()
    start = time.perf_counter()
    for _ in range(epochs):
        perm = torch.randperm(n)
        for i in range(0, n, 32):
            idx = perm[i : i + 32]
            opt.zero_grad(set_to_none=True)
            loss = loss_fn(model(xt[idx]), yt[idx])
            loss.backward()
            opt.step()
    return time.perf_counter() - start, loss.item()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--epochs", type=int, default=5)
    ap.add_argument("--rows", type=int, default=20000)
    ap.add_argument("--dropout", type=float, default=0.2)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    rng = np.random.default_rng(args.seed)
    x = rng.standard_normal((args.rows, FEATURES), dtype=np.float32)
    y = rng.integers(0, CLASSES, args.rows).astype(np.uint32)

    env = dict(os.environ)
    subprocess.run(
        ["cargo", "build", "--release", "-q", "-p", "sous-learned", "--example", "train_bench"],
        cwd=ROOT, check=True, env=env,
    )
    target = pathlib.Path(env.get("CARGO_TARGET_DIR", ROOT / "target"))
    exe = target / "release" / "examples" / "train_bench"
    with tempfile.TemporaryDirectory() as tmp:
        data = pathlib.Path(tmp) / "data.bin"
        with open(data, "wb") as f:
            f.write(struct.pack("<III", args.rows, FEATURES, CLASSES))
            f.write(x.astype("<f4").tobytes())
            f.write(y.astype("<u4").tobytes())
        rust = json.loads(
            subprocess.run(
                [str(exe), str(data), str(args.epochs), str(args.dropout), str(args.seed)],
                capture_output=True, text=True, check=True,
            ).stdout
        )
    torch_s, torch_loss = torch_train(x, y, args.epochs, args.dropout, args.seed)
    steps = args.epochs * -(-args.rows // 32)
    print(f"CPU: {cpu_name()}")
    print(f"data: {args.rows} x {FEATURES} random, {CLASSES} classes; {args.epochs} epochs, batch 32, {steps} steps, dropout {args.dropout}")
    print(f"torch {torch.__version__} (1 thread): {torch_s:8.2f} s  {torch_s / steps * 1e6:7.0f} us/step  last batch loss {torch_loss:.4f}")
    print(f"sous (Rust, 1 thread):       {rust['seconds']:8.2f} s  {rust['step_us']:7.0f} us/step  epoch loss {rust['final_loss']:.4f}")
    print(f"ratio torch / sous: {torch_s / rust['seconds']:.2f}x")


if __name__ == "__main__":
    sys.exit(main())
