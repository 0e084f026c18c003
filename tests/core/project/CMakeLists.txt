reef_add_gtest(project_test SOURCES project_test.cpp DEPS reef_project)
reef_add_gtest(curation_test SOURCES curation_test.cpp DEPS reef_project)
reef_add_gtest(curate_tools_test SOURCES curate_tools_test.cpp DEPS reef_project)
reef_add_gtest(cluster_service_test SOURCES cluster_service_test.cpp DEPS reef_project)
reef_add_gtest(label_import_test SOURCES label_import_test.cpp DEPS reef_project)
reef_add_gtest(queries_test SOURCES queries_test.cpp DEPS reef_project)
# Round trips on a tracked synthetic reef; the Sea-thru CoralNet export on ../shared/data (skips when absent).
reef_add_gtest(interchange_test SOURCES interchange_test.cpp DEPS reef_project LABELS real_data TIMEOUT 600)
# Shards combined: sums, byte-identical patches, reused models, refusals with nothing written.
reef_add_gtest(combine_test SOURCES combine_test.cpp DEPS reef_project TIMEOUT 600)
# core/project/frames and eval_service, tested directly (each also serves the CLI and the GUI).
reef_add_gtest(frames_eval_service_test SOURCES frames_test.cpp eval_service_test.cpp DEPS reef_project)
