# Layer format CLI checks: the query benchmark runs end to end on a small layer
# (writes, maps, verifies and queries temporary files; every method must agree on hit counts).
if(TARGET mg-layer-query-bench)
  add_test(NAME layer_format.query_bench_quick
           COMMAND $<TARGET_FILE:mg-layer-query-bench> --quick --dir ${CMAKE_BINARY_DIR})
  set_tests_properties(layer_format.query_bench_quick PROPERTIES LABELS "cli;bench" TIMEOUT 120)
  add_test(NAME layer_format.query_bench_rejects_unknown_option
           COMMAND $<TARGET_FILE:mg-layer-query-bench> --no-such-option)
  set_tests_properties(layer_format.query_bench_rejects_unknown_option PROPERTIES
                       LABELS cli WILL_FAIL TRUE)
endif()
