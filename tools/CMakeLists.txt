foreach(dir info compare bench export_vdb)
  if(dir STREQUAL "export_vdb" AND NOT MG_WITH_VDB)
    continue()
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
# mg-slurm and its helpers beside the executables they run (tools/slurm/mg-slurm's --bin).
foreach(script mg-slurm tasks.sh summary.sh cluster.sh)
  configure_file(${CMAKE_CURRENT_SOURCE_DIR}/slurm/${script} ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/${script}
                 COPYONLY)
endforeach()
