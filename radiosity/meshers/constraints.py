"""The discontinuity segments of one surface as the constraints of its mesh: in the surface's 2D frame,
with collinear overlaps merged (the wedges of neighbouring features often project onto one line)."""

from __future__ import annotations

import numpy as np

from radiosity.geometry import polygons as geo
from radiosity.geometry.tolerances import tol


def merge_collinear(a, b, eps):
    """Merge overlapping or touching collinear 2D segments into maximal ones.

    Two segments are on one line when the end points of each lie within ``eps`` of the other's
    line; segments on one line (transitively) are merged where they overlap or touch. The pairs
    are found through the segments sorted by direction: the end points of segment ``i`` within
    ``eps`` of another line bound the angle between the two by ``asin(2 eps / |i|)``, so each
    segment is tested against the segments no longer than itself in that window of directions
    (``O(n log n)`` for segments on many lines, instead of every pair).

    Parameters
    ----------
    a, b : (n, 2) float
    eps : float
        Distance below which points are on a line.

    Returns
    -------
    a, b : (k, 2) float
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = len(a)
    if n == 0:
        return a, b
    d = b - a
    ln = np.linalg.norm(d, axis=1)
    u = d / np.maximum(ln, 1e-300)[:, None]
    i, j = _near_parallel_pairs(u, ln, eps)
    # j's end points on i's line, and i's on j's
    def on(p, q):
        da = (a[q, 0] - a[p, 0]) * u[p, 1] - (a[q, 1] - a[p, 1]) * u[p, 0]
        db = (b[q, 0] - a[p, 0]) * u[p, 1] - (b[q, 1] - a[p, 1]) * u[p, 0]
        return (np.abs(da) < eps) & (np.abs(db) < eps)
    same = on(i, j) & on(j, i)
    i, j = i[same], j[same]
    _, label = connected_components(coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n)), directed=False)
    oa, ob = [], []
    order = np.argsort(label, kind="stable")
    starts = np.r_[0, np.nonzero(np.diff(label[order]))[0] + 1]
    for g0, g1 in zip(starts, np.r_[starts[1:], n]):
        m = order[g0:g1]
        k = m[np.argmax(ln[m])]
        o, dirn = a[k], u[k]
        s0 = (a[m] - o) @ dirn
        s1 = (b[m] - o) @ dirn
        lo, hi = np.minimum(s0, s1), np.maximum(s0, s1)
        by_lo = np.argsort(lo)
        cur_lo, cur_hi = lo[by_lo[0]], hi[by_lo[0]]
        for q in by_lo[1:]:
            if lo[q] <= cur_hi + eps:
                cur_hi = max(cur_hi, hi[q])
            else:
                oa.append(o + cur_lo * dirn)
                ob.append(o + cur_hi * dirn)
                cur_lo, cur_hi = lo[q], hi[q]
        oa.append(o + cur_lo * dirn)
        ob.append(o + cur_hi * dirn)
    return np.array(oa), np.array(ob)


def _near_parallel_pairs(u, ln, eps):
    """Candidate pairs ``(i, j)`` of :func:`merge_collinear`: ``j`` no longer than ``i`` (ties both
    ways) and their directions ``u`` ``(n, 2)`` (modulo a half turn) within ``asin(2 eps / ln[i])``."""
    n = len(u)
    ang = np.mod(np.arctan2(u[:, 1], u[:, 0]), np.pi)  # [0, pi)
    width = np.arcsin(np.minimum(1.0, 2.0 * eps / np.maximum(ln, 1e-300))) * (1 + 1e-9) + 1e-12
    order = np.argsort(ang, kind="stable")
    sa = ang[order]
    # the sorted directions three times over, shifted by a half turn each way (the wrap at 0 and pi)
    ext = np.concatenate([sa - np.pi, sa, sa + np.pi])
    ext_idx = np.concatenate([order, order, order])
    lo = np.searchsorted(ext, ang - width, side="left")
    hi = np.searchsorted(ext, ang + width, side="right")
    hi = np.minimum(hi, lo + 3 * n)
    cnt = hi - lo
    ii = np.repeat(np.arange(n), cnt)
    jj = ext_idx[np.repeat(lo, cnt) + (np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt))]
    keep = (ln[jj] <= ln[ii]) & (ii != jj)
    return ii[keep], jj[keep]


def surface_segments_2d(scene, segs, r):
    """The segments on surface ``r`` in its 2D frame, collinear overlaps merged per degree.

    Returns
    -------
    a, b : (k, 2) float
    degree : (k,) int
    """
    s = scene.surfaces[r]
    mine = segs.on(r)
    oa, ob, od = [], [], []
    eps = tol.feature * scene.diagonal
    for deg in (0, 1, 2):
        m = mine.degree == deg
        if not m.any():
            continue
        a, b = merge_collinear(geo.to_2d(mine.a[m], s.frame), geo.to_2d(mine.b[m], s.frame), 100 * eps)
        oa.append(a)
        ob.append(b)
        od.append(np.full(len(a), deg))
    if not oa:
        return np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, np.int64)
    return np.concatenate(oa), np.concatenate(ob), np.concatenate(od)
