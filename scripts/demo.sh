#!/usr/bin/env bash
# The main job: builds respira and runs the shipped example simulations of the
# source paper. Until the fit-to-subject pipeline exists these are (1) the
# generic trunk breathing once (Figure 4: ribs, diaphragm, abdomen, lungs and
# skin; its lung volume and abdominal pressure are the model's
# volume/pressure loop), (2) the complex object (Figure 2: a contracting
# muscle, a bone and a soft tissue in one incompressible compartment, inside
# a skin layer) and (3) the biceps lifting the forearm (Figure 3). Each run
# prints where its outputs are (monitors.csv, simulation.pvd for ParaView,
# summary.json).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/scripts/build.sh" respira
out="$root/out/demo"
respira="$root/build/apps/respira"
for model in trunk complex-object biceps; do
  echo "== respira phantom $model"
  "$respira" phantom "$model" --out "$out/$model"
  "$respira" simulate "$out/$model/scene.json" --out "$out/$model/run"
done
