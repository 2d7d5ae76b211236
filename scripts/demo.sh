#!/usr/bin/env bash
# The main job: builds respira and runs the shipped example simulations. Until
# the fit-to-subject pipeline exists these are (1) the sphere phantom and (2)
# the paper's Figure 2 "complex object" (a contracting muscle, a bone and a
# soft tissue in one incompressible compartment, inside a skin layer). Each
# run prints where its outputs are.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/scripts/build.sh" respira
out="$root/out/demo"
"$root/build/apps/respira" phantom sphere --nodes 642 --out "$out/sphere"
"$root/build/apps/respira" simulate "$out/sphere/scene.json" --out "$out/sphere/run"
"$root/build/apps/respira" simulate "$root/examples/scenes/complex_object.json" --out "$out/complex_object"
