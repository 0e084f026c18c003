# core/train: triplet fine-tuning (core/train/README.md). No LibTorch here: the trainable networks
# (triplet_net_torch.cpp) and the ResNet18 network (core/embed/resnet18_net.cpp) form the LibTorch
# plugin below, opened at run time by triplet_net.cpp and core/embed/resnet18.cpp (core/util/plugin.h).
reef_add_library(reef_train
  SOURCES train.cpp train_data.cpp fewshot.cpp triplet_mining.cpp triplet_net.cpp
  DEPS reef_eval reef_embed reef_store reef_util ${OpenCV_LIBS})

if(REEF_TORCH)
  # libreefsearch-torch.so: the only binary that links LibTorch. It carries its own copy of the
  # static code it uses, hidden (--exclude-libs), and exports the reef_torch_* entries only.
  add_library(reefsearch-torch MODULE triplet_net_torch.cpp ${PROJECT_SOURCE_DIR}/core/embed/resnet18_net.cpp)
  target_include_directories(reefsearch-torch PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(reefsearch-torch PRIVATE reef_train reef_embed reef_util torch)
  target_link_options(reefsearch-torch PRIVATE -Wl,--exclude-libs,ALL -Wl,--no-undefined)
  set_target_properties(reefsearch-torch PROPERTIES
    PREFIX "lib" CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
    LIBRARY_OUTPUT_DIRECTORY "${REEF_TORCH_PLUGIN_DIR}")
  reef_set_warnings(reefsearch-torch)
  install(TARGETS reefsearch-torch LIBRARY DESTINATION lib/reefsearch COMPONENT torch)
endif()

