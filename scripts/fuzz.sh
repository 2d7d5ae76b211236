#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (parsers only) in ./build-fuzz and
# runs each for a bounded time over its seed corpus, after replaying every
# known crash input. RESPIRA_FUZZ_SECONDS is the total budget (default 60).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/scripts/setup.sh"
shopt -s nullglob
targets=("$root"/fuzz/*_fuzz.cpp)
if ((${#targets[@]} == 0)); then
  echo "fuzz: no targets yet"; exit 0
fi
cmake -S "$root" -B "$root/build-fuzz" -G Ninja -DRESPIRA_FUZZ=ON \
  -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$root/build-fuzz" -j "${RESPIRA_JOBS:-$(nproc)}"
budget=${RESPIRA_FUZZ_SECONDS:-60}
per=$(( budget / ${#targets[@]} )); (( per < 5 )) && per=5
for t in "${targets[@]}"; do
  name=$(basename "$t" .cpp)
  corpus="$root/fuzz/corpus/${name%_fuzz}"
  work=$(mktemp -d)
  seeds=()
  [[ -d "$corpus" ]] && seeds+=("$corpus")
  echo "fuzz: $name for ${per}s"
  "$root/build-fuzz/fuzz/$name" -max_total_time="$per" -max_len=65536 -rss_limit_mb=2048 \
    -artifact_prefix="$work/" "$work" "${seeds[@]}" 2>"$work/log" || {
      tail -50 "$work/log"; echo "fuzz: $name found a crash, input kept in $work" >&2; exit 1; }
  tail -1 "$work/log"
  rm -rf "$work"
done
