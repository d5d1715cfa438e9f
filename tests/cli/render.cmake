# CLI tests of mg-render: --help, usage errors, and a layer file from another scene refused with
# a message naming the file. The fixture render_cli_inputs emits 2000 photons for
# scenes/room-area.gltf and builds its layer 0 (a second or so); the tests render tiny images.
if(TARGET mg-render AND TARGET mg-emit AND TARGET mg-layer)
  set(MG_RENDER_DIR ${CMAKE_CURRENT_BINARY_DIR}/render_cli)
  set(MG_RENDER_DRIVER ${MG_RENDER_DIR}/render_cli.sh)
  file(MAKE_DIRECTORY ${MG_RENDER_DIR})
  # usage: render_cli.sh EXPECT REGEX COMMAND...; EXPECT is "ok" (exit 0) or "fail" (exit 1 or
  # 2, not a crash); the output must match REGEX (grep -E) either way.
  file(WRITE ${MG_RENDER_DRIVER} [=[
set -u
expect=$1 regex=$2
shift 2
out=$("$@" 2>&1); rc=$?
fail() { echo "FAIL: $*"; echo "--- output (exit status $rc):"; echo "$out"; exit 1; }
case $expect in
  ok) [ "$rc" -eq 0 ] || fail "exit status $rc, expected 0" ;;
  fail) [ "$rc" -eq 1 ] || [ "$rc" -eq 2 ] || fail "exit status $rc, expected 1 or 2" ;;
esac
echo "$out" | grep -Eq -- "$regex" || fail "no line matches /$regex/"
echo "ok: exit status $rc, output matches /$regex/"
]=])

  set(MG_AREA ${PROJECT_SOURCE_DIR}/scenes/room-area.gltf)
  set(MG_SPOT ${PROJECT_SOURCE_DIR}/scenes/room-spot.gltf)

  add_test(NAME render_cli_emit_area
           COMMAND $<TARGET_FILE:mg-emit> ${MG_AREA} -o ${MG_RENDER_DIR}/area.mgph
                   --photons 2000 --quiet)
  add_test(NAME render_cli_layer_area
           COMMAND $<TARGET_FILE:mg-layer> ${MG_RENDER_DIR}/area.mgph
                   -o ${MG_RENDER_DIR}/area0.mglayer --quiet)
  set_tests_properties(render_cli_emit_area PROPERTIES FIXTURES_SETUP render_cli_photons
                       LABELS cli)
  set_tests_properties(render_cli_layer_area PROPERTIES FIXTURES_SETUP render_cli_inputs
                       FIXTURES_REQUIRED render_cli_photons LABELS cli)

  # name, ok|fail, regex, arguments...
  function(mg_render_cli_test name expect regex)
    add_test(NAME render_cli_${name}
             COMMAND bash ${MG_RENDER_DRIVER} ${expect} ${regex} $<TARGET_FILE:mg-render> ${ARGN})
    set_tests_properties(render_cli_${name} PROPERTIES LABELS cli)
  endfunction()

  set(MG_TINY --width 8 --height 8 --fg-samples 4 --quiet)
  mg_render_cli_test(help ok "--gather MODE +footprint\\|atlas\\|nearest" --help)
  mg_render_cli_test(unknown_gather fail "unknown --gather mode 'bogus'"
                     ${MG_SPOT} -o ${MG_RENDER_DIR}/x.exr --gather bogus ${MG_TINY})
  mg_render_cli_test(footprint_needs_layers fail "--gather footprint needs --layers"
                     ${MG_SPOT} -o ${MG_RENDER_DIR}/x.exr --gather footprint ${MG_TINY})
  mg_render_cli_test(photons_needs_photons fail "--gather photons needs --photons"
                     ${MG_SPOT} -o ${MG_RENDER_DIR}/x.exr --gather photons ${MG_TINY})
  mg_render_cli_test(unknown_option fail "--no-such-option"
                     ${MG_SPOT} -o ${MG_RENDER_DIR}/x.exr --gather path --no-such-option)
  # The area room's layer against the spot room: refused, naming the layer file, no image.
  mg_render_cli_test(foreign_layer fail
                     "mg-render: error: [^ ]*area0\\.mglayer: built for another scene"
                     ${MG_SPOT} -o ${MG_RENDER_DIR}/foreign.exr --gather footprint
                     --layers ${MG_RENDER_DIR}/area0.mglayer ${MG_TINY})
  # The same layer with its own scene renders (so the refusal above is about the scene).
  mg_render_cli_test(own_layer ok "^"
                     ${MG_AREA} -o ${MG_RENDER_DIR}/own.exr --gather footprint
                     --layers ${MG_RENDER_DIR}/area0.mglayer ${MG_TINY})
  set_tests_properties(render_cli_foreign_layer render_cli_own_layer PROPERTIES
                       FIXTURES_REQUIRED render_cli_inputs)
  # The area room's photon file in photons mode against the spot room: refused, naming it.
  mg_render_cli_test(foreign_photons fail
                     "mg-render: error: [^ ]*area\\.mgph: photon file was emitted for another scene"
                     ${MG_SPOT} -o ${MG_RENDER_DIR}/foreign_ph.exr --gather photons
                     --photons ${MG_RENDER_DIR}/area.mgph ${MG_TINY})
  mg_render_cli_test(own_photons ok "^"
                     ${MG_AREA} -o ${MG_RENDER_DIR}/own_ph.exr --gather photons
                     --photons ${MG_RENDER_DIR}/area.mgph ${MG_TINY})
  set_tests_properties(render_cli_foreign_photons render_cli_own_photons PROPERTIES
                       FIXTURES_REQUIRED render_cli_photons)
  add_test(NAME render_cli_own_layer_wrote_image
           COMMAND ${CMAKE_COMMAND} -E sha256sum ${MG_RENDER_DIR}/own.exr)
  set_tests_properties(render_cli_own_layer_wrote_image PROPERTIES
                       DEPENDS render_cli_own_layer LABELS cli)
  add_test(NAME render_cli_foreign_layer_wrote_nothing
           COMMAND ${CMAKE_COMMAND} -E sha256sum ${MG_RENDER_DIR}/foreign.exr)
  set_tests_properties(render_cli_foreign_layer_wrote_nothing PROPERTIES
                       DEPENDS render_cli_foreign_layer WILL_FAIL TRUE LABELS cli)

  # Gather sampling (issue 13): the choice is validated, guided needs layers (photons and path
  # take them for the guide alone), the default is guided exactly when layers are given, and
  # the stats record the guide.
  mg_render_cli_test(gather_sampling_unknown fail "--gather-sampling must be cosine or guided"
                     ${MG_AREA} -o ${MG_RENDER_DIR}/x.exr --gather path --gather-sampling bogus
                     ${MG_TINY})
  mg_render_cli_test(guided_needs_layers fail "--gather-sampling guided needs --layers"
                     ${MG_AREA} -o ${MG_RENDER_DIR}/x.exr --gather path --gather-sampling guided
                     ${MG_TINY})
  mg_render_cli_test(cosine_path_refuses_layers fail "--layers is unused in --gather path"
                     ${MG_AREA} -o ${MG_RENDER_DIR}/x.exr --gather path --gather-sampling cosine
                     --layers ${MG_RENDER_DIR}/area0.mglayer ${MG_TINY})
  mg_render_cli_test(guide_mix_range fail "--guide-mix must be >= 0 and < 1"
                     ${MG_AREA} -o ${MG_RENDER_DIR}/x.exr --gather footprint --guide-mix 1
                     --layers ${MG_RENDER_DIR}/area0.mglayer ${MG_TINY})
  mg_render_cli_test(guide_level_absent fail "--guide-level 3: the chain has 1 layers"
                     ${MG_AREA} -o ${MG_RENDER_DIR}/x.exr --gather footprint --guide-level 3
                     --layers ${MG_RENDER_DIR}/area0.mglayer ${MG_TINY})
  mg_render_cli_test(guided_photons ok "^"
                     ${MG_AREA} -o ${MG_RENDER_DIR}/guided_ph.exr --gather photons
                     --photons ${MG_RENDER_DIR}/area.mgph --layers ${MG_RENDER_DIR}/area0.mglayer
                     --stats ${MG_RENDER_DIR}/guided_ph.json ${MG_TINY})
  # --guide-min-cut 0 keeps the guide that room-area's judgement drops (guide_dropped below:
  # its light comes evenly from everywhere, ALGORITHM.md §3).
  mg_render_cli_test(default_footprint ok "^"
                     ${MG_AREA} -o ${MG_RENDER_DIR}/default_fp.exr --gather footprint
                     --layers ${MG_RENDER_DIR}/area0.mglayer --guide-min-cut 0
                     --stats ${MG_RENDER_DIR}/default_fp.json ${MG_TINY})
  mg_render_cli_test(guide_dropped ok "^"
                     ${MG_AREA} -o ${MG_RENDER_DIR}/dropped.exr --gather footprint
                     --layers ${MG_RENDER_DIR}/area0.mglayer
                     --stats ${MG_RENDER_DIR}/dropped.json ${MG_TINY})
  mg_render_cli_test(guide_min_cut_range fail "--guide-min-cut must be in .0, 1."
                     ${MG_AREA} -o ${MG_RENDER_DIR}/x.exr --gather footprint --guide-min-cut 2
                     --layers ${MG_RENDER_DIR}/area0.mglayer ${MG_TINY})
  mg_render_cli_test(default_path ok "^"
                     ${MG_AREA} -o ${MG_RENDER_DIR}/default_path.exr --gather path
                     --stats ${MG_RENDER_DIR}/default_path.json ${MG_TINY})
  set_tests_properties(render_cli_cosine_path_refuses_layers render_cli_guide_mix_range
                       render_cli_guide_level_absent render_cli_default_footprint
                       render_cli_guide_dropped render_cli_guide_min_cut_range
                       PROPERTIES FIXTURES_REQUIRED render_cli_inputs)
  set_tests_properties(render_cli_guided_photons PROPERTIES
                       FIXTURES_REQUIRED "render_cli_inputs;render_cli_photons")
  foreach(check "guided_ph.json:\"gather_sampling\": \"guided\""
                "guided_ph.json:\"guide_anchors_built\": [1-9]"
                "guided_ph.json:\"guide_build_thread_s\": "
                "default_fp.json:\"gather_sampling\": \"guided\""
                "default_fp.json:\"guided_points\": [1-9]"
                "dropped.json:\"gather_sampling\": \"guided\""
                "dropped.json:\"guide_dropped\": true"
                "dropped.json:\"guided_points\": 0[,}]"
                "default_path.json:\"gather_sampling\": \"cosine\"")
    string(REGEX MATCH "^[^:]+" file "${check}")
    string(REGEX REPLACE "^[^:]+:" "" pattern "${check}")
    string(MAKE_C_IDENTIFIER "${check}" id)
    add_test(NAME render_cli_stats_${id}
             COMMAND bash -c "grep -Eq -- '${pattern}' '${MG_RENDER_DIR}/${file}'")
    set_tests_properties(render_cli_stats_${id} PROPERTIES LABELS cli DEPENDS
                         "render_cli_guided_photons;render_cli_default_footprint;render_cli_default_path;render_cli_guide_dropped")
  endforeach()
endif()
