# One library per module. Layering (tests/layering/check_layering.py, the layering_test, fails on an
# include against it): util <- store, synth, video, cluster, embed; video <- track; embed <- search
# <- eval <- train; all of them <- project; search and synth <- testbed (the steering simulation,
# which no robot links). An engine module never includes core/project; the
# training job (core/project/train_service) is its own library, reef_train_service.
add_subdirectory(util)
add_subdirectory(store)
add_subdirectory(synth)
add_subdirectory(video)
add_subdirectory(track)
add_subdirectory(cluster)
add_subdirectory(embed)
add_subdirectory(search)
add_subdirectory(eval)
add_subdirectory(train)
add_subdirectory(project)
add_subdirectory(testbed)
