reef_add_gtest(project_test SOURCES project_test.cpp DEPS reef_project)
