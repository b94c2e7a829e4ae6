"""Triangle meshes back to the planar polygons of a scene: contours from a mesh's topology,
coplanar neighbours merged, and faces cleaned as Mitsuba renders them (zero-area and repeated
faces dropped, non-planar faces split), for the importers (:mod:`radiosity.scene.importer`)."""

from __future__ import annotations

import numpy as np

from radiosity.geometry import polygons as geo
from radiosity.geometry.tolerances import tol
from radiosity.scene.files import coplanar_union


def mesh_loops(vertices, faces, normal):
    """The contours of a set of coplanar triangles, by their topology: ``[(outer, holes)]`` with
    exact vertex coordinates, or None where the boundary is not a set of simple loops.

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int
        Counter-clockwise seen from the front (``normal``).

    Each contour starts at its lowest vertex index and the holes come in the order of their lowest
    index: triangles on :meth:`radiosity.scene.model.Surface.loop_triangles` give back the surface.
    """
    f = np.asarray(faces, dtype=np.int64)
    a, b = f.reshape(-1), np.roll(f, -1, axis=1).reshape(-1)
    n = len(vertices) + 1
    fwd, rev = a * n + b, b * n + a
    if len(np.unique(fwd)) < len(fwd):
        return None  # an edge used twice the same way: not an oriented surface
    boundary = ~np.isin(fwd, rev)
    nxt = {}
    for u, w in zip(a[boundary].tolist(), b[boundary].tolist()):
        if u in nxt:
            return None  # two boundary edges leave one vertex
        nxt[u] = w
    loops = []
    while nxt:
        start = min(nxt)
        loop = [start]
        cur = nxt.pop(start)
        while cur != start:
            if cur not in nxt:
                return None
            loop.append(cur)
            cur = nxt.pop(cur)
        loops.append(loop)
    V = np.asarray(vertices, dtype=float)
    frame = geo.plane_frame(np.asarray(normal, dtype=float), V[loops[0][0]])
    areas = [geo.signed_area_2d(geo.to_2d(V[lp], frame)) for lp in loops]
    outers = [i for i, x in enumerate(areas) if x > 0]
    if len(outers) != 1:
        return None
    holes = [V[lp] for i, lp in enumerate(loops) if i != outers[0]]
    return [(V[loops[outers[0]]], holes)]


def clean_faces(polys):
    """Faces as Mitsuba renders them: zero-area faces and repeated ones (the same vertices) dropped,
    non-planar faces of more than three vertices split into a fan of triangles from their first
    vertex (as Mitsuba's OBJ loader triangulates every face).

    Parameters
    ----------
    polys : list of (name, material, (k, 3) float)

    Returns
    -------
    polys : list of (name, material, (k, 3) float)
    counts : dict
        ``degenerate``, ``duplicate`` and ``split`` face counts.
    """
    out, seen = [], set()
    counts = {"degenerate": 0, "duplicate": 0, "split": 0}
    for name, mat, P in polys:
        P = np.asarray(P, dtype=float)
        d = geo.diameter(P)
        av = geo.area_vector(P)
        if not d > 0 or np.linalg.norm(av) <= tol.area * d * d:
            counts["degenerate"] += 1
            continue
        key = tuple(sorted(map(tuple, P.round(12).tolist())))
        if key in seen:
            counts["duplicate"] += 1
            continue
        seen.add(key)
        n = av / np.linalg.norm(av)
        if len(P) > 3 and np.abs((P - P.mean(axis=0)) @ n).max() > tol.planarity * d:
            counts["split"] += 1
            for k in range(1, len(P) - 1):
                t = P[[0, k, k + 1]]
                td = geo.diameter(t)
                if np.linalg.norm(geo.area_vector(t)) > tol.area * td * td:
                    out.append((f"{name}.t{k - 1}", mat, t))
            continue
        out.append((name, mat, P))
    return out, counts


def clean_note(path, counts):
    parts = [f"{counts['degenerate']} zero-area face(s) dropped" if counts["degenerate"] else "",
             f"{counts['duplicate']} repeated face(s) dropped" if counts["duplicate"] else "",
             f"{counts['split']} non-planar face(s) split into triangles" if counts["split"] else ""]
    parts = [x for x in parts if x]
    return [f"{path.name}: " + "; ".join(parts) + " (as Mitsuba renders them)"] if parts else []


def triangle_polygons(vertices, faces):
    """Planar polygons of a triangle mesh: coplanar neighbours merged into one polygon (with holes)
    by their shared edges, exact coordinates kept, ``-> [(outer (k, 3), holes)]``. A group whose
    boundary is not a set of simple loops is merged by a polygon union instead."""
    import trimesh

    V = np.asarray(vertices, dtype=float)
    F = np.asarray(faces, dtype=np.int64)
    # identical vertices welded, the first of each kept (its index orders the contours)
    _, first, inv = np.unique(V, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)
    rank = np.empty(len(first), dtype=np.int64)
    rank[order] = np.arange(len(first))
    W, F = V[first[order]], rank[inv.reshape(-1)][F]
    tm = trimesh.Trimesh(W, F, process=False)
    groups = [np.asarray(g) for g in tm.facets]
    grouped = np.zeros(len(F), dtype=bool)
    for g in groups:
        grouped[g] = True
    groups += [np.array([k]) for k in np.nonzero(~grouped)[0]]
    groups.sort(key=lambda g: int(g.min()))
    out = []
    for g in groups:
        normal = geo.area_vector(W[F[g[0]]])
        loops = mesh_loops(W, F[g], normal)
        if loops is None:  # not simple loops: a polygon union, still in double precision
            loops = coplanar_union(W[F[g]])
        out.extend(loops)
    return out


def clean_triangles(vertices, faces):
    """:func:`clean_faces` for a triangle mesh, as arrays: zero-area triangles and repeats (the
    same three vertex indices) dropped, ``-> (faces (k, 3) int, counts)``."""
    V, F = np.asarray(vertices, dtype=float), np.asarray(faces, dtype=np.int64)
    T = V[F]  # (m, 3, 3)
    d = np.max(np.linalg.norm(T - np.roll(T, 1, axis=1), axis=-1), axis=1)
    area = 0.5 * np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]), axis=1)
    ok = (d > 0) & (area > tol.area * d * d)
    _, first = np.unique(np.sort(F[ok], axis=1), axis=0, return_index=True)
    counts = {"degenerate": int((~ok).sum()), "duplicate": int(ok.sum() - len(first)), "split": 0}
    return F[ok][np.sort(first)], counts
