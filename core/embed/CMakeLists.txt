# core/embed: descriptor backends (ResNet18, classic OpenCV features) and weight files. No LibTorch
# here: the ResNet18 network (resnet18_net.cpp) is built into the LibTorch plugin (core/train's
# CMakeLists.txt); resnet18.cpp finds it at run time (core/util/plugin.h).
reef_add_library(reef_embed
  SOURCES descriptor.cpp image_input.cpp classic.cpp classic_head.cpp sequence_embedding.cpp resnet18.cpp resnet18_spec.cpp
          weights.cpp weights_pth.cpp sha256.cpp fetch.cpp model_blob.cpp
  DEPS reef_util ${OpenCV_LIBS} OpenSSL::Crypto PkgConfig::LIBZIP Threads::Threads)
