reef_add_gtest(project_test SOURCES project_test.cpp DEPS reef_project)
reef_add_gtest(curation_test SOURCES curation_test.cpp DEPS reef_project)
reef_add_gtest(curate_tools_test SOURCES curate_tools_test.cpp DEPS reef_project)
reef_add_gtest(cluster_service_test SOURCES cluster_service_test.cpp DEPS reef_project)
