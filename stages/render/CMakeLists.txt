include(${CMAKE_CURRENT_SOURCE_DIR}/differentials.cmake)
mg_library(mg_render SOURCES integrator.cpp irradiance_lookup.cpp layer_stack.cpp photon_knn.cpp
           LINKS mg_differentials mg_lights mg_scene mg_format_layer mg_format_photons mg_core TBB::tbb)
mg_executable(mg-render SOURCES main.cpp LINKS mg_render mg_layer mg_format_image)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/render_test.cpp)
  mg_gtest(render_test SOURCES render_test.cpp LINKS mg_render mg_layer mg_emit mg_test_support)
endif()
