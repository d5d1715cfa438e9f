mg_gtest(bias_test SOURCES bias_test.cpp LINKS mg_test_chain mg_render mg_layer mg_emit mg_test_support mg_scene)
