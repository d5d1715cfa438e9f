mg_library(mg_test_support SOURCES test_scenes.cpp LINKS mg_scene GTest::gtest)
