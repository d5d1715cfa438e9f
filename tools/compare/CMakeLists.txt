mg_library(mg_compare SOURCES image_metrics.cpp heatmap.cpp LINKS mg_format_image mg_core)
mg_executable(mg-compare SOURCES main.cpp LINKS mg_compare)
# Writes the small EXR inputs of tests/cli/compare.cmake; a test helper, not installed.
mg_executable(mg-make-test-exr SOURCES make_test_exr.cpp LINKS mg_format_image mg_core)
mg_gtest(compare_test SOURCES compare_test.cpp LINKS mg_compare)
