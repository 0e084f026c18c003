# bench_train: training throughput against a bare LibTorch step (not a ctest test; needs LibTorch).
if(REEF_TORCH)
  add_executable(bench_train bench_train.cpp)
  target_link_libraries(bench_train PRIVATE reef_train_service torch)
  target_compile_definitions(bench_train PRIVATE REEF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  reef_set_warnings(bench_train)
  reef_needs_torch_plugin(bench_train)
endif()
