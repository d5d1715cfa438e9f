mg_library(mg_format_layer SOURCES layer_file.cpp layer_chain.cpp LINKS mg_format_common)
mg_gtest(layer_file_test SOURCES layer_file_test.cpp LINKS mg_format_layer)
