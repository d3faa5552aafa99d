#!/usr/bin/env python3
"""Trivial baselines on a `sous collect` dataset, against which the networks of `sous train` are
judged (docs/learning.md): if a nearest-centroid or a logistic-regression classifier reaches a
network's figure, the simulator made that figure easy, and it is not a result.

  python3 bench/baselines.py DATA_DIR --validation-seeds 3 [--features mfcc+forces] [--json OUT.json]

Rows are chosen as `sous train` chooses them (SliceNet: every labelled window, in-air windows thinned
to at most 200 per episode; FoodNet: the food hits' windows labelled hitting_object, novel foods left
out), trained on the other seeds and scored on the validation seeds by weighted F1. FoodNet is also
scored as the paper scored it, on a random 20 % of its windows, whose instances it trained on: the
gap to the held-out seeds is what remembering an instance is worth. A last task checks for a leak:
FoodNet's classes from the food hits' windows labelled in_air, where the knife touches nothing —
above chance, the food is heard where it should not be.

Needs pandas, pyarrow, numpy and scikit-learn; not part of cargo test.
"""

import argparse
import glob
import json
import os
import re
import sys

import numpy as np
import pandas as pd
from sklearn.linear_model import LogisticRegression
from sklearn.metrics import f1_score, recall_score
from sklearn.neighbors import NearestCentroid
from sklearn.preprocessing import StandardScaler

NOVEL = {"peach", "pear", "jalapeno"}


def columns(names, subset):
    mfcc = [c for c in names if re.match(r"^mic\d\.mfcc\.", c)]
    forces = [c for c in names if c.startswith("wrench.")]
    audio = [c for c in names if re.match(r"^mic\d\.", c)]
    table = {
        "mfcc+forces": mfcc + forces,
        "mfcc": mfcc,
        "forces": forces,
        "audio": audio,
        "all": audio + forces,
    }
    if subset not in table:
        sys.exit(f"--features {subset}: one of {', '.join(table)}")
    return table[subset]


def load(data):
    files = sorted(glob.glob(os.path.join(data, "dataset", "*.parquet"))) or sorted(
        glob.glob(os.path.join(data, "*.parquet"))
    )
    if not files:
        sys.exit(f"{data}: no Parquet files")
    return pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)


def thin_in_air(df, most=200):
    keep = []
    for _, g in df.groupby("episode", sort=False):
        air = g.index[g.label == "in_air"]
        stride = max(1, -(-len(air) // most))
        keep.extend(air[::stride])
        keep.extend(g.index[g.label != "in_air"])
    return df.loc[sorted(keep)]


def score(train, valid, cols, target):
    scaler = StandardScaler().fit(train[cols].to_numpy())
    xt, xv = scaler.transform(train[cols].to_numpy()), scaler.transform(valid[cols].to_numpy())
    yt, yv = train[target].to_numpy(), valid[target].to_numpy()
    out = {"train_rows": len(train), "validation_rows": len(valid), "classes": int(len(set(yt)))}
    for name, model in [
        ("nearest_centroid", NearestCentroid()),
        ("logistic_regression", LogisticRegression(max_iter=300)),
    ]:
        model.fit(xt, yt)
        predicted = model.predict(xv)
        out[name] = float(f1_score(yv, predicted, average="weighted"))
        classes = sorted(set(yv))
        recall = recall_score(yv, predicted, labels=classes, average=None, zero_division=0)
        out[name + "_recall"] = {c: float(r) for c, r in zip(classes, recall)}
        # Each class's most frequent predictions, for the confusions a report names.
        out[name + "_confused_with"] = {
            c: {
                str(k): int(v)
                for k, v in pd.Series(predicted[yv == c]).value_counts().head(3).items()
            }
            for c in classes
        }
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("data")
    ap.add_argument("--validation-seeds", required=True, help="A-B or N")
    ap.add_argument("--features", default="mfcc+forces")
    ap.add_argument("--json")
    a = ap.parse_args()
    lo, _, hi = a.validation_seeds.partition("-")
    lo, hi = int(lo), int(hi or lo)
    df = load(a.data)
    cols = columns(df.columns, a.features)
    held = df.seed.between(lo, hi)
    results = {}

    events = thin_in_air(df)
    results["slicenet"] = score(events[~held[events.index]], events[held[events.index]], cols, "label")

    hits = df[(df.protocol == "food_hits") & ~df.food.isin(NOVEL)]
    touch = hits[hits.label == "hitting_object"]
    results["foodnet"] = score(touch[~held[touch.index]], touch[held[touch.index]], cols, "food")
    # The paper's protocol: a random 20 % of the same windows, so that the validation windows come
    # from the instances (and the sensor nuisances) the model trained on.
    shuffled = touch.sample(frac=1.0, random_state=0)
    cut = int(0.8 * len(shuffled))
    results["foodnet_random_split"] = score(shuffled[:cut], shuffled[cut:], cols, "food")
    air = hits[hits.label == "in_air"]
    results["foodnet_from_in_air_windows"] = score(
        air[~held[air.index]], air[held[air.index]], cols, "food"
    )
    for task, r in results.items():
        print(
            f"{task:30s} {r['classes']:3d} classes  train {r['train_rows']:7d}  valid {r['validation_rows']:7d}"
            f"  nearest centroid F1 {r['nearest_centroid']:.3f}  logistic regression F1 {r['logistic_regression']:.3f}"
        )
    print("foodnet, logistic regression: each food's most frequent predictions on the validation seeds")
    for food, top in results["foodnet"]["logistic_regression_confused_with"].items():
        print(f"  {food:18s} " + ", ".join(f"{k} {v}" for k, v in top.items()))
    recall = results["slicenet"]["logistic_regression_recall"]
    print("slicenet, logistic regression's recall per class: " + ", ".join(f"{c} {v:.3f}" for c, v in recall.items()))
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"features": a.features, "validation_seeds": [lo, hi], **results}, f, indent=2)


if __name__ == "__main__":
    main()
