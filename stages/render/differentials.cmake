# Final-gather ray differentials and directions (ALGORITHM.md §3): pure maths, no Embree.
# Included by stages/render/CMakeLists.txt.
mg_library(mg_differentials
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/differentials.cpp ${CMAKE_CURRENT_LIST_DIR}/gather_directions.cpp
          ${CMAKE_CURRENT_LIST_DIR}/guide_distribution.cpp ${CMAKE_CURRENT_LIST_DIR}/guide_binning.cpp
  LINKS mg_format_layer mg_core)
mg_gtest(differentials_test
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/differentials_test.cpp
  LINKS mg_differentials)
mg_gtest(guide_distribution_test
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/guide_distribution_test.cpp
  LINKS mg_differentials)
mg_gtest(guide_binning_test
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/guide_binning_test.cpp
  LINKS mg_differentials)
