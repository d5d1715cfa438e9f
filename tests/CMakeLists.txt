add_subdirectory(support)
add_subdirectory(fuzz)
add_subdirectory(stability)
# CLI tests: each file tests/cli/*.cmake adds its own add_test() calls.
file(GLOB MG_CLI_TEST_FILES ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cmake)
foreach(f ${MG_CLI_TEST_FILES})
  include(${f})
endforeach()
