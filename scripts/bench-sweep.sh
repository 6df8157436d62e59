#!/bin/sh
# Throughput of `coilc sweep` on 1 and 2 threads: alternating runs in one
# session (PAIRS pairs, default 3) of the shipped robustness study shortened
# to DRAWS scenarios (default 12), each printing the scenarios per second
# and the 1-minute load average before it; then the median of the per-pair
# ratios (2 threads / 1 thread). The machine may be shared: the load average
# says how busy it was.
#
#   cargo build --release -p coilc-cli && scripts/bench-sweep.sh [PAIRS] [DRAWS]
set -eu
PAIRS=${1:-3}
DRAWS=${2:-12}
BIN=${COILC:-target/release/coilc}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
"$BIN" example robustness --out "$WORK" >/dev/null
rate() {
  rm -rf "$WORK/out"
  "$BIN" sweep "$WORK/robustness.toml" --out "$WORK/out" --quiet --threads "$1" \
    --set "sweep.draws=$DRAWS" | sed -n 's/.*(\([0-9.]*\) scenarios\/s[,)].*/\1/p'
}
ratios=""
i=1
while [ "$i" -le "$PAIRS" ]; do
  l1=$(cut -d' ' -f1 /proc/loadavg); r1=$(rate 1)
  l2=$(cut -d' ' -f1 /proc/loadavg); r2=$(rate 2)
  q=$(echo "$r2 $r1" | awk '{printf "%.3f", $1 / $2}')
  echo "pair $i: 1 thread $r1 scenarios/s (load $l1), 2 threads $r2 scenarios/s (load $l2), ratio $q"
  ratios="$ratios $q"
  i=$((i + 1))
done
echo "$ratios" | tr ' ' '\n' | grep . | sort -n | awk '{a[NR]=$1} END {m = (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2; printf "median ratio (2 threads / 1 thread): %.3f over %d pairs\n", m, NR}'
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')"
