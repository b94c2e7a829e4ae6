"""The mesher registry: every initial mesh and hierarchy the solver can start from.

A mesher is a function ``mesher(scene, **options) -> MeshResult`` registered
under a name with :func:`register`. It decides the roots of the element
hierarchy (and may build trees under them); the hierarchical solver then
refines the leaves further where its oracle asks. ``radiosity solve --mesher
NAME`` and the comparison harness select meshers by name.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from . import geometry as geo
from .hierarchy import Hierarchy
from .tolerances import tol


@dataclass
class MeshResult:
    hierarchy: Hierarchy
    #: the ``mesh`` section of ``stats.json`` (mesher-specific entries allowed)
    stats: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Mesher:
    name: str
    func: object
    options: dict  #: option name -> (default, help)
    help: str


MESHERS: dict[str, Mesher] = {}


def register(name, help, options=None):
    """Decorator registering ``func(scene, **options) -> MeshResult`` as mesher ``name``."""
    def deco(func):
        if name in MESHERS:
            raise ValueError(f"mesher {name!r} registered twice")
        MESHERS[name] = Mesher(name, func, dict(options or {}), help)
        return func
    return deco


def mesher_names():
    return sorted(MESHERS)


def build_mesh(scene, name="uniform", **options) -> MeshResult:
    """Run mesher ``name`` with its options (unknown options are an error)."""
    if name not in MESHERS:
        raise KeyError(f"unknown mesher {name!r} (available: {', '.join(mesher_names())})")
    m = MESHERS[name]
    unknown = set(options) - set(m.options)
    if unknown:
        raise KeyError(f"mesher {name!r} has no option(s) {', '.join(sorted(unknown))} "
                       f"(it takes: {', '.join(sorted(m.options)) or 'none'})")
    opts = {k: v[0] for k, v in m.options.items()}
    opts.update(options)
    t0 = time.perf_counter()
    res = m.func(scene, **opts)
    res.stats.setdefault("time_s", time.perf_counter() - t0)
    res.stats.setdefault("mesher", name)
    res.stats.setdefault("options", opts)
    res.stats["quality"] = mesh_quality(res.hierarchy)
    return res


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


@register("uniform", "each surface's convex pieces are roots; the solver subdivides them 4 ways at edge midpoints")
def uniform(scene):
    h = roots_from_surfaces(scene, [s.convex_pieces() for s in scene.surfaces])
    return MeshResult(h, {"roots": int(h.n)})


# ----------------------------------------------------------------------------
# Building hierarchies from 2D trees
# ----------------------------------------------------------------------------

@dataclass
class _Tree:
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


SPLIT_SNAP = 1e-6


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
    # vertices within SPLIT_SNAP of the line are on it: no cut next to a vertex
    s = np.where(np.abs(s) <= SPLIT_SNAP * scale * np.linalg.norm(d), 0.0, s)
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
        out = _remove_collinear_pts(_remove_duplicate_pts(out))
        if len(out) < 3 or abs(_signed_area_pts(out)) <= tol.area * scale * scale:
            return None
        sides.append(np.array(out))
    return sides[0], sides[1]


def _remove_duplicate_pts(p):
    """:func:`geometry.remove_duplicate_points` on a list of 2D points."""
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


def _signed_area_pts(p):
    """:func:`geometry.signed_area_2d` on a list of 2D points."""
    n = len(p)
    return 0.5 * sum(p[i][0] * p[(i + 1) % n][1] - p[(i + 1) % n][0] * p[i][1] for i in range(n))


def segment_crosses(poly, a, b, scale=None):
    """Whether segment ``a-b`` passes through the interior of convex polygon ``poly`` (2D)."""
    return _segment_split(poly, a, b, scale) is not None


def _segment_split(poly, a, b, scale=None):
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


# ----------------------------------------------------------------------------
# The report's splitting meshers
# ----------------------------------------------------------------------------

def _seed_split(scene, which, split_order="given", pregrid_size=0.0, hierarchy="tree", seed=0):
    from .shadows import shadow

    if split_order not in ("given", "random"):
        raise ValueError(f"split_order must be 'given' or 'random', not {split_order!r}")
    if hierarchy not in ("flat", "tree"):
        raise ValueError(f"hierarchy must be 'flat' or 'tree', not {hierarchy!r}")
    rng = np.random.default_rng(seed)
    trees = []
    for k, s in enumerate(scene.surfaces):
        t = _Tree(k, scale=geo.diameter(s.outer_2d()))
        for p in s.convex_pieces():
            t.add(geo.to_2d(p, s.frame))
        if pregrid_size > 0:
            pregrid(t, pregrid_size)
        trees.append(t)
    counts = [sum(len(t.leaves()) for t in trees)]
    for em in scene.emitters:
        for occ in range(len(scene.surfaces)):
            if occ == em:
                continue
            for r, t in enumerate(trees):
                if r in (em, occ) or not _can_shadow(scene, em, occ, r):
                    continue
                sh = shadow(scene, r, [em], occluders=[occ])
                segs = []
                for w in which:
                    for c in sh.contours(w, "2d"):
                        segs.extend((c[i], c[(i + 1) % len(c)]) for i in range(len(c)))
                if not segs:
                    continue
                if split_order == "random":
                    segs = [segs[i] for i in rng.permutation(len(segs))]
                for a, b in segs:
                    for k in t.leaves_near(np.minimum(a, b), np.maximum(a, b)):
                        res = _segment_split(t.polys[k], a, b, t.scale)
                        if res is not None:
                            left, right = res
                            t.alive[k] = False
                            t.add(left, k)
                            t.add(right, k)
        counts.append(sum(len(t.leaves()) for t in trees))
    h = hierarchy_from_trees(scene, trees, flat=(hierarchy == "flat"))
    return MeshResult(h, {"roots": int(len(h.roots)), "elements_after_each_emitter": counts,
                          "hierarchy": hierarchy})


_SPLIT_OPTIONS = {
    "split_order": ("given", "order of the splitting segments: given or random"),
    "pregrid_size": (0.0, "first cut every surface by a grid of this spacing (0: none)"),
    "hierarchy": ("flat", "flat: every piece a root (the report); tree: the splits form a BSP under each surface"),
    "seed": (0, "seed of the random split order"),
}


@register("seed-split", "the report's method: split surfaces along each occluder's penumbra and umbra segments",
          _SPLIT_OPTIONS)
def seed_split(scene, **kw):
    return _seed_split(scene, ("penumbra", "umbra"), **kw)


@register("seed-split-umbra", "the report's last implementation: split along umbra segments only", _SPLIT_OPTIONS)
def seed_split_umbra(scene, **kw):
    return _seed_split(scene, ("umbra",), **kw)


@register("seed-split-penumbra", "split along penumbra segments only", _SPLIT_OPTIONS)
def seed_split_penumbra(scene, **kw):
    return _seed_split(scene, ("penumbra",), **kw)


def _can_shadow(scene, em, occ, r):
    """Cheap test: some of the occluder lies in front of both the emitter and the receiver."""
    E, O, R = scene.surfaces[em], scene.surfaces[occ], scene.surfaces[r]
    if abs(abs(float(np.dot(O.normal, R.normal))) - 1) < 1e-12 and \
            abs(float(np.dot(O.outer[0] - R.outer[0], R.normal))) < tol.merge * scene.diagonal:
        return False  # coplanar with the receiver
    hr = (O.outer - R.outer[0]) @ R.normal
    he = (O.outer - E.outer[0]) @ E.normal
    er = (E.outer - R.outer[0]) @ R.normal
    return bool(hr.max() > 0 and he.max() > 0 and er.max() > 0)


# ----------------------------------------------------------------------------
# Approximate discontinuity meshing: union, simplify, triangulate
# ----------------------------------------------------------------------------

def _split_segments(segs, eps):
    """Split 2D segments at their mutual intersections and at vertices lying on them.

    Parameters
    ----------
    segs : (m, 2, 2) float

    Returns
    -------
    vertices : (n, 2) float, merged within ``eps``
    edges : (k, 2) int
    """
    a, b = segs[:, 0], segs[:, 1]
    d = b - a
    m = len(segs)
    cuts = [[0.0, 1.0] for _ in range(m)]
    # pairwise proper intersections
    i, j = np.triu_indices(m, k=1)
    den = d[i, 0] * d[j, 1] - d[i, 1] * d[j, 0]
    ok = np.abs(den) > 1e-300
    w = a[j] - a[i]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[:, 0] * d[j, 1] - w[:, 1] * d[j, 0]) / den
        u = (w[:, 0] * d[i, 1] - w[:, 1] * d[i, 0]) / den
    hit = ok & (t > -1e-12) & (t < 1 + 1e-12) & (u > -1e-12) & (u < 1 + 1e-12)
    for ii, jj, tt, uu in zip(i[hit], j[hit], t[hit], u[hit]):
        cuts[ii].append(float(np.clip(tt, 0, 1)))
        cuts[jj].append(float(np.clip(uu, 0, 1)))
    # endpoints lying on other segments (T-junctions, collinear overlaps)
    pts = np.concatenate([a, b])
    for k in range(m):
        ll = float(d[k] @ d[k])
        if ll <= 0:
            continue
        tt = ((pts - a[k]) @ d[k]) / ll
        perp = np.abs((pts[:, 0] - a[k, 0]) * d[k, 1] - (pts[:, 1] - a[k, 1]) * d[k, 0]) / math.sqrt(ll)
        on = (perp < eps) & (tt > 0) & (tt < 1)
        cuts[k].extend(tt[on].tolist())
    verts, edges, original = [], [], []
    for k in range(m):
        ts = np.unique(np.round(np.array(cuts[k]), 12))
        p = a[k] + ts[:, None] * d[k]
        base = len(verts)
        verts.extend(p)
        original.extend((ts == 0.0) | (ts == 1.0))
        edges.extend((base + q, base + q + 1) for q in range(len(p) - 1))
    verts = np.array(verts)
    original = np.array(original)
    # merge coincident vertices
    label = np.arange(len(verts))
    for x, y in _close_pairs(verts, eps):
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
    # each merged vertex sits where its first contour vertex is (the segments' own end points
    # win over cut points, and earlier contours, the outline first, over later ones)
    rep = np.full(len(uniq), -1)
    for k in np.argsort(~original, kind="stable"):
        if rep[inv[k]] < 0:
            rep[inv[k]] = k
    edges = inv[np.array(edges)]
    edges = edges[edges[:, 0] != edges[:, 1]]
    edges = np.unique(np.sort(edges, axis=1), axis=0)
    return verts[rep], edges


def _close_pairs(points, eps):
    """Index pairs ``(i, j)``, ``i < j``, of 2D points at most ``eps`` apart, sorted.

    The points are swept in order of x; only neighbours within ``eps`` in x are compared.
    """
    p = np.asarray(points, dtype=float)
    order = np.argsort(p[:, 0], kind="stable")
    xs = p[order, 0]
    end = np.searchsorted(xs, xs + eps, side="right")
    pairs = []
    for a in np.nonzero(end - np.arange(len(p)) > 1)[0].tolist():
        i = int(order[a])
        for j in order[a + 1:end[a]].tolist():
            if math.hypot(p[i, 0] - p[j, 0], p[i, 1] - p[j, 1]) <= eps:
                pairs.append((min(i, j), max(i, j)))
    return sorted(pairs)


def _cs_unit(p2, rf):
    """A 2D polygon of a receiver frame as a CrossSection in the receiver's unit frame."""
    import manifold3d

    q = rf.to_unit(p2)
    if geo.signed_area_2d(q) < 0:
        q = q[::-1]
    return manifold3d.CrossSection([q], manifold3d.FillRule.Positive)


def _ccw(v, f):
    """Triangles ``(t, 3)`` reordered counter-clockwise."""
    a = v[f[:, 1]] - v[f[:, 0]]
    b = v[f[:, 2]] - v[f[:, 0]]
    cw = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0] < 0
    f = f.copy()
    f[cw] = f[cw][:, ::-1]
    return f


def _is_convex_pts(p):
    """:func:`geometry.is_convex_2d` on a list of ``(x, y)`` tuples (same arithmetic, no numpy:
    the greedy merging below calls it thousands of times on polygons of a few vertices)."""
    n = len(p)
    e = [(p[(i + 1) % n][0] - p[i][0], p[(i + 1) % n][1] - p[i][1]) for i in range(n)]
    m = max(max(abs(x), abs(y)) for x, y in e)
    lim = -tol.merge * float(m ** 2)
    for i in range(n):
        (x0, y0), (x1, y1) = e[i], e[(i + 1) % n]
        if x0 * y1 - y0 * x1 < lim:
            return False
    return True


def _remove_collinear_pts(p):
    """:func:`geometry.remove_collinear_2d` on a list of ``(x, y)`` tuples (same arithmetic)."""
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
        if len(merged) > max_vertices + 2:
            continue
        poly = [vl[k] for k in merged]
        if not _is_convex_pts(poly) or \
                (len(poly) > max_vertices and len(_remove_collinear_pts(poly)) > max_vertices):
            continue
        # keep the vertex loop (collinear points included) so later merges find shared edges
        loops[g1] = merged
        members[g1] += members.pop(g2)
        del loops[g2]
        owner[g2] = g1
    out = []
    for g, loop in loops.items():
        out.append({"polygon": np.array(_remove_collinear_pts([vl[k] for k in loop])), "triangles": members[g]})
    return out


def _inside(points, contours):
    """Even-odd containment in a set of contours (outer and holes), ``(n, 2) -> (n,) bool``."""
    inside = np.zeros(len(points), dtype=bool)
    for c in contours:
        inside ^= geo.points_in_contour(points, c)
    return inside


PSLG_SNAP = 1e-5
STEINER_LIMIT = 20000


def cdt_piece(t, p2, segs, *, scale, area, quality=False, min_angle=25.0, max_area=0.0, hierarchy="tree",
              regions=None):
    """Constrained Delaunay triangulation of one convex piece of a surface, added to its tree.

    Parameters
    ----------
    t : _Tree
        The surface's tree; the piece becomes a root (``tree``: over convex groups of its
        triangles, over the triangles) or each triangle a root (``flat``).
    p2 : (k, 2) float
        The piece, counter-clockwise, in the surface frame.
    segs : (m, 2, 2) float
        Constraint segments inside the piece, its outline included.
    scale : float
        The surface's size: vertices closer than ``PSLG_SNAP * scale`` are one.
    area : float
        The surface's area (``max_area`` is a fraction of it).
    regions : callable, optional
        ``regions((t, 2) centroids) -> list of int``: the region label of each triangle.

    Returns
    -------
    (t, 3, 2) float
        The triangles.
    """
    import triangle

    # snap: vertices closer than 1e-5 of the surface's size are one (near-duplicates
    # would make quality refinement insert points without end)
    verts, edges = _split_segments(segs, PSLG_SNAP * scale)
    opts = "p"
    if quality:
        opts += f"q{min_angle:g}S{STEINER_LIMIT}"
        if max_area > 0:
            opts += f"a{max_area * area:.10g}"
    out = triangle.triangulate({"vertices": verts, "segments": edges}, opts)
    tv, tf = out["vertices"], _ccw(out["vertices"], out["triangles"])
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


def _approx_dm(scene, quality=False, min_angle=25.0, max_area=0.0, merge=0.01, angle_deg=10.0,
               hierarchy="tree", simplify_shadows=True):
    from .shadows import check_shadow, cluster_emitters, shadow, simplify

    if hierarchy not in ("flat", "tree"):
        raise ValueError(f"hierarchy must be 'flat' or 'tree', not {hierarchy!r}")
    clusters = cluster_emitters(scene)
    labels = {}
    trees = []
    for r, s in enumerate(scene.surfaces):
        frame = s.frame
        shadows = []
        for cl in clusters:
            if r in cl:
                continue
            sh = shadow(scene, r, list(cl))
            if simplify_shadows:
                sh = simplify(sh, merge=merge, angle_deg=angle_deg, surface=s)
            if tol.strict:
                check_shadow(sh, s)
            shadows.append((cl, sh))
        scale = geo.diameter(s.outer_2d())
        t = _Tree(r, scale=scale)
        # Triangulate each convex piece of the surface on its own (its outline and the shadow
        # contours inside it as constraints): the pieces are the roots of the tree, convex
        # groups of their triangles the next level, the triangles the leaves.
        for piece in s.convex_pieces():
            p2 = geo.to_2d(piece, frame)
            pcs = _cs_unit(p2, shadows[0][1].rf) if shadows else None
            contours = [p2]
            for _, sh in shadows:
                for w in ("penumbra", "umbra"):
                    part = getattr(sh, w) ^ pcs
                    contours += [sh.rf.from_unit(np.asarray(c)) for c in part.to_polygons()]
            segs = np.concatenate([np.stack([c, np.roll(c, -1, axis=0)], axis=1) for c in contours])
            def regions(cen):
                # region of each triangle: for every emitter cluster lit, penumbra or umbra
                codes = [[] for _ in range(len(cen))]
                for cl, sh in shadows:
                    u = _inside(cen, sh.contours("umbra", "2d"))
                    pin = _inside(cen, sh.contours("penumbra", "2d"))
                    state = np.where(u, "umbra", np.where(pin, "penumbra", "lit"))
                    name = "+".join(scene.surfaces[e].name for e in cl)
                    for k in range(len(cen)):
                        codes[k].append(f"{name}:{state[k]}")
                return [labels.setdefault("|".join(c) or "none", len(labels)) for c in codes]

            cdt_piece(t, p2, segs, scale=scale, area=s.area, quality=quality, min_angle=min_angle,
                      max_area=max_area, hierarchy=hierarchy, regions=regions)
        trees.append(t)
    h = hierarchy_from_trees(scene, trees, flat=(hierarchy == "flat"))
    names = {v: k for k, v in labels.items()}
    leaves = h.leaves
    per_region = {}
    for code in h.region[leaves]:
        per_region[names.get(int(code), "none")] = per_region.get(names.get(int(code), "none"), 0) + 1
    return MeshResult(h, {"roots": int(len(h.roots)), "hierarchy": hierarchy, "region_names": names,
                          "elements_per_region": per_region,
                          "clusters": [[scene.surfaces[e].name for e in cl] for cl in clusters]})


_DM_OPTIONS = {
    "merge": (0.01, "simplification: merge shadow points closer than this fraction of the receiver size"),
    "angle_deg": (10.0, "simplification: drop shadow vertices turning by less than this (degrees)"),
    "hierarchy": ("tree", "tree: surfaces' convex pieces are roots over their triangles; flat: every triangle a root"),
}


@register("approx-dm", "the report's original algorithm: union, simplify, constrained Delaunay triangulation",
          _DM_OPTIONS)
def approx_dm(scene, **kw):
    return _approx_dm(scene, quality=False, **kw)


@register("approx-dm-quality", "approx-dm with Triangle's quality refinement (minimum angle, optional maximum area)",
          dict(_DM_OPTIONS, min_angle=(25.0, "minimum triangle angle, degrees"),
               max_area=(0.0, "maximum triangle area, as a fraction of its surface's area (0: none)")))
def approx_dm_quality(scene, **kw):
    return _approx_dm(scene, quality=True, **kw)


# ----------------------------------------------------------------------------
# Mesh quality
# ----------------------------------------------------------------------------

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


from . import exact_dm  # noqa: E402,F401  registers "exact-dm"
