reef_add_gtest(track_test SOURCES tracker_test.cpp DEPS reef_track)
# On the synthetic reef of core/synth (ground-truth motion and classes).
if(TARGET reef_synth)
  reef_add_gtest(track_synth_test SOURCES tracker_synth_test.cpp DEPS reef_track reef_synth)
endif()
# On real footage under $REEF_SHARED_DATA (skips cleanly when absent).
reef_add_gtest(track_real_test SOURCES tracker_real_test.cpp DEPS reef_track LABELS real_data)
