#!/usr/bin/python3
"""Would a richer classic descriptor help? (issue 14: "measure a richer classic descriptor")

The candidates add blocks to classic-v1's 48 values per 32x32 cell. classic-v1 comes from
`reefsearch describe` (the product's code); each added block is computed here with OpenCV and
numpy on the same 128x128 patches, cell by cell, normalised as classic-v1's blocks are
(square-rooted shares, so each block has unit-or-less norm):

  hue24   chroma-weighted hue histogram, 24 bins (finer colour; classic-v1 has 12)
  Lhist8  lightness histogram, 8 bins
  ab16    joint a*b* histogram, 4 x 4 bins over [-40, 40]
  lbp4    LBP riu2 at radius 4 (coarser texture)
  lbph1   LBP riu2 at radius 1 on the half-resolution image (multi-scale texture)
  lbph2   the same at radius 2
  ori2    gradient orientations after a sigma-2 blur
  log3    Laplacian-of-Gaussian energy at sigma 1, 2, 4

Each candidate is scored with the paper's rule (mean cosine to N random exemplars per class;
queries never share a group with an exemplar; 10 repeats) under three input transforms:
raw, centred (minus the set's per-channel mean) and standardised (also divided by the std).
Sets (from ../shared/data; skipped when absent):
  seathru  seathru_d3/patches/test (112 px patches resized to 128), groups = patches
  points   40 CoralNet points per Sea-thru survey still, 128 px patches cut around them, groups = stills
  suim     the 8 SUIM images: up to 40 points per mask class whose 64 px surround is >= 80% that class,
           groups = points (8 images are too few for image groups)

Usage: /usr/bin/python3 tests/bench/embed/bench_descriptor_candidates.py [--build build] [--data ../shared/data]
Prints the CPU and a table of 1-shot / 5-shot accuracy per set, candidate and transform.
"""
import argparse
import collections
import csv
import glob
import os
import subprocess
import sys
import tempfile

import cv2
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from bench_common import cpu, fewshot  # noqa: E402

CS = 32


def cut(img, y, x, s=128):
    p = cv2.copyMakeBorder(img, s, s, s, s, cv2.BORDER_REFLECT)
    return p[y + s - s // 2:y + s + s // 2, x + s - s // 2:x + s + s // 2].copy()  # not a view of the whole image


def load_sets(data, rng):
    out = {}
    root = os.path.join(data, "seathru_d3", "patches", "test")
    if os.path.isdir(root):
        P, Y = [], []
        for k, c in enumerate(sorted(os.listdir(root))):
            for f in sorted(os.listdir(os.path.join(root, c))):
                P.append(cv2.resize(cv2.imread(os.path.join(root, c, f)), (128, 128), interpolation=cv2.INTER_AREA))
                Y.append(k)
        out["seathru"] = (P, np.array(Y), np.arange(len(Y)))
    pcsv = os.path.join(data, "seathru_d3", "sequence_points.csv")
    if os.path.isfile(pcsv):
        pts = collections.defaultdict(list)
        for r in csv.DictReader(open(pcsv)):
            pts[r["image"]].append((int(r["row"]), int(r["col"]), r["label"]))
        labels = sorted({l for v in pts.values() for _, _, l in v})
        P, Y, G = [], [], []
        for gi, (im, v) in enumerate(sorted(pts.items())):
            img = cv2.imread(os.path.join(data, "seathru_d3", "sequence", im))
            for j in rng.choice(len(v), min(40, len(v)), replace=False):
                y, x, l = v[j]
                P.append(cut(img, min(y, img.shape[0] - 1), min(x, img.shape[1] - 1)))
                Y.append(labels.index(l))
                G.append(gi)
        out["points"] = (P, np.array(Y), np.array(G))
    sdir = os.path.join(data, "suim", "images")
    if os.path.isdir(sdir):
        P, Y = [], []
        for f in sorted(os.listdir(sdir)):
            img = cv2.imread(os.path.join(sdir, f))
            m = cv2.imread(glob.glob(os.path.join(data, "suim", "masks", os.path.splitext(f)[0] + ".*"))[0])
            m = cv2.resize(m, (img.shape[1], img.shape[0]), interpolation=cv2.INTER_NEAREST)
            code = ((m[:, :, 2] > 127) * 4 + (m[:, :, 1] > 127) * 2 + (m[:, :, 0] > 127)).astype(int)
            for c in np.unique(code):
                ys, xs = np.where(code == c)
                n = 0
                for j in rng.choice(len(ys), min(400, len(ys)), replace=False):
                    y, x = ys[j], xs[j]
                    if (code[max(0, y - 32):y + 32, max(0, x - 32):x + 32] == c).mean() < 0.8:
                        continue
                    P.append(cut(img, y, x))
                    Y.append(c)
                    n += 1
                    if n >= 40:
                        break
        out["suim"] = (P, np.array(Y), np.arange(len(Y)))
    return out


def classic_v1(R, patches, tmp):
    files = []
    for i, p in enumerate(patches):
        files.append(os.path.join(tmp, f"{i:05d}.png"))
        cv2.imwrite(files[-1], p)
    arrs = []
    for i in range(0, len(files), 500):
        npy = os.path.join(tmp, "d.npy")
        subprocess.run([R, "describe", *files[i:i + 500], "--out", npy], check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)
        arrs.append(np.load(npy))
    for f in files:
        os.remove(f)
    return np.concatenate(arrs)


def cellsum(a, cs=CS):
    if a.ndim == 2:
        a = a[..., None]
    H, W, K = a.shape
    return a.reshape(H // cs, cs, W // cs, cs, K).sum((1, 3))


def softhist(v, w, n, lo, hi, circ=False):
    pos = (v - lo) / (hi - lo) * n - 0.5
    f = np.floor(pos)
    i0 = f.astype(int)
    fr = pos - f
    out = np.zeros(v.shape + (n,), np.float32)
    a, b = (i0 % n, (i0 + 1) % n) if circ else (np.clip(i0, 0, n - 1), np.clip(i0 + 1, 0, n - 1))
    idx = np.indices(v.shape)
    np.add.at(out, (*idx, a), w * (1 - fr))
    np.add.at(out, (*idx, b), w * fr)
    return out


def _riu2(p):
    bits = [(p >> i) & 1 for i in range(8)]
    transitions = sum(bits[i] != bits[(i + 1) % 8] for i in range(8))
    return sum(bits) if transitions <= 2 else 9


RIU = np.array([_riu2(p) for p in range(256)])


def lbp(g8, r):
    p = cv2.copyMakeBorder(g8, r, r, r, r, cv2.BORDER_REPLICATE).astype(int)
    H, W = g8.shape
    c = g8.astype(int) + 3
    code = np.zeros((H, W), int)
    for k, (dy, dx) in enumerate([(-r, -r), (-r, 0), (-r, r), (0, r), (r, r), (r, 0), (r, -r), (0, -r)]):
        code |= (p[r + dy:r + dy + H, r + dx:r + dx + W] >= c).astype(int) << k
    return np.eye(10, dtype=np.float32)[RIU[code]]


def extra_blocks(bgr):
    f = bgr.astype(np.float32) / 255
    lab = cv2.cvtColor(f, cv2.COLOR_BGR2Lab)
    L, A, B = lab[..., 0], lab[..., 1], lab[..., 2]
    chroma = np.sqrt(A ** 2 + B ** 2)
    hue = np.arctan2(B, A) % (2 * np.pi)
    npx = CS * CS
    out = {}
    out["hue24"] = np.sqrt(cellsum(softhist(hue, chroma, 24, 0, 2 * np.pi, True)) / (cellsum(chroma) + 2 * npx))
    out["Lhist8"] = np.sqrt(cellsum(softhist(L, np.ones_like(L), 8, 0, 100)) / npx)
    ab = (softhist(np.clip(A, -40, 40), np.ones_like(A), 4, -40, 40)[..., :, None]
          * softhist(np.clip(B, -40, 40), np.ones_like(B), 4, -40, 40)[..., None, :])
    out["ab16"] = np.sqrt(cellsum(ab.reshape(*A.shape, 16)) / npx)
    g8 = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    out["lbp4"] = np.sqrt(cellsum(lbp(g8, 4)) / npx)
    half = cv2.resize(g8, (g8.shape[1] // 2, g8.shape[0] // 2), interpolation=cv2.INTER_AREA)
    out["lbph1"] = np.sqrt(cellsum(lbp(half, 1), CS // 2) / (npx / 4))
    out["lbph2"] = np.sqrt(cellsum(lbp(half, 2), CS // 2) / (npx / 4))
    g = g8.astype(np.float32) / 255
    s2 = cv2.GaussianBlur(g, (0, 0), 2.0)
    gx = cv2.Sobel(s2, cv2.CV_32F, 1, 0, ksize=3) / 8
    gy = cv2.Sobel(s2, cv2.CV_32F, 0, 1, ksize=3) / 8
    mag = np.sqrt(gx ** 2 + gy ** 2)
    ori = np.arctan2(gy, gx) % np.pi
    out["ori2"] = np.sqrt(cellsum(softhist(ori, mag, 8, 0, np.pi, True)) / (cellsum(mag) + 0.02 * npx))
    e = []
    for s in (1, 2, 4):
        lg = cv2.Laplacian(cv2.GaussianBlur(g, (0, 0), s), cv2.CV_32F) * s * s
        e.append(np.log1p(20 * cellsum(np.abs(lg)) / npx))
    out["log3"] = np.concatenate(e, -1)
    return {k: v.transpose(2, 0, 1).astype(np.float32) for k, v in out.items()}


def scores(X, Y, G):
    mu = X.mean((0, 2, 3), keepdims=True)
    sd = X.std((0, 2, 3), keepdims=True) + 1e-6
    out = {}
    for name, Z in (("raw", X), ("centred", X - mu), ("standardised", (X - mu) / sd)):
        Z = Z.reshape(len(Z), -1)
        out[name] = (fewshot(Z, Y, G, 1)[0], fewshot(Z, Y, G, 5)[0])
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default="build")
    ap.add_argument("--data", default="../shared/data")
    a = ap.parse_args()
    R = os.path.abspath(os.path.join(a.build, "app", "reefsearch"))
    data = os.path.abspath(a.data)
    sets = load_sets(data, np.random.default_rng(0))
    if not sets:
        print(f"no data under {data}: skipped")
        return
    model, flags, n = cpu()
    print(f"CPU: {model}, {n} cores; flags: {flags}")
    print("\n| set | candidate | channels | raw 1/5-shot | centred 1/5-shot | standardised 1/5-shot |")
    print("|---|---|---|---|---|---|")
    for name, (P, Y, G) in sets.items():
        with tempfile.TemporaryDirectory() as tmp:
            X = classic_v1(R, P, tmp)
        blocks = [extra_blocks(p) for p in P]
        F = {k: np.stack([b[k] for b in blocks]) for k in blocks[0]}
        cands = [("classic-v1", X)] + [("+" + k, np.concatenate([X, v], 1)) for k, v in F.items()]
        cands.append(("+all", np.concatenate([X] + list(F.values()), 1)))
        for cname, Z in cands:
            s = scores(Z, Y, G)
            cells = " | ".join(f"{s[t][0]:.3f} / {s[t][1]:.3f}" for t in ("raw", "centred", "standardised"))
            print(f"| {name} ({len(Y)}) | {cname} | {Z.shape[1]} | {cells} |", flush=True)


if __name__ == "__main__":
    main()
