# core/train: triplet fine-tuning (core/train/README.md). LibTorch only in triplet_net_torch.cpp;
# without it triplet_net_stub.cpp makes training fail with a clear message and the rest still builds.
set(REEF_TRAIN_SOURCES train.cpp train_data.cpp fewshot.cpp triplet_mining.cpp)
set(REEF_TRAIN_TORCH OFF)
if(REEF_WITH_TORCH)
  find_package(Torch QUIET)
  if(TORCH_FOUND AND TARGET torch)
    set(REEF_TRAIN_TORCH ON)
  else()
    message(WARNING "LibTorch not found (install libtorch-dev): reefsearch train will refuse to train")
  endif()
endif()
if(REEF_TRAIN_TORCH)
  reef_add_library(reef_train
    SOURCES ${REEF_TRAIN_SOURCES} triplet_net_torch.cpp
    DEPS reef_eval reef_embed reef_store reef_util ${OpenCV_LIBS}
    PRIVATE_DEPS torch)
else()
  reef_add_library(reef_train
    SOURCES ${REEF_TRAIN_SOURCES} triplet_net_stub.cpp
    DEPS reef_eval reef_embed reef_store reef_util ${OpenCV_LIBS})
endif()
