"""Umbra and penumbra polygons of planar occluders, per emitter and receiver.

For a convex emitter ``E``, a convex occluder ``O`` and a receiver plane ``P``:
project ``O`` from every vertex of ``E`` onto ``P``; the penumbra (points from
which some of ``E`` is hidden) is the convex hull of the projections, the
umbra (all of ``E`` hidden) their intersection. Only the part of ``O``
strictly between the emitter vertex and ``P`` (in front of both ``E`` and
the receiver) casts a shadow, so ``O`` is clipped to it first, per emitter
vertex. The hull is the penumbra only while ``O`` lies below every vertex of
``E`` (heights above ``P``); where ``O`` reaches the height of part of ``E``
(a tilted emitter, an occluder beside a lamp), emitter points just above ``O``
cast its shadow arbitrarily far, and the penumbra is the section of
``conv(O) + cone{o_i - e_j}`` by ``P`` (:func:`penumbra_general`), unbounded
and cut to the receiver. Non-convex polygons are cut into convex pieces: the penumbra of an
occluder is the union of its pieces' penumbras. Its umbra is not the union of
its pieces' umbras (that misses the points whose view of the emitter is hidden
partly by one piece and partly by the next: a false penumbra along every seam);
it is the umbra of its convex hull ``H`` minus the penumbras of the convex pieces
of ``H`` minus the occluder (its holes and pockets, where light passes), which is
exact (:func:`occluder_umbra`). For a non-convex emitter the penumbra is the
union and the umbra the intersection over the emitter's pieces.

Per emitter and receiver, the occluders' penumbras are united and so are their
umbras (union, not intersection), then clipped to the receiver polygon (holes
included). Polygon algebra is manifold3d's ``CrossSection`` in each
receiver's 2D frame normalised to the unit square (it snaps to a ~2e-9 grid).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from radiosity.geometry import polygons as geo
from radiosity.geometry.shafts import shaft_surfaces
from radiosity.geometry.tolerances import tol


def _cs(contours):
    import manifold3d

    cs = [np.asarray(c, dtype=float) for c in contours if len(c) >= 3]
    if not cs:
        return manifold3d.CrossSection()
    return manifold3d.CrossSection(cs, manifold3d.FillRule.Positive)


def _empty():
    import manifold3d

    return manifold3d.CrossSection()


@dataclass
class ReceiverFrame:
    """A receiver's plane frame and the normalisation of its 2D coordinates to the unit square."""

    frame: tuple  #: (origin, u, v, n)
    lo: np.ndarray  #: (2,) lower corner of the receiver's 2D bounding box
    scale: float  #: its larger side

    @classmethod
    def of(cls, surface):
        p2 = surface.outer_2d()
        lo = p2.min(axis=0)
        return cls(surface.frame, lo, float(np.ptp(p2, axis=0).max()))

    def to_unit(self, p2):
        return (np.asarray(p2, dtype=float) - self.lo) / self.scale

    def from_unit(self, q):
        return np.asarray(q, dtype=float) * self.scale + self.lo

    def to_3d(self, q):
        return geo.to_3d(self.from_unit(q), self.frame)


def receiver_region(surface, rf):
    """The receiver polygon (holes included) as a CrossSection in its unit frame."""
    outer = rf.to_unit(surface.outer_2d())
    holes = [rf.to_unit(h) for h in surface.holes_2d()]  # clockwise: holes under the Positive rule
    return _cs([outer] + holes)


def project_from_point(e, poly, plane_point, plane_normal):
    """Central projection of a polygon from point ``e`` onto a plane.

    The polygon is first clipped to the slab strictly between ``e``'s height
    above the plane and the plane itself.

    Parameters
    ----------
    e : (3,) float
    poly : (k, 3) float, convex
    plane_point, plane_normal : (3,) float

    Returns
    -------
    (j, 3) float or None
        The projected polygon, or None if nothing of it lies between.
    """
    n = plane_normal
    h_e = float(np.dot(e - plane_point, n))
    if h_e <= 0:
        return None
    eps = tol.ray_offset * max(h_e, 1e-300)
    # keep h(x) > eps (in front of the receiver) and h(x) < h_e - eps (below the emitter point)
    q = geo.clip_convex(poly, plane_point, n, eps)
    if len(q) >= 3:
        q = geo.clip_convex(q, plane_point, -n, eps - h_e)
    if len(q) < 3:
        return None
    q = geo.remove_duplicate_points(q)
    if len(q) < 3:
        return None
    t = (h_e / np.maximum(((e - q) @ n), 1e-300))[:, None]  # (e - q).n > 0 since q is below e
    return e + (q - e) * t


def convex_shadow(emitter_pieces, occluder_poly, rf, emitter_normal=None, emitter_point=None, point_shadows=None):
    """Penumbra and umbra of one convex occluder piece, in a receiver's unit frame.

    Parameters
    ----------
    emitter_pieces : list of (k, 3) float
        Convex pieces of the emitter.
    occluder_poly : (m, 3) float
        A convex occluder piece.
    rf : ReceiverFrame
    point_shadows : list, optional
        Gets the occluder's shadow from each emitter vertex (``(j, 2)`` unit-frame polygons,
        counter-clockwise): their edges are the piece's vertex-edge (VE) discontinuity lines, which
        bound the umbra, and, for an occluder narrower than the emitter seen from the receiver
        (no umbra), the plateau inside the penumbra.

    Returns
    -------
    penumbra, umbra : CrossSection
    """
    import manifold3d

    o, u, v, n = rf.frame
    occ = occluder_poly
    if emitter_normal is not None:
        # only the part in front of the emitter can hide it
        occ = geo.clip_convex(occ, emitter_point, emitter_normal)
        if len(occ) < 3:
            return _empty(), _empty()
        occ = geo.remove_duplicate_points(occ)
        if len(occ) < 3:
            return _empty(), _empty()
    pen_parts, umb = [], None
    heights = (occ - o) @ n
    h_occ = float(heights.max())
    occ_unclipped = None  # the occluder's projection polygon where no slab clips it
    for piece in emitter_pieces:
        h_e = (piece - o) @ n
        # Below every emitter vertex (clipped to none of their slabs), the penumbra is the hull
        # of the vertex projections; an occluder reaching an emitter vertex's height (or an
        # emitter behind the receiver plane) needs the general construction.
        separated = bool(h_e.min() > 0 and h_occ <= float((h_e - tol.ray_offset * h_e).min()))
        projs = []
        blocked_all = True
        for e in piece:
            # project_from_point, without its clipping where the slab below e holds all of it
            he = float(np.dot(e - o, n))
            eps = tol.ray_offset * max(he, 1e-300)
            if he > 0 and (heights - eps).min() >= 0 and (-heights - (eps - he)).min() >= 0:
                if occ_unclipped is None:
                    occ_unclipped = geo.remove_duplicate_points(occ)
                p = None
                if len(occ_unclipped) >= 3:
                    qq = occ_unclipped
                    p = e + (qq - e) * (he / np.maximum((e - qq) @ n, 1e-300))[:, None]
            else:
                p = project_from_point(e, occ, o, n)
            if p is None:
                blocked_all = False
                continue
            q = rf.to_unit(geo.to_2d(p, rf.frame))
            if geo.signed_area_2d(q) < 0:
                q = q[::-1]
            projs.append(q)
            if point_shadows is not None:
                point_shadows.append(q)
        if not separated:
            part = penumbra_general(piece, occ, rf)
            if part is not None:
                pen_parts.append(part)
        if not projs:
            umb = _empty()
            continue
        if separated:
            pen_parts.append(manifold3d.CrossSection.hull_points(np.concatenate(projs)))
        if blocked_all:
            inter = _cs([projs[0]])
            for q in projs[1:]:
                inter = inter ^ _cs([q])
        else:
            inter = _empty()
        umb = inter if umb is None else (umb ^ inter)
    pen = _empty()
    for p in pen_parts:
        pen = pen + p
    return pen, (umb if umb is not None else _empty())


#: A penumbra beyond a side of the unit square by less than this (unit frame) is none
#: (manifold3d snaps to a ~2e-9 grid).
SEPARATION = 1e-9
#: Box, in a receiver's unit frame (the receiver lies in [0, 1]^2), to which unbounded
#: penumbras are cut before the polygon algebra: clipping to it changes nothing on the receiver.
UNIT_BOX = (-1.0, 2.0)


def penumbra_general(emitter_piece, occluder_poly, rf):
    """Penumbra of a convex occluder from a convex emitter piece on a receiver's plane, for
    any heights of the two (in the receiver's unit frame, cut to :data:`UNIT_BOX`).

    A receiver point ``x`` (height 0) is partly shadowed when some segment from ``x`` to an
    emitter point ``e`` meets the occluder, at ``o = (1 - t) x + t e`` with ``0 <= t < 1``.
    The set of such ``x`` in space is the image of the convex set ``{(o, t e, t)}`` under the
    projective map ``(o - t e) / (1 - t)``, positive on it, hence convex:
    ``S = conv(O) + cone{o_i - e_j}`` over the vertices. Its section by the receiver plane is
    ``conv{o_k + h_k / (-h_ij) d_ij : h_ij < 0} + cone(R)``, with ``d_ij = o_i - e_j``,
    heights ``h`` above the plane, and ``R`` the horizontal directions of ``cone{d_ij}``
    (``d_ij`` with ``h_ij = 0`` and ``h_ab d_cd - h_cd d_ab`` for ``h_ab > 0 > h_cd``).
    When the occluder lies below every emitter vertex this is the hull of the projections of
    the occluder from the emitter's vertices; when it reaches the height of part of the
    emitter, emitter points just above it cast shadow arbitrarily far (``R`` is not empty),
    which the vertex projections miss.

    Only the part of the occluder more than ``tol.ray_offset`` times the emitter's height
    above the receiver plane counts (as for :func:`project_from_point`).

    Returns
    -------
    CrossSection or None (no shadow)
    """
    o, u, v, n = rf.frame
    if len(occluder_poly) < 3:
        return None
    e = np.asarray(emitter_piece, dtype=float)
    h_e = (e - o) @ n
    eps = tol.ray_offset * max(float(h_e.max()), 1e-300)
    q = geo.clip_convex(occluder_poly, o, n, eps)
    if len(q) < 3:
        return None
    q = geo.remove_duplicate_points(q)
    if len(q) < 3:
        return None
    h_q = (q - o) @ n
    d = (q[:, None, :] - e[None, :, :]).reshape(-1, 3)  # o_i - e_j
    h_d = d @ n
    flat = np.abs(h_d) <= 1e-12 * np.linalg.norm(d, axis=1)
    down, up = (h_d < 0) & ~flat, (h_d > 0) & ~flat
    if not down.any():
        return None  # no segment from the occluder down to the plane
    # the section's vertices lie on the rays o_k + s d_ij (h_ij < 0) of S
    pts = (q[:, None, :] + (h_q[:, None] / -h_d[down][None, :])[..., None] * d[down][None]).reshape(-1, 3)
    p2 = rf.to_unit(geo.to_2d(pts, rf.frame))
    rays = [d[flat]]
    if up.any():
        rays.append((h_d[up][:, None, None] * d[down][None] - h_d[down][None, :, None] * d[up][:, None]).reshape(-1, 3))
    rays = np.concatenate(rays)
    r2 = np.stack([rays @ u, rays @ v], axis=1)  # unit-frame directions (the scale is irrelevant)
    nr = np.linalg.norm(r2, axis=1)
    r2 = r2[nr > 0] / nr[nr > 0, None]
    # nothing to do when a side of the unit square (which holds the receiver) has all of it
    # beyond, within the polygon algebra's grid
    for k in (0, 1):
        if (p2[:, k].max() <= SEPARATION and (r2[:, k] <= SEPARATION).all()) or \
                (p2[:, k].min() >= 1 - SEPARATION and (r2[:, k] >= -SEPARATION).all()):
            return None
    if len(r2):
        # the cone of the directions, sampled at most 45 degrees apart, reached far enough
        # that the truncation lies outside UNIT_BOX
        phi = np.sort(np.arctan2(r2[:, 1], r2[:, 0]))
        gaps = np.diff(np.concatenate([phi, phi[:1] + 2 * math.pi]))
        g = int(np.argmax(gaps))
        start, arc = phi[(g + 1) % len(phi)], 2 * math.pi - float(gaps[g])
        ang = start + np.linspace(0.0, arc, int(math.ceil(arc / (math.pi / 4))) + 1)
        dirs = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        reach = 4.0 * (float(np.abs(p2).max()) + 5.0)
        p2 = _hull_2d(p2)
        p2 = np.concatenate([p2, (p2[:, None, :] + reach * dirs[None]).reshape(-1, 2)])
    poly = _hull_2d(p2)
    lo, hi = UNIT_BOX
    for c, nrm in (((lo, lo), (1.0, 0.0)), ((lo, lo), (0.0, 1.0)), ((hi, hi), (-1.0, 0.0)), ((hi, hi), (0.0, -1.0))):
        if len(poly) < 3:
            return None
        poly = geo.clip_convex(poly, np.array(c), np.array(nrm))
    if len(poly) < 3 or geo.signed_area_2d(poly) <= 0:
        return None
    return _cs([poly])


def _hull_2d(points):
    """Convex hull (Andrew's monotone chain), counter-clockwise, ``(n, 2) -> (k, 2)``."""
    pts = sorted(set(map(tuple, np.asarray(points, dtype=float).tolist())))
    if len(pts) < 3:
        return np.array(pts)

    def half(seq):
        out = []
        for p in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (p[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


@dataclass
class Shadow:
    """Umbra and penumbra of all occluders of one emitter (or emitter cluster) on one receiver."""

    receiver: int
    emitters: tuple  #: surface indices of the emitter (cluster)
    rf: ReceiverFrame
    penumbra: object  #: CrossSection, unit frame, clipped to the receiver
    umbra: object  #: CrossSection, unit frame, clipped to the receiver, inside the penumbra
    #: per emitter and occluding surface, ``(penumbra, point shadows)``: the occluder's own
    #: penumbra and its pieces' shadows from each emitter vertex (:func:`convex_shadow`'s
    #: ``point_shadows``), CrossSections in the unit frame clipped to the receiver. The union keeps
    #: only the outline of the penumbras' overlap, these their own contours (:meth:`occluder_regions`)
    parts: tuple = ()

    def contours(self, which, space="2d"):
        """Contours of ``penumbra`` or ``umbra`` (outer counter-clockwise, holes clockwise).

        ``space``: ``"unit"``, ``"2d"`` (receiver frame) or ``"3d"``.
        """
        cs = getattr(self, which)
        out = []
        for c in cs.to_polygons():
            c = np.asarray(c, dtype=float)
            if space == "unit":
                out.append(c)
            elif space == "2d":
                out.append(self.rf.from_unit(c))
            else:
                out.append(self.rf.to_3d(c))
        return out

    def occluder_regions(self, lines=True):
        """Regions whose contours are each occluder's own shadow lines where it is partly lit:
        its penumbra (:attr:`parts`) within the union's penumbra, less the umbra, and with
        ``lines`` also that region's parts shadowed from each emitter vertex, for an occluder that
        casts no umbra on the receiver.

        A shadow boundary of one occluder that falls inside another's penumbra is still a
        discontinuity of the light, which the union's contours do not show (the Vega room's
        mullion shadows across the window's penumbra on the floor). An occluder narrower than
        the emitter seen from the receiver (a mullion seen from the floor) has no umbra, and the
        light under it falls, stays flat and rises again: the vertex-edge lines between (the
        edges of its shadows from the emitter's vertices) are not on the penumbra's contour.
        Where there is an umbra, its contour and the penumbra's bound the ramp between, and the
        vertex lines are left out (each would add elements for a change of slope inside it).
        Parts of these contours repeat the union's.

        Returns
        -------
        list of CrossSection (unit frame)
        """
        out = []
        for p, points in self.parts:
            part = (p ^ self.penumbra) - self.umbra
            if part.is_empty():
                continue
            out.append(part)
            qs = points if lines else ()
            if not qs:
                continue
            inter = qs[0]
            for q in qs[1:]:
                inter = inter ^ q
            if inter.is_empty():  # no umbra: the plateau's lines are inside the penumbra
                out += [r for r in (q ^ part for q in qs) if not r.is_empty()]
        return out

    def area(self, which):
        """Area of ``penumbra`` or ``umbra`` in scene units."""
        return getattr(self, which).area() * self.rf.scale ** 2


def occluder_pieces(scene, receiver, emitters):
    """Convex pieces of every surface that can occlude ``emitters`` from ``receiver``: those whose
    boxes meet the shaft of the receiver and one of the emitters (:mod:`radiosity.geometry.shafts`), in
    the order of the scene, ``-> [(surface index, pieces)]``."""
    skip = {receiver, *emitters}
    found = np.unique(np.concatenate([shaft_surfaces(scene, receiver, e) for e in emitters]))
    return [(int(k), scene.surfaces[k].convex_pieces()) for k in found if int(k) not in skip]


def aperture_pieces(surface):
    """The convex hull of a surface and the convex pieces of the hull minus the surface.

    Returns
    -------
    hull : (k, 3) float
    pieces : list of (j, 3) float
        Convex pieces of the surface's holes and of the pockets between its outline and
        its hull (where light passes through the hull).
    """
    return surface.memo("apertures", _apertures)


def _apertures(surface):
    frame = surface.frame
    outer = surface.outer_2d()
    lo = outer.min(axis=0)
    size = float((outer.max(axis=0) - lo).max())
    hull = _hull_2d((outer - lo) / size)
    region = _cs([(outer - lo) / size] + [(h - lo) / size for h in surface.holes_2d()])  # holes clockwise
    gaps = _cs([hull]) - region
    pieces = []
    for c in gaps.to_polygons():
        c = np.asarray(c, dtype=float)
        if len(c) < 3 or geo.signed_area_2d(c) <= tol.area:
            continue  # a grid-level sliver of the difference
        for q in geo.convex_pieces_2d(c):
            if geo.signed_area_2d(q) > tol.area:
                pieces.append(geo.to_3d(q * size + lo, frame))
    return geo.to_3d(hull * size + lo, frame), pieces


def occluder_umbra(surface, emitter_pieces, rf, emitter_normal, emitter_point):
    """Umbra of a whole (non-convex) occluder surface, in a receiver's unit frame.

    A receiver point is in the umbra of ``S`` when every segment from it to the emitter
    meets ``S``: when the segments all meet the hull ``H`` of ``S`` (the umbra of ``H``)
    and none passes through ``H`` minus ``S`` (outside the penumbra of each convex piece
    of ``H - S``). Both sets clip the occluder the same way, so this is exact.

    Returns
    -------
    CrossSection
    """
    hull, gaps = aperture_pieces(surface)
    if float(((hull - rf.frame[0]) @ rf.frame[3]).max()) <= 0:
        return _empty()
    _, umb = convex_shadow(emitter_pieces, hull, rf, emitter_normal, emitter_point)
    for g in gaps:
        if umb.is_empty():
            break
        if float(((g - rf.frame[0]) @ rf.frame[3]).max()) <= 0:
            continue  # behind the receiver: no light reaches the receiver through it
        p, _ = convex_shadow(emitter_pieces, g, rf, emitter_normal, emitter_point)
        umb = umb - p
    return umb


def shadow(scene, receiver, emitters, *, occluders=None):
    """Union of the penumbras and of the umbras of all occluders on ``receiver``.

    Parameters
    ----------
    receiver : int
        Surface index.
    emitters : sequence of int
        Surface indices of one emitter or one emitter cluster: the penumbra is the
        union over the cluster, the umbra the intersection.
    occluders : sequence of int, optional
        Limit the occluders to these surfaces.

    Returns
    -------
    Shadow
    """
    surf = scene.surfaces[receiver]
    rf = ReceiverFrame.of(surf)
    region = receiver_region(surf, rf)
    pen_all, umb_all = _empty(), None
    parts = []
    for em in emitters:
        esurf = scene.surfaces[em]
        epieces = [p for p in esurf.convex_pieces()
                   if np.max((p - surf.outer[0]) @ surf.normal) > 0]  # emitter parts in front of the receiver
        pen, umb = _empty(), _empty()
        if not epieces or float(((surf.outer - esurf.outer[0]) @ esurf.normal).max()) <= 0:
            # the receiver is wholly behind the emitter's plane (or the emitter behind the
            # receiver's): the emitter lights none of it, so none of it is in its shadow
            pen_all = pen_all + pen
            umb_all = umb if umb_all is None else (umb_all ^ umb)
            continue
        for k, pieces in occluder_pieces(scene, receiver, [em]):
            if occluders is not None and k not in occluders:
                continue
            own, points = _empty(), []
            for piece in pieces:
                if float(((piece - surf.outer[0]) @ surf.normal).max()) <= 0:
                    continue  # wholly behind the receiver's plane: no shadow (and none computed)
                p, u = convex_shadow(epieces, piece, rf, esurf.normal, esurf.outer[0], point_shadows=points)
                pen = pen + p
                own = own + p
                if len(pieces) == 1:
                    umb = umb + u
            own = own ^ region
            if not own.is_empty():
                parts.append((own, tuple(q for q in (_cs([c]) ^ region for c in points) if not q.is_empty())))
            if len(pieces) > 1:
                umb = umb + occluder_umbra(scene.surfaces[k], epieces, rf, esurf.normal, esurf.outer[0])
        pen_all = pen_all + pen
        umb_all = umb if umb_all is None else (umb_all ^ umb)
    pen_all = pen_all ^ region
    umb_all = (umb_all if umb_all is not None else _empty()) ^ pen_all
    return Shadow(receiver, tuple(emitters), rf, pen_all, umb_all, tuple(parts))


def simplify(sh, *, merge=0.01, angle_deg=10.0, surface=None):
    """The report's two heuristics on a shadow's contours: merge close points and drop
    nearly straight vertices; the simplified umbra is clipped to the simplified penumbra.

    Before that, parts of the regions thinner than ``merge`` are removed (a morphological
    opening of the shadow and, with ``surface``, of the lit rest), so that no sliver of shadow,
    thin lit gap or wedge against the receiver's edge survives to force tiny triangles.

    Parameters
    ----------
    merge : float
        Points closer than this fraction of the receiver's size are merged.
    angle_deg : float
        Vertices where the contour turns by less than this are dropped.
    surface : Surface, optional
        The receiver; when given, the results are clipped to it again.
    """
    import manifold3d

    region = receiver_region(surface, sh.rf) if surface is not None else None
    miter = manifold3d.JoinType.Miter

    def opening(cs):
        return cs.offset(-0.5 * merge, miter, 2.0).offset(0.5 * merge, miter, 2.0)

    def simp(cs):
        if merge > 0 and not cs.is_empty():
            cs = opening(cs)
            if region is not None:
                cs = cs ^ region
                cs = region - opening(region - cs)  # thin lit gaps, e.g. along the receiver's edge
        out = []
        for c in cs.to_polygons():
            c = simplify_contour(np.asarray(c, dtype=float), merge, math.radians(angle_deg))
            if c is not None:
                out.append(c)
        res = _cs(out)
        return res ^ region if region is not None else res

    pen = simp(sh.penumbra)
    umb = simp(sh.umbra) ^ pen
    kept = [(simp(p), tuple(simp(q) for q in qs)) for p, qs in sh.parts]
    kept = tuple((p, tuple(q for q in qs if not q.is_empty())) for p, qs in kept if not p.is_empty())
    return Shadow(sh.receiver, sh.emitters, sh.rf, pen, umb, kept)


def simplify_contour(c, merge, angle):
    """Merge vertices closer than ``merge`` and drop those turning by less than ``angle``.

    Parameters
    ----------
    c : (n, 2) float
    merge : float
    angle : float, radians

    Returns
    -------
    (k, 2) float or None when fewer than 3 vertices remain
    """
    c = np.asarray(c, dtype=float)
    changed = True
    while changed and len(c) > 3:
        changed = False
        d = np.linalg.norm(np.roll(c, -1, axis=0) - c, axis=1)
        k = int(np.argmin(d))
        if d[k] < merge:
            nxt = (k + 1) % len(c)
            mid = 0.5 * (c[k] + c[nxt])
            c = np.delete(c, nxt, axis=0)
            c[k if k < nxt else k - 1] = mid
            changed = True
            continue
        a = c - np.roll(c, 1, axis=0)
        b = np.roll(c, -1, axis=0) - c
        turn = np.abs(np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], (a * b).sum(1)))
        k = int(np.argmin(turn))
        if turn[k] < angle:
            c = np.delete(c, k, axis=0)
            changed = True
    if len(c) < 3 or abs(geo.signed_area_2d(c)) < 1e-12:
        return None
    return c


def cluster_emitters(scene, *, color_tol=0.15, distance=0.5):
    """Group emitters of similar colour that lie close together (for meshing).

    Two emitters join a cluster when their radiance chromaticities differ by
    less than ``color_tol`` and their centroids are closer than ``distance``
    times the scene diagonal.

    Returns
    -------
    list of tuple of int
    """
    ems = scene.emitters
    chroma = {k: scene.material_of(scene.surfaces[k]).radiance / scene.material_of(scene.surfaces[k]).radiance.sum()
              for k in ems}
    cent = {k: scene.surfaces[k].outer.mean(axis=0) for k in ems}
    clusters = []
    for k in ems:
        for cl in clusters:
            j = cl[0]
            if np.abs(chroma[k] - chroma[j]).max() < color_tol and \
                    np.linalg.norm(cent[k] - cent[j]) < distance * scene.diagonal:
                cl.append(k)
                break
        else:
            clusters.append([k])
    return [tuple(c) for c in clusters]


def check_shadow(sh, surface):
    """Strict-mode invariants: umbra inside penumbra, penumbra inside the receiver."""
    rel = 1e-7
    if (sh.umbra - sh.penumbra).area() > rel * max(sh.penumbra.area(), 1e-30) + 1e-14:
        raise AssertionError(f"umbra outside penumbra on {surface.name}")
    region = receiver_region(surface, sh.rf)
    if (sh.penumbra - region).area() > rel * region.area() + 1e-14:
        raise AssertionError(f"penumbra outside the receiver {surface.name}")
