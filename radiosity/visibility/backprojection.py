"""Exact direct illumination at points, by backprojection.

:func:`direct_irradiance`: at a point ``x`` with normal ``n``, the visible part of each emitter
is the emitter less the projections, from ``x`` onto the emitter's plane, of every polygon
between (backprojection; polygon algebra with manifold3d's ``CrossSection`` in the emitter's
unit frame as in :mod:`radiosity.visibility.shadows`), cut by ``x``'s tangent plane; Lambert's contour
formula (:mod:`radiosity.elements.formfactor`) over its contours (holes negative) gives the exact
point-to-area form factor. The reconstruction's exact direct lighting
(:mod:`radiosity.display.reconstruct`) and the comparison's shadow masks use it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from radiosity.elements.formfactor import clip_to_plane, point_to_polygons
from radiosity.geometry import polygons as geo
from radiosity.geometry.bvh import median_split
from radiosity.geometry.tolerances import tol
from radiosity.visibility.shadows import ReceiverFrame, receiver_region

#: points evaluated at once
CHUNK = 4096
#: points whose shafts are tested against the pieces together (:meth:`_Backprojection.projections`)
GROUP = 128
#: a group of points is hidden at once where one piece covers its whole shaft (:func:`_one_piece_hides`;
#: a list, so that a comparison can switch it off: the values are the same either way)
HIDE_BY_ONE_PIECE = [True]
#: a group not hidden whole is tried again in quarters when it has more points than this
SUBGROUP = 16
#: the groups find the pieces near their shafts by a query of a tree over the pieces (else a scan
#: of every piece, :func:`_near_hull`; a list so that a comparison can switch it: the same pieces)
PIECE_TREE = [True]
#: pieces per leaf of the tree over the scene's convex pieces that the groups query (:class:`PieceTree`)
PIECE_LEAF = 8
#: the corners of the unit box, ``(8, 3)``
_BOX_CORNERS = np.array([[a, b, c] for a in (0, 1) for b in (0, 1) for c in (0, 1)], dtype=np.float64)


def spatial_order(X):
    """An order of points ``(n, 3)`` along a Morton curve over their bounding box, ``(n,) int``
    (consecutive points are near each other)."""
    lo, hi = X.min(axis=0), X.max(axis=0)
    q = ((X - lo) / np.maximum(hi - lo, 1e-300) * 1023).astype(np.int64)
    code = np.zeros(len(X), np.int64)
    for b in range(10):
        for a in range(3):
            code |= ((q[:, a] >> b) & 1) << (3 * b + a)
    return np.argsort(code, kind="stable")


def visible_part(scene, emitter, x, n, *, receiver=-1):
    """The part of an emitter visible from point ``x`` (normal ``n``), in 3D.

    Parameters
    ----------
    emitter : int
        Surface index.
    x, n : (3,) float
    receiver : int
        The surface ``x`` lies on (not an occluder of it).

    Returns
    -------
    list of (k, 3) float
        Contours (outer counter-clockwise seen from the emitter's front, holes clockwise); empty
        when nothing is visible.
    """
    return visible_parts(scene, emitter, np.asarray(x, float)[None], np.asarray(n, float)[None],
                         np.array([receiver]))[0]


def visible_parts(scene, emitter, points, normals, receivers):
    """:func:`visible_part` for many points, ``(n, 3), (n, 3), (n,) -> list of lists of contours``."""
    bp = _Backprojection(scene, emitter)
    out = []
    X = np.asarray(points, float).reshape(-1, 3)
    Nx = np.asarray(normals, float).reshape(-1, 3)
    recv = np.asarray(receivers, np.int64).reshape(-1)
    for s in range(0, len(X), CHUNK):
        out += bp.visible(X[s:s + CHUNK], Nx[s:s + CHUNK], recv[s:s + CHUNK])
    return out


def _drop_spikes(c, sin_tol=1e-7, merge=1e-8):
    """Remove the vertices of a 2D contour (unit frame) that repeat their predecessor (closer than
    ``merge``) or where it runs straight on or folds back on itself (``|sin|`` of the turn below
    ``sin_tol``), until none is left, ``(n, 2) -> (k, 2)``."""
    return _drop_spikes_loop(np.ascontiguousarray(c, dtype=np.float64), float(sin_tol), float(merge))


@njit(nogil=True, cache=True)
def _signed_area(c):  # pragma: no cover - compiled
    """:func:`radiosity.geometry.polygons.signed_area_2d` of one ``(n, 2)`` contour, in the same order of
    operations."""
    n = len(c)
    t = 0.0
    for k in range(n):
        q = k + 1 if k + 1 < n else 0
        t += c[k, 0] * c[q, 1] - c[q, 0] * c[k, 1]
    return 0.5 * t


@njit(nogil=True, cache=True)
def _drop_spikes_loop(c, sin_tol, merge):  # pragma: no cover - compiled
    """:func:`_drop_spikes`: each round drops all repeated vertices, or else all straight or
    folded ones, until a round drops none."""
    while len(c) >= 3:
        n = len(c)
        la = np.empty(n)
        for k in range(n):
            p = k - 1 if k > 0 else n - 1
            dx, dy = c[k, 0] - c[p, 0], c[k, 1] - c[p, 1]
            la[k] = math.sqrt(dx * dx + dy * dy)
        dup = la < merge
        if dup.any():
            c = c[~dup]
            continue
        bad = np.zeros(n, dtype=np.bool_)
        for k in range(n):
            p, q = (k - 1 if k > 0 else n - 1), (k + 1 if k + 1 < n else 0)
            ax, ay = c[k, 0] - c[p, 0], c[k, 1] - c[p, 1]
            bx, by = c[q, 0] - c[k, 0], c[q, 1] - c[k, 1]
            bad[k] = abs(ax * by - ay * bx) <= sin_tol * la[k] * la[q]
        if not bad.any():
            break
        c = c[~bad]
    return c


class PieceTree:
    """A bounding-volume hierarchy over a scene's convex pieces (:meth:`Scene.convex_piece_arrays`),
    for the pieces near a group's shaft (:func:`_near_hull_tree`): node boxes ``lo, hi`` ``(C, 3)``
    and balls ``centre, radius`` holding every member's ball, children ``left, right`` (``-1`` at a
    leaf), a node's pieces ``members[start:end]``; the pieces' own boxes ``plo, phi`` ``(M, 3)`` and
    balls ``pc, pr``. Built once per scene (:meth:`of`)."""

    def __init__(self, P):
        self.plo, self.phi = P.min(axis=1), P.max(axis=1)
        self.pc = 0.5 * (self.plo + self.phi)
        self.pr = 0.5 * np.linalg.norm(self.phi - self.plo, axis=1)
        self.members, self.start, self.end, self.left, self.right = median_split(self.pc, PIECE_LEAF)
        C = len(self.start)
        self.lo, self.hi = np.empty((C, 3)), np.empty((C, 3))
        self.centre, self.radius = np.empty((C, 3)), np.empty(C)
        _node_bounds(self.members, self.start, self.end, self.plo, self.phi, self.pc, self.pr, self.lo, self.hi,
                     self.centre, self.radius)

    @classmethod
    def of(cls, scene):
        return scene.memo("piece_tree", lambda sc: cls(sc.convex_piece_arrays()[0]))


class _Backprojection:
    """What of one emitter each of a batch of points sees."""

    def __init__(self, scene, e):
        self.scene, self.e = scene, e
        es = scene.surfaces[e]
        self.es = es
        self.ne, self.oe = es.normal, es.outer[0]
        self.rf = ReceiverFrame.of(es)
        self.region = receiver_region(es, self.rf)
        self.eps = tol.feature * scene.diagonal
        self.verts = np.concatenate([es.outer] + list(es.holes))
        self.epieces, _ = geo.pad_polygons(es.convex_pieces())
        uo = self.rf.to_unit(es.outer_2d())
        self.ulo, self.uhi = uo.min(axis=0), uo.max(axis=0)
        from scipy.spatial import ConvexHull

        self.uhull = uo[ConvexHull(uo).vertices]  # counter-clockwise
        self.hull3 = self.rf.to_3d(self.uhull)  # (H, 3)
        self.centre = self.hull3.mean(axis=0)
        #: visible contours below this area (unit frame) are numerical slivers
        self.min_area = tol.sliver_area * self.region.area()
        P, nv, owner, pn = scene.convex_piece_arrays()
        hp = np.einsum("mvk,k->mv", P - self.oe, self.ne)
        front = (hp.max(axis=1) > self.eps) & (owner != e)
        self.tree = PieceTree.of(scene)
        #: each piece's index among those in front of the emitter (-1: behind it, or the emitter's)
        self.local = np.full(len(P), -1, dtype=np.int64)
        self.local[front] = np.arange(int(front.sum()))
        self.P, self.nv, self.owner, self.pn = P[front], nv[front], owner[front], pn[front]
        self.hmin, self.hmax = hp[front].min(axis=1), hp[front].max(axis=1)
        self.p0 = self.P[:, 0]
        # the pieces' boxes and bounding balls: the scene's tree's, of the pieces in front
        t = self.tree
        self.plo, self.phi, self.pc, self.pr = t.plo[front], t.phi[front], t.pc[front], t.pr[front]

    def projections(self, X, recv):
        """Candidate occluder projections: ``(point, piece)`` pairs and ``(m, W, 2)`` unit polygons,
        and the points from which one piece hides the whole emitter, ``(k,) int``.

        The points go in spatially sorted groups of :data:`GROUP`; each group tests only the
        pieces whose bounding boxes meet the box of its points and the emitter (every shaft of
        the group lies in it), so the work grows with the pieces near each shaft, not with all
        of them. A group whose whole shaft one of those pieces covers (a wall between a room and
        a lamp in the next: :func:`_one_piece_hides`) is hidden at once, without its pairs."""
        n = len(X)
        none = np.zeros(0, np.int64)
        if n == 0 or len(self.P) == 0:
            return none, none, np.zeros((0, 3, 2)), none
        order = spatial_order(X)
        vlo, vhi = self.verts.min(axis=0), self.verts.max(axis=0)
        ec = 0.5 * (vlo + vhi)
        er = float(np.linalg.norm(self.verts - ec, axis=1).max())
        parts, hidden = [], []
        for s in range(0, n, GROUP):
            idx = order[s:s + GROUP]
            lo = np.minimum(X[idx].min(axis=0), vlo)
            hi = np.maximum(X[idx].max(axis=0), vhi)
            # the shafts from the group's points (a ball) to the emitter (a ball) lie in the hull of
            # the two balls: each of its points is within r(s) = gr + s (er - gr) of the point at s
            # on the segment between the centres, for some s in [0, 1]; a piece (a ball at pc)
            # meeting the hull is within r(s) + pr of that point, so s lies within
            # (max(gr, er) + pr) / length of pc's projection, which bounds r(s)
            gc = 0.5 * (X[idx].min(axis=0) + X[idx].max(axis=0))
            gr = float(np.linalg.norm(X[idx] - gc, axis=1).max())
            pk = self._near(gc, gr, ec, er, lo, hi)
            if len(pk):
                if HIDE_BY_ONE_PIECE[0]:
                    hide = self._hidden(X[idx], pk)
                    if hide.any():
                        hidden.append(idx[hide])
                        idx = idx[~hide]
                        if not len(idx):
                            continue
                ii, kk, u2 = self._projections(X[idx], recv[idx], pk)
                parts.append((idx[ii], kk, u2))
        hidden = np.concatenate(hidden) if hidden else none
        if not parts:
            return none, none, np.zeros((0, 3, 2)), hidden
        ii, kk = np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
        W = max(p[2].shape[1] for p in parts)
        u2 = np.concatenate([np.concatenate([p[2], p[2][:, -1:].repeat(W - p[2].shape[1], 1)], axis=1)
                             if p[2].shape[1] < W else p[2] for p in parts])
        return ii, kk, u2, hidden

    def _near(self, gc, gr, ec, er, lo, hi):
        """The pieces (indices among those in front) that may meet the hull of a group's ball
        (``gc``, ``gr``) and the emitter's (``ec``, ``er``) and whose boxes meet ``lo .. hi``,
        sorted: a query of the scene's :class:`PieceTree` (:func:`_near_hull_tree`) where
        :data:`PIECE_TREE` holds, else a scan of every piece (:func:`_near_hull`)."""
        if not PIECE_TREE[0]:
            return np.nonzero(_near_hull(self.pc, self.pr, self.plo, self.phi, gc, gr, ec, er, lo, hi,
                                         float(self.eps)))[0]
        t = self.tree
        out = np.empty(len(self.P), dtype=np.int64)
        n = _near_hull_tree(t.lo, t.hi, t.centre, t.radius, t.left, t.right, t.start, t.end, t.members, self.local,
                            t.pc, t.pr, t.plo, t.phi, gc, gr, ec, er, lo, hi, float(self.eps), out)
        return np.sort(out[:n])

    def _hidden(self, X, pk):
        """Which of points ``X`` (one group) one piece of ``pk`` hides the emitter from, ``(n,) bool``:
        the whole group at once, else each of its quarters (a group can straddle a wall)."""
        def hides(Y):
            lo, hi = Y.min(axis=0), Y.max(axis=0)
            return _one_piece_hides(lo + _BOX_CORNERS * (hi - lo), self.hull3, pk, self.P, self.nv, self.pn,
                                    float(self.eps))

        out = np.zeros(len(X), bool)
        if hides(X):
            out[:] = True
        elif len(X) > SUBGROUP:
            for q in np.array_split(np.arange(len(X)), 4):
                out[q] = hides(X[q])
        return out

    def _projections(self, X, recv, pk):
        """:meth:`projections` of points ``X`` against pieces ``pk`` (indices into the pieces).

        The shaft from each point over the emitter's hull is the intersection of the half-spaces
        bounded by the planes through the point and each hull edge: a piece wholly outside one of
        them (by more than eps) cannot hide any of the emitter. The pieces' bounding balls are
        tested against the planes first, then the cheap tests of each pair (in front of the
        emitter and behind the point, not on the point's own surface, boxes overlapping, the point
        off the piece's plane), then the piece's vertices against the planes; a piece left is
        clipped between the emitter's plane and the point's, projected from the point onto the
        emitter's plane and kept unless a separating axis (an edge of the projection or of the
        emitter's hull) parts it from the hull. Compiled loops (:func:`_shaft_pairs`,
        :func:`_project`)."""
        X = np.ascontiguousarray(X, dtype=np.float64)
        pk = np.asarray(pk, dtype=np.int64)
        o, u, v, _ = self.rf.frame
        keep = _shaft_pairs(X, np.asarray(recv, dtype=np.int64), pk, self.hull3, self.centre, self.pc, self.pr,
                            self.P, self.hmin, self.hmax, self.owner, self.p0, self.pn, self.plo, self.phi,
                            self.verts.min(axis=0), self.verts.max(axis=0), self.oe, self.ne, float(self.eps))
        ii, kk = np.nonzero(keep)
        kk = pk[kk]
        if len(ii) == 0:
            return ii, kk, np.zeros((0, 3, 2))
        u2 = np.empty((len(ii), self.P.shape[1] + 2, 2))
        ok = _project(X, ii, kk, self.P, self.oe, self.ne, float(self.eps), np.asarray(o, dtype=np.float64),
                      np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64),
                      np.asarray(self.rf.lo, dtype=np.float64), float(self.rf.scale), self.ulo, self.uhi,
                      np.ascontiguousarray(self.uhull, dtype=np.float64), u2)
        return ii[ok], kk[ok], u2[ok]

    def visible(self, X, Nx, recv, return_form_factor=False):
        """Visible contours per point (or, with ``return_form_factor``, the form factors ``(n,)``)."""
        import manifold3d

        n = len(X)
        hx = (X - self.oe) @ self.ne
        front = hx > self.eps
        out_f = np.zeros(n)
        out_c = None if return_form_factor else [[] for _ in range(n)]
        ii, _, u2, hidden = self.projections(X, recv)
        # projections counter-clockwise (padding repeats a vertex: zero-length edges)
        u2n = np.roll(u2, -1, axis=1)
        area = 0.5 * (u2[..., 0] * u2n[..., 1] - u2n[..., 0] * u2[..., 1]).sum(axis=1)
        keep = area > 1e-14
        flip = area < -1e-14
        u2 = np.where(flip[:, None, None], u2[:, ::-1], u2)
        keep |= flip
        ii, u2 = ii[keep], u2[keep]
        # umbra: one projected convex piece holds the whole emitter
        ue = self.rf.to_unit(self.es.outer_2d())
        ea, eb = u2, np.roll(u2, -1, axis=1)
        d = eb - ea
        cr = d[:, :, None, 0] * (ue[None, None, :, 1] - ea[:, :, None, 1]) \
            - d[:, :, None, 1] * (ue[None, None, :, 0] - ea[:, :, None, 0])  # (m, W, emitter vertices)
        holds = np.all(cr >= -1e-12, axis=(1, 2))
        umbra = np.zeros(n, bool)
        umbra[ii[holds]] = True
        umbra[hidden] = True
        shadowed = np.zeros(n, bool)
        shadowed[ii] = True
        shadowed[hidden] = True
        plain = front & ~shadowed
        if return_form_factor and plain.any():
            idx = np.nonzero(plain)[0]
            m = len(self.epieces)
            polys = np.repeat(self.epieces[None], len(idx), axis=0).reshape(-1, *self.epieces.shape[1:])
            pts = np.repeat(X[idx], m, axis=0)[:, None, :]
            nrm = np.repeat(Nx[idx], m, axis=0)
            out_f[idx] = point_to_polygons(pts, nrm, polys)[:, 0].reshape(len(idx), m).sum(axis=1)
        order = np.argsort(ii, kind="stable")
        ii, u2 = ii[order], u2[order]
        starts = np.searchsorted(ii, np.arange(n))
        ends = np.searchsorted(ii, np.arange(n), side="right")
        _, uu, vv, _ = self.rf.frame
        todo = np.nonzero(front & ~umbra & (shadowed | (not return_form_factor)))[0]
        o3 = geo.to_3d(self.rf.from_unit(np.zeros((1, 2))), self.rf.frame)[0]
        big = np.array([[-4.0, -4.0], [5.0, -4.0], [5.0, 5.0], [-4.0, 5.0]])
        fx, fc = [], []  # point and contour of every visible contour, for the form factors
        for i in todo:
            cs = self.region
            if ends[i] > starts[i]:
                cs = cs - manifold3d.CrossSection(list(u2[starts[i]:ends[i]]), manifold3d.FillRule.NonZero)
            # x's tangent plane: keep the side in front of x
            g3 = Nx[i]
            ev = (self.verts - X[i]) @ g3
            if ev.max() <= 0:
                continue
            if ev.min() < 0:
                # (y - x).n >= 0 with y = to_3d(from_unit(q)): linear in the unit coordinates q
                c0 = float((o3 - X[i]) @ g3)
                gu = float(uu @ g3) * self.rf.scale
                gv = float(vv @ g3) * self.rf.scale
                half = geo.clip_convex(big, np.zeros(2), np.array([gu, gv]), -c0)
                if len(half) < 3:
                    continue
                cs = cs ^ manifold3d.CrossSection([half], manifold3d.FillRule.Positive)
            # pieces sharing an edge project to edges collinear up to rounding: the difference can
            # leave spikes and slivers of no area along them
            polys = [c for c in (_drop_spikes(np.asarray(c, dtype=float)) for c in cs.to_polygons())
                     if len(c) >= 3 and abs(_signed_area(c)) > self.min_area]
            if return_form_factor:
                fx.extend([i] * len(polys))
                fc.extend(polys)
            else:
                out_c[i] = [self.rf.to_3d(np.asarray(c, dtype=float)) for c in polys]
        if return_form_factor and fc:
            # Lambert's contour formula over all visible contours at once (holes count negative)
            k = np.array([len(c) for c in fc])
            pid = np.repeat(np.array(fx), k)
            p = self.rf.to_3d(np.concatenate(fc))
            start = np.repeat(np.cumsum(k) - k, k)
            nxt = np.arange(len(p)) + 1
            nxt = np.where(nxt - start == np.repeat(k, k), start, nxt)
            r, rn = p - X[pid], p[nxt] - X[pid]
            c = np.cross(r, rn)
            cn = np.linalg.norm(c, axis=1)
            theta = np.arctan2(cn, np.einsum("ij,ij->i", r, rn))
            ok = cn > 1e-300
            term = np.where(ok, theta * np.einsum("ij,ij->i", c, Nx[pid]) / np.where(ok, cn, 1.0), 0.0)
            f = -np.bincount(pid, weights=term, minlength=n) / (2 * math.pi)
            sel = np.unique(pid)
            out_f[sel] = np.maximum(f[sel], 0.0)
        return out_f if return_form_factor else out_c


def direct_irradiance(scene, points, normals, receivers=None, *, toward=None, emitters=None):
    """Exact direct irradiance (in radiosity units: ``sum_e pi L_e F(x -> visible part of e)``).

    Parameters
    ----------
    points : (n, 3) float
    normals : (n, 3) float
        Unit normals (the side the points receive light on).
    receivers : (n,) int, optional
        The surface each point lies on (it does not occlude the point).
    toward : (n, 3) float, optional
        Move each point ``tol.inset`` x the scene diagonal towards this point first (into the
        elements around a vertex).
    emitters : sequence of int, optional
        Default: all emitters.

    Returns
    -------
    (n, 3) float
    """
    X = np.asarray(points, dtype=float).reshape(-1, 3)
    Nx = np.asarray(normals, dtype=float).reshape(-1, 3)
    if Nx.shape != X.shape:
        raise ValueError(f"points {X.shape} and normals {Nx.shape} differ in shape")
    if not np.all(np.isfinite(X)) or not np.all(np.isfinite(Nx)):
        raise ValueError("points and normals must be finite")
    nl = np.linalg.norm(Nx, axis=1)
    if len(nl) and np.abs(nl - 1).max() > 1e-6:
        raise ValueError("normals must be unit vectors")
    recv = np.full(len(X), -1, np.int64) if receivers is None else np.asarray(receivers, dtype=np.int64)
    if toward is not None:
        d = np.asarray(toward, dtype=float) - X
        dl = np.linalg.norm(d, axis=1, keepdims=True)
        X = X + np.where(dl > 0, d / np.maximum(dl, 1e-300), 0.0) * np.minimum(dl, tol.inset * scene.diagonal)
    H = np.zeros((len(X), 3))
    for e in (scene.emitters if emitters is None else emitters):
        L = scene.material_of(scene.surfaces[e]).radiance
        bp = _Backprojection(scene, e)
        f = np.zeros(len(X))
        for s in range(0, len(X), CHUNK):
            sl = slice(s, s + CHUNK)
            f[sl] = bp.visible(X[sl], Nx[sl], recv[sl], return_form_factor=True)
        H += f[:, None] * (math.pi * np.asarray(L))[None, :]
    return H


def visible_fractions(scene, emitter, points, normals, receivers):
    """Exactly visible fraction of an emitter's form factor at points, ``-> (n,)`` in [0, 1].

    NaN where the emitter lies wholly behind a point's tangent plane (it neither lights
    nor shadows the point).
    """
    X = np.asarray(points, dtype=float)
    N = np.asarray(normals, dtype=float)
    surf = scene.surfaces[emitter]
    L = scene.material_of(surf).radiance
    k = int(np.argmax(L))
    f_vis = direct_irradiance(scene, X, N, receivers, emitters=[emitter])[:, k] / (np.pi * L[k])
    f_all = np.zeros(len(X))
    for piece in surf.convex_pieces():
        f_all += point_to_polygons(X[:, None, :], N, np.repeat(piece[None], len(X), axis=0))[:, 0]
    tiny = 1e-12 * max(float(f_all.max(initial=0.0)), 1e-300)
    return np.where(f_all > tiny, np.clip(f_vis / np.maximum(f_all, 1e-300), 0.0, 1.0), np.nan)


#: visible fractions within this of 0 or 1 are fully hidden or fully visible
FRACTION_TOL = 1e-7


@njit(nogil=True, cache=True)
def _one_piece_hides(C, hull3, pk, P, nv, pn, eps):  # pragma: no cover - compiled
    """Whether one convex piece of ``pk`` hides the whole emitter (its hull ``hull3``, ``(H, 3)``)
    from every point of the box with corners ``C`` ``(8, 3)``.

    Every segment from a point of the box to a point of the emitter lies in the hull of the
    segments between their vertices. When a piece's plane parts the corners from the emitter's
    hull (each side by more than ``eps``), that hull meets the plane in the hull of those
    segments' crossings; if every crossing lies inside the (convex) piece, at least ``eps`` from
    its edges, the piece covers the whole section and no segment gets past it."""
    H = len(hull3)
    for q in range(len(pk)):
        k = pk[q]
        n0, n1, n2 = pn[k, 0], pn[k, 1], pn[k, 2]
        d = P[k, 0, 0] * n0 + P[k, 0, 1] * n1 + P[k, 0, 2] * n2
        sc = C[0, 0] * n0 + C[0, 1] * n1 + C[0, 2] * n2 - d
        if abs(sc) <= eps:
            continue
        side = 1.0 if sc > 0 else -1.0
        ok = True
        for c in range(8):
            if side * (C[c, 0] * n0 + C[c, 1] * n1 + C[c, 2] * n2 - d) <= eps:
                ok = False
                break
        if not ok:
            continue
        for h in range(H):
            if -side * (hull3[h, 0] * n0 + hull3[h, 1] * n1 + hull3[h, 2] * n2 - d) <= eps:
                ok = False
                break
        if not ok:
            continue
        m = nv[k]
        for c in range(8):
            if not ok:
                break
            fc = C[c, 0] * n0 + C[c, 1] * n1 + C[c, 2] * n2 - d
            for h in range(H):
                fh = hull3[h, 0] * n0 + hull3[h, 1] * n1 + hull3[h, 2] * n2 - d
                t = fc / (fc - fh)
                x0 = C[c, 0] + t * (hull3[h, 0] - C[c, 0])
                x1 = C[c, 1] + t * (hull3[h, 1] - C[c, 1])
                x2 = C[c, 2] + t * (hull3[h, 2] - C[c, 2])
                for w in range(m):
                    g = w + 1 if w + 1 < m else 0
                    e0, e1, e2 = P[k, g, 0] - P[k, w, 0], P[k, g, 1] - P[k, w, 1], P[k, g, 2] - P[k, w, 2]
                    el = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
                    if el <= 0.0:
                        continue
                    r0, r1, r2 = x0 - P[k, w, 0], x1 - P[k, w, 1], x2 - P[k, w, 2]
                    inward = ((e1 * r2 - e2 * r1) * n0 + (e2 * r0 - e0 * r2) * n1 + (e0 * r1 - e1 * r0) * n2) / el
                    if inward < eps:
                        ok = False
                        break
                if not ok:
                    break
        if ok:
            return True
    return False


@njit(nogil=True, cache=True)
def _shaft_pairs(X, recv, pk, hull3, centre, pc, pr, P, hmin, hmax, owner, p0, pn, plo, phi, vlo, vhi, oe, ne,
                 eps):  # pragma: no cover - compiled
    """The (point, piece) pairs of :meth:`_Backprojection._projections` that pass the shaft's
    culling tests, ``(n, len(pk)) bool``."""
    n, m, H, W = len(X), len(pk), len(hull3), P.shape[1]
    out = np.zeros((n, m), dtype=np.bool_)
    sn = np.empty((H, 3))
    for p in range(n):
        x0, x1, x2 = X[p, 0], X[p, 1], X[p, 2]
        for h in range(H):
            g = h + 1 if h + 1 < H else 0
            a0, a1, a2 = hull3[h, 0] - x0, hull3[h, 1] - x1, hull3[h, 2] - x2
            b0, b1, b2 = hull3[g, 0] - x0, hull3[g, 1] - x1, hull3[g, 2] - x2
            c0, c1, c2 = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
            ln = max(math.sqrt(c0 * c0 + c1 * c1 + c2 * c2), 1e-300)
            c0, c1, c2 = c0 / ln, c1 / ln, c2 / ln
            t = (centre[0] - x0) * c0 + (centre[1] - x1) * c1 + (centre[2] - x2) * c2
            sg = 1.0 if t > 0 else (-1.0 if t < 0 else 0.0)
            sn[h, 0], sn[h, 1], sn[h, 2] = c0 * sg, c1 * sg, c2 * sg
        hx = (x0 - oe[0]) * ne[0] + (x1 - oe[1]) * ne[1] + (x2 - oe[2]) * ne[2]
        if not hx > eps:
            continue
        lo0, lo1, lo2 = min(x0, vlo[0]), min(x1, vlo[1]), min(x2, vlo[2])
        hi0, hi1, hi2 = max(x0, vhi[0]), max(x1, vhi[1]), max(x2, vhi[2])
        for q in range(m):
            k = pk[q]
            ok = True
            for h in range(H):
                ds = (pc[k, 0] - x0) * sn[h, 0] + (pc[k, 1] - x1) * sn[h, 1] + (pc[k, 2] - x2) * sn[h, 2]
                if ds < -(pr[k] + eps):
                    ok = False
                    break
            if not ok or not (hmax[k] > eps and hmin[k] < hx - eps and owner[k] != recv[p]):
                continue
            if not (plo[k, 0] <= hi0 and plo[k, 1] <= hi1 and plo[k, 2] <= hi2
                    and phi[k, 0] >= lo0 and phi[k, 1] >= lo1 and phi[k, 2] >= lo2):
                continue
            if not abs((x0 - p0[k, 0]) * pn[k, 0] + (x1 - p0[k, 1]) * pn[k, 1] + (x2 - p0[k, 2]) * pn[k, 2]) > eps:
                continue
            for h in range(H):
                allout = True
                for w in range(W):
                    d = ((P[k, w, 0] - x0) * sn[h, 0] + (P[k, w, 1] - x1) * sn[h, 1]
                         + (P[k, w, 2] - x2) * sn[h, 2])
                    if not d < -eps:
                        allout = False
                        break
                if allout:
                    ok = False
                    break
            out[p, q] = ok
    return out


@njit(nogil=True, cache=True)
def _project(X, ii, kk, P, oe, ne, eps, fo, fu, fv, lo, scale, ulo, uhi, hull, u2):  # pragma: no cover - compiled
    """Each pair's piece clipped to the slab between the emitter's plane and the point's (each
    offset by eps), projected from the point onto the emitter's plane in the emitter's unit frame
    (into ``u2``, padded), and tested against the emitter's hull: ``(k,) bool``, kept."""
    W = P.shape[1]
    c1 = np.empty((W + 1, 3))
    c2 = np.empty((W + 2, 3))
    keep = np.zeros(len(ii), dtype=np.bool_)
    for r in range(len(ii)):
        p, k = ii[r], kk[r]
        x0, x1, x2 = X[p, 0], X[p, 1], X[p, 2]
        n1 = clip_to_plane(P[k], W, oe[0] + eps * ne[0], oe[1] + eps * ne[1], oe[2] + eps * ne[2],
                          ne[0], ne[1], ne[2], c1)
        if n1 < 3:
            continue
        n2 = clip_to_plane(c1, W + 1, x0 - eps * ne[0], x1 - eps * ne[1], x2 - eps * ne[2], -ne[0], -ne[1], -ne[2], c2)
        if n2 < 3:
            continue
        hx = (x0 - oe[0]) * ne[0] + (x1 - oe[1]) * ne[1] + (x2 - oe[2]) * ne[2]
        umin0 = umin1 = np.inf
        umax0 = umax1 = -np.inf
        for w in range(W + 2):
            hp = (c2[w, 0] - oe[0]) * ne[0] + (c2[w, 1] - oe[1]) * ne[1] + (c2[w, 2] - oe[2]) * ne[2]
            f = hx / max(hx - hp, 1e-300)
            y0 = x0 + (c2[w, 0] - x0) * f - fo[0]
            y1 = x1 + (c2[w, 1] - x1) * f - fo[1]
            y2 = x2 + (c2[w, 2] - x2) * f - fo[2]
            a = ((y0 * fu[0] + y1 * fu[1] + y2 * fu[2]) - lo[0]) / scale
            b = ((y0 * fv[0] + y1 * fv[1] + y2 * fv[2]) - lo[1]) / scale
            u2[r, w, 0], u2[r, w, 1] = a, b
            umin0, umax0 = min(umin0, a), max(umax0, a)
            umin1, umax1 = min(umin1, b), max(umax1, b)
        if not (umin0 <= uhi[0] and umin1 <= uhi[1] and umax0 >= ulo[0] and umax1 >= ulo[1]):
            continue
        area = 0.0
        for w in range(W + 2):
            g = w + 1 if w + 1 < W + 2 else 0
            area += 0.5 * (u2[r, w, 0] * u2[r, g, 1] - u2[r, g, 0] * u2[r, w, 1])
        sg = 1.0 if area > 0 else (-1.0 if area < 0 else 0.0)
        # separating axes: an edge of the (convex) projection with the hull outside it, or an
        # edge of the (counter-clockwise) hull with the projection outside it
        sep = _separates(u2[r], hull, sg) or _separates(hull, u2[r], 1.0)
        keep[r] = not sep
    return keep


@njit(nogil=True, cache=True)
def _separates(a, b, sg):  # pragma: no cover - compiled
    """Whether some edge of polygon ``a`` (``(n, 2)``, its orientation's sign ``sg``) has every
    point of ``b`` strictly outside it."""
    n = len(a)
    for w in range(n):
        g = w + 1 if w + 1 < n else 0
        d0, d1 = a[g, 0] - a[w, 0], a[g, 1] - a[w, 1]
        allout = True
        for q in range(len(b)):
            if not (d0 * (b[q, 1] - a[w, 1]) - d1 * (b[q, 0] - a[w, 0])) * sg < -1e-12:
                allout = False
                break
        if allout:
            return True
    return False


@njit(nogil=True, cache=True)
def _boxes_meet(alo, ahi, lo, hi):  # pragma: no cover - compiled
    """Whether the boxes ``alo .. ahi`` and ``lo .. hi`` (``(3,)`` each) meet."""
    return (alo[0] <= hi[0] and alo[1] <= hi[1] and alo[2] <= hi[2]
            and ahi[0] >= lo[0] and ahi[1] >= lo[1] and ahi[2] >= lo[2])


@njit(nogil=True, cache=True)
def _ball_near_hull(c0, c1, c2, r, gc, gr, ec, er, eps):  # pragma: no cover - compiled
    """Whether a ball (centre ``c``, radius ``r``) may meet the hull of a group's ball (``gc``,
    ``gr``) and the emitter's (``ec``, ``er``) (see :meth:`_Backprojection.projections`)."""
    a0, a1, a2 = ec[0] - gc[0], ec[1] - gc[1], ec[2] - gc[2]
    L2 = max(a0 * a0 + a1 * a1 + a2 * a2, 1e-300)
    L = math.sqrt(L2)
    d0, d1, d2 = c0 - gc[0], c1 - gc[1], c2 - gc[2]
    t = (d0 * a0 + d1 * a1 + d2 * a2) / L2
    reach = (max(gr, er) + r + 2 * eps) / L
    s_far = min(max(t + reach if er >= gr else t - reach, 0.0), 1.0)
    t = min(max(t, 0.0), 1.0)
    e0, e1, e2 = d0 - t * a0, d1 - t * a1, d2 - t * a2
    return math.sqrt(e0 * e0 + e1 * e1 + e2 * e2) <= gr + s_far * (er - gr) + r + 2 * eps


@njit(nogil=True, cache=True)
def _near_hull(pc, pr, plo, phi, gc, gr, ec, er, lo, hi, eps):  # pragma: no cover - compiled
    """Pieces (balls at ``pc`` of radii ``pr``, boxes ``plo .. phi``) that may meet the hull of a
    group's ball (``gc``, ``gr``) and the emitter's (``ec``, ``er``) and whose boxes meet
    ``lo .. hi``, ``(M,) bool`` (see :meth:`_Backprojection.projections`)."""
    out = np.zeros(len(pc), dtype=np.bool_)
    for k in range(len(pc)):
        if not _boxes_meet(plo[k], phi[k], lo, hi):
            continue
        out[k] = _ball_near_hull(pc[k, 0], pc[k, 1], pc[k, 2], pr[k], gc, gr, ec, er, eps)
    return out


@njit(nogil=True, cache=True)
def _near_hull_tree(nlo, nhi, nc, nr, left, right, start, end, members, local, pc, pr, plo, phi, gc, gr, ec, er, lo,
                    hi, eps, out):  # pragma: no cover - compiled
    """:func:`_near_hull` by a descent of a :class:`PieceTree`: a node whose box misses ``lo .. hi``
    or whose ball (holding its members' balls) cannot meet the hull is skipped whole; a leaf's
    pieces in front of the emitter (``local`` >= 0) get :func:`_near_hull`'s own test. Writes their
    indices among those in front into ``out`` (unsorted) and returns their number."""
    stack = np.empty(128, dtype=np.int64)
    stack[0] = 0
    top = 1
    n = 0
    while top > 0:
        top -= 1
        k = stack[top]
        if not _boxes_meet(nlo[k], nhi[k], lo, hi):
            continue
        if not _ball_near_hull(nc[k, 0], nc[k, 1], nc[k, 2], nr[k], gc, gr, ec, er, eps):
            continue
        if left[k] >= 0:
            if top + 2 > len(stack):
                stack = np.concatenate((stack, np.empty(len(stack), dtype=np.int64)))
            stack[top] = left[k]
            stack[top + 1] = right[k]
            top += 2
            continue
        for q in range(start[k], end[k]):
            m = members[q]
            if local[m] < 0:
                continue
            if not _boxes_meet(plo[m], phi[m], lo, hi):
                continue
            if _ball_near_hull(pc[m, 0], pc[m, 1], pc[m, 2], pr[m], gc, gr, ec, er, eps):
                out[n] = local[m]
                n += 1
    return n


@njit(nogil=True, cache=True)
def _node_bounds(members, start, end, plo, phi, pc, pr, lo, hi, centre, radius):  # pragma: no cover - compiled
    """Each node's box (of its members' boxes) and a ball about the box's centre holding every
    member's ball."""
    for k in range(len(start)):
        for c in range(3):
            lo[k, c] = np.inf
            hi[k, c] = -np.inf
        for q in range(start[k], end[k]):
            m = members[q]
            for c in range(3):
                lo[k, c] = min(lo[k, c], plo[m, c])
                hi[k, c] = max(hi[k, c], phi[m, c])
        for c in range(3):
            centre[k, c] = 0.5 * (lo[k, c] + hi[k, c])
        r = 0.0
        for q in range(start[k], end[k]):
            m = members[q]
            d0, d1, d2 = pc[m, 0] - centre[k, 0], pc[m, 1] - centre[k, 1], pc[m, 2] - centre[k, 2]
            r = max(r, math.sqrt(d0 * d0 + d1 * d1 + d2 * d2) + pr[m])
        radius[k] = r
