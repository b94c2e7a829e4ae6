"""Contact lines: the edges of one surface that lie on another (an occluder touching a receiver,
as a box standing on a floor). They are D0 discontinuities of the receiver's illumination (a
value jump), found once per scene through a k-d tree of the edges' midpoints; those along the
receiver's own outline (a neighbour's shared edge) part none of its elements and are left out
where a discontinuity inside the surface is wanted (:func:`interior_contact_segments`).
"""

from __future__ import annotations

import numpy as np

from radiosity.geometry import polygons as geo
from radiosity.geometry.tolerances import tol


def contact_segments(scene, k):
    """Edges of other surfaces lying on surface ``k`` (an occluder touching it: D0 discontinuities).

    Returns
    -------
    (m, 2, 3) float
        In the order of the other surfaces, then of their contours and edges.
    """
    return contact_lines(scene)[k]


def interior_contact_segments(scene, k):
    """:func:`contact_segments` of surface ``k`` less those along its own edges (a neighbour's
    shared edge: it crosses none of the surface's elements and parts none of them), ``(m, 2, 3)``
    (found once per scene for all surfaces, cached on it)."""
    def build(scene):
        eps = tol.feature * scene.diagonal
        return [cs[~_on_outline(scene.surfaces[j], cs, eps)] if len(cs) else cs
                for j, cs in enumerate(contact_lines(scene))]

    return scene.memo("interior_contacts", build)[k]


def contact_lines(scene):
    """:func:`contact_segments` of every surface, found once per scene (cached on it) through a
    k-d tree of the edges' midpoints: a surface tests only the edges whose midpoint lies in its
    bounding sphere, so the search grows as ``n log n`` with the surfaces, not ``n**2``.

    Returns
    -------
    list of (m, 2, 3) float, one per surface
    """
    return scene.memo("contact_lines", _contact_lines)


def _contact_lines(scene):
    from scipy.spatial import cKDTree

    eps = tol.contact * scene.diagonal
    a, b, owner = [], [], []
    for j, t in enumerate(scene.surfaces):
        for c in [t.outer] + list(t.holes):
            a.append(c)
            b.append(np.roll(c, -1, axis=0))
            owner.append(np.full(len(c), j))
    a, b, owner = np.concatenate(a), np.concatenate(b), np.concatenate(owner)
    normals = np.array([t.normal for t in scene.surfaces])
    tree = cKDTree(0.5 * (a + b))
    out = []
    for k, s in enumerate(scene.surfaces):
        pts = np.concatenate([s.outer] + list(s.holes))
        centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
        radius = float(np.linalg.norm(pts - centre, axis=1).max()) + eps
        cand = np.sort(np.asarray(tree.query_ball_point(centre, radius), dtype=np.int64))
        # parallel surfaces touch along no edge of theirs on this one
        cand = cand[(owner[cand] != k) & (np.abs(np.abs(normals[owner[cand]] @ s.normal) - 1) >= 1e-9)]
        da, db = (a[cand] - s.outer[0]) @ s.normal, (b[cand] - s.outer[0]) @ s.normal
        cand = cand[(np.abs(da) < eps) & (np.abs(db) < eps)]
        if len(cand):
            mid = geo.to_2d(0.5 * (a[cand] + b[cand]), s.frame)
            inside = geo.points_in_contour(mid, s.outer_2d())
            for hh in s.holes_2d():
                inside &= ~geo.points_in_contour(mid, hh)
            # a midpoint on the surface's outline (a neighbour's shared edge) is in, whatever the
            # rounding of the containment test there
            cand = cand[inside | _near_contours(mid, [s.outer_2d()] + s.holes_2d(), eps)]
        out.append(np.stack([a[cand], b[cand]], axis=1).reshape(-1, 2, 3))
    return out


def _near_contours(p, contours, eps):
    """Which 2D points ``(m, 2)`` lie within ``eps`` of an edge of the ``contours``, ``-> (m,) bool``."""
    a = np.concatenate(contours)
    b = np.concatenate([np.roll(c, -1, axis=0) for c in contours])
    d = b - a
    ll = np.maximum((d * d).sum(1), 1e-300)
    t = np.clip(((p[:, None] - a[None]) * d[None]).sum(-1) / ll[None], 0, 1)
    return (np.linalg.norm(p[:, None] - (a[None] + t[..., None] * d[None]), axis=-1) < eps).any(axis=1)


def _on_outline(surface, segs3, eps):
    """Which 3D segments ``(m, 2, 3)`` run along an edge of the surface's contours, ``-> (m,) bool``."""
    c2 = [geo.to_2d(c, surface.frame) for c in [surface.outer] + list(surface.holes)]
    a = np.concatenate(c2)
    b = np.concatenate([np.roll(c, -1, axis=0) for c in c2])
    p = geo.to_2d(segs3.reshape(-1, 3), surface.frame).reshape(-1, 2, 2)
    out = np.ones((len(p), len(a)), bool)
    d = b - a
    ll = np.maximum((d * d).sum(1), 1e-300)
    for end in (p[:, 0], p[:, 1], p.mean(axis=1)):
        t = ((end[:, None] - a[None]) * d[None]).sum(-1) / ll[None]
        q = a[None] + np.clip(t, 0, 1)[..., None] * d[None]
        out &= np.linalg.norm(end[:, None] - q, axis=-1) < 100 * eps  # (m, edges): all three on one edge
    return out.any(axis=1)
