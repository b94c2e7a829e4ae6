"""Volume clustering for hierarchical radiosity (Smits, Arvo and Greenberg 1994; Sillion 1995).

Without clusters the solver links every facing pair of roots, so its first work grows with the
square of the polygon count. With clusters it starts from one link, the root cluster to itself,
and refines links only where the light they carry is large enough to matter.

The cluster hierarchy is a bounding-volume hierarchy over the roots (the meshers' per-surface
pieces): each cluster holds a contiguous run of the roots in tree order, and has two child
clusters, or, at the bottom, its roots (at most :data:`LEAF_SIZE`). The meshers and the element
hierarchy stay per surface: clusters sit above the roots.

An *endpoint* of a cluster link is either a cluster ``c``, encoded as ``-1 - c``, or an element
(a node of the element hierarchy, ``>= 0``). A cluster link carries light between two endpoints
seen from the source's area-weighted centre, with every member's own orientation (the
"oriented" clusters of RenderPark). From source ``X`` (centre ``c_X``) to receiver ``Y``, the
irradiance of a leaf ``y`` under ``Y`` (centroid ``p_y``, normal ``n_y``) is ::

    H_y = V * (S_X . u_y) * max(0, -n_y . u_y) / |p_y - c_X|^2,
    S_X = sum_{x in X facing Y} B_x A_x e_x n_x / pi

with ``u_y`` the unit vector from ``c_X`` to ``p_y`` (``S_X . u`` is the source's radiant
intensity toward ``u`` while its members face that way; ``e``: a member's exposed fraction;
``V``: the link's visible fraction, by shadow rays between points sampled on both endpoints'
members in proportion to area times cosine toward the other). In the last gather every receiving
node down to a radius of :data:`LEAF_FRACTION` of its distance takes its own direction, distance
and cosine, and gives its irradiance to the leaves below; the source is a point, so the error falls
as the source's radius over the distance (``tests/solver/test_clusters.py`` measures it). A link is a few
numbers: the gather evaluates it on the fly in a compiled loop (:func:`_gather`), so its memory does
not depend on how many elements lie under its endpoints.

A link is admissible only when its endpoints are well separated (their centres farther apart
than :data:`SEPARATION` times the sum of their radii). It is accepted when it is admissible and
a bound on the power it carries either way (:meth:`Clusters.transport_bound`: the source's
radiant intensity toward the receiver times the receiver's projected area over the squared
distance, each bounded from per-cluster sums, the members' largest radiosity counted) is at
most the solver's link threshold.
Otherwise the endpoint of larger radius is split: a cluster into its children, an element by
the hierarchy's subdivision (only when it is :data:`ELEMENT_RATIO` times larger than a cluster
with clusters below it: a floor facing a far group of boxes). A pair of two elements leaves the
clusters: the solver's element links take it from there, as without clustering.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numba import njit

from radiosity.geometry import polygons as geo
from radiosity.geometry.bvh import median_split
from radiosity.runtime import resources
from radiosity.solver.gather import node_radii
from radiosity.solver.links import facing

#: a cluster has at most this many roots at the bottom of the tree
LEAF_SIZE = 4
#: two endpoints may share a cluster link only when their centres are farther apart than this
#: times the sum of their radii (the point approximation's relative error is of the order of the
#: ratio: ``tests/solver/test_clusters.py`` measures it)
SEPARATION = 3.0
#: an element facing a cluster is split (rather than the cluster) only when its radius exceeds
#: this times the cluster's (a floor facing a far group of boxes)
ELEMENT_RATIO = 4.0
#: ``clustering = "auto"`` clusters scenes of more than this many roots (the built-in scenes have
#: at most 36: they are solved as before)
AUTO_ROOTS = 100
#: the visible fraction of a link none of whose sampled pairs of points face each other (no
#: evidence either way)
UNKNOWN_VISIBILITY = 0.5
#: bytes per cluster link as stored (the two endpoints and the visible fraction)
LINK_BYTES = 8 + 8 + 8
#: the last gather evaluates a cluster link at each receiving member's descendants down to those
#: whose radius is at most this fraction of their distance from the source's centre (or to the
#: leaves), and pushes their irradiance to the leaves below: the light of a far cluster is smooth
#: at that scale (the point source's irradiance changes by about twice this fraction across such a
#: node), and the evaluations a link needs are bounded by its geometry, not by how finely the
#: receiver is refined (at 0.01 the closed box of ``tests/solver/test_large.py`` comes out as with every
#: leaf evaluated, to 1e-15; at 0.05 its largest error grows from 0.24 % to 1.25 %)
LEAF_FRACTION = 0.01


@dataclass
class ClusterTree:
    """A bounding-volume hierarchy over the roots, as arrays (cluster 0 is the root cluster).

    Attributes
    ----------
    members : (n,) int
        The roots (element-hierarchy nodes) in tree order.
    start, end : (C,) int
        Each cluster's members are ``members[start:end]``.
    left, right : (C,) int
        Child clusters; ``-1`` for a cluster at the bottom (its children are its members).
    center : (C, 3) float
        Area-weighted centroid of the members.
    radius : (C,) float
        Distance from the centre to the farthest corner of the members' bounding box.
    area : (C,) float
        The members' total area.
    """

    members: np.ndarray
    start: np.ndarray
    end: np.ndarray
    left: np.ndarray
    right: np.ndarray
    center: np.ndarray
    radius: np.ndarray
    area: np.ndarray

    def __len__(self):
        return len(self.start)


def build_tree(h, roots, leaf_size=LEAF_SIZE) -> ClusterTree:
    """The cluster hierarchy over ``roots`` of hierarchy ``h``: clusters are split at the median
    of their members' centroids along the axis where the centroids spread most (O(n log n))."""
    roots = np.asarray(roots, dtype=np.int64)
    n = len(roots)
    if n == 0:
        raise ValueError("clustering needs at least one root")
    order, start, end, left, right = median_split(h.centroid[roots], leaf_size)
    members = roots[order]
    a = h.area[members]
    ca = np.concatenate([[0.0], np.cumsum(a)])
    cc = np.concatenate([np.zeros((1, 3)), np.cumsum(a[:, None] * h.centroid[members], axis=0)])
    area = ca[end] - ca[start]
    center = (cc[end] - cc[start]) / np.maximum(area, 1e-300)[:, None]
    # bounding boxes bottom-up (children are made after their parents: higher indices)
    V = h.verts[members]
    lo_m, hi_m = V.min(axis=1), V.max(axis=1)
    C = len(start)
    lo, hi = np.empty((C, 3)), np.empty((C, 3))
    for k in range(C - 1, -1, -1):
        if left[k] < 0:
            lo[k], hi[k] = lo_m[start[k]:end[k]].min(axis=0), hi_m[start[k]:end[k]].max(axis=0)
        else:
            lo[k] = np.minimum(lo[left[k]], lo[right[k]])
            hi[k] = np.maximum(hi[left[k]], hi[right[k]])
    far = np.maximum(np.abs(hi - center), np.abs(center - lo))
    radius = np.linalg.norm(far, axis=1)
    return ClusterTree(members, start, end, left, right, center, radius, area)


def endpoint(c):
    """Endpoint code of clusters ``c``."""
    return -1 - np.asarray(c)


@dataclass
class ClusterLinks:
    """Unordered endpoint pairs linked as clusters (at least one endpoint a cluster); ``born``
    numbers each link in the order the links were added (increasing: :meth:`keep` keeps the
    order), so the gather's terms of the links that stay can be kept."""

    a: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    b: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    vis: np.ndarray = field(default_factory=lambda: np.zeros(0))
    born: np.ndarray = None
    version: int = 0

    FIELDS = ("a", "b", "vis", "born")

    def __post_init__(self):
        if self.born is None:
            self.born = np.arange(len(self.a), dtype=np.int64)
        self._next = int(self.born.max()) + 1 if len(self.born) else 0

    def __len__(self):
        return len(self.a)

    def extend(self, a, b, vis):
        self.a, self.b = np.concatenate([self.a, a]), np.concatenate([self.b, b])
        self.vis = np.concatenate([self.vis, vis])
        self.born = np.concatenate([self.born, np.arange(self._next, self._next + len(a), dtype=np.int64)])
        self._next += len(a)
        self.version += 1

    def keep(self, mask):
        for k in self.FIELDS:
            setattr(self, k, getattr(self, k)[mask])
        self.version += 1

    @property
    def nbytes(self):
        return sum(getattr(self, k).nbytes for k in self.FIELDS)


class Clusters:
    """The cluster tree of a solve, its links, and their part of the gather.

    Parameters
    ----------
    h : Hierarchy
        The solver's element hierarchy (it grows; the tree's members are its roots).
    roots : (n,) int
    """

    def __init__(self, h, roots):
        self.h = h
        self.tree = build_tree(h, roots)
        self.links = ClusterLinks()
        self._radius, self._radius_n = np.zeros(0), 0  # the nodes' radii, for the gather
        self._fans = None  # (h.n, geometry.fan_table of the nodes), for sample()

    # -- endpoints ------------------------------------------------------------------------------
    def _per_endpoint(self, x, of_cluster, of_element):
        """``of_cluster`` (a per-cluster array) at cluster endpoints, ``of_element(nodes)`` at
        element endpoints, ``(m, ...)``."""
        x = np.asarray(x)
        c = x < 0
        out = np.empty((len(x),) + of_cluster.shape[1:])
        out[c] = of_cluster[-1 - x[c]]
        out[~c] = of_element(x[~c])
        return out

    def centers(self, x):
        """``(m, 3)`` centres of endpoints ``x`` (a cluster's area-weighted, an element's centroid)."""
        return self._per_endpoint(x, self.tree.center, lambda e: self.h.centroid[e])

    def radii(self, x):
        """``(m,)`` radii of endpoints ``x``."""
        return self._per_endpoint(x, self.tree.radius, lambda e: node_radii(self.h, e))

    def areas(self, x):
        """``(m,)`` areas of endpoints ``x``."""
        return self._per_endpoint(x, self.tree.area, lambda e: self.h.area[e])

    def members(self, x):
        """Members of endpoints: ``(rep, node)``, ``rep`` the position in ``x`` (a cluster's
        members are its roots, an element is its own member)."""
        x = np.asarray(x)
        t = self.tree
        c = x < 0
        k = np.where(c, -1 - x, 0)
        cnt = np.where(c, t.end[k] - t.start[k], 1)
        rep = np.repeat(np.arange(len(x)), cnt)
        off = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        node = np.where(c[rep], t.members[np.minimum(t.start[k][rep] + off, len(t.members) - 1)], x[rep])
        return rep, node

    def power(self, x, weight):
        """Sum over each endpoint's members of ``weight`` (a per-node array, ``(N,)`` or
        ``(N, k)``), ``(m,)`` or ``(m, k)``."""
        x = np.asarray(x)
        t = self.tree
        w = np.asarray(weight)
        cs = np.concatenate([np.zeros((1,) + w.shape[1:]), np.cumsum(w[t.members], axis=0)])
        out = np.empty((len(x),) + w.shape[1:])
        c = x < 0
        k = -1 - x[c]
        out[c] = cs[t.end[k]] - cs[t.start[k]]
        out[~c] = w[x[~c]]
        return out

    def cluster_children(self, x):
        """Children of cluster endpoints ``x``: ``(rep, child endpoint)`` (two clusters, or the
        roots of a cluster at the bottom)."""
        t = self.tree
        k = -1 - np.asarray(x)
        inner = t.left[k] >= 0
        rep_i = np.repeat(np.nonzero(inner)[0], 2)
        kids_i = np.stack([-1 - t.left[k[inner]], -1 - t.right[k[inner]]], axis=1).ravel()
        leaf = np.nonzero(~inner)[0]
        cnt = t.end[k[leaf]] - t.start[k[leaf]]
        rep_l = np.repeat(leaf, cnt)
        off = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        kids_l = t.members[t.start[k[leaf]][np.repeat(np.arange(len(leaf)), cnt)] + off]
        return np.concatenate([rep_i, rep_l]), np.concatenate([kids_i, kids_l])

    def self_pairs(self, x):
        """Pairs of children of each cluster endpoint in ``x`` linked to itself: every unordered
        pair of children, and each child cluster with itself (an element has no self-link)."""
        rep, kid = self.cluster_children(x)
        out_a, out_b = [], []
        order = np.argsort(rep, kind="stable")
        kid, rep = kid[order], rep[order]
        bounds = np.r_[0, np.nonzero(np.diff(rep))[0] + 1, len(rep)] if len(rep) else np.zeros(1, np.int64)
        for s, e in zip(bounds[:-1], bounds[1:]):
            k = kid[s:e]
            ia, ib = np.triu_indices(len(k))
            keep = (ia != ib) | (k[ia] < 0)
            out_a.append(k[ia[keep]])
            out_b.append(k[ib[keep]])
        if not out_a:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        return np.concatenate(out_a), np.concatenate(out_b)

    # -- visibility -----------------------------------------------------------------------------
    def sample(self, x, toward, R, rng):
        """``R`` points on each endpoint's members and their normals, ``(m, R, 3)`` each: members
        drawn in proportion to their area times their cosine toward ``toward`` ``(m, 3)`` (the
        other endpoint's centre: the members that carry the link's light), a point uniform on
        each; by area where no member faces it."""
        h = self.h
        x = np.asarray(x)
        m = len(x)
        rep, node = self.members(x)
        c = np.maximum(0.0, np.einsum("mk,mk->m", h.normal[node], toward[rep] - h.centroid[node]))
        w = h.area[node] * c
        tot = np.bincount(rep, weights=w, minlength=m)
        w = np.where(tot[rep] > 0, w, h.area[node])  # nothing faces: by area
        cw = np.cumsum(w)
        cnt = np.bincount(rep, minlength=m)
        first = np.cumsum(cnt) - cnt
        lo = np.where(first > 0, cw[np.maximum(first - 1, 0)], 0.0)
        hi = cw[first + cnt - 1]
        u = rng.permuted(geo.stratified_samples(m, R, rng)[..., 0] % 1.0, axis=1)
        pos = np.searchsorted(cw, lo[:, None] + u * (hi - lo)[:, None], side="right")
        pos = np.clip(pos, first[:, None], (first + cnt - 1)[:, None])
        flat = node[pos].ravel()
        if self._fans is None or self._fans[0] != h.n:  # the nodes' fans, kept while no node is added
            self._fans = (h.n, geo.fan_table(h.verts[: h.n]))
        pts = geo.sample_fans(self._fans[1], flat, rng.random((len(flat), 1, 2)))[:, 0]
        return pts.reshape(m, R, 3), h.normal[flat].reshape(m, R, 3)

    def visibility(self, a, b, vis_tracer, R, rng, offset):
        """Visible fractions of endpoint pairs ``(a, b)`` by ``R`` shadow rays each, between points
        whose surfaces face each other (:data:`UNKNOWN_VISIBILITY` where no sampled pair does)."""
        out = np.empty(len(a))
        step = 1 << 15
        for s in range(0, len(a), step):
            aa, bb = a[s:s + step], b[s:s + step]
            x, nx = self.sample(aa, self.centers(bb), R, rng)
            y, ny = self.sample(bb, self.centers(aa), R, rng)
            d = y - x
            ok = (np.einsum("mrk,mrk->mr", d, nx) > 0) & (np.einsum("mrk,mrk->mr", d, ny) < 0)
            occ = np.ones(ok.shape, dtype=bool)
            if ok.any():
                occ[ok] = vis_tracer.occluded((x + offset * nx)[ok], (y + offset * ny)[ok])
            nok = ok.sum(axis=1)
            out[s:s + step] = np.where(nok > 0, (ok & ~occ).sum(axis=1) / np.maximum(nok, 1), UNKNOWN_VISIBILITY)
        return out

    # -- refinement -----------------------------------------------------------------------------
    def admissible(self, a, b):
        """Whether endpoints are apart enough to be linked as points, ``(m,) bool``, and their
        centre distances ``(m,)``."""
        d = np.linalg.norm(self.centers(a) - self.centers(b), axis=1)
        return (a != b) & (d > SEPARATION * (self.radii(a) + self.radii(b))), d

    def transport_bound(self, a, b, d, weight):
        """A bound on the power a link carries either way, ``(m,)``, seen from the endpoints'
        centres ``d`` apart along ``u``: ``max(I_a(u) G_b(-u), I_b(-u) G_a(u)) / d^2``.

        ``I(u) = sum_x w_x max(0, n_x . u) / pi`` is the radiant intensity with ``w`` = ``weight``
        (largest radiosity times exposed area, per node) and ``G(u) = sum_y A_y max(0, n_y . u)``
        the projected area; by Cauchy and Schwarz ``sum_x w_x |n_x . u| <= sqrt(P u^T M u)`` with
        ``P = sum w`` and ``M = sum w n n^T``, so both need only per-cluster sums (exact for an
        element)."""
        h = self.h
        N = h.n
        nn = (h.normal[:N, :, None] * h.normal[:N, None, :]).reshape(N, 9)
        ca, cb = self.centers(a), self.centers(b)
        u = (cb - ca) / np.maximum(d, 1e-300)[:, None]

        def side(x, w):
            s = self.power(x, np.concatenate([w[:, None], w[:, None] * nn], axis=1))
            q = np.einsum("mi,mij,mj->m", u, s[:, 1:].reshape(-1, 3, 3), u)
            return np.sqrt(np.maximum(s[:, 0] * q, 0.0))

        area = h.area[:N]
        ia, ib = side(a, weight) / math.pi, side(b, weight) / math.pi
        ga, gb = side(a, area), side(b, area)
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):  # a self-link is at distance 0: infinite
            return np.maximum(ia * gb, ib * ga) / (d * d)

    def facing(self, a, b):
        """Pairs that can exchange light: an element endpoint must have the other endpoint's
        bounding sphere partly in front of it."""
        h = self.h
        ok = np.ones(len(a), dtype=bool)
        ca, cb = self.centers(a), self.centers(b)
        ra, rb = self.radii(a), self.radii(b)
        ea, eb = a >= 0, b >= 0
        ok[ea] &= np.einsum("mk,mk->m", cb[ea] - ca[ea], h.normal[a[ea]]) + rb[ea] > 0
        ok[eb] &= np.einsum("mk,mk->m", ca[eb] - cb[eb], h.normal[b[eb]]) + ra[eb] > 0
        return ok

    def split(self, a, b, can_split_element):
        """Children pairs of endpoint pairs that fail: self-links into their children's pairs,
        others by splitting the endpoint of larger radius, an element's radius counted divided by
        :data:`ELEMENT_RATIO` (an element only when ``can_split_element`` says so for it; it is
        subdivided when it has no children yet)."""
        h = self.h
        selfp = a == b
        pa, pb = self.self_pairs(a[selfp])
        a, b = a[~selfp], b[~selfp]
        ra, rb = self.radii(a), self.radii(b)
        ca, cb = a < 0, b < 0
        # an element is split only when it is much larger than the cluster it faces and that
        # cluster has clusters below it: otherwise the cluster goes down to its roots, and the
        # element links refine the element (as without clustering)
        t = self.tree
        inner_a = ca & (t.left[np.where(ca, -1 - a, 0)] >= 0)
        inner_b = cb & (t.left[np.where(cb, -1 - b, 0)] >= 0)
        # (against an element, a cluster at the bottom counts as infinitely large)
        ra = np.where(ca, np.where(inner_a | cb, ra, np.inf), ra / ELEMENT_RATIO)
        rb = np.where(cb, np.where(inner_b | ca, rb, np.inf), rb / ELEMENT_RATIO)
        oka = ca | can_split_element(np.maximum(a, 0))
        okb = cb | can_split_element(np.maximum(b, 0))
        pick_a = np.where(ra >= rb, oka, oka & ~okb)
        pick_b = ~pick_a & okb  # one of the two is a cluster: every pair is split
        outs_a, outs_b = [pa], [pb]
        for pick, this, other in ((pick_a, a, b), (pick_b, b, a)):
            x, y = this[pick], other[pick]
            cl = x < 0
            if cl.any():
                rep, kid = self.cluster_children(x[cl])
                outs_a.append(kid)
                outs_b.append(y[cl][rep])
            el = ~cl
            if el.any():
                h.subdivide(x[el])
                rep, kid = h.children(x[el])
                outs_a.append(kid)
                outs_b.append(y[el][rep])
        return np.concatenate(outs_a), np.concatenate(outs_b)

    # -- the gather -----------------------------------------------------------------------------
    def _gather_args(self, exposure, per_leaf):
        """The arrays :func:`_gather` reads: the directed links, the tree, the nodes' geometry."""
        h, t, lk = self.h, self.tree, self.links
        N = h.n
        if self._radius_n != N:  # the nodes' radii, extended as the hierarchy grows
            old = self._radius
            self._radius = np.concatenate([old, node_radii(h, np.arange(len(old), N))])
            self._radius_n = N
        coef = h.area[:N] * np.asarray(exposure, dtype=float)[:N] / math.pi
        return (np.concatenate([lk.a, lk.b]), np.concatenate([lk.b, lk.a]), np.concatenate([lk.vis, lk.vis]),
                t.members, t.start, t.end, t.center, h.centroid[:N], h.normal[:N], coef, self._radius,
                h.n_children[:N], h.first_child[:N], LEAF_FRACTION if per_leaf else 0.0)

    def operator(self, exposure, per_leaf=True):
        """The cluster links' part of the gather: ``f(x) -> (L, 3)``, the irradiance at the
        hierarchy's leaves (in the order of ``h.leaves``) from node radiosities ``x (N, 3)``; with
        the bytes it holds.

        Each link is evaluated on the fly by a compiled loop (:func:`_gather`), so its memory is the
        links' own arrays and one irradiance per node, whatever the scene's layout. ``per_leaf``: a
        receiving member's descendants small against their distance from the source
        (:data:`LEAF_FRACTION`) take their own direction, distance and cosine (the last gather and
        the display); else the member's centroid stands for its descendants (the solves before the
        last). Either way each node's irradiance goes to the leaves below it (the push)."""
        h = self.h
        args = self._gather_args(exposure, per_leaf)
        leaves = h.leaves
        rows, anc = h.ancestors(leaves)
        push = sp.csr_matrix((np.ones(len(rows)), (rows, anc)), shape=(len(leaves), h.n))
        K = len(args[0])
        bounds = np.linspace(0, K, GATHER_CHUNKS + 1).astype(np.int64)

        def apply(x):
            x = np.ascontiguousarray(x, dtype=float)
            outs = [np.zeros((h.n, x.shape[1])) for _ in range(GATHER_CHUNKS)]

            def run(c):
                _gather(*args, x, bounds[c], bounds[c + 1], outs[c])

            with ThreadPoolExecutor(max_workers=min(GATHER_CHUNKS, len(os.sched_getaffinity(0)))) as pool:
                list(pool.map(run, range(GATHER_CHUNKS)))
            return push @ sum(outs)  # chunks summed in their order: the same result on any machine

        nbytes = sum(a.nbytes for a in args if isinstance(a, np.ndarray))
        nbytes += push.data.nbytes + push.indices.nbytes + push.indptr.nbytes
        return apply, nbytes

    def gather_rows(self, exposure, per_leaf=True):
        """How many (directed link, receiving node) pairs one gather evaluates."""
        args = self._gather_args(exposure, per_leaf)
        x = np.zeros((self.h.n, 1))
        return int(_gather(*args, x, 0, len(args[0]), np.zeros((self.h.n, 1))))


#: the gather's links go in this many chunks, each with its own output, run on threads
GATHER_CHUNKS = 4


@njit(nogil=True, cache=True)
def _gather(src, rcv, vis, members, start, end, center, centroid, normal, coef, radius, n_children, first_child,
            fraction, x, k0, k1, out):  # pragma: no cover - compiled
    """The irradiance of directed links ``k0 .. k1`` at their receiving nodes, added to ``out``
    ``(N, ch)``; returns the pairs evaluated.

    From source ``X`` (centre ``c_X``) the link's vector is ``S = sum coef_m n_m x_m`` over the
    members facing the receiver's centre; each receiving node ``y`` (a member, or with ``fraction``
    its descendants down to a radius of ``fraction`` times their distance from ``c_X``) takes
    ``vis (S . u) max(0, -n_y . u) / |u|^3``, ``u = p_y - c_X`` (the module's formula)."""
    ch = x.shape[1]
    S = np.zeros((3, ch))
    stack = np.empty(4096, np.int64)
    rows = 0
    for k in range(k0, k1):
        v = vis[k]
        if v == 0.0:
            continue
        a, b = src[k], rcv[k]
        ca = center[-1 - a] if a < 0 else centroid[a]
        cb = center[-1 - b] if b < 0 else centroid[b]
        S[:] = 0.0
        lo, hi = (start[-1 - a], end[-1 - a]) if a < 0 else (0, 1)
        for q in range(lo, hi):
            m = members[q] if a < 0 else a
            f = normal[m, 0] * (cb[0] - centroid[m, 0]) + normal[m, 1] * (cb[1] - centroid[m, 1]) \
                + normal[m, 2] * (cb[2] - centroid[m, 2])
            if f > 0.0:
                for d in range(3):
                    w = coef[m] * normal[m, d]
                    for c in range(ch):
                        S[d, c] += w * x[m, c]
        lo, hi = (start[-1 - b], end[-1 - b]) if b < 0 else (0, 1)
        for q in range(lo, hi):
            stack[0] = members[q] if b < 0 else b
            top = 1
            while top > 0:
                top -= 1
                y = stack[top]
                u0, u1, u2 = centroid[y, 0] - ca[0], centroid[y, 1] - ca[1], centroid[y, 2] - ca[2]
                d2 = max(u0 * u0 + u1 * u1 + u2 * u2, 1e-300)
                dist = math.sqrt(d2)
                nc = n_children[y]
                if fraction > 0.0 and nc > 0 and radius[y] > fraction * dist and top + nc <= len(stack):
                    for j in range(nc):
                        stack[top] = first_child[y] + j
                        top += 1
                    continue
                cos = -(normal[y, 0] * u0 + normal[y, 1] * u1 + normal[y, 2] * u2) / dist
                rows += 1
                if cos <= 0.0:
                    continue
                w = v * cos / (d2 * dist)
                for c in range(ch):
                    out[y, c] += w * (u0 * S[0, c] + u1 * S[1, c] + u2 * S[2, c])
    return rows


# -- the solver's use of the clusters (``s``: a :class:`radiosity.solver.state.SolverState`) ------------------


def start(s):
    """The cluster tree over the roots, and its refinement from the root cluster's self-link:
    ``-> (i, j)``, the element pairs it hands to the element links."""
    s.clusters = Clusters(s.h, s.h.roots)
    root = np.array([endpoint(0)], dtype=np.int64)
    i, j = refine(s, root, root)
    # in the order of the unclustered solve's initial pairs (the shadow rays follow the order)
    i, j = np.minimum(i, j), np.maximum(i, j)
    order = np.lexsort((j, i))
    return i[order], j[order]


def node_weight(s):
    """Per node, its largest radiosity times its exposed area, ``(N,)`` (the cluster oracle's
    power bound)."""
    s.extend_B()
    h = s.h
    return s.B.max(axis=1) * h.area[: h.n] * s.node_exposure()


def refine(s, a, b):
    """Refine endpoint pairs (:mod:`radiosity.solver.clusters`) until each is a cluster link or a
    pair of elements; the cluster links' visibility is measured by shadow rays.

    Returns
    -------
    i, j : (m,) int
        The facing element pairs, for the solver's element links.
    """
    cl, h = s.clusters, s.h
    out_i, out_j, acc_a, acc_b = [], [], [], []
    while len(a):
        resources.check_refinement(s.scene, f"round {s.round}, clusters", len(cl.links), len(a), 0,
                                   resources.BYTES_PER_CLUSTER_CANDIDATE)
        el = (a >= 0) & (b >= 0)
        if el.any():
            i, j = a[el], b[el]
            m = facing(h, i, j)
            out_i.append(i[m])
            out_j.append(j[m])
            a, b = a[~el], b[~el]
        keep = cl.facing(a, b)
        a, b = a[keep], b[keep]
        if not len(a):
            break
        ok, d = cl.admissible(a, b)
        acc = ok & (cl.transport_bound(a, b, d, node_weight(s)) <= s.bf_abs)
        acc_a.append(a[acc])
        acc_b.append(b[acc])
        a, b = cl.split(a[~acc], b[~acc], s.can_split)
    a, b = np.concatenate(acc_a + [np.zeros(0, np.int64)]), np.concatenate(acc_b + [np.zeros(0, np.int64)])
    if len(a):
        rng = np.random.default_rng([s.opt.seed, 0xC1, s.round, s.evaluated])
        vis = cl.visibility(a, b, s.vis, s.opt.rays_per_link, rng, s.offset)
        s.evaluated += len(a)
        cl.links.extend(a, b, vis)
    z = np.zeros(0, np.int64)
    return np.concatenate(out_i + [z]), np.concatenate(out_j + [z])


def recheck(s):
    """Multigridding of solver ``s``'s cluster links: re-test them with the current radiosities
    and the measured visibility (a fully hidden link as partly visible, as the element oracle
    does), refine the failures; ``-> (i, j, failed)``, the element pairs left for the element
    links and the count of links that failed."""
    cl, lk = s.clusters, s.clusters.links
    _, d = cl.admissible(lk.a, lk.b)
    v = np.maximum(lk.vis, 1.0 / (s.opt.rays_per_link + 2))
    bad = cl.transport_bound(lk.a, lk.b, d, node_weight(s)) * v > s.bf_abs
    if not bad.any():
        z = np.zeros(0, np.int64)
        return z, z, 0
    a, b = lk.a[bad], lk.b[bad]
    lk.keep(~bad)
    i, j = refine(s, *cl.split(a, b, s.can_split))
    return i, j, int(bad.sum())
