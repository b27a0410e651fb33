#!/usr/bin/env bash
# One sitting of the 2D column benchmark: talus (and optionally an earlier build) interleaved
# with LAMMPS on the four 2D cases, round after round (each round over every case), as
# bench/sitting.sh does for the 3D ones. Prints the Markdown table of BENCHMARKS.md.
#
# usage: bash bench/peers2d/sitting2d.sh OUT TALUS [TALUS_BEFORE]
# environment: ROUNDS20, ROUNDS100 (default 3 / 2), STEPS20, STEPS100 (default 600 / 300)
# needs: apt-get install -y lammps openmpi-bin
set -eu
here=$(cd "$(dirname "$0")" && pwd)
out=${1:?output folder}; talus=${2:?talus binary}; before=${3:-}
r20=${ROUNDS20:-3}; r100=${ROUNDS100:-2}; s20=${STEPS20:-600}; s100=${STEPS100:-300}
work=${TMPDIR:-/tmp}/talus-peers2d
[ -f "$work/box2d100k.hw" ] || python3 "$here/states.py" "$work"
mkdir -p "$out"
echo "$(date -u +%T) start" >> "$out/log"
# Rounds outermost, as in bench/sitting.sh.
for r in $(seq "$(( r20 > r100 ? r20 : r100 ))"); do
  for c in col2d20k box2d20k col2d100k box2d100k; do
    steps=$s20; rounds=$r20
    case $c in *100k) steps=$s100; rounds=$r100;; esac
    [ "$r" -le "$rounds" ] || continue
    walls=(); case $c in box2d*) walls=(--side-walls "$(cat "$work/$c.hw")");; esac
    for t in 1 2; do
      args=(bench collapse --dim 2 --input "$work/$c.xyz" --steps "$steps" --threads "$t" "${walls[@]}")
      if [ -n "$before" ]; then
        "$before" "${args[@]}" > "$out/base-$c-$t-$r.txt" 2>&1
      fi
      "$talus" "${args[@]}" > "$out/talus-$c-$t-$r.txt" 2>&1
      bash "$here/one2d.sh" "$c" "$t" "$steps" > "$out/lammps-$c-$t-$r.txt" 2>&1
      echo "$(date -u +%T) $c $t $r" >> "$out/log"
    done
  done
done
echo "$(date -u +%T) end" >> "$out/log"
python3 "$here/../table.py" "$out" "col2d20k box2d20k col2d100k box2d100k"
