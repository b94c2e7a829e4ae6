"""Links split between quadratic fits over nodes and pairs at the leaves.

The links' part of the radiosity at points (:class:`radiosity.solver.points.PointValues`), where
the solver's leaf gather left no pairs, is ``sum F(x -> j) V_aj B'_j`` over the links ``(a, j)``
on a point's leaf and its ancestors. A link near its receiver (a wall's whole root linked to a
box standing on it) would be evaluated again at every point below the receiver. Instead
(:class:`LinkSplit`) each link is pushed down its receiver's subtree, carrying its visibility,
until each part is either

* a node with children whose radius is at most :data:`FIT_RATIO` of its distance from the
  source less both radii (:func:`fit_kind`): there the part is summed at the node's
  :func:`fit_samples` and fitted by a quadratic in the node's plane (:func:`quadratic_basis`,
  least squares); a point adds the fits of its leaf's ancestors (:meth:`LinkSplit.fitted`);
* or a leaf, whose points gather it in a compiled loop that pushes each source down from the
  point itself (:meth:`LinkSplit.gather`), listing the parts whose visibility the caller
  measures again.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from radiosity.elements.formfactor import clip_to_plane, contour

#: in the links' part at points without the leaf gather's pairs, a link's part on a node whose radius
#: is at most this fraction of its distance from the link's source (less both radii) is evaluated at
#: the node's sample points (corners, edge midpoints, centroid) and fitted by a quadratic over the
#: node, instead of at every point below it (:class:`LinkSplit`)
FIT_RATIO = 0.0625
#: far links' sample-point pairs evaluated at once (each pair holds its ``2 V + 1`` values)
FIT_BLOCK = 1 << 16
#: links pushed down their receivers' subtrees at once (:class:`LinkSplit`)
LINK_BLOCK = 1 << 16

#: pairs per form-factor block evaluated on one thread
BLOCK = 1 << 15


def fit_samples(h, ids):
    """Sample points of nodes for a quadratic fit over each: its corners, its edges' midpoints and
    its centroid, ``-> (m, 2 V + 1, 3) points, (m, 2 V + 1) weights`` (``V``: the hierarchy's
    vertex width; a node of fewer vertices has its unused slots at its centroid with weight 0)."""
    ids = np.asarray(ids, dtype=np.int64)
    P = h.verts[ids]  # (m, V, 3)
    m, V = P.shape[:2]
    k = h.nverts[ids]
    used = np.arange(V)[None, :] < k[:, None]  # (m, V)
    nxt = (np.arange(V)[None, :] + 1) % np.maximum(k, 1)[:, None]
    mids = 0.5 * (P + P[np.arange(m)[:, None], nxt])
    cen = h.centroid[ids]
    P = np.where(used[..., None], P, cen[:, None, :])
    mids = np.where(used[..., None], mids, cen[:, None, :])
    pts = np.concatenate([P, mids, cen[:, None, :]], axis=1)
    w = np.concatenate([used, used, np.ones((m, 1), dtype=bool)], axis=1).astype(float)
    return pts, w


def quadratic_basis(h, ids, x, radii):
    """The basis ``1, u, v, u^2, u v, v^2`` of points ``x`` (``(k, 3)``) in the planes of nodes
    ``ids`` (``(k,)``): ``u, v`` along each node's first edge and across it, from its centroid, in
    units of its radius (``radii``: per node, :func:`radiosity.solver.gather.node_radii`), ``-> (k, 6)``."""
    ids = np.asarray(ids, dtype=np.int64)
    n = h.normal[ids]
    e = h.verts[ids, 1] - h.verts[ids, 0]
    e -= n * np.einsum("ka,ka->k", e, n)[:, None]
    e /= np.maximum(np.linalg.norm(e, axis=1, keepdims=True), 1e-300)
    f = np.cross(n, e)
    d = (np.asarray(x, dtype=float) - h.centroid[ids]) / np.maximum(radii[ids], 1e-300)[:, None]
    u, v = np.einsum("ka,ka->k", d, e), np.einsum("ka,ka->k", d, f)
    return np.stack([np.ones_like(u), u, v, u * u, u * v, v * v], axis=1)


def fit_kind(cen, radii, nch, r, c, ratio, tau):
    """Per pair ``(receiver node r, source node c)`` of :class:`LinkSplit`, ``(k,)`` int: 0 where
    the receiver has children and its radius is at most ``ratio`` times its distance from the
    source less both radii, with the source never pushed down from any point of it (``tau``:
    :func:`radiosity.solver.gather.expand_sources`); else 1 at a leaf and 2 (push down the receiver)."""
    return _fit_kind(cen, radii, nch, np.asarray(r, dtype=np.int64), np.asarray(c, dtype=np.int64), float(ratio),
                     float(tau))


@njit(nogil=True, cache=True)
def _fit_kind(cen, radii, nch, r, c, ratio, tau):  # pragma: no cover - compiled
    out = np.empty(len(r), dtype=np.int8)
    for p in range(len(r)):
        i, j = r[p], c[p]
        d0, d1, d2 = cen[i, 0] - cen[j, 0], cen[i, 1] - cen[j, 1], cen[i, 2] - cen[j, 2]
        d = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        ri, rj = radii[i], radii[j]
        far = ri <= ratio * (d - ri - rj) and (tau <= 0 or nch[j] <= 0 or rj <= tau * (d - ri))
        out[p] = 0 if (far and nch[i] > 0) else (1 if nch[i] <= 0 else 2)
    return out


@njit(nogil=True, cache=True)
def _point_gather(x, nrm, lf, pairs, tree, polys, nv, w, tau, defer, out, rp, rs, rf,
                  rv):  # pragma: no cover - compiled
    """Each point ``p`` (``x[p]``, normal ``nrm[p]``, leaf ``lf[p]``) gathers its leaf's pairs
    (``pairs``: CSR ``indptr, src, vis`` by node), each source pushed down while its radius exceeds
    ``tau`` times its distance from the point (as :func:`radiosity.solver.gather.expand_sources`
    does, depth first; ``tree``: the nodes' ``centroid, radius, n_children, first_child``):
    ``out[p] += F V w`` (``w``: ``(N, 3)``, the sources' exposed fraction times ``B'``). With
    ``defer``, a pushed-down part of a partly visible pair is not gathered but listed in ``rp, rs``
    (point and part: its visibility is measured again from the point), with its form factor from
    the point in ``rf`` and its pair's visibility in ``rv``. Returns the listed parts' number (past
    the lists' length only counted)."""
    indptr, src, vis = pairs
    cen, R, nch, first = tree
    buf = np.empty((polys.shape[1] + 1, 3))
    stack = np.empty(4096, dtype=np.int64)
    nred = 0
    for p in range(len(x)):
        l = lf[p]
        px, py, pz = x[p, 0], x[p, 1], x[p, 2]
        nx, ny, nz = nrm[p, 0], nrm[p, 1], nrm[p, 2]
        for k in range(indptr[l], indptr[l + 1]):
            v = vis[k]
            stack[0] = src[k]
            top = 1
            while top > 0:
                top -= 1
                j = stack[top]
                if tau > 0 and nch[j] > 0:
                    dx, dy, dz = px - cen[j, 0], py - cen[j, 1], pz - cen[j, 2]
                    if R[j] > tau * max(math.sqrt(dx * dx + dy * dy + dz * dz), 1e-300):
                        if top + nch[j] > len(stack):
                            stack = np.concatenate((stack, np.empty(len(stack) + nch[j], dtype=np.int64)))
                        for c in range(nch[j]):
                            stack[top] = first[j] + c
                            top += 1
                        continue
                cnt = clip_to_plane(polys[j], nv[j], px, py, pz, nx, ny, nz, buf)
                if defer and j != src[k] and 0.0 < v < 1.0:
                    if nred < len(rp):
                        rp[nred], rs[nred] = p, j
                        rf[nred], rv[nred] = contour(buf, cnt, px, py, pz, nx, ny, nz), v
                    nred += 1
                    continue
                f = contour(buf, cnt, px, py, pz, nx, ny, nz) * v
                if f > 0.0:
                    for c in range(3):
                        out[p, c] += f * w[j, c]
    return nred


class LinkSplit:
    """The links of a hierarchy split between fits over nodes and pairs at the leaves.

    Parameters
    ----------
    h : Hierarchy
    R : (N, N) sparse
        Each receiver's visibility of each source (directed links; ``1e-300`` keeps a fully
        hidden link).
    radii : (N,) float
        The nodes' radii (:func:`radiosity.solver.gather.node_radii`).
    weight : (N, 3) float
        Per source, its exposed fraction times the radiosity it sends (``B'``).
    tau : float
        Sources pushed down from a point while their radius exceeds ``tau`` times their distance.
    counts : (N,) int
        The nodes' vertex counts.
    pool : concurrent.futures.Executor
        Runs the fitted parts' loops, on ``threads`` of its threads.

    Attributes
    ----------
    coef : (N, 6, 3) float
        Per node, its fitted quadratic (zero where no part is fitted on it).
    leaf_pairs : (indptr (N + 1,), source (k,) int32, visibility (k,) float)
        The parts that reached the leaves, in rows by node.
    fit_nodes, fit_pairs, leaf_pair_count : int
    """

    def __init__(self, h, R, radii, weight, tau, counts, pool, threads=1):
        self.h, self.radii, self.weight, self.tau, self.counts = h, radii, weight, float(tau), counts
        self.fit_pairs = 0
        self._cap = 1 << 16  # the gather's list length (LinkSplit.gather)
        N = h.n
        R = R.tocoo()
        cen = np.ascontiguousarray(h.centroid[:N], dtype=np.float64)
        nch = np.asarray(h.n_children[:N], dtype=np.int64)
        #: the nodes' arrays of the compiled gather
        self._tree = (cen, radii, nch, np.asarray(h.first_child[:N], dtype=np.int64))
        self.weight = np.ascontiguousarray(weight, dtype=np.float64)
        self._polys = np.ascontiguousarray(h.verts[:N], dtype=np.float64)
        S = np.zeros((N, 2 * h.verts.shape[1] + 1, 3))
        fitted = np.zeros(N, dtype=bool)
        pts_all, wt_all = None, None
        leaf_r, leaf_s, leaf_v = [np.zeros(0, np.int32)], [np.zeros(0, np.int32)], [np.zeros(0)]  # none: no links
        for a0 in range(0, R.nnz, LINK_BLOCK):
            # the links in blocks: the parts of one block in flight at a time
            sl = slice(a0, a0 + LINK_BLOCK)
            r, c, v = R.row[sl].astype(np.int64), R.col[sl].astype(np.int64), R.data[sl]
            while len(r):
                kind = fit_kind(cen, self.radii, nch, r, c, FIT_RATIO, self.tau)
                at = (kind == 1) & (v > 1e-200)  # fully hidden links contribute nothing
                leaf_r.append(r[at].astype(np.int32))
                leaf_s.append(c[at].astype(np.int32))
                leaf_v.append(np.minimum(v[at], 1.0))
                fk = np.flatnonzero(kind == 0)
                if len(fk):
                    if pts_all is None:
                        inner = np.flatnonzero(nch > 0)
                        pts_all, wt_all = np.zeros((N, S.shape[1], 3)), np.zeros((N, S.shape[1]))
                        for b0 in range(0, len(inner), FIT_BLOCK):  # the samples' temporaries bounded
                            blk = inner[b0:b0 + FIT_BLOCK]
                            pts_all[blk], wt_all[blk] = fit_samples(h, blk)
                        pts_all, wt_all = np.ascontiguousarray(pts_all), np.ascontiguousarray(wt_all)
                    self._fit_pairs(pts_all, wt_all, r[fk], c[fk], v[fk], S, pool, threads)
                    fitted[r[fk]] = True
                d = kind == 2
                rep, kids = h.children(r[d])
                r, c, v = kids, c[d][rep], v[d][rep]
        self.coef = np.zeros((N, 6, 3))
        ids = np.flatnonzero(fitted)
        for a in range(0, len(ids), 1 << 14):
            blk = ids[a:a + (1 << 14)]
            q = S.shape[1]
            A = quadratic_basis(h, np.repeat(blk, q), pts_all[blk].reshape(-1, 3), self.radii).reshape(len(blk), q, 6)
            wt = wt_all[blk][..., None]
            self.coef[blk] = np.linalg.pinv(A * wt) @ (S[blk] * wt)
        lr, ls, lv = (np.concatenate(x) for x in (leaf_r, leaf_s, leaf_v))
        del leaf_r, leaf_s, leaf_v
        order = np.argsort(lr, kind="stable")
        self.leaf_pairs = (np.searchsorted(lr[order], np.arange(N + 1)), ls[order], lv[order])
        self.fit_nodes, self.leaf_pair_count = int(len(ids)), int(len(lr))

    def _fit_pairs(self, pts, wts, r, c, v, S, pool, threads):
        """Add the parts of pairs ``(node r, source c, visibility v)`` at their nodes' samples
        ``pts`` (``(N, q, 3)``, weights ``wts`` ``(N, q)``: a sample of weight 0 is not evaluated)
        to ``S`` (``(N, q, 3)``): a compiled loop (:func:`_fit_gather`) on ``threads`` of ``pool``,
        the pairs sorted by node and cut between nodes, so that each thread adds to its own rows."""
        normals = np.ascontiguousarray(self.h.normal, dtype=np.float64)
        for a0 in range(0, len(r), FIT_BLOCK):
            # in blocks of pairs (the sorted copies of one block in memory at a time)
            rr = r[a0:a0 + FIT_BLOCK]
            order = np.argsort(rr, kind="stable")
            rr, cc, ww = rr[order], c[a0:a0 + FIT_BLOCK][order], np.clip(v[a0:a0 + FIT_BLOCK][order], 0.0, 1.0)
            cuts = np.searchsorted(rr, rr[np.linspace(0, len(rr), threads + 1).astype(np.int64)[1:-1]])
            bounds = np.unique(np.concatenate([[0], cuts, [len(rr)]]))

            def run(a, b, rr=rr, cc=cc, ww=ww):
                _fit_gather(pts, wts, normals, rr[a:b], cc[a:b], ww[a:b], self._polys, self.counts, self.weight, S)

            list(pool.map(run, bounds[:-1], bounds[1:]))
        self.fit_pairs += len(r)

    def fitted(self, points, leaves):
        """The fits of each point's leaf's ancestors at the points, ``(n, 3)``."""
        h = self.h
        rows, anc = h.ancestors(leaves)
        out = np.zeros((len(points), 3))
        k = self.coef[anc].any(axis=(1, 2))
        if k.any():
            phi = quadratic_basis(h, anc[k], points[rows[k]], self.radii)
            val = np.einsum("kb,kbc->kc", phi, self.coef[anc[k]])
            for c in range(3):
                out[:, c] = np.bincount(rows[k], weights=val[:, c], minlength=len(points))
        return out

    def gather(self, points, normals, leaves, defer):
        """Each point's gather of its leaf's pairs (:func:`_point_gather`), ``-> (out (n, 3),
        rp (k,), rs (k,), rf (k,), rv (k,))``: with ``defer``, the pushed-down parts of partly
        visible pairs are left out and listed instead (point, part, its form factor from the point,
        its pair's visibility), for their visibility to be measured again from the point. The
        lists' length is the most any call has needed so far (a call that needs more runs again)."""
        out = np.zeros((len(points), 3))
        while True:
            cap = self._cap
            rp, rs = np.empty(cap, np.int64), np.empty(cap, np.int64)
            rf, rv = np.empty(cap), np.empty(cap)
            out[:] = 0.0
            n = _point_gather(np.ascontiguousarray(points, dtype=np.float64), np.ascontiguousarray(normals),
                              np.asarray(leaves, dtype=np.int64), self.leaf_pairs, self._tree, self._polys,
                              self.counts, self.weight, self.tau, bool(defer), out, rp, rs, rf, rv)
            if n <= cap:
                return out, rp[:n], rs[:n], rf[:n], rv[:n]
            self._cap = max(self._cap, n)


@njit(nogil=True, cache=True)
def _fit_gather(pts, wts, normals, r, c, w, polys, nv, weight, S):  # pragma: no cover - compiled
    """The loop of :meth:`LinkSplit._fit_pairs`: pair ``p``'s source ``polys[c[p]]`` clipped to the
    tangent plane of node ``r[p]`` at its first sample, then Lambert's contour sum at each sample
    ``a`` of weight above 0, ``S[r, a] += F w weight[c]``."""
    buf = np.empty((polys.shape[1] + 1, 3))
    q = pts.shape[1]
    for p in range(len(r)):
        i, j = r[p], c[p]
        nx, ny, nz = normals[i, 0], normals[i, 1], normals[i, 2]
        cnt = clip_to_plane(polys[j], nv[j], pts[i, 0, 0], pts[i, 0, 1], pts[i, 0, 2], nx, ny, nz, buf)
        if cnt < 3:
            continue
        for a in range(q):
            if wts[i, a] <= 0.0:
                continue
            f = contour(buf, cnt, pts[i, a, 0], pts[i, a, 1], pts[i, a, 2], nx, ny, nz) * w[p]
            if f > 0.0:
                for ch in range(3):
                    S[i, a, ch] += f * weight[j, ch]
