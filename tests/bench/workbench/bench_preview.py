#!/usr/bin/python3
"""The live preview reading ahead (issue 15: the preview overlaps its stages), on real footage.

usage: /usr/bin/python3 tests/bench/workbench/bench_preview.py [--build build] [--data ../shared/data]
           [--exemplars 10] [--frames 60] [--rounds 3] [--work DIR]

On ../shared/data/brackish/crab_test.mp4 (1920x1080) and, made here, the same clip shrunk to 640x360:
a project with --exemplars boxes cut from its frames (classic backend), then bench_preview steps the
preview's worker through --frames frames, each asked for when the last came back, with reading ahead
on and off (alternately, --rounds times), and runs the bare loop beside them in the same process
(VideoFrameReader::read + SearchEngine::heatmap, the stages one after the other). Reference in this
script: bare OpenCV decode of the same frames (cv2.VideoCapture.read, 1 thread). Prints the CPU.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from bench_common import cpu, exemplar_project  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default="build")
    ap.add_argument("--data", default="../shared/data")
    ap.add_argument("--exemplars", type=int, default=10)
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--work", default="")
    a = ap.parse_args()
    R = os.path.abspath(os.path.join(a.build, "app", "reefsearch"))
    B = os.path.abspath(os.path.join(a.build, "tests", "bench", "workbench", "bench_preview"))
    V = os.path.join(os.path.abspath(a.data), "brackish", "crab_test.mp4")
    if not os.path.exists(V):
        print(f"{V} absent: skipped")
        return
    import cv2
    work = a.work or tempfile.mkdtemp(prefix="bench_preview_")
    model, flags, ncpu = cpu()
    print(f"CPU: {model}, {ncpu} cores; flags: {flags}")
    small = os.path.join(work, "crab_640.avi")
    cap = cv2.VideoCapture(V)
    out = cv2.VideoWriter(small, cv2.VideoWriter_fourcc(*"MJPG"), cap.get(cv2.CAP_PROP_FPS) or 25, (640, 360))
    for _ in range(a.frames + 2):
        ok, f = cap.read()
        if not ok:
            break
        out.write(cv2.resize(f, (640, 360), interpolation=cv2.INTER_AREA))
    out.release()
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen")
    print(f"\n{a.exemplars} exemplars, classic backend; {a.frames} frames stepped one by one; median of {a.rounds} rounds")
    print("| video | bare OpenCV decode | bare loop (decode → heatmap) | worker, no read-ahead | worker, read-ahead | "
          "read-ahead / no read-ahead | frames read ahead | worker stages (mean ms) |")
    print("|---|---|---|---|---|---|---|---|")
    for label, video, w in (("crab_test.mp4 1920x1080", V, 1920), ("crab_640.avi 640x360", small, 640)):
        proj = os.path.join(work, f"p{w}.reef")
        exemplar_project(R, proj, video, a.exemplars, lambda k: 1 + k % a.frames, scale=w / 1920)
        cv2.setNumThreads(1)
        cap = cv2.VideoCapture(video)
        t0 = time.perf_counter()
        n = 0
        for _ in range(a.frames):
            ok, _f = cap.read()
            if not ok:
                break
            n += 1
        ref = 1000 * (time.perf_counter() - t0) / max(1, n)
        r = json.loads(subprocess.run([B, proj, "crab", video, "--frames", str(a.frames), "--rounds", str(a.rounds)],
                                      check=True, stdout=subprocess.PIPE, text=True, env=env).stdout)
        st = r["stages"]
        stages = ", ".join(f"{k[:-3]} {st[k]:.1f}" for k in ("decode_ms", "fit_ms", "descriptor_ms", "sliding_ms",
                                                              "fusion_ms", "upsample_ms"))
        print(f"| {label} | {ref:.1f} ms | {r['bare_loop_ms']:.1f} ms | {r['no_read_ahead_ms']:.1f} ms | "
              f"{r['read_ahead_ms']:.1f} ms | {r['read_ahead_ms'] / r['no_read_ahead_ms']:.2f} | "
              f"{r['read_ahead_frames']} of {a.frames - 1} | {stages} |")


if __name__ == "__main__":
    main()
