#!/usr/bin/env python3
"""RMSE (linear units, over every channel of every pixel) of OpenEXR images
against a reference, the reference first box-filtered down by SCALE (a
reference rendered at SCALE times the width and height).

    python3 scripts/exr-rmse.py REFERENCE.exr SCALE IMAGE.exr...

Needs `pip install numpy OpenEXR`. docs/performance.md ("Sampling
patterns") quotes it; the error bench computes the same RMSE in Rust.
"""
import sys

import numpy as np
import OpenEXR


def load(path, scale=1):
    with OpenEXR.File(path) as f:
        channels = f.channels()
        if "RGB" in channels:
            rgb = channels["RGB"].pixels
        else:
            rgb = np.stack([channels[c].pixels for c in "RGB"], -1)
    rgb = rgb.astype(np.float64)
    if scale > 1:
        h, w, _ = rgb.shape
        rgb = rgb.reshape(h // scale, scale, w // scale, scale, 3).mean((1, 3))
    return rgb


def main():
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    reference = load(sys.argv[1], int(sys.argv[2]))
    for path in sys.argv[3:]:
        image = load(path)
        if image.shape != reference.shape:
            sys.exit(f"{path}: {image.shape[1]}x{image.shape[0]}, the reference {reference.shape[1]}x{reference.shape[0]}")
        print(f"{path}\t{np.sqrt(((image - reference) ** 2).mean()):.5f}")


if __name__ == "__main__":
    main()
