"""Mesh quality: angles and radius ratios of elements, each judged by its best triangulation.

:func:`mesh_quality` is the ``quality`` entry of every mesh's statistics: sliver counts
(minimum angle under 10 and 20 degrees, maximum angle over 150), the median radius ratio
``2 r_in / R_circ`` and a histogram of minimum angles.
"""

from __future__ import annotations

import numpy as np


def element_angles(h, ids):
    """Interior angles (degrees) of elements, ``-> (m, V)`` with NaN for padding."""
    verts = h.verts[ids]
    nv = h.nverts[ids]
    m, V, _ = verts.shape
    out = np.full((m, V), np.nan)
    for k in np.unique(nv):
        sel = nv == k
        p = verts[sel][:, :k]
        a = np.roll(p, 1, axis=1) - p
        b = np.roll(p, -1, axis=1) - p
        cos = (a * b).sum(-1) / np.maximum(np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1), 1e-300)
        out[np.nonzero(sel)[0][:, None], np.arange(k)[None, :]] = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    return out


def _triangle_measures(a, b, c):
    """Smallest angle, largest angle (degrees) and radius ratio ``2 r_in / R_circ`` of
    triangles ``a b c`` (each ``(m, 3)`` float); a degenerate triangle has angles 0 and 180
    and ratio 0."""
    def angle(p, q, r):  # at p
        u, v = q - p, r - p
        return np.degrees(np.arctan2(np.linalg.norm(np.cross(u, v), axis=-1), (u * v).sum(-1)))

    ang = np.stack([angle(a, b, c), angle(b, c, a), angle(c, a, b)], axis=-1)
    la = np.linalg.norm(b - c, axis=-1)
    lb = np.linalg.norm(c - a, axis=-1)
    lc = np.linalg.norm(a - b, axis=-1)
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=-1)
    s = 0.5 * (la + lb + lc)
    with np.errstate(divide="ignore", invalid="ignore"):
        rr = 8 * area * area / (s * la * lb * lc)
    rr = np.where(np.isfinite(rr), rr, 0.0)
    return ang.min(-1), ang.max(-1), rr


def element_quality(h, ids):
    """Angles and radius ratio of elements, each measured by its best triangulation.

    A convex polygon is judged by the triangulation of its own vertices that maximises the
    smallest angle (for vertices in convex position: their Delaunay triangulation), found
    by dynamic programming over the polygon's chords. ``min_angle`` is that triangulation's
    smallest angle, ``max_angle`` its largest, ``radius_ratio`` the smallest ``2 r_in /
    R_circ`` of its triangles (1 for equilateral). For a triangle these are its own angles
    and ratio; a long thin rectangle (right-angled corners) gets the small angle of its
    diagonal, as the triangles that a solver or a renderer would cut from it.

    Returns
    -------
    min_angle, max_angle, radius_ratio : (m,) float each
    """
    ids = np.asarray(ids, dtype=int)
    m = len(ids)
    amin, amax, rr = np.zeros(m), np.zeros(m), np.zeros(m)
    nv = h.nverts[ids]
    for k in np.unique(nv):
        sel = np.nonzero(nv == k)[0]
        p = h.verts[ids[sel]][:, :k]
        # best[(i, j)]: the best triangulation of the chain i..j closed by the chord i-j
        best = {}
        for i in range(k - 1):
            best[(i, i + 1)] = (np.full(len(sel), np.inf), np.full(len(sel), -np.inf), np.full(len(sel), np.inf))
        for span in range(2, k):
            for i in range(k - span):
                j = i + span
                cand = None
                for l in range(i + 1, j):
                    t_min, t_max, t_rr = _triangle_measures(p[:, i], p[:, l], p[:, j])
                    (x1, y1, z1), (x2, y2, z2) = best[(i, l)], best[(l, j)]
                    c = (np.minimum(np.minimum(x1, x2), t_min), np.maximum(np.maximum(y1, y2), t_max),
                         np.minimum(np.minimum(z1, z2), t_rr))
                    if cand is None:
                        cand = c
                    else:
                        better = c[0] > cand[0]
                        cand = tuple(np.where(better, new, old) for new, old in zip(c, cand))
                best[(i, j)] = cand
        amin[sel], amax[sel], rr[sel] = best[(0, k - 1)]
    return amin, amax, rr


def radius_ratios(h, ids):
    """``2 r_in / R_circ`` of elements (1 for equilateral), each the smallest over the
    triangles of its best triangulation (:func:`element_quality`)."""
    return element_quality(h, ids)[2]


def mesh_quality(h, ids=None):
    """Sliver statistics of elements (default: the leaves).

    Every element, triangle or convex polygon, is measured by its best triangulation
    (:func:`element_quality`: the triangulation of its vertices that maximises the smallest
    angle), so that a long thin quadrilateral strip counts as the sliver it is although its
    corners are right angles.

    Returns
    -------
    dict
        ``elements``, ``min_angle``, ``max_angle``, ``slivers`` ({``min_angle_lt_10``,
        ``min_angle_lt_20``, ``max_angle_gt_150``: {``count``, ``area_fraction``}}),
        ``median_radius_ratio`` (over elements, each its worst triangle's),
        ``min_angle_histogram`` (counts per 5 degrees).
    """
    ids = h.leaves if ids is None else np.asarray(ids)
    amin, amax, rr = element_quality(h, ids)
    area = h.area[ids]
    total = max(float(area.sum()), 1e-300)

    def frac(mask):
        return {"count": int(mask.sum()), "area_fraction": float(area[mask].sum() / total)}

    hist, _ = np.histogram(amin, bins=np.arange(0, 95, 5))
    return {
        "elements": int(len(ids)),
        "min_angle": float(amin.min()) if len(ids) else None,
        "max_angle": float(amax.max()) if len(ids) else None,
        "slivers": {"min_angle_lt_10": frac(amin < 10), "min_angle_lt_20": frac(amin < 20),
                    "max_angle_gt_150": frac(amax > 150)},
        "median_radius_ratio": float(np.nanmedian(rr)) if np.isfinite(rr).any() else None,
        "min_angle_histogram": {"bin_deg": 5, "counts": hist.tolist()},
    }


