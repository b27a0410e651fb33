#!/usr/bin/env python3
"""The 2D column benchmark's states: monodisperse discs (r = 0.005 m) on a hexagonal lattice.

usage: python3 states.py OUT_DIR        writes col2d20k.xyz, box2d20k.xyz, col2d100k.xyz, box2d100k.xyz
  (one disc per line, `x y r`, SI units) and, per state, the half width of its side walls in
  OUT_DIR/<case>.hw (box cases only).

col2d: the lattice with gaps of 1e-5 m between neighbours, the lowest row on the floor,
       released with no side walls (gravity closes the gaps from the floor up: few contacts
       at first, then a compaction wave and a spreading toe).
box2d: the lattice at an overlap of 1e-6 m, between side walls that touch its ends: every
       neighbour in contact from the start (three contacts per disc in the half list), dense
       and nearly static, the worst case for contact work.
The same lattice and numbers every time (no random numbers): the states are reproducible
from this file alone."""
import math
import os
import sys

R = 0.005
CASES = {"20k": (100, 206), "100k": (224, 430)}  # discs per row, rows


def lattice(cols, rows, spacing):
    """Rows along x, every other one shifted by half a spacing; the lowest row on y = R."""
    dy = spacing * math.sqrt(3.0) / 2.0
    pts = []
    for j in range(rows):
        shift = 0.5 * spacing if j % 2 else 0.0
        for i in range(cols):
            pts.append((-0.5 * (cols - 0.5) * spacing + shift + i * spacing, R + j * dy))
    return pts


def write(path, pts):
    with open(path, "w") as f:
        for x, y in pts:
            f.write("%.12f %.12f %.4f\n" % (x, y, R))


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    for size, (cols, rows) in CASES.items():
        write(os.path.join(out, "col2d%s.xyz" % size), lattice(cols, rows, 2 * R + 1e-5))
        pts = lattice(cols, rows, 2 * R - 1e-6)
        write(os.path.join(out, "box2d%s.xyz" % size), pts)
        hw = max(abs(x) for x, _ in pts) + R
        with open(os.path.join(out, "box2d%s.hw" % size), "w") as f:
            f.write("%.12f\n" % hw)


if __name__ == "__main__":
    main()
