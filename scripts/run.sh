#!/usr/bin/env bash
# The main job: incremental smoothing of the bundled Victoria Park dataset.
# Writes out/victoria_park/{estimate.g2o, trajectory.tum, map.svg, summary.json}.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
build/bin/splam solve --input datasets/victoria_park/victoria_park.txt \
  --mode incremental --out out/victoria_park
