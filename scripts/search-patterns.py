#!/usr/bin/env python3
"""The searched sample patterns of `render::sampling::Pattern` (`SEARCHED`):
a local search (simulated annealing over row swaps, from the lattice) for a
pattern of N points, one in each row and each column of the N x N grid,
with a low RMS coverage error over random half-planes at every angle (and,
with --textures, over random checkerboards of 0.12 to 1.5 pixels a square),
while the error over half-planes within 6 degrees of an axis (the lattice's
strength) stays within 3% of the lattice's.

    python3 scripts/search-patterns.py N G ITERATIONS SEED [--textures]

G is the lattice's generator (the start). Prints the validation errors
(fresh random edges and textures: all angles, near an axis, textures) of the
lattice and of the pattern found, and the pattern's rows. Needs numpy.
docs/performance.md ("Searched patterns") gives the commands behind the
table and how its entries were picked.
"""
import math
import sys

import numpy as np


def edges(count, near_axis, rng):
    """Half-planes n.p < c crossing the unit square: (nx, ny, c, area inside)."""
    if near_axis is None:
        ang = rng.uniform(0, 2 * np.pi, count)
    else:
        ang = rng.integers(0, 4, count) * np.pi / 2 + near_axis * rng.uniform(-1, 1, count)
    nx, ny = np.cos(ang), np.sin(ang)
    lo = np.minimum(nx, 0) + np.minimum(ny, 0)
    hi = np.maximum(nx, 0) + np.maximum(ny, 0)
    c = lo + (hi - lo) * rng.uniform(0, 1, count)
    return nx, ny, c, np.array([clipped_area(*e) for e in zip(nx, ny, c)])


def clipped_area(nx, ny, c):
    """Area of the unit square where nx x + ny y < c (shoelace formula)."""
    corners = [(0, 0), (1, 0), (1, 1), (0, 1)]
    side = lambda p: nx * p[0] + ny * p[1] - c
    poly = []
    for i, p in enumerate(corners):
        q = corners[(i + 1) % 4]
        fp, fq = side(p), side(q)
        if fp <= 0:
            poly.append(p)
        if (fp < 0) != (fq < 0):
            t = fp / (fp - fq)
            poly.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
    twice = sum(poly[i][0] * poly[(i + 1) % len(poly)][1] - poly[(i + 1) % len(poly)][0] * poly[i][1]
                for i in range(len(poly)))
    return abs(twice) / 2


def cells(n):
    """The centres of the N x N cells, indexed [column, row]."""
    c = (np.arange(n) + 0.5) / n
    return np.meshgrid(c, c, indexing="ij")


def edge_table(e, n):
    """For each edge, whether each cell centre is inside; and the areas."""
    nx, ny, c, area = e
    x, y = cells(n)
    return (nx[:, None, None] * x[None] + ny[:, None, None] * y[None] < c[:, None, None]).astype(np.int8), area


def textures(count, rng, n, res=128):
    """Random checkerboards: each one's value at the cell centres, and its
    mean over the square (a jittered res x res estimate)."""
    ang = rng.uniform(0, np.pi, count)
    period = np.exp(rng.uniform(np.log(0.12), np.log(1.5), count))
    phase = rng.uniform(0, 1, (count, 2))

    def f(x, y, i):
        u = (np.cos(ang[i]) * x + np.sin(ang[i]) * y) / period[i] + phase[i, 0]
        v = (-np.sin(ang[i]) * x + np.cos(ang[i]) * y) / period[i] + phase[i, 1]
        return ((np.floor(u) + np.floor(v)) % 2).astype(np.int8)

    x, y = cells(n)
    rx, ry = cells(res)
    jitter = np.random.default_rng(5)
    table, mean = np.empty((count, n, n), np.int8), np.empty(count)
    for i in range(count):
        table[i] = f(x, y, i)
        jx = rx + (jitter.uniform(size=rx.shape) - 0.5) / res
        jy = ry + (jitter.uniform(size=rx.shape) - 0.5) / res
        mean[i] = f(jx, jy, i).mean()
    return table, mean


def rms(rows, table, n):
    inside, truth = table
    count = inside[:, np.arange(n), rows].sum(1)
    return math.sqrt(((count / n - truth) ** 2).mean())


def main():
    n, g, iterations, seed = (int(a) for a in sys.argv[1:5])
    with_textures = "--textures" in sys.argv[5:]
    rng = np.random.default_rng(seed)
    train = [edge_table(edges(12000, None, rng), n), edge_table(edges(12000, math.radians(6), rng), n)]
    if with_textures:
        train.append(textures(4000, rng, n))
    lattice = (np.arange(n) * g) % n
    base = [rms(lattice, t, n) ** 2 for t in train]
    counts = [t[0][:, np.arange(n), lattice].sum(1).astype(np.int64) for t in train]
    targets = [t[1] * n for t in train]

    def cost(cs):
        e = [((c - t) ** 2).mean() / (n * n) / b for c, t, b in zip(cs, targets, base)]
        return e[0] + sum(e[2:]) + 8.0 * max(0.0, e[1] - 1.03)

    rows, current = lattice.copy(), cost(counts)
    best = (current, rows.copy())
    for it in range(iterations):
        a, b = rng.integers(0, n, 2)
        if a == b:
            continue
        ra, rb = rows[a], rows[b]
        deltas = [t[0][:, a, rb].astype(np.int64) - t[0][:, a, ra] + t[0][:, b, ra] - t[0][:, b, rb] for t in train]
        new = cost([c + d for c, d in zip(counts, deltas)])
        temperature = 0.01 * (1 - it / iterations)
        if new < current or rng.random() < math.exp(-(new - current) / max(temperature, 1e-30)):
            rows[a], rows[b] = rb, ra
            counts = [c + d for c, d in zip(counts, deltas)]
            current = new
            if current < best[0]:
                best = (current, rows.copy())
    rows = best[1]
    check = np.random.default_rng(12345)
    tests = [edge_table(edges(40000, None, check), n), edge_table(edges(40000, math.radians(6), check), n),
             textures(10000, check, n)]
    show = lambda r: " ".join(f"{rms(r, t, n):.5f}" for t in tests)
    print(f"N = {n}, {iterations} iterations, seed {seed}{', textures' if with_textures else ''}")
    print(f"  validation (all angles, near an axis, textures): lattice {show(lattice)}")
    print(f"  validation (all angles, near an axis, textures): found   {show(rows)}")
    print("  rows", ", ".join(map(str, rows)))


if __name__ == "__main__":
    main()
