# CLI tests of mg-info against the committed photon golden file (and the layer one when layer
# support is built). Corrupt and truncated copies are made at test time, in the build tree, by
# a small bash driver written here (a bracket argument, so no CMake escaping in the script).
if(TARGET mg-info)
  set(MG_INFO_DIR ${CMAKE_CURRENT_BINARY_DIR}/info_cli)
  set(MG_INFO_DRIVER ${MG_INFO_DIR}/info_cli.sh)
  file(MAKE_DIRECTORY ${MG_INFO_DIR})
  file(WRITE ${MG_INFO_DRIVER} [=[
# usage: info_cli.sh MG_INFO GOLDEN SCRATCH_DIR MODE [ARG]; exit 0 when mg-info behaved.
set -u
info=$1 golden=$2 dir=$3 mode=$4 arg=${5:-}
mkdir -p "$dir"
out=$dir/$mode.out
fail() { echo "FAIL: $*"; echo "--- mg-info output:"; cat "$out"; exit 1; }
run() { "$info" "$@" >"$out" 2>&1; rc=$?; }
expect_rc() { [ "$rc" -eq "$1" ] || fail "exit status $rc, expected $1"; }
expect_failed() { [ "$rc" -ne 0 ] || fail "exit status 0, expected a failure"; }
expect() { grep -Eq -- "$1" "$out" || fail "no line matches /$1/"; }
expect_not() { ! grep -Eq -- "$1" "$out" || fail "a line matches /$1/"; }
# Copy of the golden file with byte $1 XORed with 0x10 (cmp checks exactly one byte differs).
corrupt_copy() {
  cp "$golden" "$2" && chmod u+w "$2"
  local b; b=$(od -An -tu1 -j"$1" -N1 "$golden" | tr -d ' ')
  printf "\\x$(printf %02x $((b ^ 16)))" | dd of="$2" bs=1 seek="$1" conv=notrunc status=none
  [ "$(cmp -l "$golden" "$2" | wc -l)" -eq 1 ] || { echo "FAIL: could not flip byte $1"; exit 1; }
}
case $mode in
  header)
    run "$golden"; expect_rc 0
    expect '^  emitted paths: +12$'; expect '^  chunk paths: +6$'; expect '^  stored photons: +10$'
    expect '^  chunks: +2$'; expect '^  total power: +12 6 3 W$'
    expect '^  content hash: +2c63602bd4e0648c$'; expect '^  file size: +664$'
    expect '^  surface samples: +5$'
    expect_not ': OK$' ;;
  verify)
    run --verify "$golden"; expect_rc 0; expect 'v2-small\.mgph: OK$' ;;
  json)
    run --json --verify "$golden"; expect_rc 0
    expect '"content_hash": "2c63602bd4e0648c"'; expect '"emitted_count": 12,'
    expect '"verified": true' ;;
  stdin)
    "$info" --verify - <"$golden" >"$out" 2>&1; rc=$?; expect_rc 0; expect '^-: OK$' ;;
  corrupt)
    corrupt_copy "$arg" "$dir/corrupt$arg.mgph"
    run --verify "$dir/corrupt$arg.mgph"; expect_failed
    expect "^mg-info: error: .*corrupt$arg\\.mgph: offset [0-9]+: "; expect_not ': OK$' ;;
  continues)
    corrupt_copy 300 "$dir/bad.mgph"
    run --verify "$dir/bad.mgph" "$golden"; expect_failed
    expect 'bad\.mgph: offset [0-9]+: .*CRC32C'; expect 'v2-small\.mgph: OK$' ;;
  truncated)
    head -c 300 "$golden" >"$dir/cut.mgph"
    run --verify "$dir/cut.mgph"; expect_failed; expect 'cut\.mgph: offset 300: truncated'
    run "$dir/cut.mgph"; expect_failed; expect 'cut\.mgph: offset [0-9]+: ' ;;
  magic)
    printf 'not a photon file at all\n' >"$dir/text.txt"
    run "$dir/text.txt"; expect_failed; expect 'text\.txt: offset 0: unknown magic' ;;
  layer)
    run --verify "$arg"; expect_rc 0; expect '^  level: +[0-9]+$'; expect ': OK$' ;;
  usage)
    run --no-such-option "$golden"; expect_rc 2; expect 'unknown option'
    run --help; expect_rc 0; expect '--verify'; expect '--json' ;;
  *) echo "unknown mode $mode"; exit 2 ;;
esac
exit 0
]=])

  set(MG_INFO_GOLDEN ${PROJECT_SOURCE_DIR}/tests/golden/photons/v2-small.mgph)
  function(mg_info_test name mode)
    add_test(NAME info_cli_${name}
             COMMAND bash ${MG_INFO_DRIVER} $<TARGET_FILE:mg-info> ${MG_INFO_GOLDEN}
                     ${MG_INFO_DIR}/${name} ${mode} ${ARGN})
    set_tests_properties(info_cli_${name} PROPERTIES LABELS cli)
  endfunction()

  mg_info_test(header header)
  mg_info_test(verify_golden verify)
  mg_info_test(json json)
  mg_info_test(stdin stdin)
  # One flipped byte in the preamble, the header body, a chunk header, a photon payload, a
  # sample payload, the trailer.
  foreach(offset 9 60 140 300 500 600)
    mg_info_test(verify_corrupt_${offset} corrupt ${offset})
  endforeach()
  mg_info_test(continues_after_error continues)
  mg_info_test(truncated truncated)
  mg_info_test(unknown_magic magic)
  mg_info_test(usage usage)
  if(TARGET mg_format_layer AND EXISTS ${PROJECT_SOURCE_DIR}/tests/golden/layer/v2-small.mglayer)
    mg_info_test(layer_verify layer ${PROJECT_SOURCE_DIR}/tests/golden/layer/v2-small.mglayer)
  endif()
endif()
