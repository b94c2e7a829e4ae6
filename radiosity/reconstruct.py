"""Reconstruction of a solution for display: the triangles and values the image is made of.

``constant``: every leaf shows its own radiosity (the report's images).
``gouraud``: radiosity at mesh vertices, averaged over the leaves of the same
surface around each vertex, interpolated linearly. T-vertices (a vertex of a
finer leaf lying on the edge of a coarser neighbour) are inserted into the
coarser leaf, which is then triangulated around its centroid, so the
interpolated surface has no cracks and no bands. Where an occluder touches the
surface (a D0 discontinuity, e.g. a table leg on the floor), vertices on the
contact line are kept apart per side, so the step in radiosity stays sharp.

With the solver's ``exact_direct`` option, direct lighting is evaluated exactly at the
display's points (:func:`radiosity.direct.direct_irradiance`) and added to the hierarchical
solution's indirect part. :mod:`radiosity.render` turns a :class:`Reconstruction` into an image.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from . import geometry as geo
from .direct import direct_irradiance
from .discontinuities import contact_segments
from .formfactor import quadrature
from .stats import ExactDirectStats
from .tolerances import tol

DISPLAYS = ("constant", "gouraud")


@dataclass
class Reconstruction:
    """A solution as triangles with radiosity values, ready to render."""

    vertices: np.ndarray  #: (n, 3) float, lifted off their surfaces by the ray offset
    faces: np.ndarray  #: (m, 3) int
    values: np.ndarray  #: (n, 3) radiosity per vertex, or (m, 3) per face
    per_vertex: bool
    display: str
    exact_direct: ExactDirectStats | None = None


def leaf_polygons(h, leaves):
    """Unpadded leaf polygons, list of ``(k, 3)`` float."""
    return [h.verts[e, : h.nverts[e]] for e in leaves]


def constant_mesh(h, leaves, values):
    """Fan-triangulated leaves with one value per face.

    Returns
    -------
    vertices : (n, 3) float
    faces : (m, 3) int
    face_values : (m, c) float
    """
    nv = h.nverts[leaves]
    V = h.verts.shape[1]
    base = np.arange(len(leaves)) * V
    verts = h.verts[leaves].reshape(-1, 3)
    k = np.arange(1, V - 1)
    tri_ok = k[None, :] < (nv[:, None] - 1)  # fan triangle (0, k, k+1) exists
    rows, cols = np.nonzero(tri_ok)
    faces = np.stack([base[rows], base[rows] + k[cols], base[rows] + k[cols] + 1], axis=1)
    return verts, faces, np.asarray(values)[rows]


def gouraud_mesh(scene, h, leaves, values, *, return_surface=False, vertex_add=None):
    """Vertex-interpolated reconstruction without cracks at T-vertices.

    Parameters
    ----------
    values : (len(leaves), c) float
        Per-leaf values.
    return_surface : bool
        Also return the input surface of every vertex.
    vertex_add : callable, optional
        ``vertex_add(surface, points (n, 3), toward (n, 3)) -> (n, c)``: added to the vertex
        values of a surface (``toward``: the area-weighted centroid of the leaves around each
        vertex, on the vertex's side of a contact line).

    Returns
    -------
    vertices : (n, 3) float
    faces : (m, 3) int
    vertex_values : (n, c) float
    surface : (n,) int, with ``return_surface``
    """
    values = np.asarray(values, dtype=float)
    out_v, out_f, out_c, out_s = [], [], [], []
    base = 0
    surf_of = h.surface[leaves]
    for s in np.unique(surf_of):
        sel = np.nonzero(surf_of == s)[0]
        add = None if vertex_add is None else (lambda p, t, s=s: vertex_add(s, p, t))
        v, f, c = _gouraud_surface(scene.surfaces[s], h, leaves[sel], values[sel], contact_segments(scene, s),
                                   vertex_add=add)
        out_v.append(v)
        out_f.append(f + base)
        out_c.append(c)
        out_s.append(np.full(len(v), s))
        base += len(v)
    res = np.concatenate(out_v), np.concatenate(out_f), np.concatenate(out_c)
    return res + (np.concatenate(out_s),) if return_surface else res


def _gouraud_surface(surface, h, leaves, values, sharp=(), vertex_add=None):
    frame = surface.frame
    nv = h.nverts[leaves]
    polys = h.verts[leaves]  # (L, V, 3)
    L, V, _ = polys.shape
    corner_mask = np.arange(V)[None, :] < nv[:, None]
    pts3 = polys[corner_mask]  # (P, 3) corners, leaf-major
    p2 = geo.to_2d(pts3, frame)
    scale = max(float(np.ptp(p2, axis=0).max()), 1e-300)
    r = tol.display_merge * scale

    # Merge coincident corners into unique vertices
    tree = cKDTree(p2)
    pairs = tree.query_pairs(r, output_type="ndarray")
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(p2), len(p2)))
    _, label = connected_components(g, directed=False)
    _, first = np.unique(label, return_index=True)  # labels are 0..K-1: first[k] represents label k
    uniq2, uniq3, corner_id = p2[first], pts3[first], label

    # T-vertices: unique vertices lying inside a leaf edge
    start = np.r_[0, np.cumsum(nv)[:-1]]
    e_a = corner_id
    nxt = np.arange(len(corner_id)) + 1
    last = start + nv - 1
    nxt[last] = start
    e_b = corner_id[nxt]
    a2, b2 = uniq2[e_a], uniq2[e_b]
    mid = 0.5 * (a2 + b2)
    half = 0.5 * np.linalg.norm(b2 - a2, axis=1)
    utree = cKDTree(uniq2)
    cand = utree.query_ball_point(mid, half + r)
    extra = [[] for _ in range(len(e_a))]
    for e, cs in enumerate(cand):
        if len(cs) <= 2:
            continue
        cs = np.asarray([c for c in cs if c != e_a[e] and c != e_b[e]])
        if len(cs) == 0:
            continue
        d = b2[e] - a2[e]
        ll = float(d @ d)
        t = ((uniq2[cs] - a2[e]) @ d) / ll
        perp = np.abs((uniq2[cs, 0] - a2[e, 0]) * d[1] - (uniq2[cs, 1] - a2[e, 1]) * d[0]) / math.sqrt(ll)
        ok = (t > 1e-9) & (t < 1 - 1e-9) & (perp < r)
        if ok.any():
            extra[e] = list(cs[ok][np.argsort(t[ok])])

    # Vertex values: area-weighted mean of the leaves touching each vertex
    loops = []
    for k in range(L):
        loop = []
        for c in range(start[k], start[k] + nv[k]):
            loop.append(int(corner_id[c]))
            loop.extend(int(x) for x in extra[c])
        loops.append(loop)

    # D0 discontinuities (an occluder touching the surface): a vertex on one is split into
    # one copy per side, so that values are averaged only with leaves on the same side
    if len(sharp):
        seg = geo.to_2d(np.asarray(sharp, dtype=float).reshape(-1, 3), frame).reshape(-1, 2, 2)
        d = seg[:, 1] - seg[:, 0]
        ll = np.maximum((d * d).sum(1), 1e-300)
        t = ((uniq2[:, None, :] - seg[None, :, 0]) * d[None]).sum(-1) / ll
        perp = np.abs((uniq2[:, None, 0] - seg[None, :, 0, 0]) * d[None, :, 1]
                      - (uniq2[:, None, 1] - seg[None, :, 0, 1]) * d[None, :, 0]) / np.sqrt(ll)
        on = (perp < 10 * r) & (t > -1e-9) & (t < 1 + 1e-9)  # (U, S)
        if on.any():
            cent2 = geo.to_2d(h.centroid[leaves], frame)
            key, first_side = {}, {}
            new_pos = list(uniq2)
            new3 = list(uniq3)
            for k, lp in enumerate(loops):
                for i, vid in enumerate(lp):
                    segs = np.nonzero(on[vid])[0]
                    if len(segs) == 0:
                        continue
                    c = cent2[k] - seg[segs, 0]
                    side = tuple(np.sign(d[segs, 0] * c[:, 1] - d[segs, 1] * c[:, 0]).astype(int))
                    kk = (vid, side)
                    if kk not in key:
                        if vid not in first_side:  # the first side keeps the original vertex
                            first_side[vid] = side
                            key[kk] = vid
                        else:
                            key[kk] = len(new_pos)
                            new_pos.append(uniq2[vid])
                            new3.append(uniq3[vid])
                    lp[i] = key[kk]
            uniq2, uniq3 = np.array(new_pos), np.array(new3)
    rows = np.concatenate([np.full(len(lp), k) for k, lp in enumerate(loops)])
    cols = np.concatenate([np.asarray(lp) for lp in loops])
    w = h.area[leaves][rows]
    acc = np.zeros((len(uniq2), values.shape[1]))
    np.add.at(acc, cols, values[rows] * w[:, None])
    wsum = np.bincount(cols, weights=w, minlength=len(uniq2))
    vval = acc / np.maximum(wsum, 1e-300)[:, None]
    if vertex_add is not None:
        cacc = np.zeros((len(uniq2), 3))
        np.add.at(cacc, cols, h.centroid[leaves][rows] * w[:, None])
        vval = vval + vertex_add(uniq3, cacc / np.maximum(wsum, 1e-300)[:, None])

    # Triangulate: plain fans where a leaf has no T-vertex, centroid fans where it has
    verts3 = [uniq3]
    vals = [vval]
    faces = []
    nextra = len(uniq3)
    cents, cvals = [], []
    for k, lp in enumerate(loops):
        if len(lp) == nv[k]:
            faces.extend((lp[0], lp[i], lp[i + 1]) for i in range(1, len(lp) - 1))
        else:
            ci = nextra + len(cents)
            corners = [int(corner_id[c]) for c in range(start[k], start[k] + nv[k])]
            cents.append(uniq3[corners].mean(axis=0))
            cvals.append(vval[corners].mean(axis=0))
            faces.extend((ci, lp[i], lp[(i + 1) % len(lp)]) for i in range(len(lp)))
    if cents:
        verts3.append(np.array(cents))
        vals.append(np.array(cvals))
    return np.concatenate(verts3), np.array(faces, dtype=np.int64).reshape(-1, 3), np.concatenate(vals)



def reconstruct(solution, display="gouraud") -> Reconstruction:
    """The triangles and radiosity values of a solution's leaves for ``display``
    (with the solver's ``exact_direct`` option, exact direct lighting at the display's points)."""
    if display not in DISPLAYS:
        raise ValueError(f"unknown display {display!r} (choose from {', '.join(DISPLAYS)})")
    if getattr(solution.options, "exact_direct", False):
        (v, f, c, per_vertex), st = _exact_direct_mesh(solution, display)
        return Reconstruction(v, f, c, per_vertex, display, st)
    v, f, c, per_vertex = _display_mesh(solution, display)
    return Reconstruction(v, f, c, per_vertex, display)


def _display_mesh(solution, display, values=None, vertex_add=None):
    h = solution.hierarchy
    leaves = h.leaves
    B = solution.B[leaves] if values is None else values
    # lift every surface off its plane along its front normal by the ray offset, so that
    # back-to-back polygons (an occluder seen from both sides) never fight for a pixel
    off = tol.ray_offset * solution.scene.diagonal
    if display == "constant":
        v, f, c = constant_mesh(h, leaves, B)
        v = v + off * np.repeat(h.normal[leaves], h.verts.shape[1], axis=0)
        return v, f, c, False
    if display == "gouraud":
        v, f, c, surf = gouraud_mesh(solution.scene, h, leaves, B, return_surface=True, vertex_add=vertex_add)
        normals = np.array([s.normal for s in solution.scene.surfaces])
        return v + off * normals[surf], f, c, True
    raise ValueError(f"unknown display {display!r} (choose from {', '.join(DISPLAYS)})")


def _exact_direct_mesh(solution, display):
    """:func:`reconstruct` with exact direct lighting: ``E + rho (H_exact + H - H_direct)``, the
    hierarchical indirect part ``H - H_direct`` reconstructed as usual and the exact direct
    irradiance (:func:`radiosity.direct.direct_irradiance`) evaluated at the display's vertices
    (``gouraud``) or at each leaf's quadrature points (``constant``).

    Returns the display mesh and :class:`~radiosity.stats.ExactDirectStats`: ``points``
    evaluated, ``time_s``, and ``vertex_change``: the sum over displayed values of ``|exact -
    plain|`` over that of the plain display's values (the effect of exact direct lighting on
    its own).
    """
    if solution.H_direct is None:
        raise ValueError("the solution carries no hierarchical direct part: solve with exact_direct=True")
    scene, h = solution.scene, solution.hierarchy
    leaves = h.leaves
    rho_s = np.array([scene.material_of(s).reflectance for s in scene.surfaces])
    normals = np.array([s.normal for s in scene.surfaces])
    rho = rho_s[h.surface[leaves]]
    base = solution.B[leaves] - rho * solution.H_direct[leaves]  # emission and indirect light
    t0 = time.perf_counter()
    count = [0]
    if display == "constant":
        pts, w = quadrature(h.verts[leaves])
        m, C, _ = pts.shape
        surf = np.repeat(h.surface[leaves], C)
        hx = direct_irradiance(scene, pts.reshape(-1, 3), normals[surf], surf).reshape(m, C, 3)
        count[0] = m * C
        res = _display_mesh(solution, display, values=base + rho * (hx * w[..., None]).sum(axis=1))
    else:
        def add(s, p, toward):
            count[0] += len(p)
            n = np.broadcast_to(normals[s], p.shape)
            return rho_s[s] * direct_irradiance(scene, p, n, np.full(len(p), s), toward=toward)

        res = _display_mesh(solution, display, values=base, vertex_add=add)
    t = time.perf_counter() - t0
    plain = _display_mesh(solution, display)[2]
    change = float(np.abs(res[2] - plain).sum() / max(float(np.abs(plain).sum()), 1e-300))
    return res, ExactDirectStats(points=int(count[0]), time_s=t, vertex_change=change)


