reef_add_gtest(search_test SOURCES heatmap_test.cpp DEPS reef_search reef_util)
