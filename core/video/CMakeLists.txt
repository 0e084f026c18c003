# Frame sources: video files and image folders, sampling to a target rate, downscaling.
reef_add_library(reef_video SOURCES frame_source.cpp DEPS reef_util ${OpenCV_LIBS})
