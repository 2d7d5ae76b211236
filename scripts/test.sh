#!/usr/bin/env bash
# The whole test suite: installs what is missing, builds, runs the bounded
# fuzzing pass (scripts/fuzz.sh, about 60 s) and then every GoogleTest test
# through ctest. Exits non-zero on any failure.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/scripts/build.sh"
bash "$root/scripts/fuzz.sh"
ctest --test-dir "$root/build" --output-on-failure -j "${RESPIRA_JOBS:-$(nproc)}"
