#!/usr/bin/env python3
"""A 2D benchmark state (`x y r [vx vy w]`, one disc per line) as a LAMMPS data file for
`dimension 2`, atom_style sphere, discs of unit thickness and density 2500 kg/m3.

usage: python3 xy2data.py IN.xyz OUT.data

LAMMPS (2021) gives a sphere of a 2D run the mass 4/3 pi r^3 rho' of the density column rho',
so the column holds rho' = rho 3 / (4 r): the mass pi r^2 rho of the disc of unit thickness
that talus (and PFC2D) use. bench.in prints the first disc's mass and pi r^2 rho, and one2d.sh
stops if they differ."""
import sys

rows = [list(map(float, l.split())) for l in open(sys.argv[1]) if l.strip()]
rho = 2500.0
pad = 0.01
x0 = min(r[0] for r in rows) - pad
x1 = max(r[0] for r in rows) + pad
y1 = max(r[1] for r in rows) + 0.05
with open(sys.argv[2], "w") as f:
    f.write("2D benchmark state from %s\n\n%d atoms\n1 atom types\n\n" % (sys.argv[1], len(rows)))
    f.write("%.6f %.6f xlo xhi\n0.0 %.6f ylo yhi\n-0.5 0.5 zlo zhi\n\nAtoms\n\n" % (x0, x1, y1))
    for i, r in enumerate(rows, 1):
        f.write("%d 1 %.6g %.12g %.12f %.12f 0.0\n" % (i, 2 * r[2], rho * 3.0 / (4.0 * r[2]), r[0], r[1]))
    if len(rows[0]) >= 6:
        f.write("\nVelocities\n\n")
        for i, r in enumerate(rows, 1):
            f.write("%d %.12g %.12g 0.0 0.0 0.0 %.12g\n" % (i, r[3], r[4], r[5]))
