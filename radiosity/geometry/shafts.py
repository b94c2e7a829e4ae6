"""Shaft culling: the surfaces that can stand between a receiver and an emitter.

Every segment from a point of an emitter to a point of a receiver lies in the convex hull of the
two polygons (the shaft; Haines and Wallace 1994 bound it by planes through the two boxes'
edges, here the hull of the two polygons themselves). A surface that meets no such segment
casts no shadow of that emitter on that receiver, so the shadow computations
(:func:`radiosity.visibility.shadows.shadow`) take only the surfaces whose bounding boxes meet the shaft.
They are found by a query of a bounding-volume hierarchy over the surfaces' boxes
(:class:`SurfaceBVH`, built once per scene): a node whose box lies wholly outside one of the
shaft's planes is skipped with everything under it, so a query visits the surfaces near the
shaft, not all of them.
"""

from __future__ import annotations

import numpy as np

from radiosity.geometry.bvh import SurfaceBVH


def hull_planes(points):
    """Outward planes ``(F, 4)`` (``n . x <= d`` inside) of the convex hull of ``(m, 3)`` points;
    for points in one plane (a receiver and an emitter that are coplanar), the planes of their
    bounding box instead."""
    from scipy.spatial import ConvexHull, QhullError

    p = np.asarray(points, dtype=float)
    try:
        eq = ConvexHull(p).equations  # (F, 4): n . x + c <= 0 inside
        return np.concatenate([eq[:, :3], -eq[:, 3:]], axis=1)
    except QhullError:
        lo, hi = p.min(axis=0), p.max(axis=0)
        eye = np.eye(3)
        return np.concatenate([np.concatenate([eye, hi[:, None]], axis=1),
                               np.concatenate([-eye, -lo[:, None]], axis=1)])


def shaft_surfaces(scene, receiver, emitter, eps=None):
    """Surfaces (other than the two) whose bounding boxes meet the convex hull of the receiver and
    the emitter, sorted, ``(k,) int``; ``eps`` (default the scene's feature tolerance times its
    diagonal) widens the shaft."""
    from radiosity.geometry.tolerances import tol

    eps = tol.feature * scene.diagonal if eps is None else eps
    r, e = scene.surfaces[receiver], scene.surfaces[emitter]
    found = SurfaceBVH.of(scene).query(hull_planes(np.concatenate([r.outer, e.outer])), eps)
    return found[(found != receiver) & (found != emitter)]
