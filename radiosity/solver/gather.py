"""The last gather's kernels: sources pushed down from a receiver, the kernel's gradient and
moments, and the visibility of (point, source) pairs measured again with shadow rays.

Shared by the solver's leaf gather (:mod:`radiosity.solver.hierarchical`) and the point values
of a solution (:mod:`radiosity.solver.points`).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from numba import njit

from radiosity.geometry import polygons as geo

#: points per batch (bounds the memory of the (point, source) pairs)
BATCH = 2048
#: pairs per form-factor block evaluated on one thread
BLOCK = 1 << 15
#: pairs whose shadow rays :func:`sampled_visibility` traces at once (each holds its rays' end
#: points several times over on their way to the tracer: about 1 kB a pair at 4 rays)
TRACE_BLOCK = 1 << 16



def regather_rays(rays_per_link):
    """Shadow rays per pair when a link's visibility is measured again for a part of its source
    (a quarter of a link's, at least 4: there are many such pairs and their errors average out)."""
    return max(4, int(rays_per_link) // 4)


def node_radii(h, ids=None):
    """Per node (or per node of ``ids``), the largest distance from its centroid to its vertices,
    ``(N,)`` (or ``(len(ids),)``)."""
    ids = np.arange(h.n) if ids is None else np.asarray(ids, dtype=np.int64).reshape(-1)
    out = np.empty(len(ids))
    _node_radii(h.verts, h.centroid, ids, out)
    return out


@njit(nogil=True, cache=True)
def _node_radii(verts, centroid, ids, out):  # pragma: no cover - compiled
    """The loop of :func:`node_radii` (padded vertices repeat a vertex: no effect on the largest)."""
    for p in range(len(ids)):
        k = ids[p]
        r = 0.0
        for v in range(verts.shape[1]):
            d0 = verts[k, v, 0] - centroid[k, 0]
            d1 = verts[k, v, 1] - centroid[k, 1]
            d2 = verts[k, v, 2] - centroid[k, 2]
            r = max(r, math.sqrt(d0 * d0 + d1 * d1 + d2 * d2))
        out[p] = r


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
        out[p, 0], out[p, 1], out[p, 2] = kernel_gradient_at(
            y[j, 0] - x[i, 0], y[j, 1] - x[i, 1], y[j, 2] - x[i, 2], nx[i], ny[j])


@njit(nogil=True, cache=True)
def kernel_gradient_at(d0, d1, d2, nx, ny):  # pragma: no cover - compiled
    """One pair of :func:`_kernel_gradient`: ``d = y - x`` and the two unit normals ``(3,)``,
    ``-> (g0, g1, g2)`` (zero where either cosine is not positive)."""
    r2 = max(d0 * d0 + d1 * d1 + d2 * d2, 1e-300)
    a = d0 * nx[0] + d1 * nx[1] + d2 * nx[2]
    b = -(d0 * ny[0] + d1 * ny[1] + d2 * ny[2])
    if not (a > 0 and b > 0):
        return 0.0, 0.0, 0.0
    s1 = 1.0 / (math.pi * r2 * r2)
    s2 = 4.0 * a * b / (math.pi * r2 ** 3)
    return ((nx[0] * b - ny[0] * a) * s1 - s2 * d0, (nx[1] * b - ny[1] * a) * s1 - s2 * d1,
            (nx[2] * b - ny[2] * a) * s1 - s2 * d2)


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
    vis : radiosity.visibility.rays.Visibility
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
