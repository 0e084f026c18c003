reef_add_gtest(util_test SOURCES util_test.cpp DEPS reef_util)
