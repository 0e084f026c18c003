# core/testbed: what only the test bed needs, kept out of the libraries a robot links: the
# closed-loop steering simulation on the synthetic reef (core/synth's world through core/search's
# engine and steering).
reef_add_library(reef_testbed
  SOURCES steer_sim.cpp
  DEPS reef_search reef_synth reef_embed reef_util ${OpenCV_LIBS})
