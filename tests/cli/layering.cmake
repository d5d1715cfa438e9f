# The layering of the code (README.md, "Layout"): nothing under formats/ includes stages/.
add_test(NAME layering.formats_below_stages
         COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/scripts/check_layering.cmake)
set_tests_properties(layering.formats_below_stages PROPERTIES LABELS "unit;cli")
