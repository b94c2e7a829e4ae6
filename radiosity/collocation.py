"""Radiosity evaluated at points of a solution (point collocation).

The radiosity at a point ``x`` of a leaf ``l`` (surface ``s``, normal ``n``) is

    B(x) = E_s + rho_s [ H_direct(x) + sum_{links (a, j), a = l or an ancestor of l} F(x -> j) V_aj B'_j ]

with ``F(x -> j)`` the exact point-to-polygon form factor (Lambert's contour formula,
:func:`radiosity.formfactor.point_to_polygons`) to the link's source element ``j``, ``V_aj``
the link's visible fraction (with the solver's leaf gather, measured again from ``x`` itself
with ``rays_per_link`` shadow rays where it is strictly between 0 and 1, as the leaf's fraction
is its mean over the leaf; with the push, only for the parts a source is pushed down to) and
``B'_j`` the source's radiosity. With ``exact_direct``,
``H_direct(x)`` is the exact direct irradiance of every emitter's visible part
(:func:`radiosity.direct.direct_irradiance`, backprojection) and ``B'_j`` the source's
radiosity less its own emission, so the emitters' light is counted once, exactly; without it,
``H_direct = 0`` and ``B'_j = B_j``. The links of a leaf and its ancestors cover the scene
once (the leaf gather's property), so no source is missed or counted twice.

With the leaf gather's pairs (the solver's last gather), each point takes its leaf's pairs:
arrays of ``(point, source)`` pairs in batches, the form factors in blocks on all cores. Without
them (a leaf gather too large to build), the links are split once (:class:`radiosity.linksplit.LinkSplit`):
each link is pushed down its receiver's subtree to nodes far from its source, where its part is
fitted by a quadratic over the node from a few sample points, or to the leaves; a point adds the
fits of its leaf's ancestors to its leaf's pairs, gathered by a compiled loop that pushes each
source down from the point itself.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import scipy.sparse as sp
from numba import njit

from . import geometry as geo
from .direct import direct_irradiance
from .formfactor import pair_point_form_factors, polygon_vertex_counts
from .linksplit import LinkSplit
from .tolerances import tol

#: points per batch (bounds the memory of the (point, source) pairs)
BATCH = 2048
#: pairs per form-factor block evaluated on one thread
BLOCK = 1 << 15
#: pairs whose shadow rays :func:`sampled_visibility` traces at once (each holds its rays' end
#: points several times over on their way to the tracer: about 1 kB a pair at 4 rays)
TRACE_BLOCK = 1 << 16

#: relative errors of the interpolation refinement (:func:`interp_refine`) are taken against the
#: value plus this fraction of the scene's mean radiosity (near-black regions are not refined for
#: nothing)
INTERP_FLOOR = 0.05


def regather_rays(rays_per_link):
    """Shadow rays per pair when a link's visibility is measured again for a part of its source
    (a quarter of a link's, at least 4: there are many such pairs and their errors average out)."""
    return max(4, int(rays_per_link) // 4)


def node_radii(h, ids=None):
    """Per node (or per node of ``ids``), the largest distance from its centroid to its vertices,
    ``(N,)`` (or ``(len(ids),)``)."""
    ids = np.arange(h.n) if ids is None else np.asarray(ids)
    return np.linalg.norm(h.verts[ids] - h.centroid[ids][:, None, :], axis=2).max(axis=1)


def expand_sources(h, x, rad, pr, sc, v, tau, tag=None):
    """Push ``(receiver, source)`` pairs down to the source's descendants while the source is
    large seen from the receiver: a source ``j`` with children is replaced by them while its
    radius exceeds ``tau`` times its distance from the receiver (less the receiver's own radius).

    The link's visibility ``v`` goes to the descendants. Gathering from the descendants' own
    radiosities then keeps the covariance of the source's radiosity and the kernel over it,
    which the source's mean loses (where both peak together, as the walls' direct light and the
    ceiling's kernel do near the top of the walls, the mean is too dark).

    Parameters
    ----------
    x : (m, 3) float
        Receiver points (centroids).
    rad : (m,) float
        Receiver radii (0 for points).
    pr, sc, v : (k,) arrays
        Pairs: receiver row, source node, visibility.
    tau : float
        0 or less: no expansion.

    tag : (k,) array, optional
        Carried along with each pair (then ``expanded`` is ``(expanded, tag)``).

    Returns
    -------
    pr, sc, v : the expanded pairs
    expanded : (k',) bool
        Whether the pair's source is a descendant of its link's source.
    """
    has_tag = tag is not None
    tag = np.zeros(len(pr), dtype=bool) if tag is None else np.asarray(tag)
    if tau <= 0:
        e = np.zeros(len(pr), dtype=bool)
        return pr, sc, v, ((e, tag) if has_tag else e)
    R = node_radii(h)
    x, rad = np.ascontiguousarray(x, dtype=np.float64), np.asarray(rad, dtype=np.float64)
    cen, nch = np.ascontiguousarray(h.centroid, dtype=np.float64), np.asarray(h.n_children, dtype=np.int64)
    out_pr, out_sc, out_v, out_e, out_t = [], [], [], [], []
    level = 0
    while len(pr):
        grow = _grows(x, np.asarray(pr, dtype=np.int64), rad, cen, np.asarray(sc, dtype=np.int64), R, nch, float(tau))
        out_pr.append(pr[~grow])
        out_sc.append(sc[~grow])
        out_v.append(v[~grow])
        out_t.append(tag[~grow])
        out_e.append(np.full(int((~grow).sum()), level > 0))
        pr, sc, v, tag = pr[grow], sc[grow], v[grow], tag[grow]
        rep, kids = h.children(sc)
        pr, sc, v, tag = pr[rep], kids, v[rep], tag[rep]
        level += 1
    e = np.concatenate(out_e)
    t = np.concatenate(out_t)
    return np.concatenate(out_pr), np.concatenate(out_sc), np.concatenate(out_v), ((e, t) if has_tag else e)


@njit(nogil=True, cache=True)
def _grows(x, pr, rad, cen, sc, R, nch, tau):  # pragma: no cover - compiled
    """The pairs of :func:`expand_sources` whose source is pushed down: it has children, and its
    radius exceeds ``tau`` times its distance from the receiver less the receiver's radius."""
    out = np.empty(len(pr), dtype=np.bool_)
    for p in range(len(pr)):
        i, j = pr[p], sc[p]
        if nch[j] <= 0:
            out[p] = False
            continue
        d0, d1, d2 = x[i, 0] - cen[j, 0], x[i, 1] - cen[j, 1], x[i, 2] - cen[j, 2]
        d = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2) - rad[i]
        out[p] = R[j] > tau * max(d, 1e-300)
    return out


def kernel_gradient(x, nx, y, ny, rows=None, cols=None):
    """Gradient in ``y`` of the point-to-point kernel ``cos+ cos+ / (pi r^2)``, ``(k, 3)``.

    ``x, nx``: receiver points and normals, ``y, ny``: source points and normals, all ``(k, 3)``;
    zero where either cosine is not positive. With ``rows`` and ``cols`` (``(k,)`` int), pair
    ``p`` takes ``x[rows[p]], nx[rows[p]]`` and ``y[cols[p]], ny[cols[p]]`` instead."""
    x, nx, y, ny = (np.ascontiguousarray(a, dtype=np.float64) for a in (x, nx, y, ny))
    if rows is None:
        rows = cols = np.arange(len(x))
    out = np.empty((len(rows), 3))
    _kernel_gradient(x, nx, np.asarray(rows, dtype=np.int64), y, ny, np.asarray(cols, dtype=np.int64), out)
    return out


@njit(nogil=True, cache=True)
def _kernel_gradient(x, nx, rows, y, ny, cols, out):  # pragma: no cover - compiled
    """The loop of :func:`kernel_gradient`: ``(nx b - ny a) / (pi r^4) - 4 a b d / (pi r^6)`` with
    ``d = y - x``, ``a = d . nx`` and ``b = -d . ny``."""
    for p in range(len(rows)):
        i, j = rows[p], cols[p]
        d0, d1, d2 = y[j, 0] - x[i, 0], y[j, 1] - x[i, 1], y[j, 2] - x[i, 2]
        r2 = max(d0 * d0 + d1 * d1 + d2 * d2, 1e-300)
        a = d0 * nx[i, 0] + d1 * nx[i, 1] + d2 * nx[i, 2]
        b = -(d0 * ny[j, 0] + d1 * ny[j, 1] + d2 * ny[j, 2])
        if a > 0 and b > 0:
            s1 = 1.0 / (math.pi * r2 * r2)
            s2 = 4.0 * a * b / (math.pi * r2 ** 3)
            out[p, 0] = (nx[i, 0] * b - ny[j, 0] * a) * s1 - s2 * d0
            out[p, 1] = (nx[i, 1] * b - ny[j, 1] * a) * s1 - s2 * d1
            out[p, 2] = (nx[i, 2] * b - ny[j, 2] * a) * s1 - s2 * d2
        else:
            out[p, 0] = out[p, 1] = out[p, 2] = 0.0


#: a source's first moment is gathered only where its radius is at most this fraction of its distance
#: from the receiving point (the kernel's first-order expansion about the source's centroid holds;
#: nearer, the gradient grows as 1 / r^3 and the expansion overshoots)
MOMENT_MAX_RATIO = 0.5


def moment_applies(h, x, src, rad=0.0, radii=None, dist=None):
    """Where the first-order expansion about source ``src``'s centroid holds for receivers at ``x``
    (``(k, 3)``, radii ``rad``: scalar or ``(k,)``), ``(k,) bool``: the source's radius is at most
    :data:`MOMENT_MAX_RATIO` times its distance less the receiver's radius (``radii``: the nodes'
    radii, :func:`node_radii`, computed when not given; ``dist``: the distances from ``x`` to the
    sources' centroids, when known)."""
    rs = (node_radii(h) if radii is None else radii)[src]
    d = (geo.pair_distances(x, None, h.centroid, src) if dist is None else dist) - rad
    return rs <= MOMENT_MAX_RATIO * d


def moment_operator(h, leaves, weight):
    """``(3 N, N)`` sparse matrix mapping node radiosities ``(N, c)`` to each node's first moment
    of radiosity about its centroid, ``m_j = sum_l w_l (c_l - c_j) (B_l - B_j)`` over its leaves
    ``l`` (``w``: the leaves' exposed areas, ``(L,)``); row ``3 j + axis``.

    With the moment, a source whose radiosity varies linearly gathers ``B_j F + grad K . m_j``
    exactly to first order in the kernel (:func:`kernel_gradient`): the covariance of the
    source's radiosity and the kernel over it, which its mean alone loses."""
    N = h.n
    rows, anc = h.ancestors(leaves)
    keep = anc != leaves[rows]
    rows, anc = rows[keep], anc[keep]
    dc = h.centroid[leaves][rows] - h.centroid[anc]  # (k, 3)
    wl = np.asarray(weight, dtype=float)[rows]
    r = (3 * anc[:, None] + np.arange(3)[None]).ravel()
    c = np.repeat(leaves[rows], 3)
    v = (wl[:, None] * dc).ravel()
    # minus B_j times sum_l w_l (c_l - c_j): zero when c_j is the weighted centroid of its leaves
    dsum = np.zeros((N, 3))
    np.add.at(dsum, anc, wl[:, None] * dc)
    rj = np.arange(3 * N)
    cj = np.repeat(np.arange(N), 3)
    return sp.csr_matrix((np.concatenate([v, -dsum.ravel()]), (np.concatenate([r, rj]), np.concatenate([c, cj]))),
                         shape=(3 * N, N))


def node_samples(h, ids, R, rng, table=False):
    """``R`` stratified points on each of the nodes ``ids``, computed once per distinct node,
    ``-> (len(ids), R, 3)`` (the pairs of a gather share their nodes' points); ``table``: the
    points of the distinct nodes and each id's row among them instead, ``((u, R, 3), (len(ids),))``."""
    u, inv = np.unique(np.asarray(ids, dtype=np.int64), return_inverse=True)
    pts = geo.sample_polygons(h.verts[u], geo.stratified_samples(len(u), R, rng))
    return (pts, inv.reshape(-1)) if table else pts[inv]


def sampled_visibility(vis, h, origins, onormals, src, R, rng):
    """Visible fractions from origins to stratified points of source nodes by shadow rays.

    Parameters
    ----------
    vis : radiosity.visibility.Visibility
    origins : (k, R, 3) float, or a table ``((u, R or 1, 3) float, (k,) int)``
        Ray origins on the receivers (``R`` per pair), or rows of points shared by the pairs
        (a row of one point: all ``R`` rays of the pair start there).
    onormals : (k, 3) float
        The receivers' front normals.
    src : (k,) int
        Source nodes (their points: :func:`node_samples`).

    Returns
    -------
    (k,) float
        The fraction of the rays that run front to front and reach the source; 0 where none can.
    """
    k = len(src)
    if k == 0:
        return np.zeros(0)
    table, rows = origins if isinstance(origins, tuple) else (origins, np.arange(k))
    table = np.ascontiguousarray(table, dtype=np.float64)
    rows = np.asarray(rows, dtype=np.int64)
    ys, yrows = node_samples(h, src, R, rng, table=True)
    onormals = np.ascontiguousarray(onormals, dtype=np.float64)
    src = np.asarray(src, dtype=np.int64)
    out = np.empty(k)
    for a in range(0, k, TRACE_BLOCK):
        b = slice(a, a + TRACE_BLOCK)
        m = len(src[b])
        # the rays that run front to front, in order of pair then ray, with their ends lifted off
        # the surfaces; the others are blocked
        ok = np.empty((m, R), dtype=np.bool_)
        o, t = np.empty((m * R, 3)), np.empty((m * R, 3))
        n = front_rays(table, rows[b], onormals[b], ys, yrows[b], h.normal, src[b], float(vis.offset), ok, o, t)
        occ = vis.occluded(o[:n], t[:n])
        nok = ok.sum(axis=1)
        seen = np.zeros(m * R, dtype=np.int64)
        seen[np.flatnonzero(ok.reshape(-1))] = ~occ
        out[b] = np.where(nok > 0, seen.reshape(m, R).sum(axis=1) / np.maximum(nok, 1), 0.0)
    return out


@njit(nogil=True, cache=True)
def front_rays(table, rows, onormals, ys, yrows, snormals, src, offset, ok, o, t):  # pragma: no cover - compiled
    """Pair ``p``'s ray ``r`` from ``table[rows[p], r]`` (or its only point) to ``ys[yrows[p], r]``
    runs front to front when ``d . n_p > 0`` and ``d . n_src < 0`` (``ok[p, r]``); those rays'
    ends, offset along their normals, fill ``o`` and ``t`` in order. Returns their count."""
    R = ok.shape[1]
    one = table.shape[1] == 1
    n = 0
    for p in range(len(rows)):
        i, j, s = rows[p], yrows[p], src[p]
        for r in range(R):
            q = 0 if one else r
            d0 = ys[j, r, 0] - table[i, q, 0]
            d1 = ys[j, r, 1] - table[i, q, 1]
            d2 = ys[j, r, 2] - table[i, q, 2]
            front = (d0 * onormals[p, 0] + d1 * onormals[p, 1] + d2 * onormals[p, 2]) > 0
            back = (d0 * snormals[s, 0] + d1 * snormals[s, 1] + d2 * snormals[s, 2]) < 0
            ok[p, r] = front and back
            if front and back:
                for c in range(3):
                    o[n, c] = table[i, q, c] + offset * onormals[p, c]
                    t[n, c] = ys[j, r, c] + offset * snormals[s, c]
                n += 1
    return n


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
        #: the near leaf sources' variation of direct light (radiosity.sourceshape.SourceShapes), gathered
        #: with the leaf gather's pairs
        self.shapes = shapes
        self._radii = None  # the nodes' radii (node_radii), when first needed
        #: without the leaf gather's pairs, the links split between fits over nodes and pairs at
        #: the leaves (radiosity.linksplit.LinkSplit), made when first needed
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

    def _gathered(self, points, leaves, pool):
        """:meth:`indirect` from the solver's gather pairs of each point's leaf."""
        h = self.h
        indptr, src, w = self.pairs
        out = np.zeros((len(points), 3))
        rows = self.row_of[leaves]
        if (rows < 0).any():
            raise ValueError("a point's leaf is not a leaf of the solution's last gather")
        for s0 in range(0, len(points), BATCH):
            r = rows[s0:s0 + BATCH]
            m = len(r)
            cnt = indptr[r + 1] - indptr[r]
            pr = np.repeat(np.arange(m), cnt)
            k = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt) + np.repeat(indptr[r], cnt)
            sc, ww = src[k], w[k]
            x = points[s0:s0 + m][pr]
            nrm = self.normals[h.surface[leaves[s0:s0 + m]][pr]]
            if self.vis is not None:
                # a partly visible source's visibility is measured again from the point: the leaf's
                # fraction is its mean over the leaf, and next to an occluder (the floor at a table
                # leg's foot) the point's own differs most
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
                out[s0:s0 + m, c] = np.bincount(pr, weights=fw * self.Bsrc[sc, c], minlength=m)
            if self.shapes is not None and len(self.shapes):
                near = np.flatnonzero(self.shapes.near(x, 0.0, sc))
                if len(near):
                    pn = self.normals[h.surface[leaves[s0:s0 + m]]]
                    out[s0:s0 + m] += self.shapes.point_terms(points[s0:s0 + m], pn, pr[near], sc[near], ww[near], m,
                                                              pool)
            if self.m1 is not None:
                # the sources' linear variation (as in the solver's last gather)
                if self._radii is None:
                    self._radii = node_radii(h)
                kids = np.flatnonzero((h.n_children[sc] > 0) & moment_applies(h, x, sc, radii=self._radii))
                v = ww[kids] / np.maximum(self.exposure[sc[kids]], 1e-300)
                gk = kernel_gradient(x, nrm, h.centroid, h.normal, rows=kids, cols=sc[kids]) * v[:, None]
                corr = np.einsum("pa,pac->pc", gk, self.m1[sc[kids]])
                for c in range(3):
                    out[s0:s0 + m, c] += np.bincount(pr[kids], weights=corr[:, c], minlength=m)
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
        if self.pairs is not None:
            with ThreadPoolExecutor(max_workers=min(8, len(os.sched_getaffinity(0)))) as pool:
                return self._gathered(points, leaves, pool)
        workers = min(8, len(os.sched_getaffinity(0)))
        with ThreadPoolExecutor(max_workers=workers) as pool:
            if self.split is None:
                if self._radii is None:
                    self._radii = node_radii(h)
                self.split = LinkSplit(h, self.R, self._radii, np.ascontiguousarray(self.exposure[:, None] * self.Bsrc),
                                       self.tau, self.counts, pool)
            out = self.split.fitted(points, leaves)
            self._leaf_gather(points, leaves, out, pool, workers)
        return out

    def _leaf_gather(self, points, leaves, out, pool, threads):
        """Add each point's gather of its leaf's pairs (:meth:`LinkSplit.gather`) to ``out``
        (``(n, 3)``), the parts of partly visible pairs pushed down measured again from the point."""
        h = self.h
        nrm = np.ascontiguousarray(self.normals[h.surface[leaves]])
        defer = self.vis is not None
        for s0 in range(0, len(points), BATCH * threads):
            chunks = [slice(a, min(a + BATCH, len(points))) for a in range(s0, min(s0 + BATCH * threads, len(points)),
                                                                          BATCH)]

            def gather(sl):
                return self.split.gather(points[sl], nrm[sl], leaves[sl], defer)

            for sl, (o, rp, rs) in zip(chunks, pool.map(gather, chunks)):
                out[sl] += o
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
                fw = self._point_form_factors(x, n, rs, pool) * v * e
                m = sl.stop - sl.start
                for c in range(3):
                    out[sl, c] += np.bincount(rp, weights=fw * self.Bsrc[rs, c], minlength=m)

    def values(self, points, leaves, *, toward=None):
        """Radiosity ``B(x)`` at points of given leaves, ``(n, 3)``.

        ``toward``: ``(n, 3)`` points inside the elements around each point; every point is moved
        towards its own by :attr:`~radiosity.tolerances.Tolerances.inset` of the scene diagonal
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
    """A :class:`PointValues` of a :class:`radiosity.solver.Solution` (its sources expanded as
    in its final gather, ``options.source_tau``)."""
    opt = solution.options
    return PointValues(solution.scene, solution.hierarchy, solution.links, solution.B, exact_direct=exact_direct,
                       tau=opt.source_tau, visibility=solution.visibility, rays=regather_rays(opt.rays_per_link),
                       seed=opt.seed, exposure=solution.exposure, pairs=solution.gather_pairs,
                       moments=opt.source_moments and solution.gather_pairs is not None, clusters=solution.clusters,
                       point_rays=opt.rays_per_link, shapes=solution.shapes)


def interp_refine(s):
    """Subdivide the leaves of solver ``s`` (a ``radiosity.solver._Solver``) whose point values a
    quadratic interpolant misses.

    For each leaf (large enough to refine), the radiosity is evaluated at its corners, at the
    midpoints of its edges and of its fan's diagonals, and at the centroids of its fan
    triangles (:class:`PointValues`: exact direct light and the links of
    the leaf and its ancestors); the error of the P2 interpolant of each fan triangle at its
    centroid, relative to the value there plus a floor (:data:`INTERP_FLOOR` of the scene's
    mean radiosity), squared and weighted by the leaf's share of the scene's area, is compared
    with ``interp_eps``. Repeated until no leaf fails; the new leaves have no links of their
    own (their ancestors' links serve them).

    Returns
    -------
    int
        Leaves subdivided.
    """
    h, opt = s.h, s.opt
    a_min = opt.interp_a_eps * s.total_area
    total = 0
    lum = np.array([0.2126, 0.7152, 0.0722])
    area_s = np.array([srf.area for srf in s.scene.surfaces])
    recv = (s.E_s.max(axis=1) == 0)
    for _ in range(16):
        s.extend_B()
        leaves = h.leaves
        ok = h.refinable[leaves] & (h.area[leaves] > 4 * a_min)
        if h.n >= opt.max_elements:
            break
        cand = leaves[ok]
        if not len(cand):
            break
        B_surf = np.zeros(len(s.scene.surfaces))
        lb = s.B[leaves] @ lum
        np.add.at(B_surf, h.surface[leaves], lb * h.area[leaves])
        floor = INTERP_FLOOR * float(B_surf[recv].sum() / max(area_s[recv].sum(), 1e-300))
        # the estimate needs the shape of the values, which the exact direct part gives: the
        # links' part is taken as the links have it (no sources pushed down)
        pv = PointValues(s.scene, h, s.links, s.B, exposure=s.node_exposure(), clusters=s.clusters)
        err = np.zeros(len(cand))
        for k in np.unique(h.nverts[cand]):
            sel = np.nonzero(h.nverts[cand] == k)[0]
            ids = cand[sel]
            P = h.verts[ids, :k]  # (m, k, 3)
            m = len(ids)
            # nodes: corners, edge midpoints, diagonal midpoints (0, d), d = 2 .. k-2;
            # test points: the centroids of the fan triangles (0, t, t + 1)
            mids = 0.5 * (P + np.roll(P, -1, axis=1))
            diag = 0.5 * (P[:, :1] + P[:, 2:k - 1]) if k > 3 else np.zeros((m, 0, 3))
            cen = (P[:, :1] + P[:, 1:k - 1] + P[:, 2:k]) / 3.0
            pts = np.concatenate([P, mids, diag, cen], axis=1)  # (m, q, 3)
            q = pts.shape[1]
            toward = np.repeat(h.centroid[ids], q, axis=0)
            v = (pv.values(pts.reshape(-1, 3), np.repeat(ids, q), toward=toward) @ lum).reshape(m, q)
            vc, vm, vd = v[:, :k], v[:, k:2 * k], v[:, 2 * k:2 * k + max(k - 3, 0)]
            vt = v[:, 2 * k + max(k - 3, 0):]
            for t in range(1, k - 1):
                # fan triangle (0, t, t+1): its three edges' midpoints
                m0t = vm[:, 0] if t == 1 else vd[:, t - 2]
                mt = vm[:, t]
                mt0 = vm[:, k - 1] if t == k - 2 else vd[:, t - 1]
                p2 = (-(vc[:, 0] + vc[:, t] + vc[:, t + 1]) + 4.0 * (m0t + mt + mt0)) / 9.0
                e = np.abs(vt[:, t - 1] - p2) / (np.abs(vt[:, t - 1]) + floor)
                err[sel] = np.maximum(err[sel], e)
        bad = cand[(h.area[cand] / s.total_area) * err ** 2 > opt.interp_eps]
        if not len(bad):
            break
        h.subdivide(bad)
        total += len(bad)
    s.extend_B()
    return total
