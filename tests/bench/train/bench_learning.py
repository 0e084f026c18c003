#!/usr/bin/python3
"""Does the operator learn from what the scientist teaches it? (issue 14's goals)

For each real reef set, in one run:
  untrained  the classic-v1 operator, `reefsearch eval classify` on the test side;
  LDA        the bar to beat: scikit-learn StandardScaler + shrinkage LDA (solver 'eigen',
             shrinkage 'auto') fitted on the classic descriptors of the training side, the test
             descriptors projected, then the paper's rule (mean cosine to N random exemplars per
             class, every other patch a query, 10 repeats) in numpy;
  trained    `reefsearch import` of the training side, `reefsearch train --mode weak` (defaults:
             the classic head), `reefsearch eval classify --model` on the test side.

eval classify draws its exemplars with its own generator and the LDA rows use numpy's, so the
first table compares untrained and trained on the same draws but LDA on others. A second table
scores all three on the same draws: the test side described by the classic backend, the LDA and
`reefsearch describe --model PROJECT:MODEL` (the trained operator as eval classify computes it),
each through bench_common's rule with one seed, and the differences taken per repeat.

Sets (from ../shared/data, skipped when absent):
  seathru    seathru_d3/patches/train -> patches/test (ImageFolders).
  points     the 68 Sea-thru survey stills with their CoralNet point export: the CSV rows of the
             first half of the images are imported with --coralnet (patches cut around the points);
             the second half's points are cut into an ImageFolder (the same 128 px patches) and
             evaluated with --group-by the image, so no query shares an image with an exemplar.
             A held-out-quadrats reef: no image is on both sides.
  suim       the 8 SUIM images (other reefs, wrecks and divers, another camera): up to 40 points per
             mask class and image whose 64 px surround is >= 80% that class (--seed), written as a
             CoralNet export; the images at even positions (sorted) are imported with --coralnet,
             the other four's points (classes the training side has) are cut into an ImageFolder
             and evaluated with --group-by a 160 px tile of the image (four test images are too few
             groups for eval classify's exclusion at 5 shots). A reef unlike Sea-thru.
  points-swap, suim-swap  the same sets with the two sides exchanged: a second held-out split of each.
  points-rN, suim-rN      the same sets with a random half of the images imported (numpy's
             default_rng(N) permutation) and the other half evaluated: more held-out splits.

Usage: /usr/bin/python3 tests/bench/train/bench_learning.py [--build build] [--data ../shared/data]
           [--sets seathru,points] [--out DIR] [--seed S] [--paired-repeats N]
           [--train-args="--head-widths 512,256 ..."]
Prints the CPU, a markdown table (mean +- std over repeats) and writes OUT/learning.json.
"""
import argparse
import csv
import json
import os
import re
import shlex
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from bench_common import cpu, fewshot, fewshot_runs  # noqa: E402



def run(cmd, **kw):
    t = time.time()
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)
    if p.returncode != 0:
        sys.exit(f"failed ({p.returncode}): {' '.join(cmd)}\n{p.stderr[-2000:]}")
    return p.stdout, time.time() - t


def eval_classify(R, patches, extra, group_by=None):
    cmd = [R, "eval", "classify", "--patches", patches, "--shots", "1,5,10", "--repeats", "10", "--json"] + extra
    if group_by:
        cmd += ["--group-by", group_by]
    out, _ = run(cmd)
    j = json.loads(out)
    rows = j["results"][0]["results"] if "results" in j and isinstance(j["results"][0], dict) and "results" in j["results"][0] else j["results"]
    res = {}
    for r in rows:
        res[r["shots"]] = (r["accuracy"]["mean"], r["accuracy"]["std"])
    return res


def list_folder(root):
    classes = sorted(d for d in os.listdir(root) if os.path.isdir(os.path.join(root, d)))
    paths, labels = [], []
    for k, c in enumerate(classes):
        for f in sorted(os.listdir(os.path.join(root, c))):
            if f.lower().endswith((".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff")):
                paths.append(os.path.join(root, c, f))
                labels.append(k)
    return paths, np.array(labels), classes


def describe(R, paths, tmp, descriptor=("--backend", "classic")):
    """The 128 px descriptors of paths, flattened; descriptor: the backend, or --model PROJECT:NAME."""
    arrs = []
    for i in range(0, len(paths), 500):
        out = os.path.join(tmp, "d.npy")
        run([R, "describe", *paths[i:i + 500], "--out", out, "--size", "128", *descriptor])
        arrs.append(np.load(out))
    X = np.concatenate(arrs)
    return X.reshape(len(X), -1)


def lda_reference(R, train_dir, test_dir, tmp, test_groups=None):
    """The LDA bar: ({shots: (mean, std)}, the test side (paths, labels, groups, classic and LDA
    descriptors)) for the paired scores."""
    from sklearn.discriminant_analysis import LinearDiscriminantAnalysis
    from sklearn.preprocessing import StandardScaler
    ptr, ytr, ctr = list_folder(train_dir)
    pte, yte, cte = list_folder(test_dir)
    assert ctr == cte or set(cte) <= set(ctr), (ctr, cte)
    yte = np.array([ctr.index(cte[k]) for k in yte])
    Xtr, Xte = describe(R, ptr, tmp), describe(R, pte, tmp)
    sc = StandardScaler().fit(Xtr)
    lda = LinearDiscriminantAnalysis(solver="eigen", shrinkage="auto").fit(sc.transform(Xtr), ytr)
    Ete = lda.transform(sc.transform(Xte))
    g = np.arange(len(yte)) if test_groups is None else np.array([test_groups(p) for p in pte])
    test = {"paths": pte, "y": yte, "groups": g, "classic": Xte, "lda": Ete}
    return {s: fewshot(Ete, yte, g, s) for s in (1, 5, 10)}, test


def paired(test, trained, shots=(1, 5, 10), repeats=10):
    """The classic, LDA and trained descriptors of the test side scored by bench_common's rule on the
    same exemplar draws: {shots: {what: (mean, std)}} with the per-repeat differences."""
    out = {}
    for s in shots:
        u, l, t = (fewshot_runs(E, test["y"], test["groups"], s, repeats) for E in (test["classic"], test["lda"], trained))
        out[s] = {"untrained": (u.mean(), u.std()), "lda": (l.mean(), l.std()), "trained": (t.mean(), t.std()),
                  "trained-untrained": ((t - u).mean(), (t - u).std()), "trained-lda": ((t - l).mean(), (t - l).std()),
                  "repeats_trained_below_lda": int((t < l).sum())}
    return out


def train_project(R, tmp, import_args, seed, train_args=()):
    proj = os.path.join(tmp, "p.reef")
    if os.path.exists(proj):
        os.remove(proj)
    run([R, "new", proj])
    out, t_import = run([R, "import", proj, *import_args, "--json"])
    imp = json.loads(out)
    out, t_train = run([R, "train", proj, "--mode", "weak", "--seed", str(seed), *train_args, "--json"])
    tr = json.loads(out)
    return proj, imp, tr, t_import, t_train


def cut_points(rows, images_dir, out_dir, size=128, tile=0):
    """Cuts a size-px patch around every row's point into out_dir/<Label>/<image>__<i>.png; with tile,
    the group part of the name is <image>_t<row/tile><col/tile>, a tile of the image."""
    import cv2
    half = size // 2
    n = 0
    cache = {}
    for i, r in enumerate(rows):
        name = r["Name"]
        if name not in cache:
            cache = {name: cv2.imread(os.path.join(images_dir, name))}
        im = cache[name]
        y, x = int(r["Row"]), int(r["Column"])
        if y < half or x < half or y + half > im.shape[0] or x + half > im.shape[1]:
            continue
        d = os.path.join(out_dir, r["Label"])
        os.makedirs(d, exist_ok=True)
        group = os.path.splitext(name)[0].rstrip("_") + (f"_t{y // tile}x{x // tile}" if tile else "")
        cv2.imwrite(os.path.join(d, f"{group}__{i}.png"), im[y - half:y + half, x - half:x + half])
        n += 1
    return n


SUIM_CLASSES = {0: "water", 1: "diver", 2: "plant", 3: "wreck", 4: "robot", 5: "reef", 6: "fish", 7: "rock"}


def suim_points(data, seed=1):
    """Rows (Name, Row, Column, Label) of points well inside one SUIM mask class."""
    import cv2
    import glob
    rng = np.random.default_rng(seed)
    sdir = os.path.join(data, "suim", "images")
    rows = []
    for f in sorted(os.listdir(sdir)):
        img = cv2.imread(os.path.join(sdir, f))
        m = cv2.imread(glob.glob(os.path.join(data, "suim", "masks", os.path.splitext(f)[0] + ".*"))[0])
        m = cv2.resize(m, (img.shape[1], img.shape[0]), interpolation=cv2.INTER_NEAREST)
        code = ((m[:, :, 2] > 127) * 4 + (m[:, :, 1] > 127) * 2 + (m[:, :, 0] > 127)).astype(int)
        h, w = code.shape
        for c in np.unique(code):
            ys, xs = np.where(code == c)
            n = 0
            for j in rng.choice(len(ys), min(400, len(ys)), replace=False):
                y, x = int(ys[j]), int(xs[j])
                if y < 64 or x < 64 or y + 64 > h or x + 64 > w:
                    continue
                if (code[y - 32:y + 32, x - 32:x + 32] == c).mean() < 0.8:
                    continue
                rows.append({"Name": f, "Row": str(y), "Column": str(x), "Label": SUIM_CLASSES[int(c)]})
                n += 1
                if n >= 40:
                    break
    return rows


def write_points(rows, path):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["Name", "Row", "Column", "Label"])
        for r in rows:
            w.writerow([r["Name"], r["Row"], r["Column"], r["Label"]])


def make_set(name, data, tmp, seed=1):
    """One real set: (train_dir, test_dir, import_args, group_by, groups), the patches cut into tmp
    where needed; None (said on stdout) when its data is absent. "points-swap" and "suim-swap" are
    the same sets with the two sides exchanged (the other images imported, the first ones evaluated)."""
    swap = name.endswith("-swap")
    name = name[:-len("-swap")] if swap else name
    m = re.fullmatch(r"(points|suim)-r(\d+)", name)
    part = int(m.group(2)) if m else None  # a random half of the images, drawn with this seed
    name = m.group(1) if m else name

    def first_half(images):
        if part is not None:
            order = np.random.default_rng(part).permutation(len(images))
            return set(images[k] for k in order[: len(images) // 2])
        if name == "points":
            return set(images[len(images) // 2:] if swap else images[: len(images) // 2])
        return set(images[1::2] if swap else images[0::2])
    if name == "seathru" and not swap:
        base = os.path.join(data, "seathru_d3", "patches")
        if not os.path.isdir(base):
            print(f"{name}: {base} absent, skipped")
            return None
        train_dir, test_dir = os.path.join(base, "train"), os.path.join(base, "test")
        import_args = ["--imagefolder", train_dir]
        group_by, groups = None, None
    elif name == "points":
        seq = os.path.join(data, "seathru_d3", "sequence")
        csv_path = os.path.join(data, "seathru_d3", "sequence_annotations_coralnet.csv")
        if not os.path.isfile(csv_path):
            print(f"{name}: {csv_path} absent, skipped")
            return None
        rows = list(csv.DictReader(open(csv_path)))
        images = sorted(set(r["Name"] for r in rows))
        first = first_half(images)
        train_csv = os.path.join(tmp, "train_points.csv")
        write_points([r for r in rows if r["Name"] in first], train_csv)
        train_dir, test_dir = os.path.join(tmp, "train_patches"), os.path.join(tmp, "test_patches")
        if not os.path.isdir(test_dir):
            cut_points([r for r in rows if r["Name"] in first], seq, train_dir)
            cut_points([r for r in rows if r["Name"] not in first], seq, test_dir)
        import_args = ["--coralnet", train_csv, "--images", seq]
        group_by = r"^[^/]+/(.+)__"
        groups = lambda p: os.path.basename(p).split("__")[0]
    elif name == "suim":
        sdir = os.path.join(data, "suim", "images")
        if not os.path.isdir(sdir):
            print(f"{name}: {sdir} absent, skipped")
            return None
        rows = suim_points(data, seed)
        images = sorted(set(r["Name"] for r in rows))
        first = first_half(images)
        train_rows = [r for r in rows if r["Name"] in first]
        kept = set(r["Label"] for r in train_rows)
        test_rows = [r for r in rows if r["Name"] not in first and r["Label"] in kept]
        train_csv = os.path.join(tmp, "train_points.csv")
        write_points(train_rows, train_csv)
        train_dir, test_dir = os.path.join(tmp, "train_patches"), os.path.join(tmp, "test_patches")
        if not os.path.isdir(test_dir):
            cut_points(train_rows, sdir, train_dir, tile=160)
            cut_points(test_rows, sdir, test_dir, tile=160)
        import_args = ["--coralnet", train_csv, "--images", sdir]
        group_by = r"^[^/]+/(.+)__"
        groups = lambda p: os.path.basename(p).split("__")[0]
    else:
        sys.exit(f"unknown set {name}")
    return train_dir, test_dir, import_args, group_by, groups


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default="build")
    ap.add_argument("--data", default="../shared/data")
    ap.add_argument("--sets", default="seathru,points")
    ap.add_argument("--out", default="")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--paired-repeats", type=int, default=100,
                    help="exemplar draws of the same-draws table (the first table keeps eval classify's 10)")
    ap.add_argument("--train-args", default="", help="more `reefsearch train` options, shell-quoted; write --train-args=\"--augment\" when they start with a dash")
    a = ap.parse_args()
    R = os.path.abspath(os.path.join(a.build, "app", "reefsearch"))
    data = os.path.abspath(a.data)
    model, flags, ncpu = cpu()
    print(f"CPU: {model}, {ncpu} cores; flags: {flags}")
    results = {"cpu": model, "flags": flags, "cores": ncpu, "train_args": a.train_args, "sets": {}}
    tmp_root = a.out or tempfile.mkdtemp(prefix="bench_learning_")
    os.makedirs(tmp_root, exist_ok=True)
    for name in a.sets.split(","):
        tmp = os.path.join(tmp_root, name)
        os.makedirs(tmp, exist_ok=True)
        made = make_set(name, data, tmp, a.seed)
        if made is None:
            continue
        train_dir, test_dir, import_args, group_by, groups = made
        t0 = time.time()
        untrained = eval_classify(R, test_dir, [], group_by)
        lda, test = lda_reference(R, train_dir, test_dir, tmp, groups)
        proj, imp, tr, t_import, t_train = train_project(R, tmp, import_args, a.seed, shlex.split(a.train_args))
        trained = eval_classify(R, test_dir, ["--model", proj + ":" + tr["model"]], group_by)
        same = paired(test, describe(R, test["paths"], tmp, ("--model", proj + ":" + tr["model"])),
                      repeats=a.paired_repeats)
        results["sets"][name] = {
            "untrained": untrained, "lda": lda, "trained": trained, "same_draws": same,
            "import": {"patches": imp["patches"], "groups": imp["groups"], "per_class": imp["per_class"],
                       "skipped_border": imp["skipped_border"], "seconds": t_import},
            "train": {"model": tr["model"], "trainable": tr.get("trainable"), "best_epoch": tr["best_epoch"],
                      "epochs_run": tr["epochs_run"], "seconds": t_train,
                      "triplets_per_second": tr["triplets_per_second"],
                      "val_few_shot_before": tr["few_shot_before"], "val_few_shot_after": tr["few_shot_after"]},
            "seconds": time.time() - t0,
        }
        print(f"\n## {name}: {imp['patches']} training patches ({imp['groups']} groups), "
              f"trained {tr['model']} in {t_train:.0f} s (best epoch {tr['best_epoch']} of {tr['epochs_run']})")
        print("| shots | untrained classic | LDA reference | trained | trained - untrained | trained - LDA |")
        print("|---|---|---|---|---|---|")
        for s in (1, 5, 10):
            u, l, t = untrained[s], lda[s], trained[s]
            print(f"| {s} | {u[0]:.3f} ± {u[1]:.3f} | {l[0]:.3f} ± {l[1]:.3f} | {t[0]:.3f} ± {t[1]:.3f} | "
                  f"{t[0] - u[0]:+.3f} | {t[0] - l[0]:+.3f} |")
        print(f"\nThe same three on the same {a.paired_repeats} exemplar draws (bench_common's rule; "
              "differences per repeat, mean ± std):")
        print("| shots | untrained classic | LDA reference | trained | trained - untrained | trained - LDA | repeats below LDA |")
        print("|---|---|---|---|---|---|---|")
        for s in (1, 5, 10):
            p = same[s]
            print(f"| {s} | " + " | ".join(f"{p[k][0]:+.3f} ± {p[k][1]:.3f}" if "-" in k else f"{p[k][0]:.3f} ± {p[k][1]:.3f}"
                                           for k in ("untrained", "lda", "trained", "trained-untrained", "trained-lda"))
                  + f" | {p['repeats_trained_below_lda']} of {a.paired_repeats} |")
        sys.stdout.flush()
    with open(os.path.join(tmp_root, "learning.json"), "w") as f:
        json.dump(results, f, indent=2)
    print(f"\nwritten {os.path.join(tmp_root, 'learning.json')}")


if __name__ == "__main__":
    main()
