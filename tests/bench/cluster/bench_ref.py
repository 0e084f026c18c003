#!/usr/bin/python3
"""One reference Ward linkage, timed: bench_ref.py METHOD INPUT.npy OUTPUT.npy

METHOD: scipy (scipy.cluster.hierarchy.linkage(X, "ward"), pdist + nearest-neighbour chain),
fastcluster (fastcluster.linkage(X, "ward"), pdist + NN chain), fastcluster_vector
(fastcluster.linkage_vector(X, "ward"), O(n d) memory). Prints {"seconds": ...} (the linkage call
only); exits 3 when the module is missing.
"""
import json
import sys
import time

import numpy as np


def main():
    method, src, dst = sys.argv[1:4]
    X = np.load(src).astype(np.float64)
    try:
        if method == "scipy":
            from scipy.cluster.hierarchy import linkage as run
        elif method == "fastcluster":
            from fastcluster import linkage as run
        elif method == "fastcluster_vector":
            from fastcluster import linkage_vector as run
        else:
            sys.exit(f"unknown method {method}")
    except ImportError as e:
        print(f"bench_ref.py: {e}", file=sys.stderr)
        sys.exit(3)
    t = time.perf_counter()
    Z = run(X, method="ward")
    seconds = time.perf_counter() - t
    np.save(dst, Z)
    print(json.dumps({"seconds": round(seconds, 4)}))


if __name__ == "__main__":
    main()
