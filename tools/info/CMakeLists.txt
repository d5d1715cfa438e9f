mg_library(mg_info SOURCES file_info.cpp
           LINKS mg_format_photons mg_format_image mg_scene mg_lights mg_core)
# Layer files are described only when the layer format library is part of the build.
if(TARGET mg_format_layer)
  target_link_libraries(mg_info PUBLIC mg_format_layer)
  target_compile_definitions(mg_info PRIVATE MG_INFO_HAS_LAYER=1)
endif()
mg_executable(mg-info SOURCES main.cpp LINKS mg_info)
