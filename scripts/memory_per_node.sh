#!/usr/bin/env bash
# Peak resident memory per node of the default trunk and the 40k-node sphere
# runs, above a 12-node model's (issue 13: at most 2 KiB per node).
#   bash scripts/memory_per_node.sh [BUILD_DIR]
set -euo pipefail
bin="${1:-build}/bench/trunk_memory_bench"
read -r _ n0 _ r0 < <("$bin" sphere 12)
echo "baseline: $n0 nodes, peak RSS $r0 KiB"
for model in "sphere 40962" "trunk"; do
  read -r _ n _ r < <("$bin" $model)
  awk -v m="$model" -v n="$n" -v r="$r" -v r0="$r0" \
    'BEGIN { printf "%s: %d nodes, peak RSS %d KiB, (RSS - baseline) / nodes = %.2f KiB per node\n", m, n, r, (r - r0) / n }'
done
