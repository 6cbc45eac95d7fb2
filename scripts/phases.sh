#!/usr/bin/env bash
# Runs each make target in turn, prints its wall time as it ends, and a table
# of all of them at the end, so a slow phase shows where the time went.
# Stops at the first target that fails (and says which).
set -uo pipefail
make_cmd=${MAKE:-make}
rows=()
status=0
total_start=$SECONDS
for target in "$@"; do
  start=$SECONDS
  echo "==> phase $target (started $(date -u +%H:%M:%S))"
  "$make_cmd" --no-print-directory "$target"
  status=$?
  took=$((SECONDS - start))
  verdict=ok
  [ "$status" -eq 0 ] || verdict="FAILED (exit $status)"
  echo "==> phase $target: ${took} s, $verdict"
  rows+=("$(printf '%-22s %6d s  %s' "$target" "$took" "$verdict")")
  [ "$status" -eq 0 ] || break
done
echo
echo "phase                  wall time"
printf '%s\n' "${rows[@]}"
printf '%-22s %6d s\n' "total" $((SECONDS - total_start))
exit "$status"
