#!/usr/bin/env python3
"""How well does a class suggestion say "no existing class fits"? (core/project/assist.h, ClassSuggestion::fits)

A person labels a few clusters of some of the true classes; the rest of the classes have no class
yet. Every other cluster gets a suggestion (its nearest labelled class centroid). A suggestion
*should* be marked "?" when the cluster's true class has not been made yet. This script reads a
project (the clustering's members and the model's embeddings, as the Assistant does) and a ground
truth CSV (sequence_id,class: `reefsearch demo` writes demo.labels.csv, `synth-project` and the
Sea-thru loop bench write theirs) and scores candidate rules over many random situations:

  alike      today's rule until round 3: the cluster is less like its nearest class than the two
             most alike labelled classes are like each other (one number per situation)
  spread     the cluster is less like its nearest class than the least typical labelled cluster
             of any class is like its own class centroid (the labelled classes' own spread)
  spread2    the same over classes with two or more labelled clusters; "alike" while none has
  either     "alike" or "spread2" (the cluster is below the larger of the two)
  neighbour  the cluster's nearest labelled cluster is farther than a typical cluster's nearest
             neighbour among all clusters (median nearest-neighbour cosine of the clustering)

Situations: k of the C true classes made (k = 2 .. C-1), 1-3 labelled clusters per made class
(largest-first among that class's clusters, then random), 200 draws. Reports precision, recall and
F1 of the "?" mark against "true class not made yet", over clusters whose truth is known.

    /usr/bin/python3 tests/bench/workbench/bench_fit_yardstick.py DEMO/demo.reef DEMO/demo.labels.csv
"""
import argparse
import csv
import sqlite3
import sys
from collections import Counter, defaultdict

import numpy as np


def load(project, labels_csv):
    db = sqlite3.connect(f"file:{project}?mode=ro", uri=True)
    clustering, model = db.execute("SELECT id, model_id FROM clusterings ORDER BY id DESC LIMIT 1").fetchone()
    truth = {}
    with open(labels_csv, newline="") as f:
        for row in csv.DictReader(f):
            truth[int(row["sequence_id"])] = row["class"]
    sums, members = {}, defaultdict(list)
    q = ("SELECT cm.cluster_id, e.sequence_id, e.rows, e.cols, e.data FROM cluster_members cm "
         "JOIN embeddings e ON e.sequence_id = cm.sequence_id AND e.model_id = ? "
         "JOIN clusters c ON c.id = cm.cluster_id WHERE cm.clustering_id = ? AND c.junk = 0")
    for cid, sid, rows, cols, blob in db.execute(q, (model, clustering)):
        v = np.frombuffer(blob, dtype=np.float32).reshape(rows, cols).mean(axis=0).astype(np.float64)
        sums[cid] = sums.get(cid, 0) + v
        members[cid].append(sid)
    ids = sorted(sums)
    cent = np.stack([sums[i] for i in ids])
    cent /= np.maximum(np.linalg.norm(cent, axis=1, keepdims=True), 1e-30)
    major = []
    for i in ids:
        c = Counter(truth[s] for s in members[i] if s in truth)
        major.append(c.most_common(1)[0][0] if c else None)
    size = np.array([len(members[i]) for i in ids])
    return ids, cent, sums, major, size


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("project")
    ap.add_argument("labels")
    ap.add_argument("--draws", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    ids, cent, sums, major, size = load(a.project, a.labels)
    classes = sorted({m for m in major if m is not None})
    n = len(ids)
    sim = cent @ cent.T
    np.fill_diagonal(sim, -2)
    median_nn = float(np.median(sim.max(axis=1)))
    print(f"{a.project}: {n} clusters, {len(classes)} true classes {classes}; median nearest-neighbour cosine {median_nn:.3f}")
    rng = np.random.default_rng(a.seed)
    tallies = defaultdict(lambda: np.zeros(3))  # tp, fp, fn
    by_class = defaultdict(list)
    for i, m in enumerate(major):
        if m is not None:
            by_class[m].append(i)
    for c in by_class:
        by_class[c].sort(key=lambda i: -size[i])
    for _ in range(a.draws):
        k = int(rng.integers(2, len(classes)))
        made = list(rng.choice(classes, size=k, replace=False))
        labelled = {}
        for c in made:
            pool = by_class[c]
            take = int(rng.integers(1, min(3, len(pool)) + 1))
            chosen = [pool[0]] + list(rng.choice(pool[1:], size=take - 1, replace=False)) if len(pool) > 1 else [pool[0]]
            for i in chosen:
                labelled[i] = c
        cls_sum = {c: sum(sums[ids[i]] for i, cc in labelled.items() if cc == c) for c in made}
        names = list(cls_sum)
        q = np.stack([cls_sum[c] / np.linalg.norm(cls_sum[c]) for c in names])
        qq = q @ q.T
        alike = max(qq[x, y] for x in range(len(names)) for y in range(x + 1, len(names)))
        own = [float(cent[i] @ q[names.index(c)]) for i, c in labelled.items()]
        spread = min(own)
        multi = [o for (i, c), o in zip(labelled.items(), own) if sum(cc == c for cc in labelled.values()) >= 2]
        spread2 = min(multi) if multi else alike
        lab_idx = np.array(sorted(labelled))
        for i in range(n):
            if i in labelled or major[i] is None:
                continue
            s = cent[i] @ q.T
            best = float(s.max())
            nearest_labelled = float(sim[i, lab_idx].max())
            truth_unmade = major[i] not in made
            for rule, flag in (("alike", best < alike), ("spread", best < spread), ("spread2", best < spread2),
                               ("neighbour", nearest_labelled < median_nn),
                               ("either", best < max(alike, spread2))):
                t = tallies[rule]
                if flag and truth_unmade:
                    t[0] += 1
                elif flag:
                    t[1] += 1
                elif truth_unmade:
                    t[2] += 1
    print(f"{'rule':<10} {'precision':>9} {'recall':>7} {'F1':>6}   (mark '?' = true class not made yet; {a.draws} situations)")
    for rule, (tp, fp, fn) in tallies.items():
        p = tp / max(tp + fp, 1)
        r = tp / max(tp + fn, 1)
        f1 = 2 * p * r / max(p + r, 1e-12)
        print(f"{rule:<10} {p:9.3f} {r:7.3f} {f1:6.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
