# mg-bench: the benchmark executable (a thin main over mg_bench) and its unit test.
mg_library(mg_bench SOURCES bench_util.cpp bias_bench.cpp bias_common.cpp equal_time_bench.cpp curve_compare.cpp emit_bench.cpp layers_bench.cpp
           cornell_bench.cpp cycles_bench.cpp layer_query_rate.cpp map_bench.cpp maps.cpp paper_bench.cpp ray_cast_rate.cpp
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

# mg-bench cycles: option errors fail before Blender is looked for; a missing Blender is a note
# and exit 0; with Blender installed, Cycles' mean at 32x32 agrees with path mode's within 3 %
# on both Cornell boxes (units, one-sided emission, the spot's falloff). The agreement test is
# skipped (not failed) where blender is not on PATH, as on the CI machine.
add_test(NAME bench.cycles_bad_spp COMMAND mg-bench cycles --cycles-spp 16,0)
set_tests_properties(bench.cycles_bad_spp PROPERTIES LABELS bench-quick WILL_FAIL TRUE)
add_test(NAME bench.cycles_no_blender COMMAND mg-bench cycles --blender ${CMAKE_CURRENT_BINARY_DIR}/no-such-blender)
set_tests_properties(bench.cycles_no_blender PROPERTIES LABELS bench-quick
                     PASS_REGULAR_EXPRESSION "cycles: skipped: .*no-such-blender")
add_test(NAME bench.cycles_agreement
         COMMAND mg-bench cycles --scenes cornell-box,cornell-box-spot --height 32
                 --cycles-spp 256 --reference path --ref-spp 16 --ref-samples 64
                 --ref-cache ${CMAKE_CURRENT_BINARY_DIR}/cycles-agreement/reference
                 --max-mean-diff 3 --threads 2 --out ${CMAKE_CURRENT_BINARY_DIR}/cycles-agreement)
set_tests_properties(bench.cycles_agreement PROPERTIES LABELS bench-quick TIMEOUT 600
                     SKIP_REGULAR_EXPRESSION "cycles: skipped:")
