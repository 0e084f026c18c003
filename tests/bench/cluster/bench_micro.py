#!/usr/bin/python3
"""Ward at survey scale: `reefsearch linkage --method micro` against exact Ward in the same run.

usage: bench_micro.py --build BUILD [--work DIR] [--with-1m] [--with-1m-768] [--reef-frames N]

  mixture     100,000 x 64, a mixture of 2,000 Gaussian centres (centres N(0, 4 I), members
              N(centre, I), seed 1): exact and micro linkage, each under /usr/bin/time -v; the
              adjusted Rand index (scikit-learn) of their K = 1,000 and K = 2,000 cuts (SciPy's
              fcluster maxclust), and of each against the true centres
  reef        the synthetic reef (`reefsearch demo --frames N`, default 1,500: about 24k sequences,
              classic embeddings): `cluster --method exact` and `--method micro` on copies, the same
              K; purity against the reef's truth (demo.labels.csv) and ARI between the two
  1m          (--with-1m) 1,000,000 x 64 (20,000 centres): micro only (exact takes about 30 minutes)
  1m-768      (--with-1m-768) 1,000,000 x 768 (20,000 centres; a 3 GB input file): micro only
Prints one JSON object (and writes it to WORK/bench_micro.json) with the CPU model and flags.
"""
import argparse
import json
import os
import shutil
import sqlite3
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
from bench_common import cpu, timed  # noqa: E402


def mixture(path, n, d, k, seed):
    rng = np.random.default_rng(seed)
    centres = rng.normal(0.0, 2.0, size=(k, d)).astype(np.float32)
    labels = rng.integers(0, k, size=n)
    x = np.lib.format.open_memmap(path, mode="w+", dtype=np.float32, shape=(n, d))
    step = 50000
    for a in range(0, n, step):
        b = min(n, a + step)
        x[a:b] = centres[labels[a:b]] + rng.normal(size=(b - a, d)).astype(np.float32)
    x.flush()
    del x
    return labels


def linkage(reef, x, z, method):
    j, rss, wall = timed([reef, "linkage", x, "--out", z, "--method", method, "--json"])
    j["peak_rss_mb"] = round(rss, 1)
    j["wall_s"] = round(wall, 2)
    return j


def ari(a, b):
    from sklearn.metrics import adjusted_rand_score
    return round(float(adjusted_rand_score(a, b)), 4)


def cuts(z, ks):
    from scipy.cluster.hierarchy import fcluster
    return {k: fcluster(np.load(z), k, "maxclust") for k in ks}


def purity(db_path, truth):
    db = sqlite3.connect(db_path)
    rows = db.execute("SELECT m.cluster_id, m.sequence_id FROM cluster_members m JOIN clusterings g ON g.id = "
                      "m.clustering_id AND g.is_current = 1").fetchall()
    db.close()
    by = {}
    for c, s in rows:
        if s in truth:
            by.setdefault(c, []).append(truth[s])
    right = sum(max(v.count(x) for x in set(v)) for v in by.values())
    total = sum(len(v) for v in by.values())
    labels = {s: c for c, s in rows}
    return right / total, labels


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", required=True)
    ap.add_argument("--work")
    ap.add_argument("--with-1m", action="store_true")
    ap.add_argument("--with-1m-768", action="store_true")
    ap.add_argument("--reef-frames", type=int, default=1500)
    a = ap.parse_args()
    reef = os.path.join(os.path.abspath(a.build), "app", "reefsearch")
    work = a.work or tempfile.mkdtemp(prefix="bench_micro_")
    os.makedirs(work, exist_ok=True)
    model, flags, cores = cpu()
    out = {"cpu": {"model": model, "flags": flags, "cores": cores}}

    # The mixture at 100k x 64.
    x = os.path.join(work, "x100k.npy")
    truth = mixture(x, 100000, 64, 2000, 1)
    res = {m: linkage(reef, x, os.path.join(work, f"z_{m}.npy"), m) for m in ("exact", "micro")}
    ce, cm = cuts(os.path.join(work, "z_exact.npy"), (1000, 2000)), cuts(os.path.join(work, "z_micro.npy"), (1000, 2000))
    res["ari"] = {str(k): {"micro_vs_exact": ari(ce[k], cm[k]), "exact_vs_truth": ari(ce[k], truth),
                           "micro_vs_truth": ari(cm[k], truth)} for k in (1000, 2000)}
    res["time_ratio_micro_to_exact"] = round(res["micro"]["wall_s"] / res["exact"]["wall_s"], 3)
    out["mixture_100k_64"] = res
    print(json.dumps(out, indent=2), flush=True)

    # The synthetic reef: a project clustered both ways.
    demo = os.path.join(work, "reef")
    subprocess.run([reef, "demo", demo, "--frames", str(a.reef_frames)], check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    truth = {}
    with open(os.path.join(demo, "demo.labels.csv")) as f:
        next(f)
        for line in f:
            s, c = line.strip().split(",", 1)
            truth[int(s)] = c
    reefres = {}
    labels = {}
    for m in ("exact", "micro"):
        p = os.path.join(work, f"reef_{m}.reef")
        shutil.copy(os.path.join(demo, "demo.reef"), p)
        j, rss, wall = timed([reef, "cluster", p, "--method", m, "--no-inherit", "--json"])
        pur, labels[m] = purity(p, truth)
        reefres[m] = {"sequences": j["sequences"], "clusters": j["clusters"], "seconds_linkage": j["seconds_linkage"],
                      "ward_method": j.get("ward_method"), "peak_rss_mb": round(rss, 1), "purity": round(pur, 4)}
    common = sorted(set(labels["exact"]) & set(labels["micro"]))
    reefres["ari_micro_vs_exact"] = ari([labels["exact"][s] for s in common], [labels["micro"][s] for s in common])
    out["synthetic_reef"] = reefres
    print(json.dumps(out, indent=2), flush=True)

    for flag, name, d in ((a.with_1m, "million_64", 64), (a.with_1m_768, "million_768", 768)):
        if not flag:
            continue
        x = os.path.join(work, f"x1m_{d}.npy")
        mixture(x, 1000000, d, 20000, 2)
        out[name] = linkage(reef, x, os.path.join(work, f"z1m_{d}.npy"), "micro")
        os.remove(x)
        print(json.dumps(out, indent=2), flush=True)
    with open(os.path.join(work, "bench_micro.json"), "w") as f:
        json.dump(out, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
