#!/usr/bin/python3
"""SciPy reference for tests/core/cluster: Ward linkage and fcluster cuts of one data set.

usage: scipy_reference.py X.npy OUT_DIR K1,K2,...

Writes to OUT_DIR:
  linkage.npy         scipy.cluster.hierarchy.linkage(float64(X), "ward"), (n-1) x 4
  maxclust_K.npy      fcluster(Z, K, "maxclust") labels (int64, from 1)
  thresholds.npy      per K a height between rows n-K-1 and n-K of Z (the cut into K clusters)
  distance_K.npy      fcluster(Z, thresholds[i], "distance") labels
Exits with status 3 (and a reason on stderr) when numpy or scipy is missing.
"""
import os
import sys

try:
    import numpy as np
    from scipy.cluster.hierarchy import fcluster, linkage
except ImportError as e:  # the C++ test skips on status 3
    print(f"scipy_reference.py: {e}", file=sys.stderr)
    sys.exit(3)


def main():
    x_path, out_dir, ks = sys.argv[1], sys.argv[2], [int(k) for k in sys.argv[3].split(",") if k]
    X = np.load(x_path).astype(np.float64)
    n = X.shape[0]
    Z = linkage(X, method="ward")
    np.save(os.path.join(out_dir, "linkage.npy"), Z)
    h = Z[:, 2]
    thresholds = []
    for k in ks:
        np.save(os.path.join(out_dir, f"maxclust_{k}.npy"), fcluster(Z, k, criterion="maxclust").astype(np.int64))
        if k <= 1:
            t = h[-1] + 1.0
        elif k >= n:
            t = h[0] / 2.0 if h[0] > 0 else -1.0
        else:
            t = 0.5 * (h[n - k - 1] + h[n - k])
        thresholds.append(t)
        np.save(os.path.join(out_dir, f"distance_{k}.npy"), fcluster(Z, t, criterion="distance").astype(np.int64))
    np.save(os.path.join(out_dir, "thresholds.npy"), np.array(thresholds, dtype=np.float64))


if __name__ == "__main__":
    main()
