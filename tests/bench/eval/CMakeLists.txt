# Evaluation benchmarks (described in core/eval/README.md): make_synth_eval writes labelled data from
# the synthetic reef; run_tables.sh runs the paper's tables on the real and synthetic data;
# bench_classify.py compares `reefsearch eval classify` with numpy + scikit-learn side by side.
add_executable(make_synth_eval make_synth_eval.cpp)
target_link_libraries(make_synth_eval PRIVATE reef_synth reef_util)
reef_set_warnings(make_synth_eval)
