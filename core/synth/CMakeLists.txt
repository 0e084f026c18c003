# core/synth: the procedural reef video with ground truth (demo data and test bed).
reef_add_library(reef_synth
  SOURCES synth.cpp synth_world.cpp synth_dataset.cpp
  DEPS reef_util ${OpenCV_LIBS})
