# cmake -DMG_BENCH=<mg-bench> -DOUT=<dir> -P check_map_csv.cmake
# The Cornell box's layer-0 map at the camera's hits against path-traced irradiance there
# (`mg-bench map --scenes cornell-box --samples 64`): over the image within 1 % and no 16x16
# tile above 1.3. Measured: 1.0022 and 1.095 at 1024 paths; with the surface samples' old
# probe rule (docs/BIAS.md cause 9) 1.0117 and 1.72 (the short box's front face). The image's
# own noise at 64 paths a pixel is ~0.1 % (16 384 pixels, ~15 % each).
cmake_minimum_required(VERSION 3.18)
if(NOT MG_BENCH OR NOT OUT)
  message(FATAL_ERROR "usage: cmake -DMG_BENCH=... -DOUT=... -P check_map_csv.cmake")
endif()
file(REMOVE ${OUT}/map-L0.csv)
execute_process(COMMAND ${MG_BENCH} map --scenes cornell-box --samples 64 --out ${OUT}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "mg-bench map failed (${rc}):\n${out}\n${err}")
endif()
file(STRINGS ${OUT}/map-L0.csv lines)
list(GET lines 0 header)
set(want "scene,level,map/path,tiles,tiles_off_5%,lowest_tile,highest_tile,no_estimate_%")
if(NOT header STREQUAL want)
  message(FATAL_ERROR "map-L0.csv header is\n  ${header}\nexpected\n  ${want}")
endif()
list(GET lines 1 row)
string(REPLACE "," ";" f "${row}")
list(GET f 2 ratio)
list(GET f 6 highest)
list(GET f 7 missing)
message(STATUS "cornell-box: map/path ${ratio}, highest tile ${highest}, no estimate ${missing} %")
if(ratio LESS 0.99 OR ratio GREATER 1.01)
  message(FATAL_ERROR "map/path over the image is ${ratio}, not within 1 %\n${out}")
endif()
if(highest GREATER 1.3)
  message(FATAL_ERROR "a tile's map/path is ${highest} (> 1.3)\n${out}")
endif()
if(missing GREATER 1)
  message(FATAL_ERROR "${missing} % of the camera's hits found no estimate")
endif()
