#!/usr/bin/python3
"""Cluster purity against ground truth for several cut sizes K: the measurement behind the default
over-clustering size of `reefsearch cluster`.

usage: purity_vs_k.py REEFSEARCH PROJECT.reef LABELS.csv K [K ...]

For each K it clusters a copy of the project (`reefsearch cluster --clusters K`), then reports
purity (sum over clusters of the majority class count / n), the number of clusters a person has to
look at, and the mean cluster size. LABELS.csv is "sequence_id,class" (the demo writes one).
"""
import csv
import shutil
import sqlite3
import subprocess
import sys
import tempfile
import time
from collections import Counter, defaultdict


def purity(db_path, labels):
    con = sqlite3.connect(db_path)
    cur = con.execute("SELECT id FROM clusterings WHERE is_current = 1")
    clustering = cur.fetchone()[0]
    members = defaultdict(list)
    for seq, cluster in con.execute(
            "SELECT sequence_id, cluster_id FROM cluster_members WHERE clustering_id = ?", (clustering,)):
        if seq in labels:
            members[cluster].append(labels[seq])
    con.close()
    n = sum(len(v) for v in members.values())
    hit = sum(Counter(v).most_common(1)[0][1] for v in members.values() if v)
    return hit / n if n else 0.0, len(members), n


def main():
    if len(sys.argv) < 5:
        print(__doc__)
        return 2
    tool, project, labels_csv = sys.argv[1:4]
    ks = [int(k) for k in sys.argv[4:]]
    labels = {}
    with open(labels_csv) as f:
        for row in csv.DictReader(f):
            labels[int(row["sequence_id"])] = row["class"]
    print(f"{'K':>6} {'purity':>8} {'clusters':>9} {'mean size':>10} {'seconds':>8}")
    with tempfile.TemporaryDirectory() as tmp:
        for k in ks:
            copy = f"{tmp}/p.reef"
            shutil.copy(project, copy)
            t = time.time()
            subprocess.run([tool, "cluster", copy, "--clusters", str(k), "--json"], check=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            dt = time.time() - t
            p, c, n = purity(copy, labels)
            print(f"{k:>6} {p:>8.3f} {c:>9} {n / c:>10.1f} {dt:>8.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
