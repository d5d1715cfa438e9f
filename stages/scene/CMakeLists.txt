# Images: libpng and libjpeg-turbo (image_decoder.cpp); tinygltf's stb_image loader is
# replaced through its image-loader hook and never runs.
mg_library(mg_scene SOURCES
  gltf_access.cpp gltf_materials.cpp image_decoder.cpp ray_tracer.cpp scene.cpp scene_loader.cpp
  LINKS mg_core mg_format_common embree TinyGLTF::TinyGLTF TBB::tbb PNG::PNG JPEG::JPEG)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/scene_test.cpp)
  mg_gtest(scene_test SOURCES scene_test.cpp ray_tracer_test.cpp scene_input_test.cpp
           image_decoder_test.cpp LINKS mg_scene GTest::gmock PNG::PNG JPEG::JPEG)
endif()
