# CLI tests of mg-export-vdb (the point-by-point checks are in export_vdb_test). A small bash
# driver (a bracket argument, so no CMake escaping) checks the exit status and the output.
if(TARGET mg-export-vdb)
  set(MG_EXPORT_VDB_DIR ${CMAKE_CURRENT_BINARY_DIR}/export_vdb_cli)
  set(MG_EXPORT_VDB_DRIVER ${MG_EXPORT_VDB_DIR}/export_vdb_cli.sh)
  file(MAKE_DIRECTORY ${MG_EXPORT_VDB_DIR})
  file(WRITE ${MG_EXPORT_VDB_DRIVER} [=[
# usage: export_vdb_cli.sh MG_EXPORT_VDB SCRATCH_DIR MODE [ARG]; exit 0 when it behaved.
set -u
tool=$1 dir=$2 mode=$3 arg=${4:-}
mkdir -p "$dir"
out=$dir/$mode.out
fail() { echo "FAIL: $*"; echo "--- mg-export-vdb output:"; cat "$out"; exit 1; }
run() { "$tool" "$@" >"$out" 2>&1; rc=$?; }
expect_rc() { [ "$rc" -eq "$1" ] || fail "exit status $rc, expected $1"; }
expect_failed() { [ "$rc" -ne 0 ] || fail "exit status 0, expected a failure"; }
expect() { grep -Eq -- "$1" "$out" || fail "no line matches /$1/"; }
no_temporaries() { ! ls "$dir" | grep -q '\.tmp\.' || fail "temporary left in $dir"; }
case $mode in
  help)
    run --help; expect_rc 0
    expect '--volume'; expect '--voxel-size'; expect '"points"'; expect '"irradiance"'
    expect '"density"'; expect 'WORLD positions'; expect 'origin' ;;
  missing)
    rm -f "$dir/missing.vdb"
    run "$dir/no-such-file.mgph" -o "$dir/missing.vdb"; expect_failed
    expect '^mg-export-vdb: error: .*no-such-file\.mgph: cannot open'
    [ ! -e "$dir/missing.vdb" ] || fail "output written"; no_temporaries ;;
  magic)
    printf 'not a photon file at all\n' >"$dir/text.txt"
    run "$dir/text.txt" -o "$dir/magic.vdb"; expect_failed
    expect '^mg-export-vdb: error: .*text\.txt: offset 0: unknown magic'; no_temporaries ;;
  usage)
    run "$arg"; expect_rc 2; expect '-o OUT.vdb is required'
    run "$arg" -o "$dir/u.vdb" --no-such-option; expect_rc 2; expect 'unknown option'
    run "$arg" -o "$dir/u.vdb" --volume; expect_rc 2; expect 'needs a layer file' ;;
  photons)
    rm -f "$dir/photons.vdb"
    run "$arg" -o "$dir/photons.vdb" --stats "$dir/photons.json"; expect_rc 0
    expect '10 photons'
    [ -s "$dir/photons.vdb" ] || fail "no output"; no_temporaries
    grep -Eq '"points": 10' "$dir/photons.json" || fail "stats: $(cat "$dir/photons.json")"
    grep -Eq '"peak_rss_bytes": [1-9]' "$dir/photons.json" || fail "stats without peak RSS"
    run "$arg" -o "$dir/quiet.vdb" --quiet; expect_rc 0
    [ ! -s "$out" ] || fail "--quiet printed something" ;;
  layer)
    run "$arg" -o "$dir/layer.vdb" --volume --stats "$dir/layer.json"; expect_rc 0
    expect 'volume [1-9][0-9]* voxels'; no_temporaries
    grep -Eq '"volume_voxels": [1-9]' "$dir/layer.json" || fail "stats: $(cat "$dir/layer.json")" ;;
  *) echo "unknown mode $mode"; exit 2 ;;
esac
exit 0
]=])

  function(mg_export_vdb_test name mode)
    add_test(NAME export_vdb_cli_${name}
             COMMAND bash ${MG_EXPORT_VDB_DRIVER} $<TARGET_FILE:mg-export-vdb>
                     ${MG_EXPORT_VDB_DIR}/${name} ${mode} ${ARGN})
    set_tests_properties(export_vdb_cli_${name} PROPERTIES LABELS cli)
  endfunction()

  set(MG_EXPORT_VDB_PHOTONS ${PROJECT_SOURCE_DIR}/tests/golden/photons/v2-small.mgph)
  set(MG_EXPORT_VDB_LAYER ${PROJECT_SOURCE_DIR}/tests/golden/layer/v2-small.mglayer)
  mg_export_vdb_test(help help)
  mg_export_vdb_test(missing_input missing)
  mg_export_vdb_test(unknown_magic magic)
  mg_export_vdb_test(usage usage ${MG_EXPORT_VDB_PHOTONS})
  mg_export_vdb_test(photons photons ${MG_EXPORT_VDB_PHOTONS})
  if(EXISTS ${MG_EXPORT_VDB_LAYER})
    mg_export_vdb_test(layer_volume layer ${MG_EXPORT_VDB_LAYER})
  endif()
endif()
