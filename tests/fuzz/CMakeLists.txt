# Fuzz targets, one per reader; each source opens with what it feeds the reader and checks.
# Always: <target>_replay, the target linked with replay_main.cpp, so any compiler's build runs
# the committed corpus (CTest label fuzz-replay, tests/cli/fuzz_replay.cmake).
# With -DMG_FUZZ=ON (clang; tools/fuzz.sh sets the sanitizer flags): <target> linked with
# libFuzzer.
set(MG_FUZZ_TARGETS fuzz_photon_file fuzz_layer_file fuzz_scene fuzz_image fuzz_cli)
set(fuzz_photon_file_LINKS mg_format_photons)
set(fuzz_layer_file_LINKS mg_format_layer mg_core)
set(fuzz_scene_LINKS mg_scene)
set(fuzz_image_LINKS mg_scene)
set(fuzz_cli_LINKS mg_core)

foreach(t ${MG_FUZZ_TARGETS})
  add_executable(${t}_replay ${t}.cpp replay_main.cpp)
  target_link_libraries(${t}_replay PRIVATE ${${t}_LINKS} mg_warnings)
  set_target_properties(${t}_replay PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  if(MG_FUZZ)
    if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
      message(FATAL_ERROR "MG_FUZZ needs clang (libFuzzer); use tools/fuzz.sh")
    endif()
    add_executable(${t} ${t}.cpp)
    target_link_libraries(${t} PRIVATE ${${t}_LINKS} mg_warnings)
    target_link_options(${t} PRIVATE -fsanitize=fuzzer)
    set_target_properties(${t} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  endif()
endforeach()
