// linkage and cluster: Ward agglomerative clustering.

#include <chrono>
#include <cstdio>
#include <iostream>

#include "app/cli/args.h"
#include "app/cli/options_cli.h"
#include "app/cli/commands.h"
#include "app/cli/progress.h"
#include "core/cluster/micro_ward.h"
#include "core/cluster/ward.h"
#include "core/project/cluster_service.h"
#include "core/project/project.h"
#include "core/util/error.h"
#include "core/util/npy.h"

namespace reef::cli {

int cmdLinkage(int argc, char** argv) {
  Args args("linkage", "INPUT.npy --out Z.npy [--method auto|exact|micro] [--micro M] [--cell-size C] [--threads T] [--json]",
            "Ward linkage of the rows of a float32 or float64 N x D matrix in O(N*D) memory. Writes the\n"
            "(N-1) x 4 float64 linkage in scipy.cluster.hierarchy format (a, b, height, size).\n"
            "  exact  exact Ward (reciprocal nearest neighbours; equals scipy's)\n"
            "  micro  exact Ward on M k-means micro-clusters, exact inside each (survey scale)\n"
            "  auto   exact up to 200,000 rows, micro above");
  args.positionals("INPUT.npy", 1, 1, "the observations, one per row");
  args.option("out", "Z.npy", "output linkage file");
  args.option("method", "M", "auto, exact or micro", "auto");
  declareTable(args, MicroWardOptions::table());  // --micro, --cell-size, --threads (exact Ward's too)
  args.option("json", "", "print timing and sizes as JSON");
  args.required("out");
  if (!args.parse(argc, argv)) return 0;
  const MicroWardOptions microOptions = readTable(args, MicroWardOptions::table());
  checkTable(MicroWardOptions::table(), microOptions);
  WardOptions wardOptions;
  wardOptions.numThreads = microOptions.numThreads;
  checkTable(WardOptions::table(), wardOptions);
  NpyFloats x = readNpyF32(args.positional()[0]);
  REEF_CHECK(x.shape.size() == 2, args.positional()[0], ": expected an N x D matrix, got ", x.shape.size(), " dimensions");
  REEF_CHECK(x.dtype == "<f4" || x.dtype == "<f8", args.positional()[0], ": expected float32 or float64, got ", x.dtype);
  const std::int64_t n = x.shape[0], d = x.shape[1];
  WardMethod method{};
  try {
    method = parseWardMethod(args.get("method"));
  } catch (const Error& e) {
    throw UsageError(e.what());
  }
  std::vector<float> rows = std::move(x.data);
  const bool micro = usesMicro(method, n);
  WardStats stats;
  MicroWardStats microStats;
  auto t0 = std::chrono::steady_clock::now();
  WardLinkage z;
  {
    TerminalProgress progress(args.has("json"));
    if (micro) {
      z = microWardLinkage(rows.data(), n, d, microOptions, progress, &microStats);
    } else {
      z = wardLinkage(rows.data(), n, d, wardOptions, progress, &stats);
    }
  }
  double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  writeNpyF64(args.get("out"), {z.rows(), 4}, z.z.data());
  if (args.has("json")) {
    Json j = Json::object().set("n", n).set("d", d).set("method", micro ? "micro" : "exact").set("seconds", seconds)
                 .set("out", args.get("out"));
    if (micro)
      j.set("micro_clusters", microStats.microClusters).set("coarse_cells", microStats.coarseCells)
          .set("largest_micro_cluster", microStats.largestMicro).set("seconds_kmeans", microStats.secondsKmeans)
          .set("seconds_inner", microStats.secondsInner).set("seconds_top", microStats.secondsTop);
    else
      j.set("kernel", stats.kernel);
    std::cout << j.dump(2) << "\n";
  } else {
    std::printf("%s Ward linkage of %lld x %lld in %.2f s -> %s\n", micro ? "micro-cluster" : "exact",
                static_cast<long long>(n), static_cast<long long>(d), seconds, args.get("out").c_str());
    if (micro)
      std::printf("  %lld micro-clusters (largest %lld) in %lld coarse cells: k-means %.1f s, inside %.1f s, above %.1f s\n",
                  static_cast<long long>(microStats.microClusters), static_cast<long long>(microStats.largestMicro),
                  static_cast<long long>(microStats.coarseCells), microStats.secondsKmeans, microStats.secondsInner,
                  microStats.secondsTop);
  }
  return 0;
}

int cmdCluster(int argc, char** argv) {
  Args args("cluster", "PROJECT.reef [--clusters K | --height H] [--pca N] [--model NAME] [--json]",
            "Over-clusters the embedded sequences of a model with Ward linkage and stores the\n"
            "dendrogram, the cut, the clusters and their members; the result becomes the clustering\n"
            "the workbench curates (the previous one and its history stay in the project).");
  args.positionals("PROJECT.reef", 1, 1, "the project");
  // ClusterOptions' table (core/util/options.h): --model, --clusters, --height, --method, --threads.
  declareTable(args, ClusterOptions::table());
  args.option("pca", "N", "reduce to N principal components first: 0 = off, auto = 256 when the embeddings have more than 1024 dimensions", "auto");
  args.option("no-inherit", "", "do not carry the classes of the current clustering over (default: every labelled "
              "sequence keeps its class, each new cluster gets its labelled members' majority class)");
  args.option("json", "", "print the result as JSON");
  args.excludes("clusters", "height");
  if (!args.parse(argc, argv)) return 0;
  ClusterOptions o = readTable(args, ClusterOptions::table());
  o.inherit = !args.has("no-inherit");
  o.pca = args.get("pca") == "auto" ? -1 : static_cast<int>(args.getInt("pca"));
  checkTable(ClusterOptions::table(), o, {{"pca", "pca"}});
  auto project = Project::open(args.positional()[0], OpenMode::ReadWrite);
  ClusterReport r;
  {
    TerminalProgress progress;
    runRecordedJob(*project, "cluster", o.toJson(), [&] { r = clusterProject(*project, o, progress); });
  }
  if (args.has("json")) {
    std::cout << r.toJson().dump(2) << "\n";
    return 0;
  }
  std::printf("clustered %lld sequences (%lld dimensions, model %s) into %lld clusters in %.1f s\n",
              static_cast<long long>(r.sequences), static_cast<long long>(r.dimensions), r.model.c_str(),
              static_cast<long long>(r.clusters), r.seconds);
  std::printf("  sizes: smallest %lld, median %.1f, largest %lld\n  histogram (size from: count):",
              static_cast<long long>(r.smallest), r.medianSize, static_cast<long long>(r.largest));
  for (auto& [lo, c] : r.sizeHistogram) std::printf(" %lld:%lld", static_cast<long long>(lo), static_cast<long long>(c));
  std::printf("\n");
  if (!r.inherited.isNull())
    std::printf("  carried over %lld labelled sequences (all kept: %lld): %lld clusters got a class, %lld of them to "
                "review; %lld conflicting sequences split off; %lld without an embedding kept in class clusters\n",
                static_cast<long long>(r.inherited["labelled_sequences"].asInt()),
                static_cast<long long>(r.inherited["kept"].asInt()),
                static_cast<long long>(r.inherited["clusters_assigned"].asInt()),
                static_cast<long long>(r.inherited["clusters_to_review"].asInt()),
                static_cast<long long>(r.inherited["conflicts_split_off"].asInt()),
                static_cast<long long>(r.inherited["not_embedded"].asInt()));
  return 0;
}

}  // namespace reef::cli
