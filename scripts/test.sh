#!/usr/bin/env bash
# The test command: install what is missing, build (Release), run every test,
# then the sanitizer pass (scripts/sanitize.sh: ASan+UBSan build in
# ./build-asan, every test again), then a short fuzz run of every harness
# (scripts/fuzz.sh: clang + libFuzzer build in ./build-fuzz,
# SPLAM_FUZZ_SMOKE_SECONDS per harness, default 20), failing on any crash or
# broken invariant. SPLAM_SKIP_SANITIZERS=1 skips the sanitizer pass and
# SPLAM_SKIP_FUZZ=1 the fuzz run, for quick local runs; CI sets neither
# (docs/reliability.md).
set -euo pipefail
cd "$(dirname "$0")/.."
start=$SECONDS
bash scripts/build.sh
echo "test: Release build done ($((SECONDS - start)) s)" >&2
ctest --test-dir build --output-on-failure -j"$(nproc)"
echo "test: Release tests passed ($((SECONDS - start)) s so far)" >&2
if [ "${SPLAM_SKIP_SANITIZERS:-0}" = "1" ]; then
  echo "test: SPLAM_SKIP_SANITIZERS=1: sanitizer pass skipped" >&2
else
  bash scripts/sanitize.sh
  echo "test: sanitizer pass passed ($((SECONDS - start)) s so far)" >&2
fi
if [ "${SPLAM_SKIP_FUZZ:-0}" = "1" ]; then
  echo "test: SPLAM_SKIP_FUZZ=1: fuzz smoke run skipped" >&2
else
  bash scripts/fuzz.sh "${SPLAM_FUZZ_SMOKE_SECONDS:-20}"
  echo "test: fuzz smoke run passed ($((SECONDS - start)) s so far)" >&2
fi
echo "test: all passed in $((SECONDS - start)) s" >&2
