#!/usr/bin/env bash
# Quickstart 1: install what is missing, build (Release), run the default scene into out/vsnc/ and render it
# into out/vsnc/render/ (docs/figures/vsnc.png in the README is out/vsnc/render/step_021.png).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
./build/apps/contactrod simulate scenes/vsnc.yaml -o out/vsnc --render
