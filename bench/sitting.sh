#!/usr/bin/env bash
# One benchmark sitting: talus (and optionally an earlier talus build) interleaved with LAMMPS
# and LIGGGHTS on the peers' column-collapse cases, round after round (each round over every
# case), so that the machine's changes of speed fall on every code alike. Prints the Markdown
# table of BENCHMARKS.md.
#
# usage: bash bench/sitting.sh OUT TALUS [TALUS_BEFORE]
#   OUT           a new folder for the raw outputs (one file per run) and the sitting's log
#   TALUS         the talus binary to time (`cargo build --release`: target/release/talus)
#   TALUS_BEFORE  optional: an earlier build, timed in the same rounds (the "before" column)
# environment:
#   PEERS       the peers' folder (default: ../shared/peers beside the repository)
#   ROUNDS20, ROUNDS100 rounds per 20k / 100k case (default 3 / 2)
#   STEPS20, STEPS100   steps per run (default 600 / 300)
#   CALM_NS     if set, wait before starting until two 200-step flow20k runs of TALUS in a row
#               take less than this many ns per ball-step at one thread (a calm machine)
# needs: apt-get install -y lammps liggghts openmpi-bin
set -eu
here=$(cd "$(dirname "$0")" && pwd)
out=${1:?output folder}; talus=${2:?talus binary}; before=${3:-}
peers=${PEERS:-$here/../../shared/peers}
r20=${ROUNDS20:-3}; r100=${ROUNDS100:-2}; s20=${STEPS20:-600}; s100=${STEPS100:-300}
mkdir -p "$out"
ns_of() { awk '$1=="ns_per_ball_step"{print $2}' | tail -n1; }
if [ -n "${CALM_NS:-}" ]; then
  calm=0
  while [ "$calm" -lt 2 ]; do
    ns=$("$talus" bench collapse --input "$peers/data/flow20k.xyz" --steps 200 --threads 1 | ns_of)
    echo "$(date -u +%T) probe $ns ns" >> "$out/log"
    if awk -v n="$ns" -v c="$CALM_NS" 'BEGIN{exit !(n < c)}'; then calm=$((calm + 1)); else calm=0; sleep 20; fi
  done
fi
echo "$(date -u +%T) start" >> "$out/log"
# Rounds outermost: a case's rounds lie minutes apart, so that a slow stretch of a shared
# host (seen to last tens of seconds, hitting one code and not another) falls on one round of
# several cases rather than on every round of one.
for r in $(seq "$(( r20 > r100 ? r20 : r100 ))"); do
  for c in col20k flow20k box20k col100k flow100k box100k; do
    steps=$s20; rounds=$r20
    case $c in *100k) steps=$s100; rounds=$r100;; esac
    [ "$r" -le "$rounds" ] || continue
    walls=(); case $c in box20k) walls=(--side-walls 0.110);; box100k) walls=(--side-walls 0.180);; esac
    for t in 1 2; do
      if [ -n "$before" ]; then
        "$before" bench collapse --input "$peers/data/$c.xyz" --steps "$steps" --threads "$t" "${walls[@]}" > "$out/base-$c-$t-$r.txt" 2>&1
      fi
      "$talus" bench collapse --input "$peers/data/$c.xyz" --steps "$steps" --threads "$t" "${walls[@]}" > "$out/talus-$c-$t-$r.txt" 2>&1
      bash "$peers/one.sh" lammps "$c" "$t" "$steps" > "$out/lammps-$c-$t-$r.txt" 2>&1
      bash "$peers/one.sh" liggghts "$c" "$t" "$steps" > "$out/liggghts-$c-$t-$r.txt" 2>&1
      echo "$(date -u +%T) $c $t $r" >> "$out/log"
    done
  done
done
echo "$(date -u +%T) end" >> "$out/log"
python3 "$here/table.py" "$out"
