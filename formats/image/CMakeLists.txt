mg_library(mg_format_image SOURCES image.cpp exr_io.cpp png_io.cpp
  LINKS mg_format_common OpenEXR::OpenEXR PNG::PNG)
mg_gtest(image_test SOURCES image_test.cpp LINKS mg_format_image)
