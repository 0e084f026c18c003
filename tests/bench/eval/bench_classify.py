"""Benchmark: `reefsearch eval classify` against the same protocol in numpy + scikit-learn, side by side.

Both classify the same descriptors (`reefsearch describe --size 128`, flattened, L2-normalised): per
repeat and class N random exemplars, every other patch to the class of the highest mean cosine, then
sklearn.metrics.classification_report. Reports the classification time of each (descriptors excluded)
and the ratio, and both accuracy tables (the draws differ, so means agree within their spread).

Usage: /usr/bin/python3 tests/bench/eval/bench_classify.py BUILD_DIR [IMAGEFOLDER] [--backend B] [--repeats R]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from sklearn.metrics import classification_report

IMAGE_EXT = {".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff"}


def list_folder(root):
    classes, paths, labels = [], [], []
    for c in sorted(d for d in os.listdir(root) if os.path.isdir(os.path.join(root, d))):
        files = []
        for dp, _, fs in os.walk(os.path.join(root, c)):
            files += [os.path.join(dp, f) for f in fs if os.path.splitext(f)[1].lower() in IMAGE_EXT]
        if not files:
            continue
        files.sort(key=lambda p: os.path.relpath(p, root))
        classes.append(c)
        paths += files
        labels += [len(classes) - 1] * len(files)
    return classes, paths, np.array(labels)


def numpy_protocol(x, labels, shots, repeats, seed):
    rng = np.random.default_rng(seed)
    k = labels.max() + 1
    out = []
    for _ in range(repeats):
        members = [np.flatnonzero(labels == c) for c in range(k)]
        kept = [c for c in range(k) if len(members[c]) >= shots + 1]
        ex = {c: rng.choice(members[c], shots, replace=False) for c in kept}
        is_ex = np.zeros(len(labels), bool)
        for c in kept:
            is_ex[ex[c]] = True
        q = np.flatnonzero(~is_ex & np.isin(labels, kept))
        centroids = np.stack([x[ex[c]].mean(0) for c in kept])
        pred = np.array(kept)[np.argmax(x[q] @ centroids.T, 1)]
        out.append(classification_report(labels[q], pred, output_dict=True, zero_division=0))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("build")
    ap.add_argument("folder", nargs="?", default=os.path.join(os.path.dirname(__file__),
                                                              "../../../../shared/data/seathru_d3/patches/test"))
    ap.add_argument("--backend", default="classic")
    ap.add_argument("--repeats", type=int, default=10)
    a = ap.parse_args()
    cli = os.path.join(a.build, "app", "reefsearch")
    folder = os.path.abspath(a.folder)
    classes, paths, labels = list_folder(folder)
    extra = ["--weights", "random"] if a.backend == "resnet18" else []
    with tempfile.TemporaryDirectory() as tmp:
        npy = os.path.join(tmp, "d.npy")
        subprocess.run([cli, "describe", *paths, "--size", "128", "--backend", a.backend, *extra, "--out", npy],
                       check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        d = np.load(npy).reshape(len(paths), -1).astype(np.float64)
    x = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
    t0 = time.perf_counter()
    proc = subprocess.run([cli, "eval", "classify", "--patches", folder, "--backend", a.backend, *extra,
                           "--repeats", str(a.repeats), "--json"], check=True, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    ours = json.loads(proc.stdout)
    print(f"{folder}: {len(paths)} patches, {len(classes)} classes, {a.backend} {x.shape[1]}-D, {a.repeats} repeats")
    print(f"{'shots':>5} {'reefsearch acc':>16} {'numpy acc':>16} {'reefsearch s':>13} {'numpy+sklearn s':>16} {'ratio':>6}")
    total_ours = total_ref = 0.0
    for row in ours["results"]:
        n = row["shots"]
        t1 = time.perf_counter()
        ref = numpy_protocol(x, labels, n, a.repeats, 1234 + n)
        t_ref = time.perf_counter() - t1
        acc = np.array([r["accuracy"] for r in ref])
        total_ours += row["seconds"]
        total_ref += t_ref
        print(f"{n:5d} {row['accuracy']['mean']:8.3f} ± {row['accuracy']['std']:.3f} {acc.mean():8.3f} ± {acc.std():.3f} "
              f"{row['seconds']:13.3f} {t_ref:16.3f} {row['seconds'] / t_ref:6.2f}")
    print(f"classification total: reefsearch {total_ours:.3f} s, numpy+sklearn {total_ref:.3f} s, "
          f"ratio {total_ours / total_ref:.2f}; reefsearch descriptors {ours['describe_seconds']:.2f} s, "
          f"whole command {wall:.1f} s")


if __name__ == "__main__":
    sys.exit(main())
