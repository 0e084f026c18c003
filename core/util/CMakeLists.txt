reef_add_library(reef_util
  SOURCES npy.cpp fileio.cpp json.cpp csv.cpp
  DEPS Threads::Threads)
