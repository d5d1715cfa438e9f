#!/usr/bin/env bash
# AddressSanitizer + UndefinedBehaviorSanitizer build (all but mg-export-vdb), then the unit tests:
#   tools/sanitize.sh   configures build-asan/ with -DMG_SANITIZE=ON, builds, runs ctest -L unit,
#                       then replays the fuzz corpus under the sanitizers (ctest -L fuzz-replay:
#                       every file in tests/fuzz/corpus/<target>/, the crash inputs included, for
#                       every target in tests/cli/fuzz_replay.cmake)
# Environment: MG_ASAN_BUILD (build-asan), MG_JOBS (nproc).
# Prints the configure/build and test times; exit status is ctest's.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${MG_ASAN_BUILD:-build-asan}
jobs=${MG_JOBS:-$(nproc)}
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
start=$(date +%s)
# -O1 and no OpenVDB (mg-export-vdb alone takes over 13 minutes under ASan): CI's 20 minutes.
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=None -DCMAKE_CXX_FLAGS="-O1" -DMG_SANITIZE=ON \
    -DMG_WITH_VDB=OFF >/dev/null
# Keep going past a target that fails to build (another folder mid-edit), test what built,
# and still fail at the end.
rc=0
cmake --build "$build" -j"$jobs" -- -k || rc=$?
built=$(date +%s)
[[ $rc == 0 ]] || echo "sanitize: the build failed (rc $rc); testing what built" >&2
ctest --test-dir "$build" -L unit --output-on-failure -j"$jobs" --timeout 600 || rc=$?
ctest --test-dir "$build" -L fuzz-replay --output-on-failure -j"$jobs" --timeout 600 || rc=$?
done_=$(date +%s)
echo "sanitize: build $((built - start)) s, tests $((done_ - built)) s, total $((done_ - start)) s"
exit $rc
