"""Constrained Delaunay triangulation of a surface's convex pieces (Shewchuk's Triangle).

:func:`cdt_piece` triangulates one convex piece with constraint segments inside it (shadow
contours, discontinuity segments), with or without Triangle's quality refinement, and adds
the result to the surface's :class:`~radiosity.meshers.tree.Tree`: the piece over convex
groups of its triangles (:func:`convex_groups`) over the triangles.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from radiosity.geometry import polygons as geo
from radiosity.geometry.tolerances import tol

#: quality refinement inserts at most this many Steiner points per constraint vertex of a piece
#: (at least STEINER_MIN): a thin face with no shadow on it keeps a handful of triangles instead of
#: the thousands that the minimum angle would call for along its length
STEINER_PER_VERTEX = 2
STEINER_MIN = 8


#: segments whose directions' sine is below this are parallel (split_segments)
PARALLEL_SIN = 1e-9


def split_segments(segs, eps, outline=0):
    """Split 2D segments at their mutual intersections and at vertices lying on them.

    Parameters
    ----------
    segs : (m, 2, 2) float
    eps : float
        Vertices closer than this are one.
    outline : int
        The first ``outline`` segments are the outline of the region: a merged vertex that holds a
        point of the outline sits on the outline (the region keeps its area to rounding), before
        any other segment's end point.

    Returns
    -------
    vertices : (n, 2) float, merged within ``eps``
    edges : (k, 2) int
    """
    a, b = segs[:, 0], segs[:, 1]
    d = b - a
    m = len(segs)
    # pairwise proper intersections
    i, j = np.triu_indices(m, k=1)
    den = d[i, 0] * d[j, 1] - d[i, 1] * d[j, 0]
    # nearly parallel pairs do not cross (their crossing point is rounding; an overlap of collinear
    # segments is found by the end points lying on the other below)
    ln = np.linalg.norm(d, axis=1)
    ok = np.abs(den) > PARALLEL_SIN * ln[i] * ln[j]
    w = a[j] - a[i]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[:, 0] * d[j, 1] - w[:, 1] * d[j, 0]) / den
        u = (w[:, 0] * d[i, 1] - w[:, 1] * d[i, 0]) / den
    hit = ok & (t > -1e-12) & (t < 1 + 1e-12) & (u > -1e-12) & (u < 1 + 1e-12)
    # every segment's cut parameters: its ends, its crossings with the others, and the end points
    # of other segments lying on it (T-junctions, collinear overlaps)
    ks, ts = _on_segment(a, d, np.concatenate([a, b]), float(eps))
    seg = np.concatenate([np.arange(m), np.arange(m), i[hit], j[hit], ks])
    par = np.concatenate([np.zeros(m), np.ones(m), np.clip(t[hit], 0, 1), np.clip(u[hit], 0, 1), ts])
    par = np.round(par, 12)
    order = np.lexsort((par, seg))
    seg, par = seg[order], par[order]
    first = np.ones(len(seg), dtype=bool)
    first[1:] = (seg[1:] != seg[:-1]) | (par[1:] != par[:-1])
    seg, par = seg[first], par[first]
    verts = a[seg] + par[:, None] * d[seg]
    original = (par == 0.0) | (par == 1.0)
    nxt = np.flatnonzero(seg[1:] == seg[:-1])
    edges = np.stack([nxt, nxt + 1], axis=1)
    # merge coincident vertices
    label = np.arange(len(verts))
    for x, y in close_pairs(verts, eps):
        rx, ry = label[x], label[y]
        while label[rx] != rx:
            rx = label[rx]
        while label[ry] != ry:
            ry = label[ry]
        if rx != ry:
            label[max(rx, ry)] = min(rx, ry)
    for k in range(len(label)):
        r = k
        while label[r] != r:
            r = label[r]
        label[k] = r
    uniq, inv = np.unique(label, return_inverse=True)
    # each merged vertex sits where its first outline point is, else its first contour vertex (the
    # segments' own end points win over cut points, and earlier contours over later ones)
    rank = np.where(seg < outline, np.where(original, 0, 1), np.where(original, 2, 3))
    rep = np.full(len(uniq), -1)
    for k in np.argsort(rank, kind="stable"):
        if rep[inv[k]] < 0:
            rep[inv[k]] = k
    edges = inv[edges].reshape(-1, 2)
    edges = edges[edges[:, 0] != edges[:, 1]]
    edges = np.unique(np.sort(edges, axis=1), axis=0)
    return verts[rep], edges


@njit(nogil=True, cache=True)
def _on_segment(a, d, pts, eps):  # pragma: no cover - compiled
    """Points ``pts`` within ``eps`` of segment ``k`` (``a[k] + t d[k]``, ``0 < t < 1``): their
    segments and parameters, ``(c,) int, (c,) float``."""
    ks, ts = [], []
    for k in range(len(a)):
        ll = d[k, 0] * d[k, 0] + d[k, 1] * d[k, 1]
        if ll <= 0:
            continue
        sl = math.sqrt(ll)
        for q in range(len(pts)):
            px, py = pts[q, 0] - a[k, 0], pts[q, 1] - a[k, 1]
            t = (px * d[k, 0] + py * d[k, 1]) / ll
            if t > 0 and t < 1 and abs(px * d[k, 1] - py * d[k, 0]) / sl < eps:
                ks.append(k)
                ts.append(t)
    return np.array(ks, dtype=np.int64), np.array(ts, dtype=np.float64)


def close_pairs(points, eps):
    """Index pairs ``(i, j)``, ``i < j``, of 2D points at most ``eps`` apart, sorted, ``(k, 2)`` int.

    The points are swept in order of x; only neighbours within ``eps`` in x are compared.
    """
    p = np.ascontiguousarray(points, dtype=float).reshape(-1, 2)
    order = np.argsort(p[:, 0], kind="stable")
    xs = p[order, 0]
    end = np.searchsorted(xs, xs + eps, side="right")
    pairs = _close_pairs(p, order, end, float(eps))
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


@njit(nogil=True, cache=True)
def _close_pairs(p, order, end, eps):  # pragma: no cover - compiled
    out = []
    for a in range(len(order)):
        i = order[a]
        for b in range(a + 1, end[a]):
            j = order[b]
            if math.hypot(p[i, 0] - p[j, 0], p[i, 1] - p[j, 1]) <= eps:
                out.append((min(i, j), max(i, j)))
    res = np.empty((len(out), 2), dtype=np.int64)
    for k in range(len(out)):
        res[k, 0], res[k, 1] = out[k]
    return res


def ccw(v, f):
    """Triangles ``(t, 3)`` reordered counter-clockwise."""
    a = v[f[:, 1]] - v[f[:, 0]]
    b = v[f[:, 2]] - v[f[:, 0]]
    cw = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0] < 0
    f = f.copy()
    f[cw] = f[cw][:, ::-1]
    return f


def convex_groups(v, f, max_vertices=8):
    """Group a triangulation into convex polygons (Hertel-Mehlhorn style greedy merging).

    Adjacent groups are merged across their longest shared edges first while the union
    stays convex and has at most ``max_vertices`` vertices.

    Parameters
    ----------
    v : (n, 2) float
    f : (t, 3) int, counter-clockwise

    Returns
    -------
    list of dict with ``polygon`` ((k, 2) float, counter-clockwise) and ``triangles`` (indices)
    """
    vl = [tuple(x) for x in np.asarray(v, dtype=float).tolist()]
    loops = {k: list(map(int, tri)) for k, tri in enumerate(f)}
    members = {k: [k] for k in range(len(f))}
    owner = list(range(len(f)))
    edge_tri = {}
    for k, tri in enumerate(f):
        for a, b in ((tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0])):
            edge_tri[(int(a), int(b))] = k
    shared = [(a, b) for (a, b) in edge_tri if (b, a) in edge_tri and a < b]
    shared.sort(key=lambda e: -float(np.linalg.norm(v[e[0]] - v[e[1]])))

    def find(k):
        while owner[k] != k:
            owner[k] = owner[owner[k]]
            k = owner[k]
        return k

    for a, b in shared:
        g1, g2 = find(edge_tri[(a, b)]), find(edge_tri[(b, a)])
        if g1 == g2:
            continue
        l1, l2 = loops[g1], loops[g2]
        if (a, b) not in zip(l1, l1[1:] + l1[:1]) or (b, a) not in zip(l2, l2[1:] + l2[:1]):
            continue
        i1 = l1.index(a)
        r1 = l1[i1 + 1:] + l1[:i1 + 1]  # starts after a, ends with a  -> b ... a
        i2 = l2.index(b)
        r2 = l2[i2 + 1:] + l2[:i2 + 1]  # b's successor ... b: a ... b
        merged = r1 + r2[1:-1]
        if len(merged) > max_vertices + 2 or len(set(merged)) != len(merged):
            continue  # too many vertices, or the groups meet elsewhere too (the loop would pinch)
        poly = [vl[k] for k in merged]
        if not geo.is_convex_pts(poly) or \
                (len(poly) > max_vertices and len(geo.remove_collinear_pts(poly)) > max_vertices):
            continue
        # keep the vertex loop (collinear points included) so later merges find shared edges
        loops[g1] = merged
        members[g1] += members.pop(g2)
        del loops[g2]
        owner[g2] = g1
    out = []
    tri_area = 0.5 * np.abs((v[f[:, 1], 0] - v[f[:, 0], 0]) * (v[f[:, 2], 1] - v[f[:, 0], 1])
                            - (v[f[:, 2], 0] - v[f[:, 0], 0]) * (v[f[:, 1], 1] - v[f[:, 0], 1]))
    for g, loop in loops.items():
        poly = geo.remove_collinear_pts([vl[k] for k in loop])
        a = sum(tri_area[k] for k in members[g])
        if len(members[g]) > 1 and abs(geo.signed_area_pts(poly) - a) > tol.area_sum * 1e-3 * a:
            # dropping "collinear" vertices of a group of slivers changed its area: its triangles
            # stay groups of their own
            out.extend({"polygon": np.array([vl[int(i)] for i in f[k]]), "triangles": [k]} for k in members[g])
            continue
        out.append({"polygon": np.array(poly), "triangles": members[g]})
    return out


#: pieces whose constraints Triangle refused (triangulated by their outline alone, or without
#: quality refinement where it left the piece), this process
REFUSED = [0]


def _tiles(out, p2):
    """Whether Triangle's output ``out`` covers the convex piece ``p2`` and nothing else: its
    triangles' area equals the piece's (to ``tol.area_sum``)."""
    tv, tf = out.get("vertices"), out.get("triangles")
    if tv is None or tf is None or not len(tf):
        return True  # nothing to judge: the caller's fallbacks handle an empty result
    e1, e2 = tv[tf[:, 1]] - tv[tf[:, 0]], tv[tf[:, 2]] - tv[tf[:, 0]]
    a = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]).sum()
    return abs(a - abs(geo.signed_area_2d(p2))) <= 0.1 * tol.area_sum * abs(geo.signed_area_2d(p2))


def cdt_piece(t, p2, segs, *, scale, area, quality=False, min_angle=25.0, max_area=0.0, hierarchy="tree",
              regions=None):
    """Constrained Delaunay triangulation of one convex piece of a surface, added to its tree.

    Parameters
    ----------
    t : Tree
        The surface's tree; the piece becomes a root (``tree``: over convex groups of its
        triangles, over the triangles) or each triangle a root (``flat``).
    p2 : (k, 2) float
        The piece, counter-clockwise, in the surface frame.
    segs : (m, 2, 2) float
        Constraint segments inside the piece, its outline's ``len(p2)`` edges first.
    scale : float
        The surface's size: vertices closer than ``tol.pslg_snap * scale`` are one.
    area : float
        The surface's area (``max_area`` is a fraction of it).
    regions : callable, optional
        ``regions((t, 2) centroids) -> list of int``: the region label of each triangle.

    Returns
    -------
    (t, 3, 2) float
        The triangles.
    """
    from radiosity.meshers.triangle_guard import TriangleCrash, triangulate

    if abs(geo.signed_area_2d(p2)) <= tol.area * scale * scale:
        return np.zeros((0, 3, 2))  # a crumb of the polygon algebra (area ~1e-17 of the surface): nothing to mesh
    # snap: vertices closer than tol.pslg_snap of the surface's size are one (near-duplicates
    # would make quality refinement insert points without end)
    verts, edges = split_segments(segs, tol.pslg_snap * scale, outline=len(p2))
    opts = "p"
    if quality:
        opts += f"q{min_angle:g}S{max(STEINER_MIN, STEINER_PER_VERTEX * len(verts))}"
        if max_area > 0:
            opts += f"a{max_area * area:.10g}"
    try:
        out = triangulate({"vertices": verts, "segments": edges}, opts)
    except TriangleCrash:  # quality refinement crashed on every try: the plain constrained triangulation
        out = triangulate({"vertices": verts, "segments": edges}, "p")
    except ValueError:
        out = None
    if out is not None and "p" != opts and not _tiles(out, p2):
        # quality refinement put points outside the piece (a constraint nearly along its outline
        # left a gap Triangle's refinement walked through): the plain constrained triangulation
        REFUSED[0] += 1
        out = triangulate({"vertices": verts, "segments": edges}, "p")
    if out is not None and not _tiles(out, p2):
        out = None
    if out is None or len(out.get("triangles", ())) == 0:
        # Triangle refused the constraints (segments meeting at near-coincident points it cannot
        # resolve) or gave no triangle at all: the piece is triangulated by its outline alone
        # (plainly, once quality refinement failed too), and counted
        REFUSED[0] += 1
        n = len(p2)
        outline = {"vertices": p2, "segments": np.stack([np.arange(n), (np.arange(n) + 1) % n], axis=1)}
        try:
            out = triangulate(outline, opts)
        except (TriangleCrash, ValueError):
            out = {}
        if len(out.get("triangles", ())) == 0:
            out = triangulate(outline, "p")
    tv, tf = out["vertices"], ccw(out["vertices"], out["triangles"])
    # degenerate triangles (three nearly collinear constraint points) carry no area worth an element
    e1, e2 = tv[tf[:, 1]] - tv[tf[:, 0]], tv[tf[:, 2]] - tv[tf[:, 0]]
    a2 = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    tf = tf[a2 > 2e-10 * abs(geo.signed_area_2d(p2))]
    tris = tv[tf]  # (t, 3, 2)
    region = regions(tris.mean(axis=1)) if regions is not None else [-1] * len(tris)
    if hierarchy == "tree":
        root = t.add(p2)
        t.alive[root] = False
        for group in convex_groups(tv, tf):
            if len(group["triangles"]) == 1:
                k = group["triangles"][0]
                t.add(tris[k], root, region[k])
                continue
            g = t.add(group["polygon"], root)
            t.alive[g] = False
            for k in group["triangles"]:
                t.add(tris[k], g, region[k])
    else:
        for k in range(len(tris)):
            t.add(tris[k], -1, region[k])
    return tris
