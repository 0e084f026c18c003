# bench_heatmap: heatmap fps at 512x512 with 1/5/10 exemplars against the bare trunk forward.
# steer_eval: informed vs random rolling on the synthetic reef (closed loop, core/testbed/steer_sim.h).
# Not ctest tests: run them by hand (see core/search/README.md for the figures and commands).
add_executable(bench_heatmap bench_heatmap.cpp)
reef_needs_torch_plugin(bench_heatmap)
target_link_libraries(bench_heatmap PRIVATE reef_search reef_synth reef_embed)
reef_set_warnings(bench_heatmap)
add_executable(steer_eval steer_eval.cpp)
reef_needs_torch_plugin(steer_eval)
target_link_libraries(steer_eval PRIVATE reef_testbed reef_search reef_synth reef_embed)
reef_set_warnings(steer_eval)
