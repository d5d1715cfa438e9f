mg_library(mg_emit SOURCES photon_emitter.cpp output_size.cpp surface_samples.cpp LINKS mg_lights mg_scene mg_format_photons mg_core TBB::tbb)
mg_executable(mg-emit SOURCES main.cpp LINKS mg_emit)
mg_gtest(emit_test SOURCES emit_test.cpp output_size_test.cpp LINKS mg_emit mg_test_support
         GTest::gmock)
