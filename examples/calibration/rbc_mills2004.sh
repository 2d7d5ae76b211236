#!/bin/sh
# Writes the red blood cell example of rbc_mills2004.json: the phantom's
# scene (rbc_mills2004/scene.json, cell.ply, protocol.json) and the measured
# diameters (rbc_mills2004_axial.csv, rbc_mills2004_transverse.csv) from the Mills et al.
# 2004 table in tests/data/rbc/mills2004_korali.txt. The committed files are
# its output; tests/calibration/rbc_mills2004_test.cpp runs it again and
# compares.
#
# Usage: rbc_mills2004.sh RESPIRA_PROGRAM [OUT_DIR]   (OUT_DIR: beside this script)
set -eu
respira=$1
here=$(cd "$(dirname "$0")" && pwd)
out=${2:-$here}
table=$here/../../tests/data/rbc/mills2004_korali.txt

# The staircase: each of the table's 13 forces held HOLD s after a RAMP s ramp.
HOLD=0.3
RAMP=0.01
forces=$(awk 'NF { printf "%s%s", (n++ ? "," : ""), $1 + 0 }' "$table")
# A checkout has the phantom's files but not its run manifest (kept out of
# git), so respira would take them for someone else's: remove them first.
rm -f "$out/rbc_mills2004/scene.json" "$out/rbc_mills2004/cell.ply" "$out/rbc_mills2004/protocol.json"
"$respira" phantom rbc --quiet --out "$out/rbc_mills2004" --nodes 162 --force-pN "$forces" --bead-diameter-um 4 \
  --hold-s $HOLD --ramp-s $RAMP --diameter-m 7.74e-6 --mass-kg 1e-7 --damping-N-s-per-m 3e-8 \
  --k-elasticity-N-per-m 1e-5 --membrane-youngs-modulus-times-thickness-N-per-m 2e-5 --membrane-poisson-ratio 0.5

# One row per force level, at the end of its plateau: the measured mean
# diameter and, as sigma, half its error bar (columns: force pN, D_T, D_A,
# D_T low, D_T high, D_A low, D_A high, um).
diameters() {  # $1: mean column, $2: low column, $3: high column
  awk -v hold=$HOLD -v ramp=$RAMP -v m="$1" -v lo="$2" -v hi="$3" '
    BEGIN { print "time_s,diameter_m,sigma_m" }
    NF { k = n++; printf "%.6g,%.6g,%.6g\n", (k + 1) * hold + k * ramp, $m * 1e-6, ($hi - $lo) / 2 * 1e-6 }' "$table"
}
diameters 3 6 7 > "$out/rbc_mills2004_axial.csv"
diameters 2 4 5 > "$out/rbc_mills2004_transverse.csv"
