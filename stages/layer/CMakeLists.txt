mg_library(mg_layer SOURCES layer_builder.cpp layer0_partitioned.cpp morton_point_grid.cpp
                            spill_file.cpp
           LINKS mg_format_layer mg_format_photons mg_core TBB::tbb)
mg_executable(mg-layer SOURCES main.cpp LINKS mg_layer)
mg_gtest(layer_test SOURCES layer_test.cpp LINKS mg_layer mg_test_support)
