"""The Markdown table of one sitting (bench/sitting.sh): for each case and thread count, each
code's smallest ns per ball-step over the rounds, the ratios of those, the range of
talus/LAMMPS round by round, the kinetic energy's relative difference from LAMMPS', and the
largest peak memory of the runs (for LAMMPS, of its largest process).

usage: python3 bench/table.py OUT [CASES]
  CASES  the cases in order, space-separated (default: the 3D peers' six); the LIGGGHTS
         columns are left out where the sitting has no LIGGGHTS runs (bench/peers2d)
"""

import glob
import math
import sys


def field(path, key):
    value = math.nan
    with open(path) as f:
        for line in f:
            parts = line.split()
            if len(parts) >= 2 and parts[0] == key:
                try:
                    value = float(parts[1])
                except ValueError:
                    value = math.nan
    return value


def runs(out, code, case, threads):
    return sorted(glob.glob(f"{out}/{code}-{case}-{threads}-*.txt"))


def main(out, cases):
    before = bool(glob.glob(f"{out}/base-*.txt"))
    lig = bool(glob.glob(f"{out}/liggghts-*.txt"))
    head = ["case", "cores"] + (["talus before"] if before else []) + ["talus", "LAMMPS"]
    head += (["LIGGGHTS"] if lig else []) + (["after/before"] if before else [])
    head += ["talus/LAMMPS"] + (["talus/LIGGGHTS"] if lig else []) + [
        "per-round talus/LAMMPS",
        "KE rel. diff vs LAMMPS",
        "peak MiB (talus / LAMMPS)",
    ]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for case in cases:
        for threads in (1, 2):
            files = {c: runs(out, c, case, threads) for c in ("base", "talus", "lammps", "liggghts")}
            if not files["talus"] or not files["lammps"] or (lig and not files["liggghts"]):
                continue
            best = {c: min(field(p, "ns_per_ball_step") for p in fs) for c, fs in files.items() if fs}
            peak = {c: max(field(p, "peak_rss_mib") for p in fs) for c, fs in files.items() if fs}
            per_round = [
                field(a, "ns_per_ball_step") / field(b, "ns_per_ball_step")
                for a, b in zip(files["talus"], files["lammps"])
            ]
            ke = field(files["talus"][0], "kinetic_energy_j")
            ke_lammps = field(files["lammps"][0], "kinetic_energy_j")
            t, l, g = best["talus"], best["lammps"], best.get("liggghts", math.nan)
            row = [case, str(threads)] + ([f"{best['base']:.1f}"] if before else [])
            row += [f"{t:.1f}", f"{l:.1f}"] + ([f"{g:.1f}"] if lig else [])
            row += [f"{t / best['base']:.2f}"] if before else []
            row += [f"{t / l:.2f}"] + ([f"{t / g:.2f}"] if lig else [])
            row += [
                f"{min(per_round):.2f}–{max(per_round):.2f}",
                f"{(ke - ke_lammps) / ke_lammps:.1e}",
                f"{peak['talus']:.0f} / {peak['lammps']:.0f}",
            ]
            print("| " + " | ".join(row) + " |")


if __name__ == "__main__":
    default = "col20k flow20k box20k col100k flow100k box100k"
    main(sys.argv[1], (sys.argv[2] if len(sys.argv) > 2 else default).split())
