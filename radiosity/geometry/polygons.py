"""Pure numpy geometry of planar polygons.

Conventions
-----------
* A *contour* is an ``(n, 3)`` or ``(n, 2)`` float array of vertices, implicitly
  closed (the last vertex connects back to the first).
* A polygon's *front* is the side from which its outer contour runs
  counter-clockwise; its normal follows the right-hand rule.
* Batches of convex polygons are stored *padded*: ``verts`` is ``(m, V, 3)``
  and a polygon with ``k < V`` vertices repeats its last vertex ``V - k``
  times. Every formula that sums over the edges ``(i, i + 1 mod V)`` is then
  exact without knowing ``k``: the padding edges have zero length.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from radiosity.geometry.tolerances import tol

# ----------------------------------------------------------------------------
# Single contours
# ----------------------------------------------------------------------------

def area_vector(contour):
    """Newell's area vector of a closed 3D contour.

    Parameters
    ----------
    contour : (n, 3) float

    Returns
    -------
    (3,) float
        Normal direction times the enclosed area (zero for a degenerate contour).
    """
    p = np.asarray(contour, dtype=float)
    p = p - p[0]  # centred: no cancellation far from the origin
    q = np.roll(p, -1, axis=0)
    return 0.5 * np.cross(p, q).sum(axis=0)


def signed_area_2d(contour):
    """Signed area of a 2D contour, positive when counter-clockwise.

    Parameters
    ----------
    contour : (n, 2) float
    """
    p = np.asarray(contour, dtype=float)
    q = np.roll(p, -1, axis=0)
    return 0.5 * float(np.sum(p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]))


def diameter(points):
    """Largest pairwise distance of a point set, ``(n, d) -> float`` (in blocks: memory stays at a
    few MB for any n)."""
    p = np.asarray(points, dtype=float)
    if not len(p):
        return 0.0
    if len(p) > 512 and p.shape[1] in (2, 3):
        # a large planar set (a polygon of many vertices): rotating calipers over its convex hull in
        # its plane, O(n log n)
        c = p - p.mean(axis=0)
        _, sv, vt = np.linalg.svd(c, full_matrices=False)
        if p.shape[1] == 2 or sv[2] <= 1e-9 * sv[0]:
            from scipy.spatial import ConvexHull

            q = c @ vt[:2].T
            try:
                hull = q[ConvexHull(q).vertices]
            except Exception:  # collinear points
                hull = None
            if hull is not None:
                return _convex_diameter_2d(hull)
    best = 0.0
    step = max(1, (1 << 18) // len(p))
    for a in range(0, len(p), step):
        d = p[a:a + step, None, :] - p[None, :, :]
        best = max(best, float((d * d).sum(-1).max()))
    return math.sqrt(best)


def _convex_diameter_2d(P):
    """Diameter of a convex polygon ``(h, 2)`` (counter-clockwise) by rotating calipers."""
    h = len(P)
    if h < 3:
        return float(np.linalg.norm(P[0] - P[-1]))

    def area2(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    best, j = 0.0, 1
    for i in range(h):
        ni = (i + 1) % h
        while area2(P[i], P[ni], P[(j + 1) % h]) > area2(P[i], P[ni], P[j]):
            j = (j + 1) % h
        best = max(best, float(np.hypot(*(P[i] - P[j]))), float(np.hypot(*(P[ni] - P[j]))))
    return best


def plane_frame(normal, origin, first_edge=None):
    """Orthonormal frame ``(origin, u, v, n)`` of a plane.

    ``u`` follows ``first_edge`` (projected into the plane) when given, so that
    an axis-aligned wall gets an axis-aligned 2D frame. ``(u, v, n)`` is
    right-handed, so counter-clockwise in 2D is counter-clockwise seen from the
    front.

    Returns
    -------
    origin, u, v, n : (3,) float each
    """
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    if first_edge is not None:
        u = np.asarray(first_edge, dtype=float)
        u = u - n * np.dot(u, n)
    else:
        u = np.zeros(3)
    if np.linalg.norm(u) < 1e-12:
        axis = np.eye(3)[int(np.argmin(np.abs(n)))]
        u = axis - n * np.dot(axis, n)
    u = u / np.linalg.norm(u)
    v = np.cross(n, u)
    return np.asarray(origin, dtype=float), u, v, n


def to_2d(points, frame):
    """Coordinates of 3D points in a plane frame, ``(m, 3) -> (m, 2)``."""
    o, u, v, _ = frame
    d = np.asarray(points, dtype=float) - o
    return np.stack([d @ u, d @ v], axis=-1)


def to_3d(points2d, frame):
    """Inverse of :func:`to_2d`, ``(m, 2) -> (m, 3)``."""
    o, u, v, _ = frame
    p = np.asarray(points2d, dtype=float)
    return o + p[..., :1] * u + p[..., 1:2] * v


def _segments_cross(a0, a1, b0, b1, scale=None):
    """Whether 2D segments properly intersect or touch, batched over the
    leading axes. Shared endpoints must be excluded by the caller. ``scale``
    (the coordinates' magnitude, for the tolerance) defaults to the largest of ``a0``, ``b0``."""
    def orient(p, q, r):
        return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0])

    if scale is None:
        scale = max(float(np.abs(a0).max(initial=0.0)), float(np.abs(b0).max(initial=0.0)))
    scale = max(scale, 1e-300)
    eps = (tol.merge * scale) ** 2
    d1 = orient(b0, b1, a0)
    d2 = orient(b0, b1, a1)
    d3 = orient(a0, a1, b0)
    d4 = orient(a0, a1, b1)
    proper = (((d1 > eps) & (d2 < -eps) | (d1 < -eps) & (d2 > eps))
              & ((d3 > eps) & (d4 < -eps) | (d3 < -eps) & (d4 > eps)))

    def on_segment(p, q, r, d):
        # r collinear with p-q and inside its bounding box
        lo, hi = np.minimum(p, q) - 1e-12, np.maximum(p, q) + 1e-12
        return (np.abs(d) <= eps) & (lo[..., 0] <= r[..., 0]) & (r[..., 0] <= hi[..., 0]) \
            & (lo[..., 1] <= r[..., 1]) & (r[..., 1] <= hi[..., 1])

    touch = (on_segment(b0, b1, a0, d1) | on_segment(b0, b1, a1, d2) | on_segment(a0, a1, b0, d3)
             | on_segment(a0, a1, b1, d4))
    return proper | touch


def _box_pairs(lo, hi, step=256):
    """The pairs of 2D boxes ``(n, 2)`` that meet, by a sweep along x: boxes sorted by their
    smallest x, box ``i`` can only meet those after it in that order whose smallest x is at most
    its largest x. Yields ``(i, j)`` index arrays a block of ``step`` boxes at a time."""
    n = len(lo)
    order = np.argsort(lo[:, 0], kind="stable")
    reach = np.searchsorted(lo[order, 0], hi[order, 0], side="right")  # (n,) end of each x-window
    for a in range(0, n, step):
        b = min(a + step, n)
        end = int(reach[a:b].max(initial=b))
        if end <= a + 1:
            continue
        ip = np.arange(a, b)[:, None]
        jp = np.arange(a + 1, end)[None, :]
        ii, jj = np.nonzero((jp > ip) & (jp < reach[a:b, None]))
        i, j = order[ip[ii, 0]], order[jp[0, jj]]
        meet = np.all(lo[i] <= hi[j], axis=1) & np.all(hi[i] >= lo[j], axis=1)
        yield i[meet], j[meet]


def contour_self_intersections(contour):
    """Pairs of non-adjacent edges of a 2D contour that intersect or touch.

    Parameters
    ----------
    contour : (n, 2) float

    Returns
    -------
    list of (int, int)
        Edge index pairs; edge ``i`` runs from vertex ``i`` to ``i + 1``.
    """
    p = np.asarray(contour, dtype=float)
    n = len(p)
    q = np.roll(p, -1, axis=0)
    scale = float(np.abs(p).max(initial=0.0))
    pad = max(1e-12, tol.merge * scale)  # as wide as the touch test's slack
    lo, hi = np.minimum(p, q) - pad, np.maximum(p, q) + pad
    found = []
    for ei, ej in _box_pairs(lo, hi):
        i, j = np.minimum(ei, ej), np.maximum(ei, ej)
        keep = (j > i + 1) & ~((i == 0) & (j == n - 1))
        i, j = i[keep], j[keep]
        hit = _segments_cross(p[i], q[i], p[j], q[j], scale)
        found += list(zip(i[hit].tolist(), j[hit].tolist()))
    return sorted(found)


def contours_intersect(a, b):
    """Whether any edge of 2D contour ``a`` intersects or touches one of ``b``."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    a1 = np.roll(a, -1, axis=0)
    b1 = np.roll(b, -1, axis=0)
    if len(a) * len(b) <= 1 << 16:
        return bool(_segments_cross(a[:, None], a1[:, None], b[None, :], b1[None, :]).any())
    # many edges: only pairs whose padded boxes meet are tested (a sweep, _box_pairs)
    scale = max(float(np.abs(a).max(initial=0.0)), float(np.abs(b).max(initial=0.0)))
    pad = tol.merge * scale + 1e-12
    p, q = np.concatenate([a, b]), np.concatenate([a1, b1])
    side = np.r_[np.zeros(len(a), bool), np.ones(len(b), bool)]
    for i, j in _box_pairs(np.minimum(p, q) - pad, np.maximum(p, q) + pad):
        keep = side[i] != side[j]
        if keep.any() and _segments_cross(p[i[keep]], q[i[keep]], p[j[keep]], q[j[keep]], scale).any():
            return True
    return False


def points_in_contour(points, contour):
    """Even-odd point-in-polygon test, ``(m, 2), (n, 2) -> (m,) bool``."""
    pts = np.asarray(points, dtype=float)
    c = np.asarray(contour, dtype=float)
    c1 = np.roll(c, -1, axis=0)
    x, y = pts[:, None, 0], pts[:, None, 1]
    yi, yj = c[None, :, 1], c1[None, :, 1]
    xi, xj = c[None, :, 0], c1[None, :, 0]
    crosses = (yi > y) != (yj > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xint = xi + (y - yi) * (xj - xi) / (yj - yi)
    return (np.count_nonzero(crosses & (x < xint), axis=1) % 2) == 1


def polygon_angles_2d(contour):
    """Interior angles (degrees) of a counter-clockwise 2D contour, ``(n, 2) -> (n,)``."""
    p = np.asarray(contour, dtype=float)
    a = np.roll(p, 1, axis=0) - p
    b = np.roll(p, -1, axis=0) - p
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    ang = np.degrees(np.arctan2(np.abs(cross), (a * b).sum(axis=1)))
    return np.where(cross <= 0, ang, 360.0 - ang)


def min_angle_2d(contour):
    """Smallest interior angle (degrees) of a counter-clockwise 2D contour."""
    return float(polygon_angles_2d(contour).min())


def is_convex_2d(contour):
    """Whether a counter-clockwise 2D contour is convex (collinear vertices allowed)."""
    p = np.asarray(contour, dtype=float)
    e = np.roll(p, -1, axis=0) - p
    cr = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
    scale = float((np.abs(e).max()) ** 2) if len(e) else 1.0
    return bool(np.all(cr >= -tol.merge * scale))


def remove_collinear_2d(contour):
    """Drop vertices of a 2D contour that repeat their predecessor or lie on the
    line through their neighbours, ``(n, 2) -> (k, 2)``."""
    p = np.asarray(contour, dtype=float)
    scale = max(diameter(p), 1e-300)
    while len(p) > 3:
        prev = np.roll(p, 1, axis=0)
        nxt = np.roll(p, -1, axis=0)
        cr = (p[:, 0] - prev[:, 0]) * (nxt[:, 1] - prev[:, 1]) - (p[:, 1] - prev[:, 1]) * (nxt[:, 0] - prev[:, 0])
        bad = np.nonzero(np.abs(cr) <= tol.merge * scale * scale)[0]
        if len(bad) == 0:
            break
        p = np.delete(p, bad[0], axis=0)
    return p


# ----------------------------------------------------------------------------
# Decomposition of a polygon with holes into convex pieces
# ----------------------------------------------------------------------------

def convex_pieces_2d(outer, holes=()):
    """Decompose a 2D polygon with holes into convex pieces.

    A convex polygon without holes is returned whole. Anything else is cut into
    trapezoids by vertical lines through its vertices (the ``x`` axis of the
    2D frame; choose the frame so that it follows the polygon's edges), and
    trapezoids of neighbouring slabs that lie between the same two edges are
    merged again, so that a wall with a rectangular window becomes four
    rectangles.

    Parameters
    ----------
    outer : (n, 2) float
        Counter-clockwise outer contour.
    holes : sequence of (k, 2) float
        Inner contours (any orientation).

    Returns
    -------
    list of (k, 2) float
        Counter-clockwise convex pieces with 3 or more vertices.
    """
    outer = remove_collinear_2d(np.asarray(outer, dtype=float))
    holes = [np.asarray(h, dtype=float) for h in holes]
    if not holes and is_convex_2d(outer):
        return [outer]
    contours = [outer] + holes
    a = np.concatenate([c for c in contours])
    b = np.concatenate([np.roll(c, -1, axis=0) for c in contours])
    scale = diameter(outer)
    eps = tol.merge * scale
    xs = np.unique(a[:, 0])
    # merge x positions closer than eps (cuts stay exactly through vertices)
    keep = np.concatenate([[True], np.diff(xs) > eps])
    xs = xs[keep]
    lo = np.minimum(a[:, 0], b[:, 0])
    hi = np.maximum(a[:, 0], b[:, 0])

    def y_at(e, x):
        t = (x - a[e, 0]) / (b[e, 0] - a[e, 0])
        return a[e, 1] + t * (b[e, 1] - a[e, 1])

    # Build the trapezoids of every slab
    slabs = []
    for k in range(len(xs) - 1):
        x0, x1 = xs[k], xs[k + 1]
        xm = 0.5 * (x0 + x1)
        edges = np.nonzero((lo < xm) & (hi > xm))[0]
        ym = np.array([y_at(e, xm) for e in edges])
        order = np.argsort(ym, kind="stable")
        edges = edges[order]
        traps = []
        for p in range(0, len(edges) - 1, 2):
            traps.append((int(edges[p]), int(edges[p + 1])))
        slabs.append(traps)

    # Merge runs of trapezoids between the same pair of edges
    pieces = []
    open_runs = {}
    for k, traps in enumerate(slabs):
        new_runs = {}
        for pair in traps:
            start = open_runs.pop(pair, k)
            new_runs[pair] = start
        for pair, start in open_runs.items():
            pieces.append((pair, start, k))
        open_runs = new_runs
    for pair, start in open_runs.items():
        pieces.append((pair, start, len(slabs)))

    out = []
    for (el, eu), k0, k1 in pieces:
        x0, x1 = xs[k0], xs[k1]
        poly = np.array([[x0, y_at(el, x0)], [x1, y_at(el, x1)], [x1, y_at(eu, x1)], [x0, y_at(eu, x0)]])
        # drop a zero-length vertical side (triangle)
        keep = [0, 1]
        if abs(poly[2, 1] - poly[1, 1]) > eps:
            keep.append(2)
        if abs(poly[3, 1] - poly[0, 1]) > eps:
            keep.append(3)
        poly = poly[keep]
        if len(poly) >= 3 and signed_area_2d(poly) > tol.area * scale * scale:
            out.append(poly)
    return out


def convex_pieces_hm(outer, holes=()):
    """Convex pieces of a 2D polygon with holes by Hertel and Mehlhorn's method: a triangulation
    on the contours' own vertices (manifold3d's), then every diagonal whose removal leaves both
    its ends convex is removed, in one pass (at most four times the fewest convex pieces). Each
    removal is a constant-time splice of a half-edge structure, so the whole is as fast as the
    triangulation, ``O(n log n)``, where :func:`convex_pieces_2d`'s slabs are ``O(n**2)``.

    Parameters
    ----------
    outer : (n, 2) float
        Counter-clockwise.
    holes : sequence of (k, 2) float
        Clockwise.

    Returns
    -------
    list of (k, 2) float
        Counter-clockwise convex pieces, on the input vertices (no vertex added).
    """
    import manifold3d

    contours = [np.asarray(outer, dtype=float)] + [np.asarray(h, dtype=float) for h in holes]
    P = np.concatenate(contours)
    tris = np.asarray(manifold3d.triangulate(contours), dtype=np.int64)
    if len(tris) == 0:
        return []
    n = len(P)
    # half-edges of the triangles: 3 t + c runs tris[t, c] -> tris[t, c + 1]
    src = tris.reshape(-1)
    dst = np.roll(tris, -1, axis=1).reshape(-1)
    H = len(src)
    nxt = (np.arange(H) // 3) * 3 + (np.arange(H) % 3 + 1) % 3
    prv = (np.arange(H) // 3) * 3 + (np.arange(H) % 3 + 2) % 3
    key = {int(k): h for h, k in enumerate((src * n + dst).tolist())}
    twin = np.array([key.get(int(d) * n + int(s_), -1) for s_, d in zip(src.tolist(), dst.tolist())])
    alive = np.ones(H, dtype=bool)
    def convex_at(h_in, h_out):
        # the turn at the shared vertex, its sine down to rounding (straight counts as convex)
        a, b, c = P[src[h_in]], P[dst[h_in]], P[dst[h_out]]
        cr = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
        return cr >= -1e-12 * math.hypot(*(b - a)) * math.hypot(*(c - b))

    for h in range(H):
        t = twin[h]
        if t < h or not alive[h]:
            continue  # each diagonal once (boundary edges have no twin)
        # removing h (u -> v) and t (v -> u): at u the merged face runs prv[h] then nxt[t], at v
        # prv[t] then nxt[h]
        if convex_at(prv[h], nxt[t]) and convex_at(prv[t], nxt[h]):
            a, b, c, d = prv[h], nxt[t], prv[t], nxt[h]
            nxt[a], prv[b] = b, a
            nxt[c], prv[d] = d, c
            alive[h] = alive[t] = False
    out = []
    seen = ~alive
    for h in range(H):
        if seen[h]:
            continue
        loop = []
        g = h
        while not seen[g]:
            seen[g] = True
            loop.append(src[g])
            g = nxt[g]
        poly = P[loop]
        if len(poly) >= 3 and signed_area_2d(poly) > 0:
            out.append(poly)
    return out


def limit_convex_vertices(poly, most):
    """A convex polygon cut into convex pieces of at most ``most`` vertices, ``(n, d) -> list of (k, d)``.

    Every ``most - 1``-th vertex (every third of them at least) makes an inner polygon; the caps
    between it and the contour are the other pieces (each ``most`` vertices at most), and the inner
    polygon is cut the same way while it has too many. The pieces tile the polygon exactly (no
    vertex is moved or added), each counter-clockwise when the polygon is; caps whose area is zero
    (collinear vertices) are left out.
    """
    if most < 4:
        raise ValueError(f"pieces need at least 4 vertices to be cut this way, not {most}")
    p = np.asarray(poly, dtype=float)
    out = []
    while len(p) > most:
        n = len(p)
        k = min(most - 1, -(-n // 3))  # at least three corners: the inner polygon is a polygon
        corners = list(range(0, n, k))
        for a in corners:
            cap = p[np.arange(a, min(a + k, n) + 1) % n]
            area = np.linalg.norm(area_vector(cap)) if p.shape[1] == 3 else abs(signed_area_2d(cap))
            if len(cap) >= 3 and area > tol.area * diameter(cap) ** 2:
                out.append(cap)
        p = p[corners]
    return out + [p]


def hole_point_2d(contour):
    """A point strictly inside a simple 2D contour, ``(n, 2) -> (2,)``."""
    c = np.asarray(contour, dtype=float)
    if signed_area_2d(c) < 0:
        c = c[::-1]
    for piece in convex_pieces_2d(c):
        if abs(signed_area_2d(piece)) > 0:
            return piece.mean(axis=0)
    return c.mean(axis=0)


# ----------------------------------------------------------------------------
# Batches of padded convex polygons
# ----------------------------------------------------------------------------

def remove_duplicate_points(contour):
    """Drop vertices equal (within ``tol.merge`` of the contour's size) to their predecessor,
    ``(n, d) -> (k, d)`` (e.g. the padding of a clipped polygon)."""
    p = np.asarray(contour, dtype=float)
    if len(p) == 0:
        return p
    scale = max(float(np.abs(p - p.mean(0)).max()), 1e-300)
    d = np.linalg.norm(p - np.roll(p, 1, axis=0), axis=1)
    keep = d > tol.merge * scale
    if not keep.any():
        return p[:1]
    return p[keep]


def clip_convex(poly, origin, normal, offset=0.0):
    """Clip one convex polygon to ``normal . (x - origin) >= offset`` (Sutherland-Hodgman).

    Parameters
    ----------
    poly : (k, d) float
    origin, normal : (d,) float

    Returns
    -------
    (j, d) float, possibly with fewer than 3 vertices when (nearly) nothing is left
    """
    p = np.asarray(poly, dtype=float)
    dist = (p - origin) @ normal - offset
    if dist.min() >= 0:
        return p
    if dist.max() <= 0:
        return p[:0]
    out = []
    k = len(p)
    for i in range(k):
        j = (i + 1) % k
        di, dj = dist[i], dist[j]
        if di >= 0:
            out.append(p[i])
        if (di >= 0) != (dj >= 0):
            out.append(p[i] + (di / (di - dj)) * (p[j] - p[i]))
    return np.array(out)


def pad_polygons(polys, width=None):
    """Stack convex polygons of varying vertex count into a padded array.

    Parameters
    ----------
    polys : sequence of (k_i, d) float
    width : int, optional
        Padded vertex count (at least the largest ``k_i``).

    Returns
    -------
    verts : (m, V, d) float
    nverts : (m,) int
    """
    nv = np.array([len(p) for p in polys], dtype=np.int64)
    V = int(max(nv.max(initial=3), width or 0))
    d = np.asarray(polys[0]).shape[1] if len(polys) else 3
    out = np.empty((len(polys), V, d))
    for i, p in enumerate(polys):
        p = np.asarray(p, dtype=float)
        out[i, : len(p)] = p
        out[i, len(p):] = p[-1]
    return out, nv


def polygon_area_vectors(verts):
    """Area vectors of padded 3D polygons, ``(m, V, 3) -> (m, 3)``."""
    v = verts - verts[:, :1]  # centred: no cancellation far from the origin
    return 0.5 * np.cross(v, np.roll(v, -1, axis=1)).sum(axis=1)


def polygon_centroids(verts):
    """Area centroids of padded planar convex polygons, ``(m, V, 3) -> (m, 3)``."""
    v0 = verts[:, :1, :]
    a = verts[:, 1:-1, :]
    b = verts[:, 2:, :]
    w = np.linalg.norm(np.cross(a - v0, b - v0), axis=-1)  # (m, V-2), twice the fan areas
    c = (v0 + a + b) / 3.0
    total = w.sum(axis=1, keepdims=True)
    safe = np.where(total > 0, total, 1.0)
    cen = (c * w[..., None]).sum(axis=1) / safe
    return np.where(total > 0, cen, verts.mean(axis=1))


def cross3(a, b):
    """Cross products of broadcast ``(..., 3)`` arrays (as ``np.cross``, without its axis moves)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def fan_table(verts):
    """The fan triangulation of padded convex polygons, for :func:`sample_fans`: ``(v0, e, cdf)``,
    the first vertices ``(m, 3)``, the edges from it ``(m, V-1, 3)`` and the fan triangles'
    cumulative area fractions ``(m, V-2)``."""
    v0 = verts[:, 0, :]
    e = verts[:, 1:, :] - v0[:, None, :]
    c = cross3(e[:, :-1], e[:, 1:])
    cdf = np.cumsum(np.sqrt(np.einsum("mtk,mtk->mt", c, c)), axis=1)  # twice the fan triangles' areas
    total = cdf[:, -1:]
    cdf /= np.where(total > 0, total, 1.0)
    return v0, e, cdf


def sample_fans(table, ids, u):
    """Points distributed uniformly on polygons ``ids`` of a :func:`fan_table`.

    Parameters
    ----------
    table : (v0, e, cdf)
    ids : (m,) int
    u : (m, k, 2) float
        Uniform samples in [0, 1)^2 (stratified samples stay stratified).

    Returns
    -------
    (m, k, 3) float
    """
    v0, e, cdf = table
    ids = np.asarray(ids, dtype=np.int64)
    out = np.empty((*u.shape[:2], 3))
    _sample_fans(np.ascontiguousarray(v0), np.ascontiguousarray(e), np.ascontiguousarray(cdf), ids,
                 np.ascontiguousarray(u, dtype=np.float64), out)
    return out


@njit(nogil=True, cache=True)
def _sample_fans(v0, e, cdf, ids, u, out):  # pragma: no cover - compiled
    """The loop of :func:`sample_fans`: the fan triangle by the first coordinate (inverse of its
    cumulative area), then ``v0 + r (1 - q) e_t + r q e_t+1`` with ``r`` the square root of the
    rescaled first coordinate and ``q`` the second."""
    T = cdf.shape[1]
    for i in range(u.shape[0]):
        j = ids[i]
        for s in range(u.shape[1]):
            u0, q = u[i, s, 0], u[i, s, 1]
            t = 0
            for c in range(T - 1):
                if u0 >= cdf[j, c]:
                    t += 1
            hi = cdf[j, t] if T > 1 else 1.0
            lo = cdf[j, t - 1] if (T > 1 and t > 0) else 0.0
            span = hi - lo
            r = math.sqrt(min(max((u0 - lo) / (span if span > 0 else 1.0), 0.0), 1.0 - 1e-12))
            a, b = r * (1 - q), r * q
            for k in range(3):
                out[i, s, k] = (e[j, t, k] * a + v0[j, k]) + e[j, t + 1, k] * b


def pair_distances(a, ia, b, ib):
    """``|a[ia] - b[ib]|`` per pair without the gathered copies, ``(k,)``; ``a, b``: ``(n, 3)``
    points, ``ia, ib``: ``(k,)`` int (``ia`` None: ``a`` is already one point per pair)."""
    ib = np.asarray(ib, dtype=np.int64)
    ia = np.arange(len(ib)) if ia is None else np.asarray(ia, dtype=np.int64)
    out = np.empty(len(ib))
    _pair_distances(np.ascontiguousarray(a, dtype=np.float64), ia, np.ascontiguousarray(b, dtype=np.float64), ib, out)
    return out


@njit(nogil=True, cache=True)
def _pair_distances(a, ia, b, ib, out):  # pragma: no cover - compiled
    for p in range(len(ia)):
        i, j = ia[p], ib[p]
        d0, d1, d2 = a[i, 0] - b[j, 0], a[i, 1] - b[j, 1], a[i, 2] - b[j, 2]
        out[p] = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)


def sample_polygons(verts, u):
    """Points distributed uniformly on padded convex polygons.

    Parameters
    ----------
    verts : (m, V, 3) float
    u : (m, k, 2) float
        Uniform samples in [0, 1)^2 (stratified samples stay stratified).

    Returns
    -------
    (m, k, 3) float
    """
    return sample_fans(fan_table(verts), np.arange(len(verts)), u)


def stratified_samples(m, R, rng):
    """Jittered stratified samples in ``[0, 1)^2``: ``R`` cells of a ``ceil(sqrt(R))`` grid per
    row, ``-> (m, R, 2)`` (for :func:`sample_polygons`)."""
    k = int(np.ceil(np.sqrt(R)))
    cells = np.stack(np.meshgrid(np.arange(k), np.arange(k), indexing="ij"), -1).reshape(-1, 2)[:R]
    return (cells[None, :, :] + rng.random((m, R, 2))) / k


# ----------------------------------------------------------------------------
# The same on lists of (x, y) points, in plain floats (for the meshers' many small polygons)
# ----------------------------------------------------------------------------

def remove_duplicate_pts(p):
    """:func:`remove_duplicate_points` on a list of 2D points."""
    if not p:
        return p
    n = len(p)
    mx = sum(x for x, _ in p) / n
    my = sum(y for _, y in p) / n
    scale = max(max(max(abs(x - mx), abs(y - my)) for x, y in p), 1e-300)
    lim = tol.merge * scale
    keep = [q for k, q in enumerate(p)
            if math.sqrt((q[0] - p[k - 1][0]) ** 2 + (q[1] - p[k - 1][1]) ** 2) > lim]
    return keep or p[:1]


def signed_area_pts(p):
    """:func:`signed_area_2d` on a list of 2D points."""
    n = len(p)
    return 0.5 * sum(p[i][0] * p[(i + 1) % n][1] - p[(i + 1) % n][0] * p[i][1] for i in range(n))


def is_convex_pts(p):
    """:func:`is_convex_2d` on a list of ``(x, y)`` tuples (same arithmetic, no numpy:
    the greedy merging of triangulations calls it thousands of times on polygons of a few vertices)."""
    n = len(p)
    e = [(p[(i + 1) % n][0] - p[i][0], p[(i + 1) % n][1] - p[i][1]) for i in range(n)]
    m = max(max(abs(x), abs(y)) for x, y in e)
    lim = -tol.merge * float(m ** 2)
    for i in range(n):
        (x0, y0), (x1, y1) = e[i], e[(i + 1) % n]
        if x0 * y1 - y0 * x1 < lim:
            return False
    return True


def remove_collinear_pts(p):
    """:func:`remove_collinear_2d` on a list of ``(x, y)`` tuples (same arithmetic)."""
    p = list(p)
    if len(p) <= 3:
        return p
    # the diameter (O(n^2)) only when a vertex is near its neighbours' line by the bounding
    # box's diagonal, which is at least the diameter
    n = len(p)
    xs, ys = [q[0] for q in p], [q[1] for q in p]
    box = (max(xs) - min(xs)) ** 2 + (max(ys) - min(ys)) ** 2
    if min(abs((p[i][0] - p[i - 1][0]) * (p[(i + 1) % n][1] - p[i - 1][1])
               - (p[i][1] - p[i - 1][1]) * (p[(i + 1) % n][0] - p[i - 1][0])) for i in range(n)) \
            > 2 * tol.merge * box:
        return p
    d2 = max((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) for a in p for b in p)
    scale = max(math.sqrt(d2), 1e-300)
    lim = tol.merge * scale * scale
    while len(p) > 3:
        n = len(p)
        for i in range(n):
            (px, py), (qx, qy), (rx, ry) = p[i - 1], p[i], p[(i + 1) % n]
            if abs((qx - px) * (ry - py) - (qy - py) * (rx - px)) <= lim:
                del p[i]
                break
        else:
            break
    return p


def crosses_convex_interior(p2, points, rel=1e-6):
    """Whether some of ``points`` (on segments through a convex polygon) lie strictly inside it, farther
    than ``rel`` of its size from its edges."""
    e = np.roll(p2, -1, axis=0) - p2
    size = float(np.ptp(p2, axis=0).max())
    nrm = np.stack([-e[:, 1], e[:, 0]], axis=1) / np.maximum(np.linalg.norm(e, axis=1), 1e-300)[:, None]
    d = np.einsum("pk,ek->pe", points, nrm) - np.einsum("ek,ek->e", p2, nrm)[None]
    return bool((d.min(axis=1) > rel * size).any())
