#!/usr/bin/env bash
# Quickstart 1: install what is missing, build (Release), and run the default scene into out/vsnc/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
./build/apps/contactrod simulate scenes/vsnc.yaml -o out/vsnc
