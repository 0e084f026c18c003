reef_add_library(reef_project
  SOURCES project.cpp import.cpp demo.cpp curation.cpp
  DEPS reef_store reef_track reef_video reef_synth reef_util ${OpenCV_LIBS})
