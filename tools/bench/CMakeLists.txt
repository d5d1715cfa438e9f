# mg-bench: the benchmark executable (a thin main over mg_bench) and its unit test.
mg_library(mg_bench SOURCES bench_util.cpp bias_bench.cpp bias_common.cpp equal_time_bench.cpp curve_compare.cpp emit_bench.cpp layers_bench.cpp
           cornell_bench.cpp layer_query_rate.cpp map_bench.cpp maps.cpp paper_bench.cpp ray_cast_rate.cpp
           reference.cpp render_bench.cpp sweep_bench.cpp
           LINKS mg_pipeline mg_compare mg_render mg_scene mg_format_layer mg_format_image mg_core TBB::tbb)
target_compile_definitions(mg_bench PRIVATE
                           MG_BENCH_DEFAULT_SCENE="${PROJECT_SOURCE_DIR}/scenes/room-spot.gltf"
                           MG_BENCH_SCENES_DIR="${PROJECT_SOURCE_DIR}/scenes"
                           MG_BENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
mg_executable(mg-bench SOURCES main.cpp LINKS mg_bench)
# mg-bench spawns its sibling stages.
add_dependencies(mg-bench mg-emit mg-layer mg-render)
mg_gtest(bench_test SOURCES bench_test.cpp LINKS mg_bench mg_test_support)
# mg-layer-query-bench: the layer file's queries on synthetic layers against point_index.h.
mg_executable(mg-layer-query-bench SOURCES layer_query_bench.cpp LINKS mg_format_layer)
