#!/usr/bin/python3
"""Ward linkage benchmark: ReefSearch's core/cluster against SciPy and fastcluster.

usage: bench_ward.py --exe BUILD/tests/bench/cluster/bench_ward [--sizes 5000,10000,20000]
                     [--with-100k] [--d 512] [--limit 120] [--work DIR] [--threads N]

For every size n the same Gaussian mixture (d dims, max(20, n / 200) centres drawn from N(0, 4 I),
members N(centre, I), float32, seed 1) goes through
  ours                bench_ward (C++; --threads, default all cores)
  scipy               scipy.cluster.hierarchy.linkage(X, "ward")      (pdist, n^2/2 doubles; 1 thread)
  fastcluster         fastcluster.linkage(X, "ward")                  (pdist, n^2/2 doubles; 1 thread)
  fastcluster_vector  fastcluster.linkage_vector(X, "ward")           (O(n d) memory; 1 thread)
each under /usr/bin/time -v (wall seconds of the linkage call itself, peak RSS of the whole
process). A reference is skipped where its time, extrapolated quadratically from the previous
size, would exceed --limit seconds (or above n = 20000 without a smaller size to extrapolate
from), or where its distance matrix would not fit in memory; the table says so. Heights are checked against ours (max relative difference).
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from bench_common import timed  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
REFS = ["scipy", "fastcluster", "fastcluster_vector"]
PDIST = {"scipy", "fastcluster"}


def mem_total_bytes():
    with open("/proc/meminfo") as f:
        for line in f:
            if line.startswith("MemTotal:"):
                return int(line.split()[1]) * 1024
    return 0


def make_data(n, d, path):
    rng = np.random.default_rng(1)
    k = max(20, n // 200)
    centres = rng.normal(0.0, 2.0, size=(k, d))
    X = centres[rng.integers(0, k, size=n)] + rng.normal(size=(n, d))
    np.save(path, X.astype(np.float32))


def max_rel(a, b):
    ha, hb = a[:, 2], b[:, 2]
    scale = np.maximum(np.abs(ha), np.abs(hb))
    ok = scale > 0
    return float(np.max(np.abs(ha - hb)[ok] / scale[ok])) if ok.any() else 0.0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--exe", required=True, help="the bench_ward executable")
    ap.add_argument("--sizes", default="5000,10000,20000")
    ap.add_argument("--with-100k", action="store_true", help="add n = 100000 (ours only, in practice)")
    ap.add_argument("--d", type=int, default=512)
    ap.add_argument("--limit", type=float, default=120.0, help="skip a reference beyond this many seconds")
    ap.add_argument("--work", default=None, help="folder for the data (default: a temporary one)")
    ap.add_argument("--threads", type=int, default=0)
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",") if s]
    if args.with_100k and 100000 not in sizes:
        sizes.append(100000)
    work = args.work or tempfile.mkdtemp(prefix="bench_ward_")
    os.makedirs(work, exist_ok=True)
    ram = mem_total_bytes()
    print(f"# d = {args.d}, Gaussian mixture, {os.cpu_count()} cores, load average at start "
          f"{os.getloadavg()[0]:.2f}; ours: {args.threads or 'all'} threads, references: 1 thread", flush=True)

    last = {}  # method -> (n, seconds)
    rows = []
    for n in sizes:
        x = os.path.join(work, f"x_{n}.npy")
        make_data(n, args.d, x)
        res = {}
        z_ours = os.path.join(work, f"z_ours_{n}.npy")
        info, rss, _ = timed([args.exe, x, z_ours, "--threads", str(args.threads)])
        res["ours"] = (info["seconds"], rss, "")
        print(f"n={n} ours: {info['seconds']:.2f} s, {rss:.0f} MB ({info['kernel']}; first pass "
              f"{info['seconds_first_pass']:.2f} s, {info['full_searches']} full searches, {info['rounds']} rounds)",
              flush=True)
        Z = np.load(z_ours)
        for method in REFS:
            if method in PDIST and 8.0 * n * (n - 1) / 2 > 0.6 * ram:
                res[method] = (None, None, f"skipped: distance matrix {8.0 * n * n / 2 / 2**30:.0f} GiB")
            elif method in last and last[method][1] * (n / last[method][0]) ** 2 > args.limit:
                est = last[method][1] * (n / last[method][0]) ** 2
                res[method] = (None, None, f"skipped: ~{est:.0f} s expected")
            elif method not in last and n > 20000:
                res[method] = (None, None, "skipped: no smaller size measured to extrapolate from")
            else:
                zr = os.path.join(work, f"z_{method}_{n}.npy")
                try:
                    rinfo, rrss, _ = timed(["/usr/bin/python3", os.path.join(HERE, "bench_ref.py"), method, x, zr])
                except RuntimeError as e:
                    res[method] = (None, None, f"failed: {e}")
                    print(f"n={n} {method}: {e}", flush=True)
                    continue
                last[method] = (n, rinfo["seconds"])
                diff = max_rel(Z, np.load(zr))
                res[method] = (rinfo["seconds"], rrss, f"heights max rel diff {diff:.1e}")
                os.remove(zr)
            t, m, note = res[method]
            print(f"n={n} {method}: " + (f"{t:.2f} s, {m:.0f} MB, {note}" if t is not None else note), flush=True)
        rows.append((n, res))
        os.remove(x)

    print()
    head = f"| {'n':>6} | {'ours s':>7} | {'ours MB':>7} |"
    for m in REFS:
        head += f" {m + ' s':>20} | {m + ' MB':>21} | {'x ours':>7} |"
    print(head)
    print("|" + "|".join("-" * (len(c)) for c in head.split("|")[1:-1]) + "|")
    for n, res in rows:
        t0, m0, _ = res["ours"]
        line = f"| {n:>6} | {t0:>7.2f} | {m0:>7.0f} |"
        for m in REFS:
            t, mem, note = res[m]
            if t is None:
                line += f" {'skipped':>20} | {'-':>21} | {'-':>7} |"
            else:
                line += f" {t:>20.2f} | {mem:>21.0f} | {t / t0:>7.1f} |"
        print(line)
    notes = [f"n={n} {m}: {res[m][2]}" for n, res in rows for m in REFS if res[m][0] is None]
    if notes:
        print("\n" + "\n".join(notes))
    print(f"\n# load average at end {os.getloadavg()[0]:.2f} (the machine may be shared)")


if __name__ == "__main__":
    sys.exit(main())
