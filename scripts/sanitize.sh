#!/usr/bin/env bash
# The sanitizer pass (run by scripts/test.sh after the Release tests; skip it
# there with SPLAM_SKIP_SANITIZERS=1): builds every library and test with
# AddressSanitizer + UndefinedBehaviorSanitizer (+ LeakSanitizer) in
# ./build-asan and runs ctest there. Any sanitizer report fails the run:
# the code is built with -fno-sanitize-recover=all, the runtimes abort on the
# first report, and the test log is searched for reports as a backstop.
#
# install_consumer_test is left out: it installs the (sanitized, static)
# libraries and links examples/embed against them without the sanitizer
# runtime, which cannot link; the Release pass runs it, and the installed
# headers and CMake package do not depend on the sanitizer flags.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs="$(nproc)"
start=$SECONDS
# -O1 -g1 (line tables, no local variables): ASan's reports keep file:line,
# and the build is about 40 % faster than at -O2 -g (solvers/eif.cc under
# ASan+UBSan: 122 s against 215 s), which keeps CI inside its limit.
cmake -S . -B build-asan -DSPLAM_SANITIZE=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DBUILD_BENCHMARKS=OFF "$@"
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
# The build runs the test binaries too (gtest_discover_tests lists them), so
# the runtime options are set before it.
cmake --build build-asan -j"$jobs"
echo "sanitize: build done ($((SECONDS - start)) s)" >&2
status=0
ctest --test-dir build-asan --output-on-failure -j"$jobs" \
  -E '^install_consumer_test$' || status=$?
log=build-asan/Testing/Temporary/LastTest.log
if [ -f "$log" ] && grep -Eq 'ERROR: (Address|Leak)Sanitizer|runtime error:|SUMMARY: (Address|Leak|UndefinedBehavior)Sanitizer' "$log"; then
  echo "sanitize: sanitizer report(s) in $log:" >&2
  grep -E -m 20 'ERROR: (Address|Leak)Sanitizer|runtime error:|SUMMARY: .*Sanitizer' "$log" >&2
  status=1
fi
if [ "$status" -ne 0 ]; then
  echo "sanitize: FAILED" >&2
  exit "$status"
fi
echo "sanitize: every test passed under ASan+UBSan+LSan ($((SECONDS - start)) s)" >&2
