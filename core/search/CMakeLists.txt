# core/search: exemplars, heatmaps, fusion, steering, the dive pack runtime.
reef_add_library(reef_search
  SOURCES heatmap.cpp
  DEPS reef_util ${OpenCV_LIBS})
