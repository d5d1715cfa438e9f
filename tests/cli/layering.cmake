# The layering of the code (README.md, "Layout"): nothing under formats/ includes stages/, and
# a stage includes only the stages it builds on (scripts/check_layering.cmake's table).
add_test(NAME layering.includes
         COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/scripts/check_layering.cmake)
set_tests_properties(layering.includes PROPERTIES LABELS "unit;cli")
