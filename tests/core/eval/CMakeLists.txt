# core/eval tests: metrics against scikit-learn (REEF_PYTHON; skipped when sklearn is missing),
# segmentation metrics on hand-made masks, the protocol's leakage rules, mask decoding, bad input,
# and the eval CLI commands run as the real reefsearch program.
reef_add_gtest(eval_test SOURCES eval_test.cpp DEPS reef_eval reef_synth LABELS eval TIMEOUT 600)

# `reefsearch eval classify|segment` as the real program: exit codes, table and JSON output.
reef_add_gtest(eval_cli_test SOURCES eval_cli_test.cpp DEPS reef_util ${OpenCV_LIBS} LABELS eval TIMEOUT 600)
add_dependencies(eval_cli_test reefsearch)
target_compile_definitions(eval_cli_test PRIVATE REEF_CLI="$<TARGET_FILE:reefsearch>")

# On ../shared/data (seathru patches, SUIM masks); skips when the folder is absent.
reef_add_gtest(eval_real_test SOURCES eval_real_test.cpp DEPS reef_eval LABELS eval real_data TIMEOUT 600)
