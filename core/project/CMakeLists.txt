reef_add_library(reef_project
  SOURCES project.cpp
  DEPS reef_store reef_util)
