#pragma once
// core/cluster: over-clustering of embeddings for the merge workbench.
//
//   ward.h     wardLinkage(): exact Ward dendrogram (SciPy's format), O(n d) memory
//   cut.h      cutToK(), cutAtHeight(): flat clusterings (fcluster "maxclust" / "distance")
//   suggest.h  mergeSuggestions(), splitCluster(), clusterCentroids(): workbench helpers
//   pca.h      fitPca(), pcaReduce(): optional dimension reduction before clustering
//
// All functions are plain C++ (no Qt), throw reef::Error for bad input with a message naming the
// culprit, take a JobContext for progress and cancellation (reef::Cancelled), and use up to
// numThreads worker threads internally (0 = all cores); they are safe to call from any one thread
// at a time per call (no shared state between calls). See README.md for the algorithm.

#include "core/cluster/cut.h"
#include "core/cluster/pca.h"
#include "core/cluster/suggest.h"
#include "core/cluster/ward.h"
