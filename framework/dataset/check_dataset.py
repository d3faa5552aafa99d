#!/usr/bin/env python3
"""Checks sous dataset files with the tools a user reads them with: pandas and pyarrow.

    python3 framework/dataset/check_dataset.py DIR_OR_FILE...

A directory stands for the *.parquet files in its dataset/ folder when it has one, else for those
directly in it (as `sous_dataset::store::dataset_files`). Every file must have the columns of
`framework/dataset/src/store.rs`, in order, with their types and no null; the dotted feature names
must select columns in pyarrow and pandas. Prints rows, columns and the class counts of `label`
and `truth`; exits 1 on any mismatch. Needs pyarrow and pandas (`pip install pyarrow pandas`).
"""

import sys
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

# The feature layout of monitors/features/src/layout.rs: per microphone, the families in order.
FAMILIES = [("mfcc", 40), ("chroma", 12), ("mel", 128), ("contrast", 7), ("tonnetz", 6)]
MICS = 4
WRENCH_SAMPLES = 10
WRENCH_AXES = ["fx", "fy", "fz", "tx", "ty", "tz"]


def feature_names():
    names = [
        f"mic{m}.{family}.{k}"
        for m in range(MICS)
        for family, width in FAMILIES
        for k in range(width)
    ]
    names += [
        f"wrench.t-{WRENCH_SAMPLES - 1 - s}.{axis}"
        for s in range(WRENCH_SAMPLES)
        for axis in WRENCH_AXES
    ]
    assert len(names) == 832
    return names


TEXT, U64, U32, F64, F32 = "string", "uint64", "uint32", "float64", "float32"
ARROW = {TEXT: pa.string(), U64: pa.uint64(), U32: pa.uint32(), F64: pa.float64(), F32: pa.float32()}

COLUMNS = (
    [
        ("episode", TEXT),
        ("protocol", TEXT),
        ("food", TEXT),
        ("seed", U64),
        ("index", U32),
        ("t_start", F64),
        ("t_end", F64),
        ("skill", TEXT),
        ("skill_t", F64),
        ("truth", TEXT),
        ("truth_fraction", F32),
        ("label", TEXT),
        ("phi_x_cm", F32),
        ("phi_z_cm", F32),
        ("force_z", F32),
        ("force_norm", F32),
    ]
    + [(f"audio_rms_{m}", F32) for m in range(MICS)]
    + [(name, F32) for name in feature_names()]
)


def files_of(arg):
    path = Path(arg)
    if not path.is_dir():
        return [path]
    if (path / "dataset").is_dir():
        path = path / "dataset"
    files = sorted(p for p in path.glob("*.parquet") if p.is_file())
    if not files:
        raise SystemExit(f"{path}: no *.parquet file")
    return files


def pandas_dtype_ok(series, kind):
    if kind == TEXT:
        return pd.api.types.is_string_dtype(series.dtype)
    return str(series.dtype) == kind


def check(path):
    """The problems of one file (empty when it is good) and its pandas frame."""
    problems = []
    pf = pq.ParquetFile(path)
    schema = pf.schema_arrow
    names = schema.names
    expected = [name for name, _ in COLUMNS]
    if names != expected:
        missing = [n for n in expected if n not in names]
        extra = [n for n in names if n not in expected]
        problems.append(f"columns differ: missing {missing[:5]}, extra {extra[:5]}")
    for name, kind in COLUMNS:
        if name not in names:
            continue
        field = schema.field(name)
        # A file pandas rewrote may say large_string: the same text to any reader.
        text_ok = kind == TEXT and field.type in (pa.string(), pa.large_string())
        if field.type != ARROW[kind] and not text_ok:
            problems.append(f"column `{name}` is {field.type} in pyarrow, not {ARROW[kind]}")
    for rg in range(pf.metadata.num_row_groups):
        group = pf.metadata.row_group(rg)
        for c in range(group.num_columns):
            column = group.column(c)
            if column.compression != "SNAPPY":
                problems.append(f"column `{column.path_in_schema}` is {column.compression}")
                break

    table = pq.read_table(path)
    for name in table.column_names:
        if table.column(name).null_count:
            problems.append(f"column `{name}` holds nulls")

    df = pd.read_parquet(path)
    for name, kind in COLUMNS:
        if name in df.columns and not pandas_dtype_ok(df[name], kind):
            problems.append(f"column `{name}` is {df[name].dtype} in pandas, not {kind}")

    # The dotted feature names select plain columns, in pyarrow, its filters, and pandas.
    dotted = ["mic0.mfcc.0", "mic3.tonnetz.5", "wrench.t-9.fx", "wrench.t-0.tz"]
    if not all(n in names for n in dotted):
        return problems, df
    picked = pq.read_table(path, columns=dotted)
    if picked.column_names != dotted:
        problems.append(f"pyarrow selected {picked.column_names} for {dotted}")
    elif any(not picked.column(n).equals(table.column(n)) for n in dotted):
        problems.append("pyarrow's selected feature columns differ from the full read")
    low = float(df["mic0.mfcc.0"].min()) if len(df) else 0.0
    filtered = pq.read_table(path, columns=["mic0.mfcc.0"], filters=[("mic0.mfcc.0", ">", low)])
    if filtered.num_rows != int((df["mic0.mfcc.0"] > low).sum()):
        problems.append("a pyarrow filter on `mic0.mfcc.0` kept the wrong rows")
    sub = pd.read_parquet(path, columns=dotted)
    if list(sub.columns) != dotted or not sub.equals(df[dotted]):
        problems.append(f"pandas selected {list(sub.columns)} for {dotted}")
    return problems, df


def main(args):
    if not args:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    files = [f for arg in args for f in files_of(arg)]
    frames, bad = [], 0
    for path in files:
        try:
            problems, df = check(path)
        except Exception as e:  # not Parquet, truncated, missing: a mismatch, not a crash
            print(f"{path}: MISMATCH: cannot be read: {e}")
            bad += 1
            continue
        meta = pq.ParquetFile(path).metadata.metadata or {}
        sous = {k.decode(): v.decode() for k, v in meta.items() if k.startswith(b"sous.")}
        status = "ok" if not problems else "MISMATCH"
        print(f"{path}: {status}: {len(df)} rows, {len(df.columns)} columns, meta {sous}")
        for p in problems:
            print(f"  {p}")
        bad += bool(problems)
        frames.append(df)
    df = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    print(f"{len(files)} file(s), {len(df)} rows, {len(df.columns)} columns")
    for column in ("label", "truth"):
        if column in df.columns:
            counts = df[column].replace("", "(empty)").value_counts().sort_index()
            print(f"{column}: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    if bad:
        print(f"{bad} file(s) do not match the documented columns", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
