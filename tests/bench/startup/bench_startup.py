#!/usr/bin/python3
"""Start-up and whole-process memory of the CLI and the studio (issue 15's start-up and Ward goals).

usage: /usr/bin/python3 tests/bench/startup/bench_startup.py [--build build] [--runs 15] [--ward-n 20000]
           [--ward-d 512] [--skip-ward] [--work DIR]

Each program runs --runs times under /usr/bin/time (wall seconds and peak RSS of the whole
process; the median and the range are printed). In the same run, as references:
  - the sqlite3 shell opening a new database (the floor: one process with SQLite and libc);
  - reefsearch-engine --help, the program every command other than the light ones runs in (all
    of OpenCV's modules used, no LibTorch);
  - an empty C++ program linked with LibTorch and the same OpenCV modules, built here: what every
    command paid at start when the CLI linked LibTorch;
  - describe --backend resnet18 on one 32x32 image: the LibTorch plugin loaded and one forward.
The studio: `reefsearch-studio --screenshot` (offscreen: its window built, shown, grabbed, exit).
Ward: `reefsearch linkage` on ward-n x ward-d float32, a 50-centre Gaussian mixture and a plain
Gaussian, peak RSS of the whole process, heights checked against fastcluster.linkage_vector (the
same Ward heights as scipy's, in O(N d) memory). Prints the CPU with every figure.
"""
import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from bench_common import cpu, remove_project  # noqa: E402


def timed(cmd, env=None):
    """(wall seconds, peak RSS MB) of one run: the wall clock around the process (perf_counter; the
    few hundred microseconds of /usr/bin/time's own start included), peak RSS from /usr/bin/time."""
    t0 = time.perf_counter()
    p = subprocess.run(["/usr/bin/time", "-f", "TIME %e %M"] + cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       text=True, env=env)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(f"failed ({p.returncode}): {' '.join(cmd)}\n{p.stderr[-2000:]}")
    m = re.findall(r"TIME ([\d.]+) (\d+)", p.stderr)[-1]
    return wall, int(m[1]) / 1024.0


def series(name, make_cmd, runs, env=None):
    walls, rss = [], []
    for i in range(runs):
        w, r = timed(make_cmd(i), env)
        walls.append(w)
        rss.append(r)
    return {"name": name, "wall_ms": 1000 * statistics.median(walls), "wall_ms_min": 1000 * min(walls),
            "wall_ms_max": 1000 * max(walls), "rss_mb": statistics.median(rss), "rss_mb_max": max(rss)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default="build")
    ap.add_argument("--runs", type=int, default=15)
    ap.add_argument("--ward-n", type=int, default=20000)
    ap.add_argument("--ward-d", type=int, default=512)
    ap.add_argument("--skip-ward", action="store_true")
    ap.add_argument("--work", default="")
    a = ap.parse_args()
    build = os.path.abspath(a.build)
    R = os.path.join(build, "app", "reefsearch")
    E = os.path.join(build, "app", "reefsearch-engine")
    S = os.path.join(build, "app", "reefsearch-studio")
    work = a.work or tempfile.mkdtemp(prefix="bench_startup_")
    os.makedirs(work, exist_ok=True)
    model, flags, ncpu = cpu()
    print(f"CPU: {model}, {ncpu} cores; flags: {flags}")
    proj = os.path.join(work, "info.reef")
    if not os.path.exists(proj):
        subprocess.run([R, "new", proj], check=True, stdout=subprocess.DEVNULL)
    img = os.path.join(work, "tiny.png")
    import cv2
    cv2.imwrite(img, np.zeros((32, 32, 3), np.uint8))

    def fresh(i):
        p = os.path.join(work, f"new{i}.reef")
        remove_project(p)
        return p

    rows = []
    rows.append(series("sqlite3 shell, new database (floor)", lambda i: ["sqlite3", fresh(i), "PRAGMA user_version=1;"],
                       a.runs))
    rows.append(series("reefsearch --help", lambda i: [R, "--help"], a.runs))
    rows.append(series("reefsearch new", lambda i: [R, "new", fresh(i)], a.runs))
    rows.append(series("reefsearch info", lambda i: [R, "info", proj], a.runs))
    rows.append(series("reefsearch track --help (execs the engine)", lambda i: [R, "track", "--help"], a.runs))
    rows.append(series("reefsearch-engine --help (every command before the split)", lambda i: [E, "--help"], a.runs))
    # What every command paid when the CLI linked LibTorch: an empty program linked the same way.
    hello = os.path.join(work, "hello_torch")
    src = hello + ".cpp"
    with open(src, "w") as f:
        f.write("int main() { return 0; }\n")
    libs = ["-lsqlite3", "-lopencv_core", "-lopencv_imgproc", "-lopencv_imgcodecs", "-lopencv_videoio",
            "-lopencv_features2d", "-lopencv_calib3d", "-ltorch_cpu", "-lc10"]
    if subprocess.run(["c++", src, "-o", hello, "-Wl,--no-as-needed"] + libs, stderr=subprocess.DEVNULL).returncode == 0:
        rows.append(series("an empty program linked with LibTorch + those OpenCV modules (the CLI before)",
                           lambda i: [hello], a.runs))
    plugin = os.path.join(build, "lib", "libreefsearch-torch.so")
    if os.path.exists(plugin):
        rows.append(series("describe --backend resnet18, one 32x32 image (LibTorch loaded)",
                           lambda i: [R, "describe", img, "--backend", "resnet18", "--out", os.path.join(work, "d.npy")],
                           max(3, a.runs // 3)))
    if os.path.exists(S):
        env = dict(os.environ, QT_QPA_PLATFORM="offscreen")
        rows.append(series("reefsearch-studio --screenshot (window built, shown, grabbed)",
                           lambda i: [S, "--screenshot", os.path.join(work, "s.png")], max(3, a.runs // 3), env))
    print("\n| program | wall ms, median (min-max) | peak RSS MB, median (max) |")
    print("|---|---|---|")
    for r in rows:
        print(f"| {r['name']} | {r['wall_ms']:.1f} ({r['wall_ms_min']:.0f}-{r['wall_ms_max']:.0f}) | "
              f"{r['rss_mb']:.1f} ({r['rss_mb_max']:.1f}) |")

    if a.skip_ward:
        return
    import fastcluster
    n, d = a.ward_n, a.ward_d
    rng = np.random.default_rng(1)
    sets = {
        "50-centre mixture": rng.normal(0, 2, (50, d))[rng.integers(0, 50, n)] + rng.normal(size=(n, d)),
        "plain Gaussian": rng.normal(size=(n, d)),
    }
    print(f"\n| reefsearch linkage, {n} x {d} float32 | wall s | peak RSS MB | max rel. height diff. vs fastcluster |")
    print("|---|---|---|---|")
    for name, X in sets.items():
        X = X.astype(np.float32)
        x = os.path.join(work, "X.npy")
        z = os.path.join(work, "Z.npy")
        np.save(x, X)
        w, rss = timed([R, "linkage", x, "--out", z])
        Z = np.load(z)
        ref = fastcluster.linkage_vector(X.astype(np.float64), method="ward")
        diff = np.max(np.abs(np.sort(Z[:, 2]) - np.sort(ref[:, 2])) / np.maximum(np.sort(ref[:, 2]), 1e-12))
        print(f"| {name} | {w:.1f} | {rss:.0f} | {diff:.1e} |")


if __name__ == "__main__":
    main()
