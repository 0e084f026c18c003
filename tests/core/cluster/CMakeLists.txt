# Needs /usr/bin/python3 with numpy + scipy for WardVsScipy (skipped with the reason otherwise).
reef_add_gtest(cluster_test
  SOURCES ward_test.cpp micro_ward_test.cpp cut_test.cpp suggest_test.cpp pca_test.cpp kernels_test.cpp
  DEPS reef_cluster reef_util
  TIMEOUT 900)
