# Behaviour tests of the stage executables through their command lines: the contract scripts
# rely on (--help/--version/usage errors, "-" for pipes, one-line errors with the byte offset,
# no partial outputs, thread-count independence, mg-run's outputs). The checks are bash scripts
# in cli/scripts/ (README.md there lists them); every file they write is under
# ${CMAKE_BINARY_DIR}/cli-work/<test>/. Label: cli.
if(TARGET mg-emit AND TARGET mg-layer AND TARGET mg-render AND TARGET mg-run AND TARGET mg-info)
  set(MG_STAGES_SCRIPTS ${CMAKE_CURRENT_SOURCE_DIR}/cli/scripts)
  set(MG_STAGES_WORK ${CMAKE_BINARY_DIR}/cli-work)
  set(MG_STAGES_INPUTS ${MG_STAGES_WORK}/inputs)
  set(MG_STAGES_BIN $<TARGET_FILE_DIR:mg-emit>)
  set(MG_STAGES_SCENE ${PROJECT_SOURCE_DIR}/scenes/room-spot.gltf)

  # mg_stages_test(NAME SCRIPT ARGS...): bash SCRIPT ARGS..., after the shared inputs exist
  # (except for usage.* and run.*, which need none). Exit 77 means skipped.
  function(mg_stages_test name script)
    add_test(NAME stages_cli.${name} COMMAND bash ${MG_STAGES_SCRIPTS}/${script} ${ARGN})
    set_tests_properties(stages_cli.${name} PROPERTIES LABELS cli TIMEOUT 300
                         SKIP_RETURN_CODE 77)
    if(NOT name MATCHES "^(usage|run)\\.")
      set_tests_properties(stages_cli.${name} PROPERTIES FIXTURES_REQUIRED stages_cli_inputs)
    endif()
  endfunction()

  add_test(NAME stages_cli.inputs
           COMMAND bash ${MG_STAGES_SCRIPTS}/fixture.sh ${MG_STAGES_BIN} ${MG_STAGES_SCENE}
                   ${MG_STAGES_INPUTS})
  set_tests_properties(stages_cli.inputs PROPERTIES LABELS cli TIMEOUT 60
                       FIXTURES_SETUP stages_cli_inputs)
  add_test(NAME stages_cli.inputs.cleanup COMMAND ${CMAKE_COMMAND} -E rm -rf ${MG_STAGES_INPUTS})
  set_tests_properties(stages_cli.inputs.cleanup PROPERTIES LABELS cli
                       FIXTURES_CLEANUP stages_cli_inputs)

  # --help, --version, an unknown option.
  set(MG_STAGES_EXES mg-emit mg-layer mg-render mg-run mg-info)
  foreach(exe mg-compare mg-export-vdb)
    if(TARGET ${exe})
      list(APPEND MG_STAGES_EXES ${exe})
    endif()
  endforeach()
  foreach(exe ${MG_STAGES_EXES})
    mg_stages_test(usage.${exe} usage.sh $<TARGET_FILE:${exe}> ${exe}
                   ${MG_STAGES_WORK}/usage.${exe})
  endforeach()

  # "-" for stdin and stdout.
  mg_stages_test(pipe pipe.sh ${MG_STAGES_BIN} ${MG_STAGES_SCENE} ${MG_STAGES_INPUTS}
                 ${MG_STAGES_WORK}/pipe)

  # Damaged inputs: reader x format x damage.
  set(MG_STAGES_DAMAGE truncated flip magic empty newer missing)
  foreach(tool layer info render render-photons)
    foreach(format photons layer)
      if((tool STREQUAL "render" AND format STREQUAL "photons") OR
         (tool STREQUAL "render-photons" AND format STREQUAL "layer"))
        continue()
      endif()
      set(cases ${MG_STAGES_DAMAGE})
      if(format STREQUAL "layer")
        list(APPEND cases cells)
      endif()
      foreach(case ${cases})
        mg_stages_test(bad_input.${tool}.${format}.${case} bad_input.sh ${MG_STAGES_BIN}
                       ${MG_STAGES_SCENE} ${MG_STAGES_INPUTS}
                       ${MG_STAGES_WORK}/bad_input.${tool}.${format}.${case}
                       ${tool} ${format} ${case})
      endforeach()
    endforeach()
  endforeach()

  # Output bytes independent of --threads.
  foreach(part emit layer)
    mg_stages_test(determinism.${part} determinism.sh ${MG_STAGES_BIN} ${MG_STAGES_SCENE}
                   ${MG_STAGES_WORK}/determinism.${part} ${part})
  endforeach()
  if(TARGET mg-compare)
    mg_stages_test(determinism.render determinism.sh ${MG_STAGES_BIN} ${MG_STAGES_SCENE}
                   ${MG_STAGES_WORK}/determinism.render render $<TARGET_FILE:mg-compare>)
  endif()

  # Atomic outputs: SIGKILL mid-write, and a full disk.
  foreach(mode replace new)
    mg_stages_test(atomic_kill.${mode} atomic_kill.sh ${MG_STAGES_BIN} ${MG_STAGES_SCENE}
                   ${MG_STAGES_INPUTS} ${MG_STAGES_WORK}/atomic_kill.${mode} ${mode})
  endforeach()
  foreach(stage emit emit-small emit-replace emit-stdout layer render)
    mg_stages_test(disk_full.${stage} disk_full.sh ${MG_STAGES_BIN} ${MG_STAGES_SCENE}
                   ${MG_STAGES_INPUTS} ${MG_STAGES_WORK}/disk_full.${stage} ${stage})
  endforeach()

  # Outputs that are not regular files are written in place; a symlink is replaced through.
  foreach(kind chardev fifo symlink)
    mg_stages_test(special_outputs.${kind} special_outputs.sh ${MG_STAGES_BIN} ${MG_STAGES_SCENE}
                   ${MG_STAGES_INPUTS} ${MG_STAGES_WORK}/special_outputs.${kind} ${kind})
  endforeach()

  # SIGINT, SIGTERM, SIGHUP mid-work: temporaries removed, exit status 128 + signal.
  foreach(stage emit layer render)
    foreach(sig INT TERM HUP)
      mg_stages_test(signals.${stage}.${sig} signals.sh ${MG_STAGES_BIN} ${MG_STAGES_SCENE}
                     ${MG_STAGES_INPUTS} ${MG_STAGES_WORK}/signals.${stage}.${sig} ${stage} ${sig})
    endforeach()
  endforeach()

  # "-" where the README promises it (and the README's own pipeline examples).
  set(MG_STAGES_COMPARE "")
  if(TARGET mg-compare)
    set(MG_STAGES_COMPARE $<TARGET_FILE:mg-compare>)
  endif()
  mg_stages_test(stdio stdio.sh ${MG_STAGES_BIN} ${MG_STAGES_SCENE} ${MG_STAGES_INPUTS}
                 ${MG_STAGES_WORK}/stdio ${MG_STAGES_COMPARE})
  mg_stages_test(readme_pipes readme_pipes.sh ${MG_STAGES_BIN} ${PROJECT_SOURCE_DIR}
                 ${MG_STAGES_WORK}/readme_pipes)

  # Issue 12: mg-render's progressive passes: --time reproduced by --passes, --noise within
  # its bound of the full render, an interrupt keeping the finished passes.
  foreach(case time noise run INT TERM)
    mg_stages_test(passes.${case} passes.sh ${MG_STAGES_BIN} ${MG_STAGES_SCENE}
                   ${MG_STAGES_INPUTS} ${MG_STAGES_WORK}/passes.${case} ${case}
                   ${MG_STAGES_COMPARE})
  endforeach()

  # mg-info on glTF scenes and mg-render's EXRs.
  foreach(kind gltf exr)
    mg_stages_test(info.${kind} info_files.sh ${MG_STAGES_BIN} ${MG_STAGES_SCENE}
                   ${MG_STAGES_INPUTS} ${MG_STAGES_WORK}/info.${kind} ${kind})
  endforeach()

  # Progress only on a terminal.
  foreach(stage emit layer0 layer0-ooc layer1 render)
    mg_stages_test(progress.${stage} progress.sh ${MG_STAGES_BIN} ${MG_STAGES_SCENE}
                   ${MG_STAGES_INPUTS} ${MG_STAGES_WORK}/progress.${stage} ${stage})
  endforeach()

  # The --memory contract: peaks under the budget, bytes independent of it.
  foreach(part layer render)
    if(part STREQUAL "render" AND NOT TARGET mg-compare)
      continue()
    endif()
    mg_stages_test(memory.${part} memory.sh ${MG_STAGES_BIN} ${MG_STAGES_SCENE}
                   ${MG_STAGES_WORK}/memory.${part} ${part})
    set_tests_properties(stages_cli.memory.${part} PROPERTIES TIMEOUT 600)
  endforeach()

  # Sharded emission: mg-layer over the shards = over the whole file (issue 14).
  mg_stages_test(shards shards.sh ${MG_STAGES_BIN} ${MG_STAGES_SCENE}
                 ${PROJECT_SOURCE_DIR}/scenes/room-area.gltf ${MG_STAGES_WORK}/shards)

  # Tiled rendering: the tiles joined = the untiled render (issue 14).
  mg_stages_test(tiles tiles.sh ${MG_STAGES_BIN} ${MG_STAGES_SCENE} ${MG_STAGES_INPUTS}
                 ${MG_STAGES_WORK}/tiles)

  # mg-slurm on a private single-node Slurm (skipped without slurm-wlm and munge).
  mg_stages_test(slurm slurm.sh ${MG_STAGES_BIN} ${MG_STAGES_SCENE} ${MG_STAGES_WORK}/slurm)

  # The whole pipeline.
  foreach(mode default keep bad-scene)
    mg_stages_test(run.${mode} run.sh ${MG_STAGES_BIN} ${MG_STAGES_WORK}/run.${mode} ${mode})
  endforeach()
  # Signals to mg-run alone: passed on, no stage left; interrupted, then resumed.
  foreach(sig INT TERM KILL)
    mg_stages_test(run.signal.${sig} run_interrupt.sh ${MG_STAGES_BIN}
                   ${MG_STAGES_WORK}/run.signal.${sig} ${sig} ${MG_STAGES_COMPARE})
  endforeach()
  mg_stages_test(run.resume run_resume.sh ${MG_STAGES_BIN} ${MG_STAGES_WORK}/run.resume)
  # Issue 12: one chain for every camera, refused on content changes; the chain's files as a
  # user handles them; option errors naming the option and its limit.
  mg_stages_test(run.views views.sh ${MG_STAGES_BIN} ${PROJECT_SOURCE_DIR}/scenes
                 ${MG_STAGES_WORK}/run.views)
  mg_stages_test(run.chain chain.sh ${MG_STAGES_BIN} ${MG_STAGES_WORK}/run.chain)
  mg_stages_test(options options.sh ${MG_STAGES_BIN} ${MG_STAGES_SCENE} ${MG_STAGES_INPUTS}
                 ${MG_STAGES_WORK}/options)
endif()
