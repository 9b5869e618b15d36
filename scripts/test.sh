#!/usr/bin/env bash
# The test command: install what is missing, build (Release), run every test,
# then the sanitizer pass (scripts/sanitize.sh: ASan+UBSan build in
# ./build-asan, every test again). SPLAM_SKIP_SANITIZERS=1 skips the sanitizer
# pass for quick local runs; CI does not set it. Fuzzing is scripts/fuzz.sh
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
fi
echo "test: all passed in $((SECONDS - start)) s" >&2
