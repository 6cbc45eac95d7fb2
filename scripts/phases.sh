#!/usr/bin/env bash
# Runs make targets in phases, prints each phase's wall time (and the CPU
# time of its processes) as it ends and a table of all of them at the end,
# so a slow phase shows where the time went, and whether it waited (wall
# time well above CPU time / 2 on two cores) or computed.
#
#   phases.sh [--lane "T1 T2 ..."]... [--] T3 T4 ...
#
# Each --lane is a list of targets run one after another; all lanes run at
# the same time (their output prefixed with the lane's number), then the
# remaining targets run one after another. A lane that downloads (the
# Python environment) thus overlaps one that compiles (the Rust build and
# tests). Stops at the first target that fails, and says which.
set -uo pipefail
make_cmd=${MAKE:-make}
rows_file=$(mktemp)
total_start=$SECONDS

times_file=$(mktemp)
trap 'rm -f "$rows_file" "$times_file"' EXIT

# Sets CPU to the CPU seconds (user + system) this shell's finished children
# have used (`times` runs in this shell, not in a command substitution's).
children_cpu() {
  times >"$times_file"
  # Its second line, "0m1.250s 0m0.040s": minutes and seconds of user, then of system time.
  CPU=$(awk 'NR == 2 { t = 0; for (i = 1; i <= 2; i++) { split($i, p, "m"); t += p[1] * 60 + p[2] } printf "%d", t }' "$times_file")
}

# run_targets LABEL TARGET...: the targets in turn; returns the first failure's status.
run_targets() {
  local label=$1 target start took status verdict cpu_start cpu
  shift
  for target in "$@"; do
    start=$SECONDS
    children_cpu
    cpu_start=$CPU
    echo "==> phase $target (started $(date -u +%H:%M:%S))"
    "$make_cmd" --no-print-directory "$target"
    status=$?
    took=$((SECONDS - start))
    children_cpu
    cpu=$((CPU - cpu_start))
    verdict=ok
    [ "$status" -eq 0 ] || verdict="FAILED (exit $status)"
    echo "==> phase $target: ${took} s (${cpu} CPU s), $verdict"
    printf '%-6s %-24s %6d s %7d s  %s\n' "$label" "$target" "$took" "$cpu" "$verdict" >>"$rows_file"
    [ "$status" -eq 0 ] || return "$status"
  done
}

lanes=()
while [ $# -gt 0 ]; do
  case $1 in
    --lane) lanes+=("$2"); shift 2 ;;
    --) shift; break ;;
    *) break ;;
  esac
done

status=0
if [ ${#lanes[@]} -gt 0 ]; then
  pids=()
  for i in "${!lanes[@]}"; do
    label="lane$((i + 1))"
    # shellcheck disable=SC2086 # a lane is a space-separated list of targets
    ( run_targets "$label" ${lanes[$i]} 2>&1 | sed -u "s/^/[$label] /"; exit "${PIPESTATUS[0]}" ) &
    pids+=($!)
  done
  for pid in "${pids[@]}"; do
    wait "$pid" || status=$?
  done
  printf '%-6s %-24s %6d s\n' "" "(the lanes together)" $((SECONDS - total_start)) >>"$rows_file"
fi
if [ "$status" -eq 0 ]; then
  run_targets "" "$@"
  status=$?
fi
echo
printf '%-6s %-24s %8s %9s\n' "lane" "phase" "wall" "CPU"
cat "$rows_file"
printf '%-6s %-24s %6d s\n' "" "total" $((SECONDS - total_start))
[ "$status" -eq 0 ] || echo "make test failed"
exit "$status"
