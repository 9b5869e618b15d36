#!/usr/bin/env bash
# Builds the libFuzzer harnesses (clang, ASan+UBSan, ./build-fuzz) and runs
# each for N seconds, then prints one line per harness: seconds, executions,
# corpus size and crashes. Exits non-zero if any harness found a crash, leak,
# timeout or broken invariant; the input is kept in build-fuzz/artifacts/ (copy
# it to tests/fuzz/regressions/<harness>/ once the bug is fixed).
#
#   scripts/fuzz.sh [seconds] [harness...]     harnesses: g2o victoria_park
#                                              format end_to_end incremental
#                                              laser_log world line_extraction
#                                              (default all)
#   SPLAM_FUZZ_SECONDS=600 scripts/fuzz.sh     same as the first argument
#   SPLAM_FUZZ_CXX=clang++-14                  compiler (default clang++)
#   SPLAM_BUILD_LOCK=/tmp/splam-build.lock     serialise the build step with
#                                              flock (shared machines)
#
# The grown corpus stays in build-fuzz/corpus/<harness> (not committed) and is
# reused by the next run; the committed seeds are tests/fuzz/corpus/<harness>.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-${SPLAM_FUZZ_SECONDS:-60}}"
[ $# -gt 0 ] && shift
harnesses=("$@")
[ ${#harnesses[@]} -gt 0 ] || harnesses=(g2o victoria_park format end_to_end incremental laser_log
                                        world line_extraction)
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [ "$seconds" -lt 1 ]; then
  echo "fuzz: seconds must be a positive integer, got '$seconds'" >&2
  exit 2
fi

targets=()
for h in "${harnesses[@]}"; do targets+=("${h}_fuzzer"); done
lock=()
[ -n "${SPLAM_BUILD_LOCK:-}" ] && lock=(flock "$SPLAM_BUILD_LOCK")
"${lock[@]}" cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER="${SPLAM_FUZZ_CXX:-clang++}" \
  -DSPLAM_FUZZ=ON -DSPLAM_SANITIZE=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DBUILD_TESTING=OFF -DBUILD_BENCHMARKS=OFF >/dev/null
"${lock[@]}" cmake --build build-fuzz -j"$(nproc)" --target "${targets[@]}"

export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
summary=()
failed=0
for h in "${harnesses[@]}"; do
  corpus=build-fuzz/corpus/$h
  artifacts=build-fuzz/artifacts/$h
  log=build-fuzz/fuzz-$h.log
  mkdir -p "$corpus" "$artifacts"
  seeds=(tests/fuzz/corpus/"$h")
  [ -d tests/fuzz/regressions/"$h" ] && seeds+=(tests/fuzz/regressions/"$h")
  case "$h" in
    end_to_end|incremental) max_len=4096 ;;  # they skip longer inputs
    laser_log) max_len=16384 ;;  # a Mines line is ~3.5 KB
    line_extraction) max_len=1108 ;;  # 8-byte header + 1100 beams
    *) max_len=8192 ;;
  esac
  # slow-unit-* files are inputs that took > 10 s once (a starved process on
  # a loaded machine, not a hang: those are timeout-* and fail the run).
  count_crashes() { find "$artifacts" -type f ! -name 'slow-unit-*' | wc -l; }
  before=$(count_crashes)
  echo "fuzz: $h for $seconds s (log: $log)" >&2
  rc=0
  build-fuzz/tests/fuzz/"${h}_fuzzer" -max_total_time="$seconds" \
    -print_final_stats=1 -timeout=10 -max_len="$max_len" \
    -dict=tests/fuzz/splam.dict -artifact_prefix="$artifacts/" \
    "$corpus" "${seeds[@]}" >"$log" 2>&1 || rc=$?
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || true)
  units=$(find "$corpus" -type f | wc -l)
  crashes=$(( $(count_crashes) - before ))
  if [ "$rc" -ne 0 ]; then
    failed=1
    grep -E -m 5 'invariant violated|ERROR: |runtime error|SUMMARY|Test unit written' "$log" >&2 || true
  fi
  summary+=("$(printf '%-14s %6s s %12s execs %6s corpus %4s crashes (exit %s)' \
    "$h" "$seconds" "${execs:-?}" "$units" "$crashes" "$rc")")
done
printf 'fuzz: %s\n' "${summary[@]}"
exit "$failed"
