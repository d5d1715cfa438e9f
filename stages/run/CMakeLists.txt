mg_library(mg_pipeline SOURCES pipeline.cpp resume.cpp
           LINKS mg_core mg_format_common mg_format_layer mg_format_photons)
mg_executable(mg-run SOURCES main.cpp LINKS mg_pipeline mg_scene mg_layer mg_format_layer)
target_compile_definitions(mg-run PRIVATE MG_DEFAULT_SCENE="${PROJECT_SOURCE_DIR}/scenes/room-spot.gltf")
# mg-run spawns its sibling stages.
add_dependencies(mg-run mg-emit mg-layer mg-render)
