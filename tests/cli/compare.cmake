# CLI tests of mg-compare. Inputs are written at test time by mg-make-test-exr (fixture
# compare_inputs): ref = 0.5 everywhere, offset = 0.75 (RMSE 0.25 exactly), hot = ref with
# pixel (3,2) at 8.5 (RMSE over 8x8 = 8/8 = 1), small = 4x4.
if(TARGET mg-compare AND TARGET mg-make-test-exr)
  set(MG_COMPARE_DIR ${CMAKE_CURRENT_BINARY_DIR}/compare_cli)
  set(MG_RMSE_COMBINED "\"combined\": \\{[^}]*\"rmse\": ")

  add_test(NAME compare_cli_setup
           COMMAND ${CMAKE_COMMAND} -E make_directory ${MG_COMPARE_DIR})
  set_tests_properties(compare_cli_setup PROPERTIES FIXTURES_SETUP compare_dir LABELS cli)
  foreach(spec "ref;--value;0.5" "offset;--value;0.75" "hot;--hot;3,2;--hot-value;8.5"
               "small;--size;4,4" "nan;--nan;1,1;--hot;1,1;--hot-value;99")
    list(POP_FRONT spec name)
    add_test(NAME compare_cli_make_${name}
             COMMAND $<TARGET_FILE:mg-make-test-exr> ${MG_COMPARE_DIR}/${name}.exr ${spec})
    set_tests_properties(compare_cli_make_${name} PROPERTIES
                         FIXTURES_SETUP compare_inputs FIXTURES_REQUIRED compare_dir LABELS cli)
  endforeach()

  # name, expected-output regex, arguments...
  function(mg_compare_test name regex)
    add_test(NAME compare_cli_${name} COMMAND $<TARGET_FILE:mg-compare> ${ARGN})
    set_tests_properties(compare_cli_${name} PROPERTIES FIXTURES_REQUIRED compare_inputs
                         LABELS cli PASS_REGULAR_EXPRESSION "${regex}")
  endfunction()

  mg_compare_test(json_offset "${MG_RMSE_COMBINED}0\\.25,[^}]*\"bias_ratio\": 1\\.5,"
                  ${MG_COMPARE_DIR}/offset.exr ${MG_COMPARE_DIR}/ref.exr --json)
  mg_compare_test(json_hot "${MG_RMSE_COMBINED}1,[^}]*\"max_x\": 3,[^}]*\"max_y\": 2,"
                  ${MG_COMPARE_DIR}/hot.exr ${MG_COMPARE_DIR}/ref.exr --json)
  # The hot pixel lies outside [4,8)x[0,8): the region is identical to the reference.
  mg_compare_test(json_region "\"pixels\": 32,.*${MG_RMSE_COMBINED}0,"
                  ${MG_COMPARE_DIR}/hot.exr ${MG_COMPARE_DIR}/ref.exr --json --region 4,0,8,8)
  mg_compare_test(json_nan "\"test_nan_pixels\": 1,.*${MG_RMSE_COMBINED}0,"
                  ${MG_COMPARE_DIR}/nan.exr ${MG_COMPARE_DIR}/ref.exr --json)
  mg_compare_test(json_epsilon "\"epsilon\": 0\\.5,[^}]*\"relmse\": 0\\.0833333333"
                  ${MG_COMPARE_DIR}/offset.exr ${MG_COMPARE_DIR}/ref.exr --json --epsilon 0.5)
  mg_compare_test(table "combined +0\\.25 "
                  ${MG_COMPARE_DIR}/offset.exr ${MG_COMPARE_DIR}/ref.exr)
  mg_compare_test(help "--epsilon E.*\\(0\\.01\\)" --help)
  mg_compare_test(heatmap "heatmap: "
                  ${MG_COMPARE_DIR}/hot.exr ${MG_COMPARE_DIR}/ref.exr
                  --heatmap ${MG_COMPARE_DIR}/heat.png)
  set_tests_properties(compare_cli_heatmap PROPERTIES FIXTURES_SETUP compare_heatmap)
  add_test(NAME compare_cli_heatmap_exists
           COMMAND ${CMAKE_COMMAND} -E sha256sum ${MG_COMPARE_DIR}/heat.png)
  set_tests_properties(compare_cli_heatmap_exists PROPERTIES
                       FIXTURES_REQUIRED compare_heatmap LABELS cli)

  # Bad input: a one-line error naming the file, and a non-zero exit status.
  mg_compare_test(size_message "mg-compare: error: [^\n]*small\\.exr: size 4x4 differs"
                  ${MG_COMPARE_DIR}/small.exr ${MG_COMPARE_DIR}/ref.exr)
  foreach(bad "size;${MG_COMPARE_DIR}/small.exr;${MG_COMPARE_DIR}/ref.exr"
              "region;${MG_COMPARE_DIR}/offset.exr;${MG_COMPARE_DIR}/ref.exr;--region;0,0,9,8"
              "missing;${MG_COMPARE_DIR}/none.exr;${MG_COMPARE_DIR}/ref.exr"
              "option;${MG_COMPARE_DIR}/offset.exr;${MG_COMPARE_DIR}/ref.exr;--bogus"
              "epsilon;${MG_COMPARE_DIR}/offset.exr;${MG_COMPARE_DIR}/ref.exr;--epsilon;0"
              "one_file;${MG_COMPARE_DIR}/offset.exr")
    list(POP_FRONT bad name)
    add_test(NAME compare_cli_fails_${name} COMMAND $<TARGET_FILE:mg-compare> ${bad})
    set_tests_properties(compare_cli_fails_${name} PROPERTIES
                         FIXTURES_REQUIRED compare_inputs WILL_FAIL TRUE LABELS cli)
  endforeach()
endif()
