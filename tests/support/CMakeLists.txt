mg_library(mg_test_support SOURCES test_scenes.cpp LINKS mg_scene GTest::gtest)
mg_library(mg_test_chain SOURCES test_chain.cpp LINKS mg_test_support mg_emit mg_layer)
