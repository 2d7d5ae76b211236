#!/usr/bin/env bash
# The main job: builds respira and runs the shipped example. Until the
# fit-to-subject pipeline exists this is a simulation of the example sphere
# phantom; it prints where its outputs are.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/scripts/build.sh" respira
out="$root/out/demo"
"$root/build/apps/respira" phantom sphere --nodes 642 --out "$out/sphere"
"$root/build/apps/respira" simulate "$out/sphere/scene.json" --out "$out/sphere/run"
