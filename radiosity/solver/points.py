"""Radiosity evaluated at points of a solution (point collocation).

The radiosity at a point ``x`` of a leaf ``l`` (surface ``s``, normal ``n``) is

    B(x) = E_s + rho_s [ H_direct(x) + sum_{links (a, j), a = l or an ancestor of l} F(x -> j) V_aj B'_j ]

with ``F(x -> j)`` the exact point-to-polygon form factor (Lambert's contour formula,
:func:`radiosity.elements.formfactor.point_to_polygons`) to the link's source element ``j``, ``V_aj``
the link's visible fraction (with the solver's leaf gather, measured again from ``x`` itself
with ``rays_per_link`` shadow rays where it is strictly between 0 and 1, as the leaf's fraction
is its mean over the leaf; with the push, only for the parts a source is pushed down to) and
``B'_j`` the source's radiosity. With ``exact_direct``,
``H_direct(x)`` is the exact direct irradiance of every emitter's visible part
(:func:`radiosity.visibility.backprojection.direct_irradiance`, backprojection) and ``B'_j`` the source's
radiosity less its own emission, so the emitters' light is counted once, exactly; without it,
``H_direct = 0`` and ``B'_j = B_j``. The links of a leaf and its ancestors cover the scene
once (the leaf gather's property), so no source is missed or counted twice.

With the leaf gather's pairs (the solver's last gather), each point takes its leaf's pairs:
arrays of ``(point, source)`` pairs in batches, the form factors in blocks on all cores. Without
them (a leaf gather too large to build), the links are split once (:class:`radiosity.solver.linksplit.LinkSplit`):
each link is pushed down its receiver's subtree to nodes far from its source, where its part is
fitted by a quadratic over the node from a few sample points, or to the leaves; a point adds the
fits of its leaf's ancestors to its leaf's pairs, gathered by a compiled loop that pushes each
source down from the point itself; of the parts of partly visible links pushed down from the
point, only those that carry more than :data:`REMEASURE_TAIL` of the point's links' part have
their visibility measured again (:func:`remeasured`).
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import scipy.sparse as sp
from numba import njit

from radiosity.elements.formfactor import clip_to_plane, contour, pair_point_form_factors, polygon_vertex_counts
from radiosity.geometry.tolerances import tol
from radiosity.solver.gather import (
    BATCH,
    BLOCK,
    MOMENT_MAX_RATIO,
    kernel_gradient,
    kernel_gradient_at,
    moment_applies,
    moment_operator,
    node_radii,
    regather_rays,
    sampled_visibility,
)
from radiosity.solver.linksplit import LinkSplit
from radiosity.visibility.backprojection import direct_irradiance

#: where a point's gather lists the parts of partly visible links pushed down from it (without the
#: leaf gather's pairs), the parts whose unoccluded share of the point's links' part is largest are
#: measured again from the point until the rest add up to at most this fraction of it; the rest keep
#: their link's visibility (:func:`remeasured`)
REMEASURE_TAIL = 0.01


def remeasured(total, rows, a, v, tail):
    """Which listed parts have their visibility measured again, ``(k,) bool``.

    ``total``: ``(m, 3)`` each point's links' part without the listed parts; ``rows``: ``(k,)``
    each part's point, non-decreasing (the gather lists a point's parts together); ``a``: ``(k,)``
    its unoccluded part (form factor times the source's weight, in luminance); ``v``: ``(k,)`` its
    link's visibility. Per point, the parts in decreasing ``a`` until those after them add up to at
    most ``tail`` times the point's links' part (the listed parts at their links' visibility
    included): leaving them at their link's visibility changes the point's value by at most that
    fraction (a visibility lies in [0, 1]). ``tail`` 0: all of them."""
    rows = np.asarray(rows, dtype=np.int64)
    k = len(rows)
    if tail <= 0 or k == 0:
        return np.ones(k, dtype=bool)
    if np.any(np.diff(rows) < 0):
        raise ValueError("remeasured: the parts' points must be non-decreasing")
    out = np.empty(k, dtype=bool)
    _remeasured(np.abs(np.asarray(total, dtype=np.float64).mean(axis=1)), rows, np.asarray(a, dtype=np.float64),
                np.asarray(v, dtype=np.float64), float(tail), out)
    return out


@njit(nogil=True, cache=True)
def _remeasured(total, rows, a, v, tail, out):  # pragma: no cover - compiled
    """The loop of :func:`remeasured`, one point's run of parts at a time: the parts binned by the
    exponent of ``a`` (a bin's values within a factor of 2), whole bins left from the smallest while
    they fit the budget, and only the bin that does not fit sorted (O(k) but for that bin)."""
    k = len(rows)
    nb = 64
    bsum = np.zeros(nb)
    s = 0
    while s < k:
        e = s
        av = 0.0
        amax = 0.0
        while e < k and rows[e] == rows[s]:
            av += a[e] * v[e]
            amax = max(amax, a[e])
            e += 1
        budget = tail * (total[rows[s]] + av)
        # bin b holds a in (amax 2^-(b + 1), amax 2^-b]; the last bin everything smaller
        bsum[:] = 0.0
        for i in range(s, e):
            b = _bin(a[i], amax, nb)
            bsum[b] += a[i]
        left = 0.0
        cut = -1  # bins above cut are left whole
        for b in range(nb - 1, -1, -1):
            if left + bsum[b] > budget:
                cut = b
                break
            left += bsum[b]
        for i in range(s, e):
            out[i] = _bin(a[i], amax, nb) <= cut
        if cut >= 0:
            # the bin that does not fit: its smallest parts while they fit
            idx = np.empty(e - s, dtype=np.int64)
            m = 0
            for i in range(s, e):
                if _bin(a[i], amax, nb) == cut:
                    idx[m] = i
                    m += 1
            idx = idx[:m]
            order = np.argsort(a[idx])
            for q in range(m):
                i = idx[order[q]]
                left += a[i]
                out[i] = left > budget
        s = e
    return out


@njit(nogil=True, cache=True)
def _add_parts(out, rows, src, f, weight):  # pragma: no cover - compiled
    """``out[rows[k]] += f[k] weight[src[k]]`` over the parts ``k`` (``out``: ``(m, 3)``)."""
    for k in range(len(rows)):
        for c in range(3):
            out[rows[k], c] += f[k] * weight[src[k], c]


@njit(nogil=True, cache=True)
def _bin(x, amax, nb):  # pragma: no cover - compiled
    """The bin of :func:`_remeasured` of a value ``x`` in ``[0, amax]``: ``floor(-log2(x / amax))``,
    at most ``nb - 1`` (also for 0, for a ratio that underflows and for NaN: never an integer
    conversion of an infinity)."""
    if not (x > 0.0 and amax > 0.0):
        return nb - 1
    r = x / amax
    if r >= 1.0:
        return 0
    b = -math.log2(r)
    return int(b) if b < nb - 1 else nb - 1


class PointValues:
    """Evaluate a solution's radiosity at points.

    Parameters
    ----------
    scene : Scene
    hierarchy : Hierarchy
    links : object with arrays ``i``, ``j``, ``vis`` (unordered element pairs)
    B : (N, 3) float
        Radiosity of every node.
    exact_direct : bool
        Direct light from the emitters by backprojection (else through the links).
    """

    def __init__(self, scene, hierarchy, links, B, *, exact_direct=True, tau=0.0, visibility=None, rays=16,
                 seed=0, exposure=None, pairs=None, moments=False, clusters=None, point_rays=None, shapes=None):
        self.scene, self.h, self.exact_direct = scene, hierarchy, bool(exact_direct)
        h = hierarchy
        mats = [scene.material_of(s) for s in scene.surfaces]
        self.rho_s = np.array([m.reflectance for m in mats])  # (S, 3)
        self.E_s = np.array([math.pi * m.radiance for m in mats])  # (S, 3)
        self.normals = np.array([s.normal for s in scene.surfaces])
        N = h.n
        recv = np.concatenate([links.i, links.j])
        src = np.concatenate([links.j, links.i])
        vis = np.concatenate([links.vis, links.vis])
        # 1e-300 keeps the pattern of fully hidden links (they contribute nothing, but they are links)
        self.R = sp.csr_matrix((np.clip(vis, 0.0, 1.0) + 1e-300, (recv, src)), shape=(N, N))
        Bs = np.asarray(B, dtype=float)[:N]
        self.Bsrc = Bs - self.E_s[h.surface[:N]] if self.exact_direct else Bs
        self.points_evaluated = 0
        self.tau = tau
        #: each source's exposed fraction (the links' visibility is between exposed parts)
        self.exposure = np.ones(N) if exposure is None else np.asarray(exposure, dtype=float)[:N]
        self.vis, self.rays, self.seed, self.calls = visibility, int(rays), int(seed), 0
        #: shadow rays from a point to each partly visible source of its leaf's gather
        self.point_rays = int(point_rays) if point_rays else int(rays)
        self.pairs = None
        #: the near leaf sources' variation of direct light (radiosity.solver.source_shapes.SourceShapes), gathered
        #: with the leaf gather's pairs
        self.shapes = shapes
        self._radii = None  # the nodes' radii (node_radii), when first needed
        #: without the leaf gather's pairs, the links split between fits over nodes and pairs at
        #: the leaves (radiosity.solver.linksplit.LinkSplit), made when first needed
        self.split = None
        self.counts = polygon_vertex_counts(h.verts)  # the nodes' vertex counts (the form factors' loops)
        #: each node's first moment of B' over its leaves, (N, 3 axes, 3 channels), or None
        self.m1 = None
        if moments:
            lv = h.leaves
            self.m1 = np.asarray(moment_operator(h, lv, h.area[lv] * self.exposure[lv]) @ self.Bsrc).reshape(N, 3, 3)
        #: (N, 3) at the leaves, the irradiance through the cluster links (far light: constant over a leaf)
        self.cluster_leaf = None
        if clusters is not None and len(clusters.links):
            apply, _ = clusters.operator(self.exposure)
            self.cluster_leaf = np.zeros((N, 3))
            self.cluster_leaf[h.leaves] = apply(self.Bsrc)
        if pairs is not None:
            # every leaf's sources, from the solver's last gather: CSR rows by leaf
            pl, lr, sc, w = pairs
            order = np.argsort(lr, kind="stable")
            self.row_of = np.full(N, -1)
            self.row_of[pl] = np.arange(len(pl))
            self.pairs = (np.searchsorted(lr[order], np.arange(len(pl) + 1)), sc[order], w[order])

    def _gathered(self, points, leaves, pool, threads=1):
        """:meth:`indirect` from the solver's gather pairs of each point's leaf.

        A compiled loop (:func:`_pair_gather`, on ``threads`` of ``pool``) gathers every pair whose
        visibility stands and whose source has no parts near the point: the form factor times its
        weight and ``B'``, plus the source's first moment where it applies. It lists the others,
        whose visibility is measured again from the point or whose source is gathered over its
        parts; those are gathered here, in the order of the points and their pairs."""
        h = self.h
        indptr, src, w = self.pairs
        out = np.zeros((len(points), 3))
        rows = self.row_of[leaves]
        if (rows < 0).any():
            raise ValueError("a point's leaf is not a leaf of the solution's last gather")
        points = np.ascontiguousarray(points, dtype=np.float64)
        normals = np.ascontiguousarray(self.normals[h.surface[leaves]])
        if self.m1 is not None and self._radii is None:
            self._radii = node_radii(h)
        kernel = self._kernel_arrays()
        for s0 in range(0, len(points), BATCH):
            m = min(BATCH, len(points) - s0)
            bounds = np.linspace(s0, s0 + m, max(1, min(threads, m)) + 1).astype(np.int64)

            def run(a, b, s0=s0):
                r = rows[a:b]
                cap = int((indptr[r + 1] - indptr[r]).sum())
                lp, lk = np.empty(cap, np.int64), np.empty(cap, np.int64)
                n = _pair_gather(points[a:b], normals[a:b], r, indptr, src, w, *kernel, out[a:b], lp, lk)
                return lp[:n] + (a - s0), lk[:n]

            listed = list(pool.map(run, bounds[:-1], bounds[1:]))
            pr = np.concatenate([q[0] for q in listed])
            k = np.concatenate([q[1] for q in listed])
            if len(k):
                out[s0:s0 + m] += self._listed(points[s0:s0 + m], normals[s0:s0 + m], pr, src[k], w[k], m, pool)
        return out

    def _kernel_arrays(self):
        """The arrays of :func:`_pair_gather` after the points' and the pairs' own."""
        h = self.h
        N = h.n
        empty3 = np.zeros((1, 3, 3))
        use_m = self.m1 is not None
        sh = self.shapes if self.shapes is not None and len(self.shapes) else None
        return (np.ascontiguousarray(h.verts[:N], dtype=np.float64), np.asarray(self.counts, dtype=np.int64),
                np.ascontiguousarray(self.exposure, dtype=np.float64), np.ascontiguousarray(self.Bsrc),
                self.vis is not None,
                use_m, np.ascontiguousarray(self.m1) if use_m else empty3,
                np.ascontiguousarray(self._radii if use_m else np.zeros(N)),
                np.asarray(h.n_children[:N], dtype=np.int64), np.ascontiguousarray(h.centroid[:N], dtype=np.float64),
                np.ascontiguousarray(h.normal[:N], dtype=np.float64), float(MOMENT_MAX_RATIO),
                sh is not None, np.asarray(sh.nfirst if sh else np.zeros(N), dtype=np.int64),
                np.ascontiguousarray(sh.radii if sh else np.zeros(N), dtype=np.float64), float(sh.tau if sh else 0.0),
                np.ascontiguousarray(sh.node_centroid[:N] if sh else np.zeros((N, 3)), dtype=np.float64))

    def _listed(self, points, normals, pr, sc, ww, m, pool):
        """The listed pairs' part (points ``pr`` of ``points`` ``(m, 3)``, sources ``sc``, weights
        ``ww``), ``(m, 3)``: a partly visible source's visibility measured again from the point (the
        leaf's fraction is its mean over the leaf, and next to an occluder, the floor at a table
        leg's foot, the point's own differs most), near sources over their parts, first moments."""
        h = self.h
        out = np.zeros((m, 3))
        x, nrm = points[pr], normals[pr]
        if self.vis is not None:
            e = self.exposure[sc]
            v = ww / np.maximum(e, 1e-300)
            redo = (v > 0) & (v < 1)
            if redo.any():
                rng = np.random.default_rng([self.seed, 0x901, self.calls])
                self.calls += 1
                o = (x[redo][:, None, :], np.arange(int(redo.sum())))
                ww = ww.copy()
                ww[redo] = np.minimum(sampled_visibility(self.vis, h, o, nrm[redo], sc[redo], self.point_rays, rng),
                                      e[redo])
        fw = self._point_form_factors(x, nrm, sc, pool) * ww
        for c in range(3):
            out[:, c] = np.bincount(pr, weights=fw * self.Bsrc[sc, c], minlength=m)
        if self.shapes is not None and len(self.shapes):
            near = np.flatnonzero(self.shapes.near(x, 0.0, sc))
            if len(near):
                out += self.shapes.point_terms(points, normals, pr[near], sc[near], ww[near], m, pool)
        if self.m1 is not None:
            # the sources' linear variation (as in the solver's last gather)
            kids = np.flatnonzero((h.n_children[sc] > 0) & moment_applies(h, x, sc, radii=self._radii))
            v = ww[kids] / np.maximum(self.exposure[sc[kids]], 1e-300)
            gk = kernel_gradient(x, nrm, h.centroid, h.normal, rows=kids, cols=sc[kids]) * v[:, None]
            corr = np.einsum("pa,pac->pc", gk, self.m1[sc[kids]])
            for c in range(3):
                out[:, c] += np.bincount(pr[kids], weights=corr[:, c], minlength=m)
        return out

    def _point_form_factors(self, x, nrm, src, pool):
        """Form factors from points ``x`` (normals ``nrm``, both ``(k, 3)``) to nodes ``src``,
        ``(k,)``, in blocks on ``pool``'s threads."""
        f = np.empty(len(src))

        def block(a):
            b = slice(a, a + BLOCK)
            f[b] = pair_point_form_factors(x[b][:, None, :], nrm[b], np.arange(len(f[b])), self.h.verts, src[b],
                                           self.counts)[:, 0]

        list(pool.map(block, range(0, len(src), BLOCK)))
        return f

    def indirect(self, points, leaves):
        """The links' part ``sum F V B'`` at points of given leaves, ``(n, 3)``; zero at points
        of covered leaves (inside a solid standing on the surface: nothing reaches them)."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        leaves = np.asarray(leaves, dtype=np.int64).reshape(-1)
        out = self._indirect(points, leaves)
        if self.cluster_leaf is not None:
            out += self.cluster_leaf[leaves]
        return out * (self.exposure[leaves] > 0)[:, None]

    def _indirect(self, points, leaves):
        h = self.h
        workers = min(8, len(os.sched_getaffinity(0)))
        if self.pairs is not None:
            with ThreadPoolExecutor(max_workers=workers) as pool:
                return self._gathered(points, leaves, pool, workers)
        with ThreadPoolExecutor(max_workers=workers) as pool:
            if self.split is None:
                if self._radii is None:
                    self._radii = node_radii(h)
                self.split = LinkSplit(h, self.R, self._radii, np.ascontiguousarray(self.exposure[:, None] * self.Bsrc),
                                       self.tau, self.counts, pool, workers)
            out = self.split.fitted(points, leaves)
            self._leaf_gather(points, leaves, out, pool, workers)
        return out

    def _leaf_gather(self, points, leaves, out, pool, threads):
        """Add each point's gather of its leaf's pairs (:meth:`LinkSplit.gather`) to ``out``
        (``(n, 3)``), the parts of partly visible pairs pushed down measured again from the point."""
        h = self.h
        nrm = np.ascontiguousarray(self.normals[h.surface[leaves]])
        defer = self.vis is not None
        wmean = self.split.weight.mean(axis=1)  # each source's weight in luminance, for remeasured
        for s0 in range(0, len(points), BATCH * threads):
            chunks = [slice(a, min(a + BATCH, len(points))) for a in range(s0, min(s0 + BATCH * threads, len(points)),
                                                                          BATCH)]

            def gather(sl):
                # on the pool's threads: the gather, then the listed parts that stay at their
                # link's visibility added; the rest returned, to be measured again
                o, rp, rs, rf, rv = self.split.gather(points[sl], nrm[sl], leaves[sl], defer)
                o += out[sl]
                if len(rp):
                    again = remeasured(o, rp, rf * wmean[rs], rv, REMEASURE_TAIL)
                    t = ~again
                    _add_parts(o, rp[t], rs[t], rf[t] * rv[t], self.split.weight)
                    del t, rv
                    rp, rs, rf = rp[again], rs[again], rf[again]
                out[sl] = o
                return rp, rs, rf

            for sl, (rp, rs, rf) in zip(chunks, pool.map(gather, chunks)):
                if not len(rp):
                    continue
                # a partly visible link's visibility, pushed down to a part of its source, is
                # measured again from the point (visibility and radiosity vary together)
                x, n = points[sl][rp], nrm[sl][rp]
                rng = np.random.default_rng([self.seed, 0x5EED, self.calls])
                self.calls += 1
                e = self.exposure[rs]
                seen = sampled_visibility(self.vis, h, (x[:, None, :], np.arange(len(rp))), n, rs, self.rays, rng)
                # measured to the whole part: its covered share is blocked; between exposed parts:
                v = np.where(e > 0, np.minimum(seen / np.maximum(e, 1e-300), 1.0), 0.0)
                _add_parts(out[sl], rp, rs, rf * v, self.split.weight)

    def values(self, points, leaves, *, toward=None):
        """Radiosity ``B(x)`` at points of given leaves, ``(n, 3)``.

        ``toward``: ``(n, 3)`` points inside the elements around each point; every point is moved
        towards its own by :attr:`~radiosity.geometry.tolerances.Tolerances.inset` of the scene diagonal
        first, so that a vertex on a contact line gets the value of its own side, and a vertex on
        a surface's edge sees the surfaces meeting it there from inside its own (at a point on a
        source polygon's edge line, the contour formula loses that edge's term).
        """
        direct, links = self.parts(points, leaves, toward=toward)
        return self.radiosity(leaves, direct + links)

    def parts(self, points, leaves, *, toward=None, links=True):
        """The two parts of the irradiance at points: exact direct, and through the links
        (``links=False``: the direct part only, the links' part zero), ``-> (n, 3), (n, 3)``;
        ``toward`` as in :meth:`values`."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        leaves = np.asarray(leaves, dtype=np.int64).reshape(-1)
        if toward is not None:
            d = np.asarray(toward, dtype=float).reshape(-1, 3) - points
            dl = np.linalg.norm(d, axis=1, keepdims=True)
            step = np.minimum(dl, tol.inset * self.scene.diagonal)
            points = points + np.where(dl > 0, d / np.maximum(dl, 1e-300), 0.0) * step
        surf = self.h.surface[leaves]
        H = self.indirect(points, leaves) if links else np.zeros((len(points), 3))
        D = np.zeros((len(points), 3))
        if self.exact_direct and len(points):
            D = direct_irradiance(self.scene, points, self.normals[surf], surf)
        self.points_evaluated += len(points)
        return D, H

    def radiosity(self, leaves, H):
        """``E + rho H`` on the surfaces of given leaves."""
        surf = self.h.surface[np.asarray(leaves, dtype=np.int64).reshape(-1)]
        return self.E_s[surf] + self.rho_s[surf] * H


def solution_values(solution, *, exact_direct=True):
    """A :class:`PointValues` of a :class:`radiosity.solver.hierarchical.Solution` (its sources expanded as
    in its final gather, ``options.source_tau``)."""
    opt = solution.options
    return PointValues(solution.scene, solution.hierarchy, solution.links, solution.B, exact_direct=exact_direct,
                       tau=opt.source_tau, visibility=solution.visibility, rays=regather_rays(opt.rays_per_link),
                       seed=opt.seed, exposure=solution.exposure, pairs=solution.gather_pairs,
                       moments=opt.source_moments and solution.gather_pairs is not None, clusters=solution.clusters,
                       point_rays=opt.rays_per_link, shapes=solution.shapes)


@njit(nogil=True, cache=True)
def _pair_gather(x, nrm, rows, indptr, src, w, polys, nv, exposure, bsrc, remeasure, use_m, m1, mradii, nch, centroid,
                 normal, mratio, use_s, s_nfirst, s_radii, s_tau, s_centroid, out, lp,
                 lk):  # pragma: no cover - compiled
    """The loop of :meth:`PointValues._gathered`: point ``p`` (``x[p]``, normal ``nrm[p]``) gathers
    the pairs ``k`` of its row ``rows[p]`` (CSR ``indptr``, sources ``src``, weights ``w``: visibility
    times exposure), ``out[p] += F(x -> polys[src]) w bsrc[src]``, plus with ``use_m`` the first
    moment ``grad K . m1[src] w / exposure`` where the source has children and its radius
    (``mradii``) is at most ``mratio`` times its distance. It does not gather but lists
    (``lp[n], lk[n] = p, k``) a pair whose visibility is measured again (``remeasure`` and
    ``0 < w / exposure < 1``) or whose source has parts near the point (``use_s``: ``s_radii``
    over ``s_tau`` times the distance to ``s_centroid``). Returns the listed pairs' number."""
    buf = np.empty((polys.shape[1] + 1, 3))
    n = 0
    for p in range(len(x)):
        r = rows[p]
        px, py, pz = x[p, 0], x[p, 1], x[p, 2]
        nx, ny, nz = nrm[p, 0], nrm[p, 1], nrm[p, 2]
        for k in range(indptr[r], indptr[r + 1]):
            j = src[k]
            ww = w[k]
            v = ww / max(exposure[j], 1e-300)
            listed = remeasure and 0.0 < v < 1.0
            if not listed and use_s and s_nfirst[j] > 0:
                d0, d1, d2 = px - s_centroid[j, 0], py - s_centroid[j, 1], pz - s_centroid[j, 2]
                listed = s_radii[j] > s_tau * max(math.sqrt(d0 * d0 + d1 * d1 + d2 * d2), 1e-300)
            if listed:
                lp[n], lk[n] = p, k
                n += 1
                continue
            cnt = clip_to_plane(polys[j], nv[j], px, py, pz, nx, ny, nz, buf)
            f = contour(buf, cnt, px, py, pz, nx, ny, nz) * ww
            for c in range(3):
                out[p, c] += f * bsrc[j, c]
            if use_m and nch[j] > 0:
                d0, d1, d2 = centroid[j, 0] - px, centroid[j, 1] - py, centroid[j, 2] - pz
                if mradii[j] <= mratio * math.sqrt(d0 * d0 + d1 * d1 + d2 * d2):
                    g0, g1, g2 = kernel_gradient_at(d0, d1, d2, nrm[p], normal[j])
                    for c in range(3):
                        out[p, c] += v * (g0 * m1[j, 0, c] + g1 * m1[j, 1, c] + g2 * m1[j, 2, c])
    return n
