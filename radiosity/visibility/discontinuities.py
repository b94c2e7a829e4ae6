"""Discontinuity geometry: the critical segments of every emitter on every surface, and contact lines.

The full discontinuity mesh (Heckbert 1992; Lischinski, Tampieri and Greenberg 1992) is built
from these segments by the ``exact-dm`` mesher (:mod:`radiosity.meshers.exact_dm`); the
display keeps contact lines (:func:`radiosity.geometry.contacts.contact_segments`) sharp.

Critical surfaces
-----------------
For an emitter ``E`` and the other surfaces (occluders; all planar polygons), the direct
illumination of a receiver plane changes its form where, seen from the receiver point, a
feature of an occluder crosses a feature of the emitter:

* VE (vertex-edge): an emitter vertex ``v`` and an occluder edge ``ab``. The critical surface
  is the planar wedge of lines from ``v`` through the edge; on the receiver it is the edge
  projected from ``v`` (``ab`` clipped first to the part strictly between ``v``'s height above
  the receiver and the receiver, and in front of the emitter).
* EV (edge-vertex): an emitter edge ``q0 q1`` and an occluder vertex ``w``: the wedge of lines
  from the edge through ``w``; on the receiver, ``w`` projected from every point of the edge
  (the edge clipped to the part higher above the receiver than ``w``).

Features are those of the surfaces' contours (outer and holes, collinear vertices dropped):
the cuts between the convex pieces of one surface are no edges of it. Edges and vertices
shared by several surfaces (the faces of a box, back-to-back polygons) are taken once.
Edge-edge-edge (EEE) events, whose critical surfaces are quadrics (lines through three mutually
skew edges: an emitter edge and two occluder edges), are left out. They arise only where, seen
from the receiver, the shadows of two occluders that are not coplanar overlap (in the Vega room,
where the table's edges cross the window's blue image); there the mesh lacks those curved
discontinuities. Edges of one plane (a window's frame and its mullions) give no EEE event.

Only the features of the surfaces in the shaft of the emitter and the receiver can make a
wedge that reaches the receiver (a line of sight joins a point of the emitter to one of the
receiver, so it lies in the two polygons' convex hull), and only those surfaces can hide one;
they are found by a query of the surfaces' hierarchy (:func:`radiosity.geometry.shafts.shaft_surfaces`),
not by testing every occluder.

Visibility of a wedge
---------------------
A point ``x`` of a segment is an event only if the line of sight from ``x`` to the emitter
feature (``v`` for VE, the point ``q`` of the emitter edge behind ``w`` for EV) is free: every
other polygon that crosses the wedge's plane strictly (its part in the plane is a chord, minus
``eps`` at both ends so that grazing contact along shared edges and at shared vertices does not
count) hides the rays through it, an interval of the segment's parameter (the chord seen from
the wedge's apex, inside the wedge's triangles ``(apex, x0, x1)`` and, for EV, ``(w, q0, q1)``).
What is left of the segment is kept.

Degree
------
``0`` where an occluder touches the receiver (its edges lying on the receiver, the contact
lines of :func:`radiosity.geometry.contacts.contact_segments`), ``1`` where the wedge's plane holds an
emitter edge and an occluder edge (parallel edges: the illumination's derivative jumps), ``2``
otherwise (the second derivative jumps).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from radiosity.geometry import polygons as geo
from radiosity.geometry.contacts import interior_contact_segments
from radiosity.geometry.segment_clip import clip_params, clip_to_convex
from radiosity.geometry.shafts import shaft_surfaces
from radiosity.geometry.tolerances import tol

#: wedges processed at once in the visibility pass
CHUNK = 4096
#: wedge and piece pairs tested at once (each holds its piece's vertices and their distances)
PAIR_BLOCK = 1 << 18


# ----------------------------------------------------------------------------
# Segments
# ----------------------------------------------------------------------------

@dataclass
class Segments:
    """Discontinuity segments in 3D.

    Attributes
    ----------
    receiver : (n,) int
    a, b : (n, 3) float
        End points, on the receiver's plane.
    degree : (n,) int
        0, 1 or 2.
    kind : (n,) str
        ``"VE"``, ``"EV"`` or ``"D0"`` (a contact line).
    emitter : (n,) int
        Emitter surface (``-1`` for contact lines).
    apex : (n, 3) float
        The wedge's apex: the emitter vertex (VE), the occluder vertex (EV), NaN (D0).
    occluder : (n, 2, 3) float
        The occluder feature: its edge's end points (VE), its vertex twice (EV), NaN (D0).
    sharpness : (n,) float
        How sharp the occluder feature is, in [0, 1] (:func:`feature_sharpness`; NaN for D0).
    """

    receiver: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    a: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    b: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    degree: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    kind: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype="<U2"))
    emitter: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    apex: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    occluder: np.ndarray = field(default_factory=lambda: np.zeros((0, 2, 3)))
    sharpness: np.ndarray = field(default_factory=lambda: np.zeros(0))

    FIELDS = ("receiver", "a", "b", "degree", "kind", "emitter", "apex", "occluder", "sharpness")

    def __len__(self):
        return len(self.receiver)

    def select(self, mask):
        return Segments(**{k: getattr(self, k)[mask] for k in self.FIELDS})

    @staticmethod
    def concat(parts):
        parts = [p for p in parts if len(p)]
        if not parts:
            return Segments()
        return Segments(**{k: np.concatenate([getattr(p, k) for p in parts]) for k in Segments.FIELDS})

    def on(self, r):
        """The segments on surface ``r``."""
        return self.select(self.receiver == r)

    def length(self):
        return np.linalg.norm(self.b - self.a, axis=1)


def _contours(s):
    """Contours of a surface (outer and holes) without collinear vertices."""
    return [geo.to_3d(geo.remove_collinear_2d(geo.to_2d(c, s.frame)), s.frame) for c in [s.outer] + list(s.holes)]


@dataclass
class _Features:
    """Edges and vertices of the contours of a set of surfaces, each once, with the faces at them."""

    edges: np.ndarray  #: (m, 2, 3) float
    #: per edge: (j, 3) unit vectors in each face holding it, perpendicular to it, into the face
    edge_inward: list
    verts: np.ndarray  #: (k, 3) float
    #: per vertex: (j, 3, 3) float, per face holding it: its normal, the directions of its next
    #: and of its previous contour edge
    vert_faces: list
    #: per surface of the scene: (i,) int, the edges of its contours (empty for a skipped one)
    surf_edges: list
    #: per surface of the scene: (i,) int, the vertices of its contours
    surf_verts: list

    def of_surfaces(self, surfaces):
        """The edges and the vertices of ``surfaces``, each once, sorted: ``-> (edges, verts)``."""
        if len(surfaces) == 0:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        return (np.unique(np.concatenate([self.surf_edges[k] for k in surfaces])),
                np.unique(np.concatenate([self.surf_verts[k] for k in surfaces])))

    def vert_dirs(self, k):
        """Unit directions of the edges at vertex ``k``, ``(2 j, 3)``."""
        f = self.vert_faces[k]
        return f[:, 1:].reshape(-1, 3)


def _features(scene, skip):
    """:class:`_Features` of the contours of all surfaces but ``skip``."""
    q = tol.feature * scene.diagonal

    def key(p):
        return tuple(np.round(p / q).astype(np.int64))

    ekeys, edges, inward = {}, [], []
    vkeys, verts, vfaces = {}, [], []
    surf_e, surf_v = [[] for _ in scene.surfaces], [[] for _ in scene.surfaces]
    for k, s in enumerate(scene.surfaces):
        if k in skip:
            continue
        for c in _contours(s):
            n = len(c)
            for i in range(n):
                a, b = c[i], c[(i + 1) % n]
                ka, kb = key(a), key(b)
                ek = (min(ka, kb), max(ka, kb))
                if ek not in ekeys:
                    ekeys[ek] = len(edges)
                    edges.append((a, b))
                    inward.append([])
                surf_e[k].append(ekeys[ek])
                d = b - a
                into = np.cross(s.normal, d)  # the face lies left of its counter-clockwise edges
                inward[ekeys[ek]].append(into / np.linalg.norm(into))
                if ka not in vkeys:
                    vkeys[ka] = len(verts)
                    verts.append(a)
                    vfaces.append([])
                surf_v[k].append(vkeys[ka])
                dn, dp = b - a, c[i - 1] - a
                vfaces[vkeys[ka]].append((s.normal, dn / np.linalg.norm(dn), dp / np.linalg.norm(dp)))
    return _Features(np.array(edges).reshape(-1, 2, 3), [np.array(x).reshape(-1, 3) for x in inward],
                     np.array(verts).reshape(-1, 3), [np.array(x).reshape(-1, 3, 3) for x in vfaces],
                     [np.array(x, dtype=np.int64) for x in surf_e], [np.array(x, dtype=np.int64) for x in surf_v])


def feature_sharpness(feat, kind, k):
    """How sharply the surfaces fold at occluder feature ``k`` (an edge for ``"VE"``, a vertex for
    ``"EV"``), in [0, 1]: 1 at a feature of one face only (a plate's edge or corner) or where two
    faces fold back onto each other, 1/2 at a right angle, 0 where faces continue flat; in between
    ``(1 + cos)/2`` of the angle between the faces' inward directions at an edge, ``(1 - cos)/2``
    of the widest angle between the faces' normals at a vertex. A tessellated curved surface has
    features of sharpness near 0, whose wedges change the light by as little."""
    if kind == "VE":
        v = feat.edge_inward[k]
        if len(v) < 2:
            return 1.0
        c = v @ v.T
        return float((1 + c[np.triu_indices(len(v), 1)].max()) / 2)
    n = feat.vert_faces[k][:, 0]
    if len(n) < 2:
        return 1.0
    c = n @ n.T
    return float((1 - c[np.triu_indices(len(n), 1)].min()) / 2)


def _parallel(d, dirs, owner, n):
    """Which of ``n`` sets of unit directions hold one parallel to ``d``, ``-> (n,) bool``.

    ``dirs`` ``(j, 3)`` are the directions of all sets, ``owner`` ``(j,)`` the set of each."""
    d = d / np.linalg.norm(d)
    hit = np.linalg.norm(np.cross(dirs, d), axis=1) < 1e-9
    out = np.zeros(n, bool)
    out[owner[hit]] = True
    return out


def _wedges(scene, e, eps, cull=True):
    """Unresolved VE and EV wedges of emitter ``e`` on every receiver, from the features of the
    surfaces in each receiver's shaft (``cull``; else of every surface).

    Returns a dict of arrays: ``receiver``, ``x0``, ``x1`` (segment on the receiver plane),
    ``apex``, ``q0``, ``q1`` (the emitter side: ``q0 = q1 = apex`` for VE), ``degree``, ``kind``.
    """
    es = scene.surfaces[e]
    ne, oe = es.normal, es.outer[0]
    econt = _contours(es)
    ev = np.concatenate(econt)
    e_edges = np.concatenate([np.stack([c, np.roll(c, -1, axis=0)], axis=1) for c in econt])
    e_dirs = []  # unit directions of the emitter's edges at each of its vertices
    for c in econt:
        for i in range(len(c)):
            d1, d2 = c[(i + 1) % len(c)] - c[i], c[i - 1] - c[i]
            e_dirs.append(np.array([d1 / np.linalg.norm(d1), d2 / np.linalg.norm(d2)]))
    feat = _features(scene, {e})
    o_edges, o_verts = feat.edges, feat.verts
    # D1: the wedge's plane holds an emitter edge and an occluder edge (they are parallel)
    od = o_edges[:, 1] - o_edges[:, 0]
    od = od / np.maximum(np.linalg.norm(od, axis=1), 1e-300)[:, None]
    idx = np.arange(len(od))
    par_ve = np.array([_parallel(dd[0], od, idx, len(od)) | _parallel(dd[1], od, idx, len(od))
                       for dd in e_dirs]).reshape(len(ev), len(od))
    vd = [feat.vert_dirs(k) for k in range(len(o_verts))]
    v_own = np.repeat(np.arange(len(vd)), [len(x) for x in vd])
    vd = np.concatenate(vd) if vd else np.zeros((0, 3))
    par_ev = np.array([_parallel(q1 - q0, vd, v_own, len(o_verts)) for q0, q1 in e_edges]).reshape(
        len(e_edges), len(o_verts))
    out, shafts = [], {}
    for r, rs in enumerate(scene.surfaces):
        if r == e:
            continue
        nr, orr = rs.normal, rs.outer[0]
        hv = (ev - orr) @ nr  # (V,)
        if not (hv > eps).any():
            continue  # the emitter lies behind the receiver's plane: no wedge reaches it
        # the occluders in the shaft of the receiver and the emitter (every line of sight lies in it)
        shafts[r] = shaft_surfaces(scene, r, e, eps) if cull else \
            np.setdiff1d(np.arange(len(scene.surfaces)), [r, e])
        ce, cv = feat.of_surfaces(shafts[r])
        # -- VE: emitter vertex x occluder edge
        if len(ce):
            iv, ie = np.nonzero((hv[:, None] > eps) & np.ones((1, len(ce)), bool))
            ie = ce[ie]
            v = ev[iv]
            a, b = o_edges[ie, 0], o_edges[ie, 1]
            ha, hb = (a - orr) @ nr, (b - orr) @ nr
            lo, hi = np.zeros(len(iv)), np.ones(len(iv))
            lo, hi = clip_params(ha - eps, hb - eps, lo, hi)  # above the receiver
            lo, hi = clip_params(hv[iv] - eps - ha, hv[iv] - eps - hb, lo, hi)  # below v
            lo, hi = clip_params((a - oe) @ ne - eps, (b - oe) @ ne - eps, lo, hi)  # in front of E
            ok = hi - lo > 1e-12
            if ok.any():
                v, a, b, lo, hi, iv_, ie_ = v[ok], a[ok], b[ok], lo[ok], hi[ok], iv[ok], ie[ok]
                pa = a + lo[:, None] * (b - a)
                pb = a + hi[:, None] * (b - a)
                hvv = ((v - orr) @ nr)[:, None]
                x0 = v + (pa - v) * hvv / (hvv - ((pa - orr) @ nr)[:, None])
                x1 = v + (pb - v) * hvv / (hvv - ((pb - orr) @ nr)[:, None])
                deg = np.where(par_ve[iv_, ie_], 1, 2)
                out.append(dict(receiver=np.full(len(v), r), x0=x0, x1=x1, apex=v, q0=v, q1=v, degree=deg,
                                kind=np.full(len(v), "VE"), feature=ie_, occ_a=a, occ_b=b))
        # -- EV: emitter edge x occluder vertex
        if len(cv):
            hw = (o_verts[cv] - orr) @ nr
            fw = (o_verts[cv] - oe) @ ne
            okw = (hw > eps) & (fw > eps)
            if okw.any():
                ie, iw = np.nonzero(np.ones((len(e_edges), 1), bool) & okw[None, :])
                hw, iw = hw[iw], cv[iw]
                q0, q1 = e_edges[ie, 0], e_edges[ie, 1]
                w = o_verts[iw]
                hq0, hq1 = (q0 - orr) @ nr, (q1 - orr) @ nr
                lo, hi = clip_params(hq0 - hw - eps, hq1 - hw - eps, np.zeros(len(ie)), np.ones(len(ie)))
                ok = hi - lo > 1e-12
                if ok.any():
                    q0, q1, w, lo, hi, iw_, ie_ = q0[ok], q1[ok], w[ok], lo[ok], hi[ok], iw[ok], ie[ok]
                    qa = q0 + lo[:, None] * (q1 - q0)
                    qb = q0 + hi[:, None] * (q1 - q0)
                    hwv = ((w - orr) @ nr)[:, None]
                    ha_, hb_ = ((qa - orr) @ nr)[:, None], ((qb - orr) @ nr)[:, None]
                    x0 = qa + (w - qa) * ha_ / (ha_ - hwv)
                    x1 = qb + (w - qb) * hb_ / (hb_ - hwv)
                    deg = np.where(par_ev[ie_, iw_], 1, 2)
                    out.append(dict(receiver=np.full(len(w), r), x0=x0, x1=x1, apex=w, q0=qa, q1=qb, degree=deg,
                                    kind=np.full(len(w), "EV"), feature=iw_, occ_a=w, occ_b=w))
    if not out:
        return None, feat, shafts
    return {k: np.concatenate([o[k] for o in out]) for k in out[0]}, feat, shafts

def _by_receiver(receiver):
    """The wedges of each receiver: ``-> [(receiver, indices ascending)]``, receivers ascending."""
    order = np.argsort(receiver, kind="stable")
    rs, starts = np.unique(receiver[order], return_index=True)
    ends = np.r_[starts[1:], len(order)]
    return [(int(r), order[a:b]) for r, a, b in zip(rs, starts, ends)]


def _restrict(wd, keep, t0, t1):
    """Wedges ``keep`` with their receiver segment narrowed to ``[t0, t1]`` (and the emitter side with it)."""
    out = {k: v[keep] for k, v in wd.items()}
    x0, x1 = out["x0"], out["x1"]
    d = x1 - x0
    nx0 = x0 + t0[:, None] * d
    nx1 = x0 + t1[:, None] * d
    ev = out["kind"] == "EV"
    if ev.any():
        w = out["apex"][ev]
        q0, q1 = out["q0"][ev], out["q1"][ev]
        qd = q1 - q0
        for name, x in (("q0", nx0[ev]), ("q1", nx1[ev])):
            m = w - x
            cm = np.cross(qd, m)
            sig = -np.einsum("ij,ij->i", np.cross(q0 - w, m), cm) / np.maximum(np.einsum("ij,ij->i", cm, cm), 1e-300)
            out[name] = out[name].copy()
            out[name][ev] = q0 + sig[:, None] * qd
    out["x0"], out["x1"] = nx0, nx1
    return out


# ----------------------------------------------------------------------------
# Visibility of wedges
# ----------------------------------------------------------------------------

def _frame2(p, origin, u, v):
    """Coordinates of points ``(m, 3)`` in per-row plane frames ``(origin, u, v)``, ``-> (m, 2)``."""
    r = p - origin
    return np.stack([np.einsum("mk,mk->m", r, u), np.einsum("mk,mk->m", r, v)], axis=1)


def _central_t(c, X0, X1):
    """Parameter ``t`` where the line from the origin through ``c`` meets ``X0 + t (X1 - X0)`` (rows, 2D)."""
    D = X1 - X0
    num = -(c[:, 0] * X0[:, 1] - c[:, 1] * X0[:, 0])
    den = c[:, 0] * D[:, 1] - c[:, 1] * D[:, 0]
    return num / np.where(np.abs(den) > 1e-300, den, 1e-300)


def _blocked_intervals(wd, pieces, shafts, eps):
    """Parameter intervals of each wedge's receiver segment whose lines of sight another polygon hides.

    Only the pieces of the surfaces in the wedge's shaft (``shafts``: receiver -> surfaces, of
    :func:`_wedges`) are tested: a line of sight joins a point of the emitter to one of the
    receiver, so it lies in their convex hull.

    Returns
    -------
    wedge : (k,) int, t0 : (k,) float, t1 : (k,) float
    """
    P, _, owner, pn = pieces
    A = wd["apex"]
    x0, x1, q0, q1 = wd["x0"], wd["x1"], wd["q0"], wd["q1"]
    N = np.cross(x0 - A, x1 - A)
    nn = np.linalg.norm(N, axis=1)
    N = N / np.maximum(nn, 1e-300)[:, None]
    pts = np.stack([A, x0, x1, q0, q1], axis=1)
    wlo, whi = pts.min(axis=1) - eps, pts.max(axis=1) + eps
    plo, phi = P.min(axis=1), P.max(axis=1)
    top = max([int(owner.max())] + [int(sh.max()) for sh in shafts.values() if len(sh)])
    first = np.searchsorted(owner, np.arange(top + 2))  # the pieces of surface k: first[k]:first[k + 1]
    out_w, out_t0, out_t1 = [], [], []
    for r, mine in _by_receiver(wd["receiver"]):
        sh = shafts[r]
        pc = np.concatenate([np.arange(first[k], first[k + 1]) for k in sh]) if len(sh) else np.zeros(0, np.int64)
        if len(pc) == 0:
            continue
        step = max(1, min(CHUNK, PAIR_BLOCK // len(pc)))  # wedges x pieces tested at once: bounded
        for s0 in range(0, len(mine), step):
            wsl = mine[s0:s0 + step]
            cand = np.all(wlo[wsl, None] <= phi[None, pc], axis=2) & np.all(whi[wsl, None] >= plo[None, pc], axis=2)
            wi, pi = np.nonzero(cand)
            for c0 in range(0, len(wi), PAIR_BLOCK):
                w_, t0_, t1_ = _chord_intervals(wd, P, pn, N, wsl[wi[c0:c0 + PAIR_BLOCK]], pc[pi[c0:c0 + PAIR_BLOCK]],
                                                eps)
                out_w += w_
                out_t0 += t0_
                out_t1 += t1_
    if not out_w:
        return np.zeros(0, np.int64), np.zeros(0), np.zeros(0)
    return np.concatenate(out_w), np.concatenate(out_t0), np.concatenate(out_t1)


def _chord_intervals(wd, P, pn, N, wi, pi, eps):
    """The intervals of :func:`_blocked_intervals` for the wedge and piece pairs ``(wi, pi)``:
    the chord of the piece in the wedge's plane, clipped to the wedge's triangles and seen from
    its apex on the receiver segment: ``-> (wedges, t0s, t1s)`` lists of arrays."""
    A = wd["apex"]
    x0, x1, q0, q1 = wd["x0"], wd["x1"], wd["q0"], wd["q1"]
    out_w, out_t0, out_t1 = [], [], []
    # signed distances of the piece's vertices to the wedge plane
    d = np.einsum("mvk,mk->mv", P[pi] - A[wi][:, None, :], N[wi])
    cross = (d.max(axis=1) > eps) & (d.min(axis=1) < -eps)
    wi, pi, d = wi[cross], pi[cross], d[cross]
    if len(wi) == 0:
        return out_w, out_t0, out_t1
    # the chord: crossings of edges with a strict sign change, and vertices on the plane
    verts = P[pi]
    dn = np.roll(d, -1, axis=1)
    vn = np.roll(verts, -1, axis=1)
    strict = ((d > eps) & (dn < -eps)) | ((d < -eps) & (dn > eps))
    tt = np.where(strict, d / np.where(strict, d - dn, 1.0), 0.0)
    cp = verts + tt[..., None] * (vn - verts)
    onp = np.abs(d) <= eps
    cand_pts = np.concatenate([cp, verts], axis=1)
    cand_ok = np.concatenate([strict, onp], axis=1)
    L = np.cross(N[wi], pn[pi])
    L = L / np.maximum(np.linalg.norm(L, axis=1), 1e-300)[:, None]
    proj = np.einsum("mvk,mk->mv", cand_pts - A[wi][:, None, :], L)
    pmin = np.where(cand_ok, proj, np.inf).min(axis=1)
    pmax = np.where(cand_ok, proj, -np.inf).max(axis=1)
    okc = pmax - pmin > 2 * eps
    wi, pi, pmin, pmax, L = wi[okc], pi[okc], pmin[okc], pmax[okc], L[okc]
    if len(wi) == 0:
        return out_w, out_t0, out_t1
    # chord points in the wedge's 2D frame (origin at the apex): shortened by eps at both ends
    base = cand_pts[okc]  # any point of the chord line: the one of the smallest projection
    pr = proj[okc]
    ref = np.take_along_axis(base, np.argmin(np.where(cand_ok[okc], pr, np.inf), axis=1)[:, None, None]
                             .repeat(3, -1), axis=1)[:, 0]
    refp = np.einsum("mk,mk->m", ref - A[wi], L)
    c0 = ref + ((pmin + eps) - refp)[:, None] * L
    c1 = ref + ((pmax - eps) - refp)[:, None] * L
    u = x0[wi] - A[wi]
    u = u / np.maximum(np.linalg.norm(u, axis=1), 1e-300)[:, None]
    vax = np.cross(N[wi], u)
    Aw = A[wi]
    C0, C1 = _frame2(c0, Aw, u, vax), _frame2(c1, Aw, u, vax)
    X0, X1 = _frame2(x0[wi], Aw, u, vax), _frame2(x1[wi], Aw, u, vax)
    tris = [(X0, X1)]
    ev = wd["kind"][wi] == "EV"
    if ev.any():
        tris.append((_frame2(q0[wi], Aw, u, vax), _frame2(q1[wi], Aw, u, vax)))
    for k, (T1, T2) in enumerate(tris):
        # clip the chord to the triangle (origin, T1, T2)
        lo, hi = np.zeros(len(wi)), np.ones(len(wi))
        orient = np.sign(T1[:, 0] * T2[:, 1] - T1[:, 1] * T2[:, 0])
        for pa, pb in ((np.zeros_like(T1), T1), (T1, T2), (T2, np.zeros_like(T1))):
            ed = pb - pa
            nin = np.stack([-ed[:, 1], ed[:, 0]], axis=1) * orient[:, None]
            f0 = np.einsum("mk,mk->m", C0 - pa, nin)
            f1 = np.einsum("mk,mk->m", C1 - pa, nin)
            lo, hi = clip_params(f0, f1, lo, hi)
        ok = (hi > lo) & (orient != 0)
        if k == 1:
            ok &= ev
        if not ok.any():
            continue
        D = C1 - C0
        lo, hi = np.where(ok, lo, 0.0), np.where(ok, hi, 0.0)
        ta = _central_t(C0 + lo[:, None] * D, X0, X1)
        tb = _central_t(C0 + hi[:, None] * D, X0, X1)
        lo_t, hi_t = np.clip(np.minimum(ta, tb), 0, 1), np.clip(np.maximum(ta, tb), 0, 1)
        ok &= hi_t > lo_t
        out_w.append(wi[ok])
        out_t0.append(lo_t[ok])
        out_t1.append(hi_t[ok])
    return out_w, out_t0, out_t1


def _wedge_t(wd, idx, dirs):
    """Receiver-segment parameters of the lines through the apex along ``dirs`` ``(m, 3)`` (wedge ``idx``)."""
    A, x0, x1 = wd["apex"][idx], wd["x0"][idx], wd["x1"][idx]
    # x0 + t (x1 - x0) - A parallel to dirs: cross(x0 - A + t D, dirs) = 0
    D = x1 - x0
    c0 = np.cross(x0 - A, dirs)
    cd = np.cross(D, dirs)
    return -np.einsum("ij,ij->i", c0, cd) / np.maximum(np.einsum("ij,ij->i", cd, cd), 1e-300)


def _crossing_intervals(wd, feat, eps):
    """Parameter intervals where a wedge's lines of sight pass through a surface at its own apex
    feature (between two faces meeting there, as at the corner edges of a room).

    VE: the faces holding the occluder edge lie on both sides of the wedge's plane (a silhouette
    edge has them on one side): the whole wedge is hidden. EV: the faces at the occluder vertex
    meet the wedge's plane in rays from it; a line of sight with such rays on both sides crosses
    the surface there. A compiled loop over the wedges (:func:`_crossings`), the features' faces
    as flat arrays.
    """
    A, x0, x1 = (np.ascontiguousarray(wd[k], dtype=np.float64) for k in ("apex", "x0", "x1"))
    W = len(A)
    if W == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0)
    N = np.cross(x0 - A, x1 - A)
    N = N / np.maximum(np.linalg.norm(N, axis=1), 1e-300)[:, None]
    ve = np.asarray(wd["kind"] == "VE")
    feature = np.asarray(wd["feature"], dtype=np.int64)
    inw_ptr = np.concatenate([[0], np.cumsum([len(v) for v in feat.edge_inward])]).astype(np.int64)
    inw = np.concatenate(feat.edge_inward + [np.zeros((0, 3))]).astype(np.float64)
    vf_ptr = np.concatenate([[0], np.cumsum([len(v) for v in feat.vert_faces])]).astype(np.int64)
    vf = np.concatenate(feat.vert_faces + [np.zeros((0, 3, 3))]).astype(np.float64)
    # rows out: one per VE wedge, at most one per interval between its rays' cuts per EV wedge
    cap = int(ve.sum() + (2 * np.diff(vf_ptr)[feature[~ve]] + 1).sum())
    ow, o0, o1 = np.empty(cap, dtype=np.int64), np.empty(cap), np.empty(cap)
    n = _crossings(A, x0, x1, np.ascontiguousarray(N), ve, feature, inw_ptr, inw, vf_ptr, vf, ow, o0, o1)
    return ow[:n], o0[:n], o1[:n]


@njit(cache=True)
def _crossings(A, x0, x1, N, ve, feature, inw_ptr, inw, vf_ptr, vf, ow, o0, o1):  # pragma: no cover - compiled
    """The loop of :func:`_crossing_intervals`: writes ``(wedge, ta, tb)`` rows, returns their number."""
    two_pi = 2 * math.pi
    n = 0
    rays = np.empty((2 * max(1, vf.shape[0]), 3))
    tr = np.empty(2 * max(1, vf.shape[0]) + 2)
    for w in range(len(A)):
        k = feature[w]
        if ve[w]:
            a, b = inw_ptr[k], inw_ptr[k + 1]
            if b - a < 2:
                continue
            pos = neg = False
            for q in range(a, b):
                side = inw[q, 0] * N[w, 0] + inw[q, 1] * N[w, 1] + inw[q, 2] * N[w, 2]
                pos = pos or side > 1e-9
                neg = neg or side < -1e-9
            if pos and neg:
                ow[n], o0[n], o1[n] = w, 0.0, 1.0
                n += 1
            continue
        a, b = vf_ptr[k], vf_ptr[k + 1]
        if b - a < 2:
            continue
        nr = 0
        for q in range(a, b):
            f0, f1, f2 = vf[q, 0, 0], vf[q, 0, 1], vf[q, 0, 2]
            e0 = N[w, 1] * f2 - N[w, 2] * f1
            e1 = N[w, 2] * f0 - N[w, 0] * f2
            e2 = N[w, 0] * f1 - N[w, 1] * f0
            ln = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
            if ln < 1e-9:
                continue  # the face lies in the wedge's plane
            e0, e1, e2 = e0 / ln, e1 / ln, e2 / ln
            dn0, dn1, dn2 = vf[q, 1, 0], vf[q, 1, 1], vf[q, 1, 2]
            dp0, dp1, dp2 = vf[q, 2, 0], vf[q, 2, 1], vf[q, 2, 2]
            c0, c1, c2 = dn1 * dp2 - dn2 * dp1, dn2 * dp0 - dn0 * dp2, dn0 * dp1 - dn1 * dp0
            span = math.atan2(f0 * c0 + f1 * c1 + f2 * c2, dn0 * dp0 + dn1 * dp1 + dn2 * dp2) % two_pi
            for sg in (1.0, -1.0):
                r0, r1, r2 = sg * e0, sg * e1, sg * e2
                c0, c1, c2 = dn1 * r2 - dn2 * r1, dn2 * r0 - dn0 * r2, dn0 * r1 - dn1 * r0
                ang = math.atan2(f0 * c0 + f1 * c1 + f2 * c2, dn0 * r0 + dn1 * r1 + dn2 * r2) % two_pi
                if 1e-9 < ang < span - 1e-9:
                    rays[nr, 0], rays[nr, 1], rays[nr, 2] = r0, r1, r2
                    nr += 1
        if nr < 2:
            continue
        # the receiver segment's parameters of the lines through the apex along the rays
        D0, D1, D2 = x1[w, 0] - x0[w, 0], x1[w, 1] - x0[w, 1], x1[w, 2] - x0[w, 2]
        g0, g1, g2 = x0[w, 0] - A[w, 0], x0[w, 1] - A[w, 1], x0[w, 2] - A[w, 2]
        nt = 2
        tr[0], tr[1] = 0.0, 1.0
        for q in range(nr):
            r0, r1, r2 = rays[q, 0], rays[q, 1], rays[q, 2]
            c0, c1, c2 = g1 * r2 - g2 * r1, g2 * r0 - g0 * r2, g0 * r1 - g1 * r0
            d0, d1, d2 = D1 * r2 - D2 * r1, D2 * r0 - D0 * r2, D0 * r1 - D1 * r0
            t = -(c0 * d0 + c1 * d1 + c2 * d2) / max(d0 * d0 + d1 * d1 + d2 * d2, 1e-300)
            if math.isfinite(t):
                tr[nt] = min(max(t, 0.0), 1.0)
                nt += 1
        cuts = np.unique(tr[:nt])
        for c in range(len(cuts) - 1):
            ta, tb = cuts[c], cuts[c + 1]
            if tb - ta <= 1e-12:
                continue
            h = 0.5 * (ta + tb)
            m0, m1, m2 = x0[w, 0] + h * D0 - A[w, 0], x0[w, 1] + h * D1 - A[w, 1], x0[w, 2] + h * D2 - A[w, 2]
            pos = neg = False
            for q in range(nr):
                r0, r1, r2 = rays[q, 0], rays[q, 1], rays[q, 2]
                side = (m1 * r2 - m2 * r1) * N[w, 0] + (m2 * r0 - m0 * r2) * N[w, 1] + (m0 * r1 - m1 * r0) * N[w, 2]
                pos = pos or side > 1e-12
                neg = neg or side < -1e-12
            if pos and neg:
                ow[n], o0[n], o1[n] = w, ta, tb
                n += 1
    return n


def _free_intervals(W, wedge, t0, t1):
    """``[0, 1]`` minus the union of the intervals of each wedge, ``-> (wedge, ta, tb)`` arrays."""
    order = np.lexsort((t0, wedge))
    wedge, t0, t1 = wedge[order], t0[order], t1[order]
    starts = np.searchsorted(wedge, np.arange(W))
    ends = np.searchsorted(wedge, np.arange(W), side="right")
    ow, oa, ob = [], [], []
    free = ends == starts
    fw = np.nonzero(free)[0]
    ow.append(fw)
    oa.append(np.zeros(len(fw)))
    ob.append(np.ones(len(fw)))
    for w in np.nonzero(~free)[0]:
        cur = 0.0
        for a, b in zip(t0[starts[w]:ends[w]], t1[starts[w]:ends[w]]):
            if a > cur:
                ow.append([w])
                oa.append([cur])
                ob.append([a])
            cur = max(cur, b)
        if cur < 1.0:
            ow.append([w])
            oa.append([cur])
            ob.append([1.0])
    return (np.concatenate([np.asarray(x, dtype=np.int64) for x in ow]),
            np.concatenate([np.asarray(x, dtype=float) for x in oa]),
            np.concatenate([np.asarray(x, dtype=float) for x in ob]))


# ----------------------------------------------------------------------------
# All segments of a scene
# ----------------------------------------------------------------------------

def critical_segments(scene, emitters=None, *, resolve=True, stats=None, cull=True):
    """Discontinuity segments of the emitters' VE and EV wedges on every surface, plus the
    contact lines (D0).

    Parameters
    ----------
    emitters : sequence of int, optional
        Emitter surfaces (default: all).
    resolve : bool
        Clip segments where the wedge's lines of sight are hidden (default on; off gives the
        segments of each occluder alone).
    stats : dict, optional
        Filled with ``wedges`` (on some receiver), ``hidden_length_fraction``.
    cull : bool
        Take the occluders of each emitter and receiver from their shaft, by a query of the
        surfaces' hierarchy (:func:`radiosity.geometry.shafts.shaft_surfaces`; default); off, every surface
        (the same segments, in time quadratic in the surfaces).

    Returns
    -------
    Segments
        Raw segments (collinear overlaps not merged), each inside its receiver.
    """
    diag = scene.diagonal
    eps = tol.feature * diag
    emitters = list(scene.emitters if emitters is None else emitters)
    pieces = scene.convex_piece_arrays()
    frames = [s.frame for s in scene.surfaces]
    cpieces = [[geo.to_2d(p, s.frame) for p in s.convex_pieces()] for s in scene.surfaces]
    parts = []
    n_wedges, len_before, len_after = 0, 0.0, 0.0
    for e in emitters:
        wd, feat, shafts = _wedges(scene, e, eps, cull)
        if wd is None:
            continue
        # keep the part of each segment over its receiver (the hull of its parts over the pieces)
        t0 = np.full(len(wd["receiver"]), np.inf)
        t1 = np.full(len(wd["receiver"]), -np.inf)
        for r, m in _by_receiver(wd["receiver"]):
            a2, b2 = geo.to_2d(wd["x0"][m], frames[r]), geo.to_2d(wd["x1"][m], frames[r])
            for p2 in cpieces[r]:
                lo, hi = clip_to_convex(a2, b2, p2)
                ok = hi > lo
                t0[m[ok]] = np.minimum(t0[m[ok]], lo[ok])
                t1[m[ok]] = np.maximum(t1[m[ok]], hi[ok])
        keep = t1 - t0 > 1e-12
        long_enough = np.linalg.norm(wd["x1"] - wd["x0"], axis=1) * np.where(keep, t1 - t0, 0) > tol.segment_min * diag
        keep &= long_enough
        if not keep.any():
            continue
        wd = _restrict(wd, keep, t0[keep], t1[keep])
        W = len(wd["receiver"])
        n_wedges += W
        if resolve:
            # the wedges a surface hides at their own feature first (the edges of a closed mesh that
            # are no silhouette seen from the apex): the other occluders are tested on the rest only
            iw, i0, i1 = _crossing_intervals(wd, feat, eps)
            whole = np.zeros(W, bool)
            whole[iw[(i0 <= 0.0) & (i1 >= 1.0)]] = True
            rest = np.nonzero(~whole)[0]
            bw, b0, b1 = _blocked_intervals({k: v[rest] for k, v in wd.items()}, pieces, shafts, eps)
            bw = rest[bw]
            bw, b0, b1 = np.concatenate([bw, iw]), np.concatenate([b0, i0]), np.concatenate([b1, i1])
            vw, va, vb = _free_intervals(W, bw, b0, b1)
        else:
            vw, va, vb = np.arange(W), np.zeros(W), np.ones(W)
        d = wd["x1"] - wd["x0"]
        a3 = wd["x0"][vw] + va[:, None] * d[vw]
        b3 = wd["x0"][vw] + vb[:, None] * d[vw]
        ln = np.linalg.norm(b3 - a3, axis=1)
        len_before += float(np.linalg.norm(d, axis=1).sum())
        ok = ln > tol.segment_min * diag
        len_after += float(ln[ok].sum())
        vw = vw[ok]
        sharp = {}
        for kind, k in zip(wd["kind"][vw], wd["feature"][vw]):
            if (kind, k) not in sharp:
                sharp[kind, k] = feature_sharpness(feat, kind, k)
        parts.append(Segments(receiver=wd["receiver"][vw], a=a3[ok], b=b3[ok], degree=wd["degree"][vw],
                              kind=wd["kind"][vw], emitter=np.full(len(vw), e), apex=wd["apex"][vw],
                              occluder=np.stack([wd["occ_a"][vw], wd["occ_b"][vw]], axis=1),
                              sharpness=np.array([sharp[kind, k] for kind, k in zip(wd["kind"][vw],
                                                                                    wd["feature"][vw])])))
    # contact lines (those along the receiver's own outline are no discontinuity inside it)
    for r in range(len(scene.surfaces)):
        cs = interior_contact_segments(scene, r)
        if len(cs):
            parts.append(Segments(receiver=np.full(len(cs), r), a=cs[:, 0], b=cs[:, 1],
                                  degree=np.zeros(len(cs), np.int64), kind=np.full(len(cs), "D0"),
                                  emitter=np.full(len(cs), -1), apex=np.full((len(cs), 3), np.nan),
                                  occluder=np.full((len(cs), 2, 3), np.nan), sharpness=np.full(len(cs), np.nan)))
    segs = Segments.concat(parts)
    if stats is not None:
        stats["wedges"] = int(n_wedges)
        stats["hidden_length_fraction"] = float(1 - len_after / len_before) if len_before > 0 else 0.0
    if tol.strict and len(segs):
        normals = np.array([s.normal for s in scene.surfaces])
        origins = np.array([s.outer[0] for s in scene.surfaces])
        for p in (segs.a, segs.b):
            h = np.einsum("ij,ij->i", p - origins[segs.receiver], normals[segs.receiver])
            if np.abs(h).max() > 1e-6 * diag:
                raise AssertionError(f"a discontinuity segment leaves its receiver's plane by {np.abs(h).max()!r}")
    return segs
