# core/cluster: Ward linkage (exact, O(n d) memory), cuts, PCA, merge suggestions.
# Built for the baseline target; the AVX2+FMA kernels are selected at run time (kernels.cpp).
reef_add_library(reef_cluster
  SOURCES parallel.cpp kernels.cpp neighbours.cpp ward.cpp micro_ward.cpp cut.cpp suggest.cpp pca.cpp
  DEPS reef_util Eigen3::Eigen Threads::Threads)
