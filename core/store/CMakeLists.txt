reef_add_library(reef_store
  SOURCES database.cpp schema.cpp
  DEPS reef_util SQLite::SQLite3)
