#!/usr/bin/env python3
"""Writes the scenes of docs/performance.md "Octree traversal" into DIR:

- spheres.scene: the 10,000 spheres on a plane of benches/render.rs
  (`spheres_scene`), octree on with 8 objects per leaf;
- overlap.scene: 300 large spheres, 300 rods 40 long, 2,000 small spheres
  (objects in many leaves);
- straddle.scene: 200 spheres of radius 6-10 around one point and 200 rods
  60 long in one bundle (objects that straddle every octant).

Usage: python3 scripts/octree-bench-scenes.py DIR
"""
import os
import random
import sys

HEADER = """4 5.333   0 1 0   0 0.35 1   0 0 6   0 2 6
0.01   0 0   0 0 0 0 0   1 8   0 0   0 0   0 0
0.1 0.1 0.1   0.2 0.2 0.2
2
0.8 0.8 0.8   -20 30 20
0.3 0.3 0.3   30 10 0"""
PLANE = "6   0 0 20 1   0.1 0.8 0 0   0 0 0   0.8 0.8 0.8   0 0 0   0 1 0"


def spheres():
    out = HEADER.split("\n") + [PLANE]
    for i in range(100):
        for j in range(100):
            reflective = (i * 7 + j * 3) % 5 == 0
            ks = "0.6" if reflective else "0.2"
            colour = f"{(i % 3) / 2:.1f} {(j % 4) / 3:.3f} 0.6"
            out.append(
                f"1   {int(reflective)} 0 20 1   0.1 0.7 {ks} 0   0 0 0   {colour}   {i - 49.5} 0.4 {-j} 0.4"
            )
    return out


def overlap():
    rng = random.Random(3)
    out = HEADER.split("\n") + [PLANE]
    out[0] = "4 5.333   0 1 0   0 0.6 1   0 0 6   0 14 14"
    for _ in range(300):
        r = rng.uniform(3, 6)
        x, z = rng.uniform(-50, 50), rng.uniform(-100, 0)
        out.append(f"1   0 0 20 1   0.1 0.7 0.2 0   0 0 0   0.8 0.3 0.3   {x:.3f} {r * 0.5:.3f} {z:.3f} {r:.3f}")
    for i in range(300):
        x, z, y = rng.uniform(-50, 10), rng.uniform(-100, 0), rng.uniform(0, 3)
        if i % 2 == 0:
            out.append(f"2   0 0 20 1   0.1 0.7 0.2 0   0 0 0   0.3 0.8 0.3   {x:.3f} {y:.3f} {z:.3f} 40 0.2 0.2")
        else:
            z = z - 20 if z > -60 else z
            out.append(f"2   0 0 20 1   0.1 0.7 0.2 0   0 0 0   0.3 0.3 0.8   {x + 20:.3f} {y:.3f} {z:.3f} 0.2 0.2 40")
    for _ in range(2000):
        x, z = rng.uniform(-50, 50), rng.uniform(-100, 0)
        out.append(f"1   1 0 20 1   0.1 0.7 0.6 0   0 0 0   0.5 0.5 0.6   {x:.3f} 0.3 {z:.3f} 0.3")
    return out


def straddle():
    rng = random.Random(5)
    out = HEADER.split("\n")
    out[0] = "4 5.333   0 1 0   0 0.3 1   0 0 6   0 5 40"
    for _ in range(200):
        x, y, z = (rng.uniform(-3, 3) for _ in range(3))
        r = rng.uniform(6, 10)
        out.append(f"1   0 1 20 1.2   0.1 0.3 0.2 0.5   0 0 0   0.8 0.3 0.3   {x:.3f} {y + 10:.3f} {z:.3f} {r:.3f}")
    for _ in range(200):
        x, y, z = (rng.uniform(-3, 3) for _ in range(3))
        out.append(f"2   0 0 20 1   0.1 0.7 0.2 0   0 0 0   0.3 0.8 0.3   {x - 30:.3f} {y + 10:.3f} {z:.3f} 60 0.3 0.3")
    return out


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    for name, lines in [("spheres", spheres()), ("overlap", overlap()), ("straddle", straddle())]:
        with open(os.path.join(sys.argv[1], f"{name}.scene"), "w") as f:
            f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
