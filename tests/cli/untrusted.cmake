# Untrusted scenes and sizes through the executables (tests/cli/scripts/untrusted.sh): refused
# before any work with one error line, or noted once. Label: cli.
if(TARGET mg-emit AND TARGET mg-run)
  foreach(mode huge-output required-ext missing-texture albedo notes-once)
    add_test(NAME stages_cli.untrusted.${mode}
             COMMAND bash ${CMAKE_CURRENT_LIST_DIR}/scripts/untrusted.sh $<TARGET_FILE_DIR:mg-emit>
                     ${PROJECT_SOURCE_DIR}/scenes/room-spot.gltf
                     ${CMAKE_BINARY_DIR}/cli-work/untrusted.${mode} ${mode})
    set_tests_properties(stages_cli.untrusted.${mode} PROPERTIES LABELS cli TIMEOUT 300)
  endforeach()
endif()
