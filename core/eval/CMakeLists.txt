# core/eval: the paper's two tables (few-shot classification, heatmap segmentation) on any labelled
# data, for any descriptor backend. Depends on embed (backends), search (heatmaps) and video (image file names); core/project
# and the front ends build on it (layering: eval <- project).
reef_add_library(reef_eval
  SOURCES metrics.cpp image_io.cpp classify.cpp segment.cpp
  DEPS reef_embed reef_search reef_video reef_util ${OpenCV_LIBS})
