#!/usr/bin/python3
"""Heatmap centring (EngineSettings::centre): raw cosine against the frame's mean, on real data.

Two measurements, each run with --centre none and --centre frame side by side:

  points   the 68 Sea-thru survey stills and their CoralNet points (sequence_points.csv). Each
           trial takes one point of a class (Coral or NotCoral, alternating) on one still, cuts the
           128 px patch around it as the exemplar, and computes `reefsearch heatmap --exemplar
           PATCH --image OTHER` on another still. Scored: the ROC AUC of the map's values at the
           other still's points (the exemplar's class against the rest), and the map's spread
           (standard deviation, 5th and 95th percentiles) -- the contrast a fixed colour scale shows.
  suim     `reefsearch eval segment` on the 8 SUIM images with their masks (leave-one-image-out
           exemplars, 1/5/10 shots): mean IoU and pixel accuracy.

Usage: /usr/bin/python3 tests/bench/search/bench_centring.py [--build build] [--data ../shared/data]
           [--trials 60] [--out DIR]
Prints the CPU and a markdown table; writes OUT/centring.json.
"""
import argparse
import collections
import csv
import json
import os
import sys
import tempfile

import cv2
import numpy as np
from sklearn.metrics import roc_auc_score

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from bench_common import cpu, run  # noqa: E402


def cut(img, y, x, s=128):
    p = cv2.copyMakeBorder(img, s, s, s, s, cv2.BORDER_REFLECT)
    return p[y + s - s // 2:y + s + s // 2, x + s - s // 2:x + s + s // 2].copy()  # not a view of the whole image


def points_trials(R, data, trials, tmp):
    seq = os.path.join(data, "seathru_d3", "sequence")
    pts = collections.defaultdict(list)
    for r in csv.DictReader(open(os.path.join(data, "seathru_d3", "sequence_points.csv"))):
        pts[r["image"]].append((int(r["row"]), int(r["col"]), r["label"]))
    images = sorted(pts)
    rng = np.random.default_rng(0)
    res = collections.defaultdict(list)
    for t in range(trials):
        label = ("Coral", "NotCoral")[t % 2]
        ei = int(rng.integers(len(images)))
        qi = (ei + 1 + int(rng.integers(len(images) - 1))) % len(images)
        cand = [(r, c) for r, c, l in pts[images[ei]] if l == label]
        truth = [l == label for _, _, l in pts[images[qi]]]
        if not cand or not (0 < sum(truth) < len(truth)):
            continue
        img = cv2.imread(os.path.join(seq, images[ei]))
        r, c = cand[int(rng.integers(len(cand)))]
        ex = os.path.join(tmp, "exemplar.png")
        cv2.imwrite(ex, cut(img, min(r, img.shape[0] - 1), min(c, img.shape[1] - 1)))
        for centre in ("none", "frame"):
            npy = os.path.join(tmp, "map.npy")
            run([R, "heatmap", "--exemplar", ex, "--image", os.path.join(seq, images[qi]), "--npy", npy,
                 "--centre", centre, "--threads", "2"])
            m = np.load(npy)
            v = [m[min(rr, m.shape[0] - 1), min(cc, m.shape[1] - 1)] for rr, cc, _ in pts[images[qi]]]
            res[centre].append((roc_auc_score(truth, v), float(m.std()), float(np.percentile(m, 5)),
                                float(np.percentile(m, 95))))
    return {k: {"trials": len(v), "auc": float(np.mean([x[0] for x in v])),
                "auc_sem": float(np.std([x[0] for x in v]) / np.sqrt(len(v))),
                "map_std": float(np.mean([x[1] for x in v])), "p5": float(np.mean([x[2] for x in v])),
                "p95": float(np.mean([x[3] for x in v]))} for k, v in res.items()}


def suim(R, data):
    out = {}
    for centre in ("none", "frame"):
        j = json.loads(run([R, "eval", "segment", "--images", os.path.join(data, "suim", "images"), "--masks",
                            os.path.join(data, "suim", "masks"), "--palette", "suim", "--shots", "1,5,10",
                            "--repeats", "5", "--centre", centre, "--json"]))
        rows = j["results"][0]["results"] if "results" in j["results"][0] else j["results"]
        out[centre] = {str(r["shots"]): {"miou": r["mean_iou"]["mean"], "pixel_accuracy": r["pixel_accuracy"]["mean"]}
                       for r in rows}
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default="build")
    ap.add_argument("--data", default="../shared/data")
    ap.add_argument("--trials", type=int, default=60)
    ap.add_argument("--out", default="")
    a = ap.parse_args()
    R = os.path.abspath(os.path.join(a.build, "app", "reefsearch"))
    data = os.path.abspath(a.data)
    if not os.path.isdir(os.path.join(data, "seathru_d3", "sequence")):
        print(f"{data}/seathru_d3/sequence absent: skipped")
        return
    model, flags, n = cpu()
    print(f"CPU: {model}, {n} cores; flags: {flags}")
    out = a.out or tempfile.mkdtemp(prefix="bench_centring_")
    os.makedirs(out, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        pts = points_trials(R, data, a.trials, tmp)
    seg = suim(R, data) if os.path.isdir(os.path.join(data, "suim", "images")) else {}
    print("\n| centre | Sea-thru points AUC (± sem) | map std | p5 | p95 | SUIM mIoU 1/5/10 | SUIM pixel acc. 1/5/10 |")
    print("|---|---|---|---|---|---|---|")
    for c in ("none", "frame"):
        p = pts[c]
        s = seg.get(c, {})
        miou = "/".join(f"{s[k]['miou']:.3f}" for k in ("1", "5", "10")) if s else "-"
        pa = "/".join(f"{s[k]['pixel_accuracy']:.3f}" for k in ("1", "5", "10")) if s else "-"
        print(f"| {c} | {p['auc']:.3f} ± {p['auc_sem']:.3f} ({p['trials']} trials) | {p['map_std']:.3f} | "
              f"{p['p5']:.2f} | {p['p95']:.2f} | {miou} | {pa} |")
    with open(os.path.join(out, "centring.json"), "w") as f:
        json.dump({"cpu": model, "flags": flags, "points": pts, "suim": seg}, f, indent=2)
    print(f"\nwritten {os.path.join(out, 'centring.json')}")


if __name__ == "__main__":
    main()
