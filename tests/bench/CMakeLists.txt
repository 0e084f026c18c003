add_subdirectory(track)
