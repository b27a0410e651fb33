#!/usr/bin/env bash
# Run one case of the 2D column benchmark in LAMMPS and print its figures, as the peers'
# one.sh does for the 3D cases.
# usage: bash bench/peers2d/one2d.sh CASE RANKS STEPS    CASE = col2d20k box2d20k col2d100k box2d100k
# prints: ns_per_ball_step, kinetic_energy_j (translational, after STEPS steps), peak_rss_mib
#   (largest single process)
# needs: apt-get install -y lammps openmpi-bin; the states from states.py (made here if absent)
set -eu
here=$(cd "$(dirname "$0")" && pwd)
case=$1; np=$2; steps=$3
work=${TMPDIR:-/tmp}/talus-peers2d; mkdir -p "$work"
[ -f "$work/$case.xyz" ] || python3 "$here/states.py" "$work"
walls=0; hw=0
case $case in box2d*) walls=1; hw=$(cat "$work/$case.hw");; esac
data=$work/$case.data
[ -f "$data" ] || python3 "$here/xy2data.py" "$work/$case.xyz" "$data"
log=$work/lammps-$case-$np-$steps.log
/usr/bin/time -o "$log.time" -f "%M" mpirun --allow-run-as-root --oversubscribe --bind-to core -np "$np" \
  lmp -in "$here/bench.in" -var data "$data" -var steps "$steps" -var px "$np" -var walls $walls -var hw "$hw" \
  -log none -echo none > "$log" 2>&1 || { tail -n 20 "$log" >&2; exit 1; }
awk '$1 == 0 && NF == 5 { if (($4 - $5) * ($4 - $5) > 1e-20) { print "disc mass " $4 " is not pi r^2 rho = " $5 > "/dev/stderr"; bad = 1 }; exit } END { exit bad }' "$log"
loop=$(grep -a "^Loop time" "$log" | tail -1 | awk '{print $4}')
n=$(grep -a "^Loop time" "$log" | tail -1 | sed 's/.*with \([0-9]*\) atoms.*/\1/')
ke=$(awk -v s="$steps" '$1==s && NF>=3 {k=$3} END{print k}' "$log")
echo "ns_per_ball_step $(awk -v t="$loop" -v n="$n" -v s="$steps" 'BEGIN{printf "%.1f", t/(n*s)*1e9}')"
echo "kinetic_energy_j $ke"
echo "peak_rss_mib $(awk '{printf "%.0f", $1/1024}' "$log.time")"
