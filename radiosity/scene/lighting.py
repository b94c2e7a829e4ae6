"""Whether anything in a scene can be lit, checked before any work.
"""

from __future__ import annotations

import numpy as np

from radiosity.geometry.polygons import polygon_area_vectors as geo_area_vectors
from radiosity.geometry.tolerances import tol


def lighting_problem(scene):
    """Why nothing in ``scene`` can be lit, or None: no emitter has another surface strictly in front
    of it that faces it back (the test of :func:`facing`, on the surfaces' convex pieces; an
    emitter lights other emitters too). Such a scene solves to its emitters' own light and nothing
    else, and its path-traced image shows only them."""
    verts, nv, owner, normal = scene.convex_piece_arrays()
    valid = np.arange(verts.shape[1])[None, :] < nv[:, None]
    centre = np.einsum("mvk,mv->mk", verts, valid) / nv[:, None]
    scale = np.sqrt(np.linalg.norm(geo_area_vectors(verts), axis=1))
    emitting = np.zeros(len(scene.surfaces), bool)
    emitting[scene.emitters] = True
    for e in np.nonzero(emitting[owner])[0]:
        other = np.nonzero(owner != owner[e])[0]
        ev = verts[e, :nv[e]]
        # a vertex of the other piece in front of the emitter, and an emitter vertex in front of it
        d_r = np.where(valid[other], np.einsum("mvk,k->mv", verts[other] - centre[e], normal[e]), -np.inf).max(axis=1)
        d_e = (np.einsum("vk,mk->mv", ev, normal[other])
               - np.einsum("mk,mk->m", centre[other], normal[other])[:, None]).max(axis=1)
        eps = tol.facing * np.maximum(scale[e], scale[other])
        if np.any((d_r > eps) & (d_e > eps)):
            return None
    if len(scene.surfaces) == len(scene.emitters) == 1:
        return "its only surface is an emitter, with nothing to light"
    return ("its emitters face no other surface: none lies in front of an emitter and faces it (an emitter "
            "shines on its front side only, the side from which its vertices run counter-clockwise)")


def check_lit(scene):
    """Raise :class:`~radiosity.scene.files.SceneError` naming the scene's file when nothing in it can be
    lit (:func:`lighting_problem`); called before any work."""
    from radiosity.scene.files import SceneError

    why = lighting_problem(scene)
    if why is not None:
        raise SceneError(scene.path, None, f"nothing to light: {why}")
