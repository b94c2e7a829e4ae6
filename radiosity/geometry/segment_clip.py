"""Segments clipped against half-planes and convex polygons, as parameter ranges.
"""

from __future__ import annotations

import numpy as np


def clip_params(f0, f1, lo, hi):
    """Narrow ``[lo, hi]`` to where ``f0 + s (f1 - f0) > 0`` (arrays)."""
    df = f1 - f0
    with np.errstate(divide="ignore", invalid="ignore"):
        s = -f0 / df
    up = df > 0  # f grows: s > root
    dn = df < 0
    lo = np.where(up, np.maximum(lo, s), lo)
    hi = np.where(dn, np.minimum(hi, s), hi)
    dead = (df == 0) & (f0 <= 0)
    hi = np.where(dead, -np.inf, hi)
    return lo, hi


def clip_to_convex(a, b, poly):
    """Parameter range of segments ``a + t (b - a)`` inside a convex counter-clockwise polygon
    (its boundary included, within ``1e-9`` of its size).

    Parameters
    ----------
    a, b : (n, 2) float
    poly : (k, 2) float

    Returns
    -------
    lo, hi : (n,) float (empty where ``hi <= lo``)
    """
    lo, hi = np.zeros(len(a)), np.ones(len(a))
    slack = 1e-9 * float(np.ptp(poly, axis=0).max())
    for i in range(len(poly)):
        p, q = poly[i], poly[(i + 1) % len(poly)]
        e = q - p
        nin = np.array([-e[1], e[0]]) / max(float(np.linalg.norm(e)), 1e-300)  # inward unit normal
        lo, hi = clip_params((a - p) @ nin + slack, (b - p) @ nin + slack, lo, hi)
    return lo, hi
