mg_library(mg_scene SOURCES
  gltf_access.cpp gltf_materials.cpp ray_tracer.cpp scene.cpp scene_loader.cpp
  LINKS mg_core mg_format_common embree TinyGLTF::TinyGLTF TBB::tbb)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/scene_test.cpp)
  mg_gtest(scene_test SOURCES scene_test.cpp ray_tracer_test.cpp LINKS mg_scene GTest::gmock PNG::PNG)
endif()
