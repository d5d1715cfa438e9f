#!/usr/bin/env bash
# Runs each libFuzzer target for SECONDS: tools/fuzz.sh SECONDS [target...]
#   Builds the targets with clang++ -fsanitize=fuzzer-no-link,address,undefined into build-fuzz/
#   (only the fuzz targets and what they link), then fuzzes each one, two at a time at most
#   (MG_FUZZ_JOBS, default 2), starting from the committed corpus tests/fuzz/corpus/<target>.
#   New inputs go to build-fuzz/corpus/<target> (not committed); crashes, leaks and timeouts
#   to build-fuzz/artifacts/<target>/. Prints executions per target; exit 1 if any target failed.
#   Targets: fuzz_photon_file fuzz_layer_file fuzz_scene fuzz_image fuzz_cli (default: all).
#   Environment: MG_FUZZ_BUILD (build-fuzz), MG_FUZZ_JOBS (2), MG_FUZZ_ARGS (extra libFuzzer flags).
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ $# -lt 1 || ! $1 =~ ^[0-9]+$ ]]; then
  echo "usage: tools/fuzz.sh SECONDS [target...]" >&2
  exit 2
fi
seconds=$1
shift
targets=("$@")
[[ ${#targets[@]} -gt 0 ]] || targets=(fuzz_photon_file fuzz_layer_file fuzz_scene fuzz_image fuzz_cli)
build=${MG_FUZZ_BUILD:-build-fuzz}
jobs=${MG_FUZZ_JOBS:-2}
flags="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined"
flags+=" -fno-omit-frame-pointer -g -O1"

cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMG_FUZZ=ON \
  -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang \
  -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_C_FLAGS="$flags" >/dev/null
cmake --build "$build" --target "${targets[@]}" -j"$jobs"

# The targets write each input to a private temporary directory; a crash leaves it behind.
export TMPDIR=$PWD/$build/tmp
mkdir -p "$TMPDIR"
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
run_one() {
  local t=$1 corpus=$build/corpus/$1 art=$build/artifacts/$1
  mkdir -p "$corpus" "$art"
  # -timeout: one input running longer is a hang; -rss_limit_mb: a memory blow-up is a bug.
  "$build/fuzz/$t" "$corpus" "tests/fuzz/corpus/$t" -max_total_time="$seconds" -timeout=10 \
    -rss_limit_mb=2048 -max_len=65536 -print_final_stats=1 -artifact_prefix="$art/" \
    ${MG_FUZZ_ARGS:-} >"$build/$t.log" 2>&1
}

mkdir -p "$build"
for t in "${targets[@]}"; do
  while [[ $(jobs -rp | wc -l) -ge $jobs ]]; do sleep 1; done
  echo "fuzzing $t for ${seconds}s (log: $build/$t.log)"
  (run_one "$t" && echo 0 >"$build/$t.rc" || echo $? >"$build/$t.rc") &
done
wait

failed=0
printf '%-18s %12s %8s %s\n' target executions corpus result
for t in "${targets[@]}"; do
  rc=$(cat "$build/$t.rc")
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$build/$t.log" | tail -1 | grep -o '[0-9]*$' || echo '?')
  files=$(find "$build/corpus/$t" -type f | wc -l)
  result=ok
  if [[ $rc != 0 ]]; then
    result="FAILED (rc $rc): $(ls "$build/artifacts/$t" | tr '\n' ' ')"
    failed=1
  fi
  printf '%-18s %12s %8s %s\n' "$t" "$execs" "$files" "$result"
done
exit $failed
