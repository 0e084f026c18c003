# One library per module. Layering (enforced by these links):
# util <- store, video <- track, embed <- cluster, train, search, eval <- project
add_subdirectory(util)
add_subdirectory(store)
add_subdirectory(synth)
add_subdirectory(video)
add_subdirectory(track)
add_subdirectory(cluster)
add_subdirectory(embed)
add_subdirectory(search)
add_subdirectory(eval)
add_subdirectory(project)
add_subdirectory(train)  # above project: a training run is a project job
