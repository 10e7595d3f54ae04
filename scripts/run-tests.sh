#!/usr/bin/env bash
# Quickstart 2: install what is missing, build with warnings as errors, and run every test through ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh -DCONTACTROD_WERROR=ON
ctest --test-dir build --output-on-failure --parallel "$(nproc)"
