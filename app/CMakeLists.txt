# The two programs: wiring only.
add_executable(reefsearch
  cli/main.cpp cli/args.cpp cli/progress.cpp
  cli/cmd_project.cpp cli/cmd_synth.cpp cli/cmd_track.cpp cli/cmd_cluster.cpp cli/cmd_curate.cpp cli/cmd_embed.cpp cli/cmd_eval.cpp cli/cmd_train.cpp cli/cmd_search.cpp)
target_include_directories(reefsearch PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(reefsearch PRIVATE reef_project reef_search reef_embed reef_train_service)
reef_set_warnings(reefsearch)
install(TARGETS reefsearch RUNTIME DESTINATION bin)

if(REEF_BUILD_GUI)
  add_executable(reefsearch-studio studio/main.cpp)
  target_link_libraries(reefsearch-studio PRIVATE reef_ui reef_resources)
  reef_set_warnings(reefsearch-studio)
  install(TARGETS reefsearch-studio RUNTIME DESTINATION bin)
endif()
