reef_add_gtest(synth_test SOURCES synth_test.cpp DEPS reef_synth TIMEOUT 120)
