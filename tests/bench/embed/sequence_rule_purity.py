#!/usr/bin/python3
"""Scores the sequence-embedding rules written by measure_embed (core/embed/README.md).

usage: sequence_rule_purity.py OUTDIR [--ks 25,50,100,200]

For every <set>_<backend>_<rule>.npy in OUTDIR: Ward linkage (scipy, Euclidean on the L2-normalised
embeddings, as core/cluster does), cut into k clusters (fcluster maxclust), purity = share of
sequences whose cluster's majority label is their own; and leave-one-out 1-NN accuracy under
cosine similarity. The random rule is averaged over its seeds. Uses Debian's numpy/scipy.
"""
import collections
import glob
import os
import re
import sys

import numpy as np
import scipy.cluster.hierarchy as hier


def purity(labels, clusters):
    total = 0
    for c in np.unique(clusters):
        total += collections.Counter(labels[clusters == c]).most_common(1)[0][1]
    return total / len(labels)


def nn_accuracy(x, labels):
    s = x @ x.T
    np.fill_diagonal(s, -np.inf)
    return float(np.mean(labels[np.argmax(s, axis=1)] == labels))


def main():
    out = sys.argv[1]
    ks = [25, 50, 100, 200]
    if "--ks" in sys.argv:
        ks = [int(v) for v in sys.argv[sys.argv.index("--ks") + 1].split(",")]
    order = ["random", "first", "middle", "mean-2", "mean-4", "mean-8", "mean-all"]
    for labels_file in sorted(glob.glob(os.path.join(out, "*_labels.npy"))):
        dataset = os.path.basename(labels_file)[: -len("_labels.npy")]
        labels = np.load(labels_file).astype(int)
        lengths = np.load(os.path.join(out, dataset + "_lengths.npy")).astype(int)
        counts = collections.Counter(labels)
        print("\n%s: %d sequences, classes %s, length mean %.1f, >=4: %d, majority baseline %.3f" % (
            dataset, len(labels), dict(sorted(counts.items())), lengths.mean(), int((lengths >= 4).sum()),
            max(counts.values()) / len(labels)))
        for subset, keep in (("all sequences", lengths >= 1), ("sequences of >= 3 patches", lengths >= 3)):
            if keep.sum() < 50:
                continue
            sub = labels[keep]
            sc = collections.Counter(sub)
            print(" %s: %d, majority baseline %.3f" % (subset, int(keep.sum()), max(sc.values()) / len(sub)))
            for backend in ("classic", "resnet18"):
                files = sorted(glob.glob(os.path.join(out, "%s_%s_*.npy" % (dataset, backend))))
                if not files:
                    continue
                rows = collections.defaultdict(list)
                for f in files:
                    rule = re.sub(r"_\d+$", "", os.path.basename(f)[len(dataset) + len(backend) + 2: -4])
                    x = np.load(f).astype(np.float64)[keep]
                    z = hier.linkage(x, method="ward")
                    scores = [purity(sub, hier.fcluster(z, k, criterion="maxclust")) for k in ks if k < len(sub)]
                    scores.append(nn_accuracy(x, sub))
                    rows[rule].append(scores)
                print("  %-9s %-9s %s   1-NN" % (backend, "rule", "  ".join("k=%-4d" % k for k in ks if k < len(sub))))
                for rule in order:
                    if rule not in rows:
                        continue
                    m = np.mean(np.array(rows[rule]), axis=0)
                    seeds = " (mean of %d seeds)" % len(rows[rule]) if len(rows[rule]) > 1 else ""
                    print("  %-9s %-9s %s   %.3f%s" % ("", rule, "  ".join("%.3f " % v for v in m[:-1]), m[-1], seeds))

if __name__ == "__main__":
    main()
