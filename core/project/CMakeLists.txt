reef_add_library(reef_project
  SOURCES project.cpp queries.cpp import.cpp label_import.cpp interchange.cpp combine.cpp demo.cpp curation.cpp frames.cpp cluster_service.cpp embed_service.cpp embeddings.cpp export.cpp export_interchange.cpp synth_project.cpp assist.cpp simulate.cpp model_service.cpp eval_service.cpp search_service.cpp
  DEPS reef_store reef_cluster reef_search reef_eval reef_embed reef_track reef_video reef_synth reef_util ${OpenCV_LIBS} Eigen3::Eigen)
# The training job: reef_project plus core/train (whose networks are in the LibTorch plugin), kept apart
# so that what does not train does not link it.
reef_add_library(reef_train_service
  SOURCES train_service.cpp
  DEPS reef_project reef_train reef_util)
