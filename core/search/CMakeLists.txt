# core/search: exemplars, heatmaps, fusion, steering, the dive pack runtime.
reef_add_library(reef_search
  SOURCES heatmap.cpp exemplars.cpp engine.cpp overlay.cpp steer.cpp pack.cpp runtime.cpp
  DEPS reef_embed reef_video reef_util ${OpenCV_LIBS} Eigen3::Eigen)
