"""Element trees of 2D polygons per surface, turned into one element hierarchy.

The split meshers cut a surface's convex pieces into a binary space partition; the
triangulating meshers put convex groups of triangles under each piece. Both build a
:class:`Tree` per surface (a forest of convex 2D polygons in the surface's frame) and turn
the trees into one :class:`~radiosity.elements.hierarchy.Hierarchy` with :func:`hierarchy_from_trees`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from radiosity.elements.hierarchy import Hierarchy
from radiosity.geometry import polygons as geo
from radiosity.geometry.tolerances import tol


def roots_from_surfaces(scene, polygons_per_surface):
    """A hierarchy whose roots are the given convex polygons.

    Parameters
    ----------
    polygons_per_surface : list (one entry per scene surface) of lists of (k, 3) float
    """
    polys, owner = [], []
    for s, plist in enumerate(polygons_per_surface):
        for p in plist:
            polys.append(p)
            owner.append(s)
    width = max(4, max(len(p) for p in polys))
    verts, _ = geo.pad_polygons(polys, width)
    h = Hierarchy(width=width, capacity=max(1024, 8 * len(polys)))
    h.add(verts, np.array(owner))
    return h




@dataclass
class Tree:
    """Convex 2D polygons of one surface, as a forest: ``parent[k]`` is -1 for roots."""

    surface: int
    scale: float = None  # the surface's size, for split tolerances
    polys: list = field(default_factory=list)  # (k, 2) float, counter-clockwise
    parent: list = field(default_factory=list)
    region: list = field(default_factory=list)

    def __post_init__(self):
        self._lo = np.zeros((16, 2))
        self._hi = np.zeros((16, 2))
        self._alive = np.zeros(16, dtype=bool)

    @property
    def alive(self):
        return self._alive[: len(self.polys)]

    def add(self, poly, parent=-1, region=-1):
        k = len(self.polys)
        if k == len(self._alive):
            self._lo = np.concatenate([self._lo, np.zeros_like(self._lo)])
            self._hi = np.concatenate([self._hi, np.zeros_like(self._hi)])
            self._alive = np.concatenate([self._alive, np.zeros_like(self._alive)])
        p = np.asarray(poly, dtype=float)
        self.polys.append(p)
        self.parent.append(parent)
        self.region.append(region)
        self._lo[k], self._hi[k] = p.min(axis=0), p.max(axis=0)
        self._alive[k] = True
        return k

    def leaves(self):
        return np.nonzero(self.alive)[0].tolist()

    def leaves_near(self, lo, hi):
        """Live pieces whose bounding boxes meet the box ``[lo, hi]``."""
        n = len(self.polys)
        m = self._alive[:n] & np.all(self._lo[:n] <= hi, axis=1) & np.all(self._hi[:n] >= lo, axis=1)
        return np.nonzero(m)[0].tolist()


def hierarchy_from_trees(scene, trees, flat=False):
    """Turn per-surface 2D forests into one :class:`Hierarchy`.

    ``flat``: only the leaves, each a root (every mesh element linked with every other).
    """
    items = []  # (surface, node key, parent key, poly3d, region)
    for t in trees:
        frame = scene.surfaces[t.surface].frame
        for k, p in enumerate(t.polys):
            if flat and not t.alive[k]:
                continue
            par = -1 if flat else t.parent[k]
            items.append((t.surface, (t.surface, k), (t.surface, par) if par >= 0 else None,
                          geo.to_3d(p, frame), t.region[k]))
    width = max(4, max(len(it[3]) for it in items))
    h = Hierarchy(width=width, capacity=max(1024, 4 * len(items)))
    index = {}
    # roots first, then children grouped by parent, level by level
    level = [it for it in items if it[2] is None]
    while level:
        level.sort(key=lambda it: index.get(it[2], -1))
        verts, _ = geo.pad_polygons([it[3] for it in level], width)
        parents = None if level[0][2] is None else np.array([index[it[2]] for it in level])
        ids = h.add(verts, np.array([it[0] for it in level]), parent=parents,
                    region=np.array([it[4] for it in level]))
        for it, i in zip(level, ids):
            index[it[1]] = int(i)
        keys = {it[1] for it in level}
        level = [it for it in items if it[2] in keys]
    return h


def split_convex(poly, a, b, scale=None):
    """Split a convex 2D polygon by the line through ``a`` and ``b``.

    ``scale`` is the size of the surface the polygon belongs to (default: the polygon's):
    tolerances are relative to it, so that no split leaves a part negligible on that surface.

    Returns
    -------
    (left, right) or None
        None when the line does not cross the polygon's interior (or a part would be
        negligible).
    """
    d = np.asarray(b, dtype=float) - a
    s = (poly[:, 0] - a[0]) * d[1] - (poly[:, 1] - a[1]) * d[0]  # > 0: right of the line
    scale = max(scale or geo.diameter(poly), 1e-300)
    eps = tol.merge * scale * np.linalg.norm(d)
    # vertices within tol.split_snap of the line are on it: no cut next to a vertex
    s = np.where(np.abs(s) <= tol.split_snap * scale * np.linalg.norm(d), 0.0, s)
    if s.max() <= eps or s.min() >= -eps:
        return None
    # both sides in plain floats (the meshers split thousands of small polygons)
    pts, sl = poly.tolist(), s.tolist()
    n = len(pts)
    sides = []
    for sign in (-1.0, 1.0):
        out = []
        for i in range(n):
            p, q = pts[i], pts[(i + 1) % n]
            sp, sq = sign * sl[i], sign * sl[(i + 1) % n]
            if sp >= 0:
                out.append(p)
            if (sp > 0 and sq < 0) or (sp < 0 and sq > 0):
                t = sp / (sp - sq)
                out.append([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])])
        out = geo.remove_collinear_pts(geo.remove_duplicate_pts(out))
        if len(out) < 3 or abs(geo.signed_area_pts(out)) <= tol.area * scale * scale:
            return None
        sides.append(np.array(out))
    return sides[0], sides[1]



def segment_crosses(poly, a, b, scale=None):
    """Whether segment ``a-b`` passes through the interior of convex polygon ``poly`` (2D)."""
    return segment_split(poly, a, b, scale) is not None


def segment_split(poly, a, b, scale=None):
    """``split_convex(poly, a, b, scale)`` when segment ``a-b`` passes through the interior of
    convex polygon ``poly`` (2D), else None."""
    ax, ay = float(a[0]), float(a[1])
    dx, dy = float(b[0]) - ax, float(b[1]) - ay
    t0, t1 = 0.0, 1.0
    pts = poly.tolist()
    n = len(pts)
    for i in range(n):
        (px, py), (qx, qy) = pts[i], pts[(i + 1) % n]
        nx, ny = py - qy, qx - px  # inward normal for counter-clockwise polygons
        num = (ax - px) * nx + (ay - py) * ny
        den = dx * nx + dy * ny
        if abs(den) < 1e-300:
            if num <= 0:
                return None
            continue
        t = -num / den
        if den > 0:
            t0 = max(t0, t)
        else:
            t1 = min(t1, t)
        if t0 >= t1:
            return None
    if t1 - t0 <= 1e-9:
        return None
    # the clipped part must not run along the boundary
    tm = 0.5 * (t0 + t1)
    mid = np.array([ax + tm * dx, ay + tm * dy])
    if not geo.points_in_contour(mid[None], poly)[0]:
        return None
    return split_convex(poly, a, b, scale)


def pregrid(tree, size):
    """Split every current piece of a tree by a grid of lines ``size`` apart (in the surface frame)."""
    pts = np.concatenate([tree.polys[k] for k in tree.leaves()])
    lo, hi = pts.min(0), pts.max(0)
    lines = [((x, 0.0), (x, 1.0)) for x in np.arange(math.floor(lo[0] / size) + 1, math.ceil(hi[0] / size)) * size]
    lines += [((0.0, y), (1.0, y)) for y in np.arange(math.floor(lo[1] / size) + 1, math.ceil(hi[1] / size)) * size]
    for a, b in lines:
        a, b = np.array(a), np.array(b)
        for k in tree.leaves():
            res = split_convex(tree.polys[k], a, b, tree.scale)
            if res is not None:
                tree.alive[k] = False
                tree.add(res[0], k)
                tree.add(res[1], k)

