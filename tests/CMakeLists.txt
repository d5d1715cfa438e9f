add_subdirectory(support)
add_subdirectory(fuzz)
add_subdirectory(stability)
add_subdirectory(bias)
# CLI tests: each file tests/cli/*.cmake adds its own add_test() calls.
file(GLOB MG_CLI_TEST_FILES ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cmake)
foreach(f ${MG_CLI_TEST_FILES})
  include(${f})
endforeach()

# $TMPDIR of every test: ${MG_TEST_TMPDIR}, emptied first; test_tmpdir.leftovers runs after all
# the others (a fixture cleanup) and fails listing whatever they left there.
add_test(NAME test_tmpdir.setup
         COMMAND bash -c "rm -rf \"$1\" && mkdir -p \"$1\"" setup ${MG_TEST_TMPDIR})
add_test(NAME test_tmpdir.leftovers
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/scripts/leftovers.sh ${MG_TEST_TMPDIR})
set_tests_properties(test_tmpdir.setup PROPERTIES FIXTURES_SETUP mg_test_tmpdir LABELS "unit;cli")
set_tests_properties(test_tmpdir.leftovers PROPERTIES FIXTURES_CLEANUP mg_test_tmpdir
                     LABELS "unit;cli")
get_property(mg_tests DIRECTORY PROPERTY TESTS)
foreach(t ${mg_tests})
  if(NOT t MATCHES "^test_tmpdir\\.")
    set_property(TEST ${t} APPEND PROPERTY FIXTURES_REQUIRED mg_test_tmpdir)
    set_property(TEST ${t} APPEND PROPERTY ENVIRONMENT TMPDIR=${MG_TEST_TMPDIR})
  endif()
endforeach()
