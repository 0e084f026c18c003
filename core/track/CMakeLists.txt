# ORB patch-sequence tracking and random patches.
reef_add_library(reef_track SOURCES tracker.cpp DEPS reef_video ${OpenCV_LIBS})
