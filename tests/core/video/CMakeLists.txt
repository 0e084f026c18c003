reef_add_gtest(video_test SOURCES frame_source_test.cpp DEPS reef_video)
