#!/usr/bin/env bash
# The CLI's start-up in CPU time (user + system) of a 0.01 s run of examples/paper.toml,
# two trees interleaved, six rounds each (issue 23, docs/benchmarks.md):
#     benchmarks/cli_startup.sh /tmp/base /work/main
# Prints each tree's mean CPU time and minimum wall time.
set -euo pipefail
venv="$(cd "$(dirname "$0")/.." && pwd)/.venv"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
sed -E 's/^t_end *=.*/t_end = 0.01/; s/^output_dt *=.*/output_dt = 0.001/' \
    "$(dirname "$0")/../examples/paper.toml" > "$work/short.toml"
for _ in 1 2 3 4 5 6; do
  for tree in "$@"; do
    /usr/bin/time -f "$tree %U %S %e" -a -o "$work/times" env PYTHONPATH="$tree/src" \
        "$venv/bin/spatial-pendulum" simulate "$work/short.toml" --out "$work/r.csv" --force \
        > /dev/null
  done
done
awk '{cpu[$1] += $2 + $3; n[$1]++; if (!($1 in w) || $4 < w[$1]) w[$1] = $4}
     END {for (k in cpu) printf "%s: CPU %.2f s mean, wall %.2f s min\n", k, cpu[k] / n[k], w[k]}' \
    "$work/times"
