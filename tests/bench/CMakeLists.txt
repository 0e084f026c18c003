add_subdirectory(track)
if(REEF_BUILD_GUI)
  add_subdirectory(workbench)
endif()
