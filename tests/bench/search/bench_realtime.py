#!/usr/bin/python3
"""The classic backend end to end on real 1080p footage (issue 15's classic heatmap goal).

usage: /usr/bin/python3 tests/bench/search/bench_realtime.py [--build build] [--data ../shared/data]
           [--exemplars 10] [--work DIR]

On ../shared/data/brackish/crab_test.mp4 (1920x1080, 231 frames): a project with --exemplars boxes
cut from its frames, a dive pack (classic), then in one run
  steer     `reefsearch steer PACK --video V --hold 0.001` (every frame evaluated: decode, fit,
            descriptor, sliding, fusion, upsample to 1920x1080), mean ms per stage, whole-run Hz;
  heatmap   `reefsearch heatmap --repeat 20` on frame 0 saved as PNG (PNG decode included);
each with the allocator kept (the default, core/util/memory.h) and with REEF_KEEP_FREED_MEMORY=0
(glibc's defaults: what every per-frame path did before). Reference, bare OpenCV in this process:
VideoCapture decode of the same clip, cv2.resize to 512x288 (INTER_AREA), and cv2.resize of a
16x16 float map to 1920x1080 (INTER_LINEAR) per frame. Prints the CPU with every figure.
"""
import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from bench_common import cpu, exemplar_project, run_json  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default="build")
    ap.add_argument("--data", default="../shared/data")
    ap.add_argument("--exemplars", type=int, default=10)
    ap.add_argument("--work", default="")
    a = ap.parse_args()
    R = os.path.abspath(os.path.join(a.build, "app", "reefsearch"))
    V = os.path.join(os.path.abspath(a.data), "brackish", "crab_test.mp4")
    if not os.path.exists(V):
        print(f"{V} absent: skipped")
        return
    import cv2
    import numpy as np
    work = a.work or tempfile.mkdtemp(prefix="bench_realtime_")
    model, flags, ncpu = cpu()
    print(f"CPU: {model}, {ncpu} cores; flags: {flags}")
    proj = os.path.join(work, "p.reef")
    exemplar_project(R, proj, V, a.exemplars, lambda k: 10 + 20 * k)
    pack = os.path.join(work, "crab.pack")
    subprocess.run([R, "pack", proj, "--search", "crab", "--out", pack], check=True, stdout=subprocess.DEVNULL)
    cap = cv2.VideoCapture(V)
    ok, frame0 = cap.read()
    png = os.path.join(work, "frame0.png")
    cv2.imwrite(png, frame0)
    exdir = os.path.join(work, "ex")
    os.makedirs(exdir, exist_ok=True)

    # Bare OpenCV in this process.
    cv2.setNumThreads(1)
    cap = cv2.VideoCapture(V)
    dec, fit, up, n = [], [], [], 0
    small = np.random.default_rng(1).random((16, 16)).astype(np.float32)
    while True:
        t0 = time.perf_counter()
        ok, f = cap.read()
        t1 = time.perf_counter()
        if not ok:
            break
        cv2.resize(f, (512, 288), interpolation=cv2.INTER_AREA)
        t2 = time.perf_counter()
        cv2.resize(small, (1920, 1080), interpolation=cv2.INTER_LINEAR)
        t3 = time.perf_counter()
        dec.append(t1 - t0)
        fit.append(t2 - t1)
        up.append(t3 - t2)
        n += 1
    ref = {"decode_ms": 1000 * statistics.mean(dec), "fit_ms": 1000 * statistics.mean(fit),
           "upsample_ms": 1000 * statistics.mean(up)}
    print(f"\nbare OpenCV (1 thread), {n} frames of 1920x1080: decode {ref['decode_ms']:.2f} ms, resize to 512x288 "
          f"{ref['fit_ms']:.2f} ms, resize of a 16x16 float map to 1920x1080 {ref['upsample_ms']:.2f} ms")

    print(f"\n| path ({a.exemplars} exemplars, classic) | allocator | decode | fit | descriptor | sliding | fusion | "
          f"upsample | total ms | Hz |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for label, env in (("kept (default)", None), ("glibc defaults", dict(os.environ, REEF_KEEP_FREED_MEMORY="0"))):
        t0 = time.perf_counter()
        j = run_json([R, "steer", pack, "--video", V, "--hold", "0.001", "--json"], env)
        wall = time.perf_counter() - t0
        m = j["mean_ms"]
        print(f"| steer, 1080p video, mean of {j['evaluated']} frames | {label} | {m['decode_ms']:.2f} | {m['fit_ms']:.2f} | "
              f"{m['descriptor_ms']:.2f} | {m['sliding_ms']:.2f} | {m['fusion_ms']:.2f} | {m['upsample_ms']:.2f} | "
              f"{m['total_ms']:.2f} | {j['frames'] / j['seconds']:.1f} (process {j['frames'] / wall:.1f}) |")
        j = run_json([R, "heatmap", "--project", proj, "--search", "crab", "--image", png, "--repeat", "20", "--json"], env)
        m = j["median_ms"]
        print(f"| heatmap, 1080p PNG, median of 20 | {label} | {m['decode_ms']:.2f} | {m['fit_ms']:.2f} | "
              f"{m['descriptor_ms']:.2f} | {m['sliding_ms']:.2f} | {m['fusion_ms']:.2f} | {m['upsample_ms']:.2f} | "
              f"{m['total_ms']:.2f} | {j['hz']:.1f} |")


if __name__ == "__main__":
    main()
