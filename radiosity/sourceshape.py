"""A leaf source's variation of direct light, gathered by the receivers near it (source shapes).

The gathers take a leaf source ``j`` at its mean radiosity ``B'_j``. Far from the source that
is right to second order. Near it, the kernel weighs the source's part next to the receiver
most. Where the source's direct light varies steeply, that part is far from the mean: a wall
just below a ceiling lamp's plane is lit at grazing angles, its light rising from zero at that
plane, so a point of the ceiling at the crease takes the wall's bright mean with the kernel's
largest values and comes out too bright.

A source's direct irradiance ``E_d`` is exact anywhere (:func:`radiosity.direct.direct_irradiance`)
and the rest of its radiosity is smooth. So the radiosity over a part ``t_k`` of leaf ``j`` is taken as ``B'_j + delta_jk``:

    delta_jk = rho_j (E_d(c_k) - sum_k a_k E_d(c_k) / sum_k a_k)

with ``c_k`` and ``a_k`` the part's centroid and area. The deviations have zero mean over the
source, so its power is unchanged. A receiver near the source gathers ``V F(x -> t_k) delta_jk``
over its parts besides ``V F(x -> j) B'_j``. Near means the source's radius is above
:data:`SHAPE_TAU` times its distance from the receiver, less the receiver's radius (the rule that
pushes a source with children down to them, :func:`radiosity.collocation.expand_sources`; a leaf
has no children, so its parts stand in for them); the parts are one midpoint subdivision of the
leaf, two where the radius is above :data:`SHAPE_FINE_TAU` times the distance. A coarse part's
deviation is the area-weighted mean of its four fine parts'.

A leaf keeps its mean alone (it gets no parts) when

* its direct light at its corners and centroid spreads by less than :data:`SHAPE_SPREAD` of its
  mean radiosity;
* or it is partly covered by a solid standing on it: its covered part sends nothing, and its
  parts' direct light would count it.
"""

from __future__ import annotations

import numpy as np

from .direct import direct_irradiance
from .formfactor import pair_element_form_factors, pair_point_form_factors, polygon_vertex_counts, subdivide_midpoint
from .geometry import polygon_area_vectors, polygon_centroids

#: a pair takes its leaf source's parts where the source's radius exceeds this times its distance
#: from the receiver less the receiver's radius: one midpoint subdivision (4 parts of a triangle or
#: a quadrilateral) ...
SHAPE_TAU = 0.3
#: ... and two (16 parts) where it exceeds this
SHAPE_FINE_TAU = 1.0
#: a leaf source whose direct light (times its reflectance) spreads over its corners and centroid by
#: less than this fraction of its mean radiosity keeps its mean
SHAPE_SPREAD = 0.1
#: part pairs whose form factors are computed at once
BLOCK = 1 << 16


def leaf_parts(verts, levels):
    """Parts of padded convex polygons, ``levels`` times midpoint-subdivided
    (:func:`radiosity.formfactor.subdivide_midpoint`), ``(m, V, 3) -> (m, P, V, 3)``, and each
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
    """The parts of the leaf sources whose direct light varies, and their deviations from the mean.

    Parameters
    ----------
    scene : Scene
    h : Hierarchy
    leaves : (k,) int
        The leaf sources to consider (those some receiver is near).
    B_src : (N, 3) float
        Each node's radiosity that the gathers take (for the spread test).
    exposure : (N,) float
        Each node's exposed fraction.
    radii : (N,) float
        Each node's radius (:func:`radiosity.collocation.node_radii`).

    Attributes
    ----------
    leaves : (s,) int
        The leaves that have parts.
    levels : list of two dicts
        The coarse and the fine parts: ``start``, ``count`` ``(N,)`` int (each node's first part
        and number of parts; 0 without), ``parts`` ``(K, V, 3)`` (padded polygons), ``counts``
        ``(K,)`` (their vertex counts) and ``delta`` ``(K, 3)`` (each part's deviation of radiosity
        from its leaf's mean).
    """

    def __init__(self, scene, h, leaves, B_src, exposure, radii, *, spread=None):
        spread = SHAPE_SPREAD if spread is None else spread
        N = h.n
        self.centroid, self.radii = h.centroid, np.asarray(radii, dtype=float)
        self.tau, self.fine_tau = SHAPE_TAU, SHAPE_FINE_TAU
        leaves = np.unique(np.asarray(leaves, dtype=np.int64))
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
        steep = rho.mean(axis=1) * (hi - lo) > spread * np.maximum(b, 1e-300)
        leaves, rho, nrm, surf = leaves[steep], rho[steep], nrm[steep], surf[steep]
        self.leaves = leaves
        k = len(leaves)
        coarse, c1 = leaf_parts(h.verts[leaves], 1)  # (k, P1, V, 3)
        fine, c2 = leaf_parts(h.verts[leaves], 2)  # each coarse part's four children in a row
        flat1 = coarse[np.arange(coarse.shape[1])[None, :] < c1[:, None]]
        flat2 = fine[np.arange(fine.shape[1])[None, :] < c2[:, None]]
        owner = np.repeat(np.arange(k), c2)
        start1 = np.concatenate([[0], np.cumsum(c1)[:-1]]).astype(np.int64)
        start2 = np.concatenate([[0], np.cumsum(c2)[:-1]]).astype(np.int64)
        # the fine parts' direct light at their centroids; each leaf's mean over them
        a = np.linalg.norm(polygon_area_vectors(flat2), axis=1) if len(flat2) else np.zeros(0)
        ed = direct_irradiance(scene, polygon_centroids(flat2), nrm[owner], surf[owner]) if len(flat2) \
            else np.zeros((0, 3))
        delta2 = rho[owner] * (ed - _area_mean(owner, a, ed, k)[owner])
        # a coarse part's deviation: its four fine parts' mean
        up = start1[owner] + (np.arange(len(flat2)) - start2[owner]) // 4
        delta1 = _area_mean(up, a, delta2, len(flat1))
        self.levels = []
        for flat, start, cnt, delta in ((flat1, start1, c1, delta1), (flat2, start2, c2, delta2)):
            st, ct = np.zeros(N, dtype=np.int64), np.zeros(N, dtype=np.int64)
            st[leaves], ct[leaves] = start, cnt
            flat = np.ascontiguousarray(flat.reshape(-1, V, 3))
            self.levels.append(dict(start=st, count=ct, parts=flat, counts=polygon_vertex_counts(flat), delta=delta))

    def __len__(self):
        """The number of fine parts."""
        return len(self.levels[1]["parts"])

    def level(self, x, rad, sc, dist=None):
        """Which parts each pair (receivers ``x`` ``(m, 3)`` of radii ``rad``, sources ``sc``
        ``(m,)``) gathers its source over, ``(m,) int``: 0 none (the source has no parts or is
        not near), 1 the coarse, 2 the fine ones (``dist``: the distances from ``x`` to the
        sources' centroids, when known)."""
        sc = np.asarray(sc, dtype=np.int64)
        out = np.zeros(len(sc), dtype=np.int64)
        k = np.flatnonzero(self.levels[0]["count"][sc] > 0)
        j = sc[k]
        d = np.linalg.norm(np.asarray(x)[k] - self.centroid[j], axis=1) if dist is None else np.asarray(dist)[k]
        r = self.radii[j] / np.maximum(d - (rad[k] if np.ndim(rad) else rad), 1e-300)
        out[k] = np.where(r > self.fine_tau, 2, np.where(r > self.tau, 1, 0))
        return out

    def _expand(self, lv, sc):
        """Each pair's parts at level ``lv``: ``(rep, part)``, the pair of each part pair and its part."""
        cnt = lv["count"][sc]
        rep = np.repeat(np.arange(len(sc)), cnt)
        off = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        return rep, lv["start"][sc][rep] + off

    def point_terms(self, points, normals, rows, sc, w, level, n_out, pool=None):
        """``sum V F(x -> t_k) delta_jk`` at receiving points, ``-> (n_out, 3)`` summed by row.

        Pairs ``(rows, sc)`` ``(m,)`` with weights ``w`` (visibility times exposure) and their
        :meth:`level`; ``points`` and ``normals`` ``(P, 3)``, one per row."""
        pts = np.ascontiguousarray(points, dtype=np.float64)[:, None, :]

        def ff(lv, r, part, s):
            return pair_point_form_factors(pts, normals, r[s], lv["parts"], part[s], lv["counts"])[:, 0]

        return self._terms(ff, rows, sc, w, level, n_out, pool)

    def element_terms(self, qp, qw, normals, rows, sc, w, level, n_out, pool=None):
        """:meth:`point_terms` averaged over receivers' quadrature points ``qp`` ``(P, C, 3)``
        with weights ``qw`` ``(P, C)`` (:func:`radiosity.formfactor.quadrature`)."""

        def ff(lv, r, part, s):
            return pair_element_form_factors(qp, qw, normals, r[s], lv["parts"], part[s], lv["counts"])

        return self._terms(ff, rows, sc, w, level, n_out, pool)

    def _terms(self, ff, rows, sc, w, level, n_out, pool):
        out = np.zeros((n_out, 3))
        rows, sc, w = np.asarray(rows, dtype=np.int64), np.asarray(sc, dtype=np.int64), np.asarray(w, dtype=float)
        for k, lv in enumerate(self.levels, start=1):
            sel = np.flatnonzero(np.asarray(level) == k)
            if not len(sel):
                continue
            rep, part = self._expand(lv, sc[sel])
            r = rows[sel][rep]
            f = np.empty(len(r))

            def block(a0, lv=lv, r=r, part=part, f=f):
                s = slice(a0, a0 + BLOCK)
                f[s] = ff(lv, r, part, s)

            starts = range(0, len(r), BLOCK)
            if pool is None:
                for a0 in starts:
                    block(a0)
            else:
                list(pool.map(block, starts))
            fw = f * w[sel][rep]
            for c in range(3):
                out[:, c] += np.bincount(r, weights=fw * lv["delta"][part, c], minlength=n_out)
        return out


def _area_mean(group, a, values, n):
    """Area-weighted mean of ``values`` ``(K, 3)`` per group ``(K,)`` of ``n``, ``-> (n, 3)``."""
    asum = np.bincount(group, weights=a, minlength=n)
    m = np.stack([np.bincount(group, weights=a * values[:, c], minlength=n) for c in range(3)], axis=1)
    return m / np.maximum(asum, 1e-300)[:, None]
