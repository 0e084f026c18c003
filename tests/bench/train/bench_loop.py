#!/usr/bin/python3
"""The label-train-recluster loop on real footage (issue 14's loop goal).

The 68 Sea-thru survey stills (../shared/data/seathru_d3/sequence) are tracked into patch
sequences, embedded with the classic backend and over-clustered, as a new user would:

    reefsearch new / track / embed / cluster

Each sequence's true class is the majority of the CoralNet point labels (sequence_points.csv,
image,row,col,label) that fall inside its patches' boxes; sequences no point falls in have no
truth and are left out. Then, in one run on the same project:

    reefsearch simulate --labels truth.csv                 paper flow and workbench, one pass
    reefsearch simulate --labels truth.csv --loop C        the workbench flow as the loop: pass 1
                                                           to coverage C, train --mode weak
                                                           --reembed, pass 2 to the target

Usage: /usr/bin/python3 tests/bench/train/bench_loop.py [--build build] [--data ../shared/data]
           [--out DIR] [--loop 0.6,0.75] [--epochs 10]
Prints the CPU, a markdown table of actions and writes OUT/loop.json. Where seathru_d3/patches/test is
present, also eval classify on it with classic-v1 and with the model each loop trained on pass 1's
labels (what the person's first pass taught the search operator).
"""
import argparse
import collections
import csv
import json
import os
import re
import sqlite3
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from bench_common import cpu, remove_project  # noqa: E402


def run(cmd):
    t = time.time()
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if p.returncode != 0:
        sys.exit(f"failed ({p.returncode}): {' '.join(cmd)}\n{p.stderr[-3000:]}")
    return p.stdout, time.time() - t


def natural_key(s):
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", s)]


def descriptor_bound(proj, truth_csv, clusters_from=None):
    """How well the current model's sequence embeddings can tell the true classes apart at all: the
    leave-one-out 1-NN accuracy (cosine) and 5-fold cross-validated accuracy of classifiers fitted on
    the true labels themselves (scikit-learn). No labelling flow that moves whole clusters, nor any
    operator trained on the person's labels, does better than a classifier given the truth."""
    import numpy as np
    from sklearn.discriminant_analysis import LinearDiscriminantAnalysis
    from sklearn.linear_model import LogisticRegression
    from sklearn.model_selection import cross_val_score
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler
    truth = {int(r["sequence_id"]): r["class"] for r in csv.DictReader(open(truth_csv))}
    db = sqlite3.connect(proj)
    model = db.execute("SELECT model_id FROM clusterings WHERE is_current = 1").fetchone()[0]
    rows = [(sid, np.frombuffer(b, dtype=np.float32)) for sid, b in
            db.execute("SELECT sequence_id, data FROM embeddings WHERE model_id = ?", (model,)) if sid in truth]
    db.close()
    X = np.stack([v for _, v in rows]).astype(np.float64)
    X /= np.linalg.norm(X, axis=1, keepdims=True) + 1e-12
    y = np.array([truth[sid] for sid, _ in rows])
    S = X @ X.T
    np.fill_diagonal(S, -np.inf)
    nn1 = float(np.mean(y[S.argmax(1)] == y))
    lda = make_pipeline(StandardScaler(), LinearDiscriminantAnalysis(solver="eigen", shrinkage="auto"))
    logreg = make_pipeline(StandardScaler(), LogisticRegression(C=0.1, max_iter=3000))
    out = {"sequences": len(y), "nn1": nn1, "lda_cv": float(cross_val_score(lda, X, y, cv=5).mean()),
           "logreg_cv": float(cross_val_score(logreg, X, y, cv=5).mean()),
           "majority": collections.Counter(y).most_common(1)[0][1] / len(y)}
    out["proposals"] = move_proposals(clusters_from or proj, rows, y)
    return out


def move_proposals(proj, rows, y):
    """What a review of single sequences could save after pass 1: every cluster labelled with its
    members' majority class (pass 1's end state, as coverage 0.849 shows), a classifier fitted on those
    labels (out of fold, 5-fold), and the sequences where it disagrees with their cluster's class
    proposed as moves. Counts the labels that are wrong, the proposals, and the proposals that are right
    (the person would accept them; every other one costs a click to reject). The clusters are `proj`'s
    current clustering (for the trained operator: the first pass's, from the untouched project)."""
    import numpy as np
    from sklearn.discriminant_analysis import LinearDiscriminantAnalysis
    from sklearn.model_selection import StratifiedKFold, cross_val_predict
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler
    db = sqlite3.connect(proj)
    cid = db.execute("SELECT id FROM clusterings WHERE is_current = 1").fetchone()[0]
    member = dict(db.execute("SELECT sequence_id, cluster_id FROM cluster_members WHERE clustering_id = ?", (cid,)))
    db.close()
    X = np.stack([v for _, v in rows]).astype(np.float64)
    X /= np.linalg.norm(X, axis=1, keepdims=True) + 1e-12
    cl = np.array([member[sid] for sid, _ in rows])
    label = {c: collections.Counter(y[cl == c]).most_common(1)[0][0] for c in set(cl)}
    yn = np.array([label[c] for c in cl])
    lda = make_pipeline(StandardScaler(), LinearDiscriminantAnalysis(solver="eigen", shrinkage="auto"))
    pred = cross_val_predict(lda, X, yn, cv=StratifiedKFold(5, shuffle=True, random_state=0))
    proposed = pred != yn
    right = proposed & (pred == y)
    return {"labels_wrong": int((yn != y).sum()), "proposed": int(proposed.sum()), "proposals_right": int(right.sum()),
            "precision": float(right.sum() / max(1, proposed.sum()))}


def loop_model(copy):
    """The model the loop trained in its kept copy (the current clustering's), or None."""
    db = sqlite3.connect(copy)
    row = db.execute("SELECT m.name FROM clusterings c JOIN models m ON m.id = c.model_id WHERE c.is_current = 1 "
                     "AND m.name != 'classic-v1'").fetchone()
    db.close()
    return row[0] if row else None


def few_shot(R, patches, proj, model):
    """eval classify's mean accuracy per shot count ({"1": a, "5": a, "10": a}) with PROJECT:MODEL."""
    o, _ = run([R, "eval", "classify", "--patches", patches, "--model", f"{proj}:{model}", "--json"])
    j = json.loads(o)
    return {str(x["shots"]): x["accuracy"]["mean"] for x in j["results"]}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default="build")
    ap.add_argument("--data", default="../shared/data")
    ap.add_argument("--out", default="")
    ap.add_argument("--loop", default="0.6")
    ap.add_argument("--epochs", default="10")
    a = ap.parse_args()
    R = os.path.abspath(os.path.join(a.build, "app", "reefsearch"))
    seq_dir = os.path.join(os.path.abspath(a.data), "seathru_d3", "sequence")
    points_csv = os.path.join(os.path.abspath(a.data), "seathru_d3", "sequence_points.csv")
    if not os.path.isdir(seq_dir) or not os.path.isfile(points_csv):
        print(f"{seq_dir} or {points_csv} absent: skipped")
        return
    out = a.out or tempfile.mkdtemp(prefix="bench_loop_")
    os.makedirs(out, exist_ok=True)
    model, flags, ncpu = cpu()
    print(f"CPU: {model}, {ncpu} cores; flags: {flags}")
    proj = os.path.join(out, "sea.reef")
    remove_project(proj)
    run([R, "new", proj])
    _, t_track = run([R, "track", proj, seq_dir])
    _, t_embed = run([R, "embed", proj])
    _, t_cluster = run([R, "cluster", proj])

    # Ground truth from the points.
    images = sorted((f for f in os.listdir(seq_dir) if f.lower().endswith((".jpg", ".jpeg", ".png"))), key=natural_key)
    points = collections.defaultdict(list)
    for r in csv.DictReader(open(points_csv)):
        points[r["image"]].append((int(r["col"]), int(r["row"]), r["label"]))
    db = sqlite3.connect(proj)
    votes = collections.defaultdict(collections.Counter)
    for seq, frame, x, y, w, h in db.execute("SELECT sequence_id, frame_index, x, y, w, h FROM patches"):
        if frame < 0 or frame >= len(images):
            continue
        for px, py, label in points[images[frame]]:
            if x <= px < x + w and y <= py < y + h:
                votes[seq][label] += 1
    kinds = dict(db.execute("SELECT id, kind FROM sequences"))
    db.close()
    truth = os.path.join(out, "truth.csv")
    with open(truth, "w", newline="") as f:
        wr = csv.writer(f)
        wr.writerow(["sequence_id", "class"])
        for seq, c in sorted(votes.items()):
            wr.writerow([seq, c.most_common(1)[0][0]])
    classes = collections.Counter(c.most_common(1)[0][0] for c in votes.values())
    print(f"{len(kinds)} sequences ({sum(1 for k in kinds.values() if k == 'tracked')} tracked), "
          f"{len(votes)} with a point label: {dict(classes)}; track {t_track:.0f} s, embed {t_embed:.0f} s, "
          f"cluster {t_cluster:.1f} s")

    results = {"cpu": model, "flags": flags, "sequences": len(kinds), "with_truth": len(votes),
               "classes": dict(classes), "runs": {}, "bound": descriptor_bound(proj, truth)}
    b = results["bound"]
    print(f"What the classic sequence embeddings allow against these labels ({b['sequences']} sequences): "
          f"leave-one-out 1-NN {b['nn1']:.3f}; a classifier fitted on the true labels themselves, 5-fold CV: "
          f"shrinkage LDA {b['lda_cv']:.3f}, logistic regression {b['logreg_cv']:.3f} (majority class {b['majority']:.3f}). "
          f"0.95 coverage needs the person to place the rest one by one.")
    pr = b["proposals"]
    print(f"Moves proposed by a classifier fitted on pass 1's labels (every cluster by its majority: {pr['labels_wrong']} "
          f"labels wrong): {pr['proposed']} proposals, {pr['proposals_right']} right (precision {pr['precision']:.2f}).")
    o, t = run([R, "simulate", proj, "--labels", truth, "--json"])
    results["runs"]["one pass"] = json.loads(o)
    results["runs"]["one pass"]["wall_seconds"] = t
    for c in a.loop.split(","):
        work = os.path.join(out, f"loop_{c}")
        os.makedirs(work, exist_ok=True)
        o, t = run([R, "simulate", proj, "--labels", truth, "--loop", c, "--loop-epochs", a.epochs, "--keep",
                    "--work-dir", work, "--json"])
        r = json.loads(o)
        r["wall_seconds"] = t
        results["runs"][f"loop {c}"] = r
        # The same bound on the operator the loop trained (its copy's current clustering is on it).
        copy = r["workbench"].get("copy")
        if copy and os.path.isfile(copy):
            tb = descriptor_bound(copy, truth, clusters_from=proj)
            r["bound_trained"] = tb
            print(f"loop {c}: the trained operator's sequence embeddings: 1-NN {tb['nn1']:.3f}, LDA {tb['lda_cv']:.3f}, "
                  f"logistic regression {tb['logreg_cv']:.3f}; moves proposed after pass 1 {tb['proposals']['proposed']}, "
                  f"right {tb['proposals']['proposals_right']} (precision {tb['proposals']['precision']:.2f})")
            # What pass 1's labels taught the operator, on labelled patches the loop never saw.
            test = os.path.join(os.path.abspath(a.data), "seathru_d3", "patches", "test")
            model = loop_model(copy)
            if os.path.isdir(test) and model:
                fs = {m: few_shot(R, test, copy, m) for m in ("classic-v1", model)}
                r["patches_test_few_shot"] = fs
                print(f"loop {c}: eval classify on seathru_d3/patches/test, classic-v1 -> {model} (trained on pass 1's "
                      f"labels): " + ", ".join(f"{k}-shot {fs['classic-v1'][k]:.3f} -> {fs[model][k]:.3f}" for k in fs[model]))

    print("\n| run | paper actions (coverage) | workbench actions (coverage) | pass 1 | pass 2 | ratio | clusters after re-clustering, coverage inherited |")
    print("|---|---|---|---|---|---|---|")
    for name, r in results["runs"].items():
        p, w = r["paper"], r["workbench"]
        loop = r.get("loop")
        if loop:
            p1 = f"{loop['pass1']['actions']} ({loop['pass1']['coverage']:.3f})"
            p2 = f"{loop['pass2']['actions']} ({loop['pass2']['coverage']:.3f})"
            re_ = f"{loop['clusters_after_reclustering']}, {loop['coverage_after_reclustering']:.3f}"
        else:
            p1 = p2 = re_ = "-"
        print(f"| {name} | {p['actions']} ({p['coverage']:.3f}) | {w['actions']} ({w['coverage']:.3f}) | {p1} | {p2} | "
              f"{r['ratio']:.3f} | {re_} |")
    with open(os.path.join(out, "loop.json"), "w") as f:
        json.dump(results, f, indent=2)
    print(f"\nwritten {os.path.join(out, 'loop.json')}")


if __name__ == "__main__":
    main()
