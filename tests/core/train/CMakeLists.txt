# core/train tests. train_data_test: data, split, sampling, mining, few-shot, bad input (fast).
# model_blob_test: model blobs and the model service (LibTorch parts skip without it).
# train_test: training on the synthetic reef with LibTorch (label embed).
reef_add_gtest(train_data_test SOURCES train_data_test.cpp DEPS reef_train_service LABELS train TIMEOUT 300)
reef_add_gtest(model_blob_test SOURCES model_blob_test.cpp DEPS reef_train_service LABELS embed TIMEOUT 300)
reef_add_gtest(train_test SOURCES train_test.cpp DEPS reef_train_service LABELS embed TIMEOUT 900)
