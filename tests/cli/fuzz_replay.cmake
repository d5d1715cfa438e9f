# Replays the committed fuzz corpus (seeds and every crash input found so far) through each
# fuzz target built without libFuzzer (tests/fuzz/replay_main.cpp). Label: fuzz-replay.
foreach(t fuzz_photon_file fuzz_layer_file fuzz_scene fuzz_image fuzz_cli)
  if(TARGET ${t}_replay)
    add_test(NAME ${t}.replay
             COMMAND ${t}_replay ${PROJECT_SOURCE_DIR}/tests/fuzz/corpus/${t})
    set_tests_properties(${t}.replay PROPERTIES LABELS fuzz-replay TIMEOUT 120)
  endif()
endforeach()
