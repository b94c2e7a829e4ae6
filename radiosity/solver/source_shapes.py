"""A leaf source's variation of direct light, gathered by the receivers near it (source shapes).

The gathers take a leaf source ``j`` at its mean radiosity ``B'_j``. Far from the source that
is right to second order. Near it, the kernel weighs the source's part next to the receiver
most. Where the source's direct light varies steeply, that part is far from the mean: a wall
just below a ceiling lamp's plane is lit at grazing angles, its light rising from zero at that
plane, so a point of the ceiling at the crease takes the wall's bright mean with the kernel's
largest values and comes out too bright.

A source's direct irradiance ``E_d`` is exact anywhere (:func:`radiosity.visibility.backprojection.direct_irradiance`)
and the rest of its radiosity is smooth. So over a part ``t_k`` of leaf ``j`` the radiosity is
taken as ``B'_j + delta_jk``, with

    delta_jk = rho_j (E_k - mean over the leaf of E)

where ``E_k`` is the part's direct light. The deviations have zero mean over the source, so its
power is unchanged. A receiver near the source gathers ``V F(x -> t_k) delta_jk`` over its parts
besides ``V F(x -> j) B'_j``. Near means the source's radius is above :data:`SHAPE_TAU` times its
distance from the receiver, less the receiver's radius (a leaf has no children to push the
source down to, :func:`radiosity.solver.gather.expand_sources`; its parts stand in for them).

The parts form a tree. Each part is midpoint-subdivided
(:func:`radiosity.elements.formfactor.subdivide_midpoint`) down to the depth that the leaf's nearest
receiver needs, at most :data:`SHAPE_DEPTH` levels. The direct light is evaluated at the
centroids of the deepest parts, and a part's value is the area-weighted mean of its children's,
so every cut through the tree has the leaf's mean. A pair starts from the leaf's first parts and
replaces a part by its children while the part's radius exceeds :data:`PART_TAU` times its
distance from the receiver (less the receiver's radius): parts next to the receiver are small,
far ones large.

A leaf keeps its mean alone (it gets no parts) when

* its direct light at its corners and centroid spreads by less than :data:`SHAPE_SPREAD` of its
  mean radiosity;
* or it is partly covered by a solid standing on it: its covered part sends nothing, and its
  parts' direct light would count it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from radiosity.elements.formfactor import clip_to_plane, contour, polygon_vertex_counts, subdivide_midpoint
from radiosity.geometry.polygons import polygon_area_vectors, polygon_centroids
from radiosity.visibility.backprojection import direct_irradiance

#: a pair takes its leaf source's parts where the source's radius exceeds this times its distance
#: from the receiver less the receiver's radius
SHAPE_TAU = 1.0
#: a pair takes a part's children where the part's radius exceeds this times its distance from the
#: receiver less the receiver's radius
PART_TAU = 0.3
#: midpoint-subdivision levels of a leaf's parts at most (3: 64 parts of a triangle or a quadrilateral)
SHAPE_DEPTH = 3
#: the parts of all leaves, at most this many times the hierarchy's leaves: past it, the leaves whose
#: receivers are farthest get shallower trees, then none (:func:`_within_budget`)
SHAPE_BUDGET = 4
#: ... and never fewer than this many parts in all
SHAPE_BUDGET_MIN = 1 << 16
#: a leaf source whose direct light (times its reflectance) spreads over its corners and centroid by
#: less than this fraction of its mean radiosity keeps its mean
SHAPE_SPREAD = 0.1
#: pairs whose parts one thread gathers at once
BLOCK = 1 << 14


def leaf_parts(verts, levels):
    """Parts of padded convex polygons, ``levels`` times midpoint-subdivided
    (:func:`radiosity.elements.formfactor.subdivide_midpoint`), ``(m, V, 3) -> (m, P, V, 3)``, and each
    polygon's part count ``(m,)`` (a polygon with fewer parts repeats its last one)."""
    parts = np.asarray(verts, dtype=np.float64)[:, None]  # (m, 1, V, 3)
    count = np.ones(len(parts), dtype=np.int64)
    for _ in range(int(levels)):
        m, P, V, _ = parts.shape
        kids, kc = subdivide_midpoint(parts.reshape(m * P, V, 3))  # (m P, C, V, 3)
        C = kids.shape[1]
        kc = kc.reshape(m, P)
        valid = np.arange(P)[None, :] < count[:, None]  # (m, P)
        kids = kids.reshape(m, P * C, *kids.shape[2:])
        keep = (valid[:, :, None] & (np.arange(C)[None, None, :] < kc[:, :, None])).reshape(m, P * C)
        # each polygon's valid parts first, in order, its last one repeated
        order = np.argsort(~keep, axis=1, kind="stable")
        kids = np.take_along_axis(kids, order[:, :, None, None], axis=1)
        count = keep.sum(axis=1)
        last = np.take_along_axis(kids, (count - 1)[:, None, None, None], axis=1)
        pad = np.arange(P * C)[None, :] >= count[:, None]
        parts = np.where(pad[:, :, None, None], last, kids)
    return parts, count


class SourceShapes:
    """The part trees of the leaf sources whose direct light varies, and their deviations from
    the mean.

    Parameters
    ----------
    scene : Scene
    h : Hierarchy
    leaves : (k,) int
        Leaf sources some receiver is near.
    need : (k,) float
        For each, its radius over the distance of its nearest receiver less that receiver's
        radius (it sets the depth of the leaf's parts; repeated leaves take their largest).
    B_src : (N, 3) float
        Each node's radiosity that the gathers take (for the spread test).
    exposure : (N,) float
        Each node's exposed fraction.
    radii : (N,) float
        Each node's radius (:func:`radiosity.solver.gather.node_radii`).

    Attributes
    ----------
    leaves : (s,) int
        The leaves that have parts.
    first, nfirst : (N,) int
        Each node's first parts (in the tree's first level): where they start and how many
        (0: no parts).
    poly : (K, V, 3) float
        Every part's padded polygon; ``counts`` ``(K,)`` their vertex counts.
    child, nchild : (K,) int
        Each part's children: where they start and how many (0: a deepest part).
    centroid, radius : (K, 3), (K,) float
    delta : (K, 3) float
        Each part's deviation of radiosity from its leaf's mean.
    """

    def __init__(self, scene, h, leaves, need, B_src, exposure, radii, *, spread=None):
        spread = SHAPE_SPREAD if spread is None else spread
        N = h.n
        self.node_centroid, self.radii = h.centroid, np.asarray(radii, dtype=float)
        self.tau, self.part_tau = SHAPE_TAU, PART_TAU
        leaves = np.asarray(leaves, dtype=np.int64)
        most = np.zeros(N)
        np.maximum.at(most, leaves, np.asarray(need, dtype=float))
        leaves = np.unique(leaves)
        leaves = leaves[(h.n_children[leaves] == 0) & (np.asarray(exposure)[leaves] >= 1.0 - 1e-9)]
        rho = np.array([scene.material_of(s).reflectance for s in scene.surfaces])[h.surface[leaves]]  # (k, 3)
        nrm = h.normal[leaves]
        surf = h.surface[leaves]
        # the spread test: direct light at the corners (a hair inside) and the centroid
        V = h.verts.shape[1]
        nv = h.nverts[leaves]
        cen = h.centroid[leaves]
        test = np.concatenate([h.verts[leaves], cen[:, None, :]], axis=1).reshape(-1, 3)
        e = direct_irradiance(scene, test, np.repeat(nrm, V + 1, axis=0), np.repeat(surf, V + 1),
                              toward=np.repeat(cen, V + 1, axis=0)).sum(axis=1).reshape(len(leaves), V + 1)
        used = np.concatenate([np.arange(V)[None, :] < nv[:, None], np.ones((len(leaves), 1), dtype=bool)], axis=1)
        hi = np.where(used, e, -np.inf).max(axis=1)
        lo = np.where(used, e, np.inf).min(axis=1)
        b = np.maximum(np.asarray(B_src, dtype=float)[leaves].sum(axis=1), 0.0)
        rel = rho.mean(axis=1) * (hi - lo) / np.maximum(b, 1e-300)
        steep = rel > spread
        leaves, rho, nrm, surf, rel = leaves[steep], rho[steep], nrm[steep], surf[steep], rel[steep]
        # each leaf's depth: its parts' radius (about its own over 2^depth) at most PART_TAU times the
        # distance of its nearest receiver, within [1, SHAPE_DEPTH]
        depth = np.clip(np.ceil(np.log2(np.maximum(most[leaves], 1e-300) / self.part_tau)), 1, SHAPE_DEPTH)
        depth = _within_budget(depth.astype(np.int64), np.minimum(most[leaves], self.part_tau * 2.0 ** SHAPE_DEPTH),
                               rel, max(SHAPE_BUDGET * len(h.leaves), SHAPE_BUDGET_MIN))
        keep = depth > 0
        leaves, rho, nrm, surf, depth = leaves[keep], rho[keep], nrm[keep], surf[keep], depth[keep]
        self.leaves = leaves
        # the tree, level by level: polygons, owner leaf (row of ``leaves``), parent part
        polys, owner, parent = [np.asarray(h.verts[leaves], dtype=np.float64)], [np.arange(len(leaves))], [None]
        for level in range(1, SHAPE_DEPTH + 1):
            prev, pown = polys[-1], owner[-1]
            grow = np.flatnonzero(depth[pown] >= level)
            kids, kc = leaf_parts(prev[grow], 1)  # (g, C, V, 3)
            valid = np.arange(kids.shape[1])[None, :] < kc[:, None]
            polys.append(kids[valid])
            owner.append(np.repeat(pown[grow], kc))
            parent.append(np.repeat(grow, kc))
        # parts only (level 0, the leaves themselves, is left out); offsets of each level
        sizes = [len(p) for p in polys[1:]]
        base = np.concatenate([[0], np.cumsum(sizes)])
        poly = np.concatenate(polys[1:]) if sum(sizes) else np.zeros((0, V, 3))
        own = np.concatenate(owner[1:]) if sum(sizes) else np.zeros(0, dtype=np.int64)
        self.poly = np.ascontiguousarray(poly)
        self.counts = polygon_vertex_counts(self.poly)
        self.centroid = polygon_centroids(self.poly) if len(poly) else np.zeros((0, 3))
        self.radius = np.linalg.norm(self.poly - self.centroid[:, None, :], axis=2).max(axis=1) if len(poly) \
            else np.zeros(0)
        area = np.linalg.norm(polygon_area_vectors(self.poly), axis=1) if len(poly) else np.zeros(0)
        K = len(poly)
        self.child = np.zeros(K, dtype=np.int64)
        self.nchild = np.zeros(K, dtype=np.int64)
        self.first = np.zeros(N, dtype=np.int64)
        self.nfirst = np.zeros(N, dtype=np.int64)
        if K:
            self.first[leaves] = np.searchsorted(own[:sizes[0]], np.arange(len(leaves)))
            self.nfirst[leaves] = np.bincount(own[:sizes[0]], minlength=len(leaves))
        for level in range(2, SHAPE_DEPTH + 1):
            par = parent[level] + base[level - 2]  # parent parts' global index
            if len(par):
                # a parent's children are consecutive, in the order of their parents
                uniq, idx, cnt = np.unique(par, return_index=True, return_counts=True)
                self.child[uniq] = base[level - 1] + idx
                self.nchild[uniq] = cnt
        # the direct light at the deepest parts' centroids, summed up the tree by area
        value = np.zeros((K, 3))
        deep = np.flatnonzero(self.nchild == 0)
        if len(deep):
            value[deep] = direct_irradiance(scene, self.centroid[deep], nrm[own[deep]], surf[own[deep]])
        for level in range(SHAPE_DEPTH - 1, 0, -1):
            sl = np.arange(base[level - 1], base[level])
            inner = sl[self.nchild[sl] > 0]
            if not len(inner):
                continue
            rep = np.repeat(inner, self.nchild[inner])
            kid = self.child[rep] + (np.arange(len(rep)) - np.repeat(np.cumsum(self.nchild[inner]) - self.nchild[inner],
                                                                     self.nchild[inner]))
            value[inner] = _area_mean(np.searchsorted(inner, rep), area[kid], value[kid], len(inner))
        # deviations from each leaf's mean over its first parts (every cut has that mean)
        top = np.arange(sizes[0]) if K else np.zeros(0, dtype=np.int64)
        mean = _area_mean(own[top], area[top], value[top], len(leaves)) if K else np.zeros((0, 3))
        self.delta = rho[own] * (value - mean[own]) if K else np.zeros((0, 3))
        self.area = area

    def __len__(self):
        """The number of parts."""
        return len(self.poly)

    def near(self, x, rad, sc, dist=None):
        """Which pairs (receivers ``x`` ``(m, 3)`` of radii ``rad``, sources ``sc`` ``(m,)``)
        gather their source over its parts, ``(m,) bool``: it has parts and is near (``dist``:
        the distances from ``x`` to the sources' centroids, when known)."""
        sc = np.asarray(sc, dtype=np.int64)
        out = np.zeros(len(sc), dtype=bool)
        k = np.flatnonzero(self.nfirst[sc] > 0)
        j = sc[k]
        d = np.linalg.norm(np.asarray(x)[k] - self.node_centroid[j], axis=1) if dist is None else np.asarray(dist)[k]
        out[k] = self.radii[j] > self.tau * np.maximum(d - (rad[k] if np.ndim(rad) else rad), 1e-300)
        return out

    def point_terms(self, points, normals, rows, sc, w, n_out, pool=None):
        """``sum V F(x -> t_k) delta_jk`` at receiving points, ``-> (n_out, 3)`` summed by row.

        Pairs ``(rows, sc)`` ``(m,)`` with weights ``w`` (visibility times exposure); ``points``
        and ``normals`` ``(P, 3)``, one per row. Each pair gathers its source's cut: from the
        source's first parts, a part is replaced by its children while its radius exceeds
        :data:`PART_TAU` times its distance from the point."""
        pts = np.ascontiguousarray(points, dtype=np.float64)
        return self._terms(pts[:, None, :], np.ones((len(pts), 1)), False, normals, pts, np.zeros(len(pts)), rows,
                           sc, w, n_out, pool)

    def element_terms(self, qp, qw, normals, centroids, rad, rows, sc, w, n_out, pool=None):
        """:meth:`point_terms` averaged over receivers' quadrature points ``qp`` ``(P, C, 3)`` with
        weights ``qw`` ``(P, C)`` (:func:`radiosity.elements.formfactor.quadrature`); the parts are cut for
        the receivers' ``centroids`` ``(P, 3)`` and radii ``rad`` ``(P,)`` (distances less the radius)."""
        return self._terms(qp, qw, True, normals, centroids, rad, rows, sc, w, n_out, pool)

    def _terms(self, qp, qw, weighted, normals, centres, rad, rows, sc, w, n_out, pool):
        arr = [np.ascontiguousarray(a, dtype=np.float64) for a in (qp, qw, normals, centres, rad)]
        rows, sc = np.asarray(rows, dtype=np.int64), np.asarray(sc, dtype=np.int64)
        w = np.asarray(w, dtype=np.float64)
        chunks = [slice(a, a + BLOCK) for a in range(0, len(rows), BLOCK)]

        def run(sl):
            out = np.zeros((n_out, 3))
            _shape_gather(*arr, bool(weighted), rows[sl], sc[sl], w[sl], self.first, self.nfirst, self.child,
                          self.nchild, self.centroid, self.radius, self.poly, self.counts, self.delta,
                          float(self.part_tau), out)
            return out

        parts = list(pool.map(run, chunks)) if pool is not None else [run(sl) for sl in chunks]
        return sum(parts, np.zeros((n_out, 3)))


@njit(nogil=True, cache=True)
def _shape_gather(qp, qw, normals, centres, rad, weighted, rows, sc, w, first, nfirst, child, nchild, centroid,
                  radius, poly, counts, delta, part_tau, out):  # pragma: no cover - compiled
    """The loop of :meth:`SourceShapes.point_terms` and :meth:`~SourceShapes.element_terms`: per
    pair, its source's parts cut depth first (a part is replaced by its children while its radius
    exceeds ``part_tau`` times its distance from the receiver's centre less the receiver's radius),
    each part's form factor from the receiver's points (clipped to the receiver's tangent plane,
    Lambert's contour sum; the weighted mean over its quadrature points when ``weighted``), and
    ``out[row] += w F delta``."""
    V = poly.shape[1]
    buf = np.empty((V + 1, 3))
    stack = np.empty(4096, dtype=np.int64)
    q = qp.shape[1]
    for k in range(len(rows)):
        r, j = rows[k], sc[k]
        nx, ny, nz = normals[r, 0], normals[r, 1], normals[r, 2]
        top = 0
        for a in range(nfirst[j]):
            stack[top] = first[j] + a
            top += 1
        while top > 0:
            top -= 1
            p = stack[top]
            d0, d1, d2 = centroid[p, 0] - centres[r, 0], centroid[p, 1] - centres[r, 1], centroid[p, 2] - centres[r, 2]
            d = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2) - rad[r]
            if nchild[p] > 0 and radius[p] > part_tau * max(d, 1e-300) and top + nchild[p] <= len(stack):
                for c in range(nchild[p]):
                    stack[top] = child[p] + c
                    top += 1
                continue
            cnt = clip_to_plane(poly[p], counts[p], qp[r, 0, 0], qp[r, 0, 1], qp[r, 0, 2], nx, ny, nz, buf)
            f = 0.0
            for a in range(q):
                if weighted:
                    if qw[r, a] > 0.0:
                        f += qw[r, a] * contour(buf, cnt, qp[r, a, 0], qp[r, a, 1], qp[r, a, 2], nx, ny, nz)
                else:
                    f += contour(buf, cnt, qp[r, a, 0], qp[r, a, 1], qp[r, a, 2], nx, ny, nz)
            f *= w[k]
            for c in range(3):
                out[r, c] += f * delta[p, c]


def _within_budget(depth, need, spread, budget):
    """Each leaf's depth of parts ``(k,)`` such that their parts (about ``4 + 16 + ...`` per leaf)
    number at most ``budget``: the leaves of largest ``need`` (nearest receivers), then of largest
    ``spread`` (relative variation), keep theirs, the next take the deepest level that still fits,
    and the rest none (depth 0)."""
    cost = lambda d: (4 ** (d + 1) - 4) // 3  # noqa: E731
    out = np.zeros(len(depth), dtype=np.int64)
    left = int(budget)
    for k in np.lexsort((-np.asarray(spread), -np.asarray(need))):
        d = int(depth[k])
        while d > 0 and cost(d) > left:
            d -= 1
        out[k] = d
        left -= cost(d)
    return out


def _area_mean(group, a, values, n):
    """Area-weighted mean of ``values`` ``(K, 3)`` per group ``(K,)`` of ``n``, ``-> (n, 3)``."""
    asum = np.bincount(group, weights=a, minlength=n)
    m = np.stack([np.bincount(group, weights=a * values[:, c], minlength=n) for c in range(3)], axis=1)
    return m / np.maximum(asum, 1e-300)[:, None]
