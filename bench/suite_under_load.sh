#!/usr/bin/env bash
# The suite's determinism check: N clean clones of this repository, each running `./run test`
# (set-up included) with BURNERS CPU-burning processes beside it, one after the other.
#
#   bench/suite_under_load.sh [N=5] [BURNERS=2]
#
# Prints one line per run (result, pytest's closing line, wall time) and a closing summary
# `N passed, N failed`. A run's log is kept in $OUT (default /tmp/pitchstab_suite_under_load).
set -uo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
runs="${1:-5}"
burners="${2:-2}"
out="${OUT:-/tmp/pitchstab_suite_under_load}"
mkdir -p "$out"
pids=()
stop_burners() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done; pids=(); }
trap stop_burners EXIT
for _ in $(seq "$burners"); do
  ( while :; do :; done ) &
  pids+=("$!")
done
echo "suite under load: $runs clean clones of $(git -C "$here" rev-parse --short HEAD)," \
  "$burners CPU burners, $(nproc) cores"
passed=0
failed=0
for i in $(seq "$runs"); do
  clone="$(mktemp -d)/pitchstab_ros"
  git clone -q "$here" "$clone"
  log="$out/run$i.log"
  t0=$(date +%s)
  if (cd "$clone" && CI=true ./run test -q -p no:cacheprovider) >"$log" 2>&1; then
    result=pass
    passed=$((passed + 1))
  else
    result=FAIL
    failed=$((failed + 1))
  fi
  t1=$(date +%s)
  closing=$(grep -E '(passed|failed)' "$log" | tail -n 1)
  echo "run $i: $result in $((t1 - t0)) s ($closing)"
  grep -E '^(FAILED|ERROR) ' "$log" | sed 's/^/    /'
  rm -rf "$(dirname "$clone")"
done
echo "suite under load: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
