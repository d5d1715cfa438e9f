# mg_library(NAME SOURCES... LINKS ...): a static library with the project's include root.
function(mg_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LINKS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_LINKS} PRIVATE mg_warnings)
endfunction()

# mg_executable(mg-name SOURCES... LINKS ...): a thin main linking a stage library.
function(mg_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LINKS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LINKS} mg_warnings)
endfunction()

# mg_gtest(NAME SOURCES... LINKS ...): a GoogleTest binary whose cases all show in CTest, each
# with $TMPDIR in the build tree (checked for leftovers after the suite).
function(mg_gtest name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LINKS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  target_link_libraries(${name} PRIVATE ${ARG_LINKS} GTest::gtest_main mg_warnings)
  target_compile_definitions(${name} PRIVATE MG_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             MG_BINARY_DIR="${CMAKE_BINARY_DIR}")
  gtest_discover_tests(${name} WORKING_DIRECTORY ${CMAKE_BINARY_DIR} DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS unit ENVIRONMENT TMPDIR=${MG_TEST_TMPDIR}
                                  FIXTURES_REQUIRED mg_test_tmpdir)
endfunction()
