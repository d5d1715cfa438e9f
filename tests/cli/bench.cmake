# mg-bench sweep --quick (CI): runs the whole sweep on a tiny image and checks the CSV schema.
# Timings are never asserted; only that the pipeline ran and the table is well formed.
if(TARGET mg-bench)
  add_test(NAME bench.sweep_quick
           COMMAND ${CMAKE_COMMAND} -DMG_BENCH=$<TARGET_FILE:mg-bench>
                   -DOUT=${CMAKE_BINARY_DIR}/bench-quick
                   -P ${PROJECT_SOURCE_DIR}/tools/bench/check_sweep_csv.cmake)
  set_tests_properties(bench.sweep_quick PROPERTIES LABELS bench-quick TIMEOUT 120)
  # The map itself against path-traced irradiance at the camera's hits (docs/BIAS.md cause 9).
  add_test(NAME bench.map_cornell
           COMMAND ${CMAKE_COMMAND} -DMG_BENCH=$<TARGET_FILE:mg-bench>
                   -DOUT=${CMAKE_BINARY_DIR}/bench-map
                   -P ${PROJECT_SOURCE_DIR}/tools/bench/check_map_csv.cmake)
  set_tests_properties(bench.map_cornell PROPERTIES LABELS bench-quick TIMEOUT 300)
  add_test(NAME bench.usage COMMAND mg-bench nonsense)
  set_tests_properties(bench.usage PROPERTIES LABELS bench-quick WILL_FAIL TRUE)
endif()
