# The programs: wiring only.
#
# The CLI is two executables built from the same main.cpp (see its head): `reefsearch` runs the
# light commands (help, new, info, linkage, cluster) with SQLite, Eigen and OpenCV's core only, and
# execs `reefsearch-engine` for the rest. `--as-needed` keeps what the light commands never call
# (image codecs, video, features) out of its NEEDED list; neither program links LibTorch (it is
# the plugin core/util/plugin.h opens when a command needs it).
set(REEF_CLI_ENGINE_SOURCES
  cli/main.cpp cli/args.cpp cli/progress.cpp
  cli/cmd_project.cpp cli/cmd_synth.cpp cli/cmd_track.cpp cli/cmd_cluster.cpp cli/cmd_curate.cpp cli/cmd_embed.cpp cli/cmd_eval.cpp cli/cmd_train.cpp cli/cmd_search.cpp)
add_executable(reefsearch-engine ${REEF_CLI_ENGINE_SOURCES})
target_include_directories(reefsearch-engine PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(reefsearch-engine PRIVATE REEF_INSTALL_PREFIX="${CMAKE_INSTALL_PREFIX}")
target_link_libraries(reefsearch-engine PRIVATE reef_project reef_search reef_embed reef_train_service CLI11::CLI11)
reef_set_warnings(reefsearch-engine)
reef_needs_torch_plugin(reefsearch-engine)
install(TARGETS reefsearch-engine RUNTIME DESTINATION lib/reefsearch)

add_executable(reefsearch cli/main.cpp cli/args.cpp cli/progress.cpp cli/cmd_project.cpp cli/cmd_cluster.cpp)
target_include_directories(reefsearch PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(reefsearch PRIVATE REEF_CLI_LIGHT=1 REEF_INSTALL_PREFIX="${CMAKE_INSTALL_PREFIX}")
target_link_libraries(reefsearch PRIVATE reef_project CLI11::CLI11)
target_link_options(reefsearch PRIVATE -Wl,--as-needed)
add_dependencies(reefsearch reefsearch-engine)
reef_set_warnings(reefsearch)
install(TARGETS reefsearch RUNTIME DESTINATION bin)

if(REEF_BUILD_GUI)
  add_executable(reefsearch-studio studio/main.cpp)
  target_link_libraries(reefsearch-studio PRIVATE reef_ui reef_resources)
  reef_set_warnings(reefsearch-studio)
  reef_needs_torch_plugin(reefsearch-studio)
  install(TARGETS reefsearch-studio RUNTIME DESTINATION bin)
endif()
