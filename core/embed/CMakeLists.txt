# core/embed: descriptor backends (ResNet18 in LibTorch, classic OpenCV features) and weight files.
# LibTorch is confined to resnet18.cpp (one slow translation unit); without it (REEF_WITH_TORCH=OFF
# or no LibTorch installed) resnet18_stub.cpp makes the resnet18 backend fail with a clear message.
set(REEF_EMBED_SOURCES
  descriptor.cpp classic.cpp classic_head.cpp sequence_embedding.cpp resnet18_spec.cpp
  weights.cpp weights_pth.cpp sha256.cpp fetch.cpp model_blob.cpp)

set(REEF_EMBED_TORCH OFF)
if(REEF_WITH_TORCH)
  find_package(Torch QUIET)
  if(TORCH_FOUND AND TARGET torch)
    set(REEF_EMBED_TORCH ON)
  else()
    message(WARNING "LibTorch not found (install libtorch-dev): the resnet18 backend is disabled")
  endif()
endif()

if(REEF_EMBED_TORCH)
  reef_add_library(reef_embed
    SOURCES ${REEF_EMBED_SOURCES} resnet18.cpp
    DEPS reef_util ${OpenCV_LIBS} Threads::Threads
    PRIVATE_DEPS torch)
  target_compile_definitions(reef_embed PUBLIC REEF_HAVE_TORCH=1)
else()
  reef_add_library(reef_embed
    SOURCES ${REEF_EMBED_SOURCES} resnet18_stub.cpp
    DEPS reef_util ${OpenCV_LIBS} Threads::Threads)
  target_compile_definitions(reef_embed PUBLIC REEF_HAVE_TORCH=0)
endif()
