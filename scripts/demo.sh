#!/usr/bin/env bash
# The main job: builds respira and runs the end-to-end demo (`respira demo`):
# a synthetic subject made from the generic trunk with a known similarity, a
# smooth warp and known stiffnesses, simulated over one breath and written as
# a lab hands it over (out/demo/subject/: markers.c3d, labels.nii.gz, vp.csv,
# placement.json, fit.json, truth.json), then fitted by `respira fit` on those
# files (out/demo/fit/, the report in out/demo/fit/report/report.html). It
# prints each stage's time and the recovered parameters against the truth
# (also out/demo/recovery.csv). A rerun replaces the subject (the same bytes
# for the same seed) and resumes the fit. The paper's example simulations:
# `respira phantom trunk|complex-object|biceps --out DIR` then
# `respira simulate DIR/scene.json --out DIR/run`.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/scripts/build.sh" respira
"$root/build/apps/respira" demo --out "$root/out/demo" --force
