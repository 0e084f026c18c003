reef_add_gtest(store_test SOURCES store_test.cpp DEPS reef_store)
