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
display's points (:func:`radiosity.visibility.backprojection.direct_irradiance`) and added to the hierarchical
solution's indirect part. :mod:`radiosity.display.image` turns a :class:`Reconstruction` into an image.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from radiosity.elements.formfactor import quadrature
from radiosity.geometry import polygons as geo
from radiosity.geometry.contacts import interior_contact_segments
from radiosity.geometry.tolerances import tol
from radiosity.io.runstats import ExactDirectStats, PointStats
from radiosity.options import DEFAULT_DISPLAY
from radiosity.solver.points import solution_values
from radiosity.visibility.backprojection import direct_irradiance

#: name -> :class:`Display`, the registered displays (:func:`register_display`)
DISPLAY_REGISTRY: dict = {}
#: each quadratic triangle is rendered as this many squared sub-triangles (even: the edge
#: midpoints are sub-vertices)
QUADRATIC_SUBDIVISIONS = 4


@dataclass
class Reconstruction:
    """A solution as triangles with radiosity values, ready to render."""

    vertices: np.ndarray  #: (n, 3) float, lifted off their surfaces by the ray offset
    faces: np.ndarray  #: (m, 3) int
    values: np.ndarray  #: (n, 3) radiosity per vertex, or (m, 3) per face
    per_vertex: bool
    display: str
    exact_direct: ExactDirectStats | None = None
    points: PointStats | None = None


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


@dataclass
class SurfaceMesh:
    """The conforming display topology of one surface's leaves.

    Corners of the leaves closer than :attr:`~radiosity.geometry.tolerances.Tolerances.display_merge` of the
    surface's size are one vertex; a vertex lying inside a coarser neighbour's edge (a T-vertex)
    is inserted into that neighbour's loop; a vertex on a contact line (an occluder touching the
    surface: a D0 discontinuity) is split into one copy per side.
    """

    surface: int
    leaves: np.ndarray  #: (L,) hierarchy ids
    points: np.ndarray  #: (U, 3) the vertices
    loops: list  #: per leaf, its vertex ids counter-clockwise, T-vertices included
    corners: list  #: per leaf, the positions in its loop of its own corners
    rows: np.ndarray  #: (k,) leaf row of each (leaf, vertex) incidence
    cols: np.ndarray  #: (k,) vertex id of each incidence

    def toward(self, h):
        """Per vertex, the area-weighted centroid of the leaves around it (on its side), ``(U, 3)``."""
        w = h.area[self.leaves][self.rows]
        acc = np.zeros((len(self.points), 3))
        np.add.at(acc, self.cols, h.centroid[self.leaves][self.rows] * w[:, None])
        return acc / np.maximum(np.bincount(self.cols, weights=w, minlength=len(self.points)), 1e-300)[:, None]

    def first_leaf(self):
        """Per vertex, the first leaf row whose loop holds it, ``(U,)``."""
        order = np.lexsort((self.rows, self.cols))
        out = np.full(len(self.points), -1)
        out[self.cols[order][::-1]] = self.rows[order][::-1]
        return out


def vertices_on_segments(points, seg, r, tree=None):
    """The segments each point lies on: within ``r`` of the segment's line, its parameter in
    ``[0, 1]`` (to 1e-9).

    Candidates come from a k-d tree of the points (``tree``, built when not given): those in a
    ball around each segment's midpoint; the exact test decides. Linear in the points and the
    segments near them, not their product.

    Parameters
    ----------
    points : (U, 2) float
    seg : (S, 2, 2) float

    Returns
    -------
    dict
        point index -> ``(k,) int`` its segments, ascending (points on none are absent).
    """
    tree = cKDTree(points) if tree is None else tree
    d = seg[:, 1] - seg[:, 0]
    ll = np.maximum((d * d).sum(1), 1e-300)
    near = tree.query_ball_point(0.5 * (seg[:, 0] + seg[:, 1]), 0.5 * np.sqrt(ll) * (1 + 1e-6) + r)
    sv = np.repeat(np.arange(len(seg)), [len(x) for x in near])
    uv = np.concatenate([np.asarray(x, dtype=np.int64) for x in near]) if len(sv) else np.zeros(0, np.int64)
    t = ((points[uv] - seg[sv, 0]) * d[sv]).sum(-1) / ll[sv]
    perp = np.abs((points[uv, 0] - seg[sv, 0, 0]) * d[sv, 1]
                  - (points[uv, 1] - seg[sv, 0, 1]) * d[sv, 0]) / np.sqrt(ll[sv])
    ok = (perp < r) & (t > -1e-9) & (t < 1 + 1e-9)
    uv, sv = uv[ok], sv[ok]
    order = np.lexsort((sv, uv))
    uv, sv = uv[order], sv[order]
    if len(uv) == 0:
        return {}
    cut = np.flatnonzero(np.diff(uv)) + 1
    return dict(zip(uv[np.r_[0, cut]].tolist(), np.split(sv, cut)))


def surface_mesh(surface_index, surface, h, leaves, sharp=()):
    """:class:`SurfaceMesh` of a surface's leaves; ``sharp``: contact lines ``(m, 2, 3)`` on it."""
    frame = surface.frame
    nv = h.nverts[leaves]
    polys = h.verts[leaves]  # (L, V, 3)
    L, V, _ = polys.shape
    corner_mask = np.arange(V)[None, :] < nv[:, None]
    pts3 = polys[corner_mask]  # (P, 3) corners, leaf-major
    p2 = geo.to_2d(pts3, frame)
    scale = max(float(np.ptp(p2, axis=0).max()), 1e-300)
    r = tol.display_merge * scale
    if L == 1 and not len(sharp):
        # one leaf (a large scene's small surfaces): its corners are the vertices, unless two of
        # them merge
        gap = np.linalg.norm(p2[:, None] - p2[None], axis=2) + np.eye(len(p2)) * 2 * r
        if gap.min() > r:
            k = np.arange(len(p2))
            return SurfaceMesh(surface_index, np.asarray(leaves), pts3, [k.tolist()], [k.tolist()],
                               np.zeros(len(k), int), k)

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

    # Loops of vertex ids, corners and T-vertices
    loops, corners = [], []
    for k in range(L):
        loop, cpos = [], []
        for c in range(start[k], start[k] + nv[k]):
            cpos.append(len(loop))
            loop.append(int(corner_id[c]))
            loop.extend(int(x) for x in extra[c])
        loops.append(loop)
        corners.append(cpos)

    # D0 discontinuities (an occluder touching the surface): a vertex on one is split into
    # one copy per side, so that values are taken only with leaves on the same side
    if len(sharp):
        seg = geo.to_2d(np.asarray(sharp, dtype=float).reshape(-1, 3), frame).reshape(-1, 2, 2)
        d = seg[:, 1] - seg[:, 0]
        on = vertices_on_segments(uniq2, seg, 10 * r, utree)
        if on:
            cent2 = geo.to_2d(h.centroid[leaves], frame)
            key, first_side = {}, {}
            new3 = list(uniq3)
            for k, lp in enumerate(loops):
                for i, vid in enumerate(lp):
                    segs = on.get(vid)
                    if segs is None:
                        continue
                    c = cent2[k] - seg[segs, 0]
                    side = tuple(np.sign(d[segs, 0] * c[:, 1] - d[segs, 1] * c[:, 0]).astype(int))
                    kk = (vid, side)
                    if kk not in key:
                        if vid not in first_side:  # the first side keeps the original vertex
                            first_side[vid] = side
                            key[kk] = vid
                        else:
                            key[kk] = len(new3)
                            new3.append(uniq3[vid])
                    lp[i] = key[kk]
            uniq3 = np.array(new3)
    rows = np.concatenate([np.full(len(lp), k) for k, lp in enumerate(loops)])
    cols = np.concatenate([np.asarray(lp) for lp in loops])
    return SurfaceMesh(surface_index, np.asarray(leaves), uniq3, loops, corners, rows, cols)


def fan_triangles(sm):
    """Triangles of a :class:`SurfaceMesh`: a plain fan where a leaf has no T-vertex, a fan around
    its centroid where it has.

    Returns
    -------
    faces : (m, 3) int
        Vertex ids; ids ``>= len(sm.points)`` are the centroids, in the order of ``centred``.
    face_leaf : (m,) int
        Leaf row of each triangle.
    centred : (c,) int
        Leaf rows fanned around their centroid.
    """
    faces, face_leaf, centred = [], [], []
    U = len(sm.points)
    for k, lp in enumerate(sm.loops):
        if len(lp) == len(sm.corners[k]):
            faces.extend((lp[0], lp[i], lp[i + 1]) for i in range(1, len(lp) - 1))
            face_leaf.extend([k] * (len(lp) - 2))
        else:
            ci = U + len(centred)
            centred.append(k)
            faces.extend((ci, lp[i], lp[(i + 1) % len(lp)]) for i in range(len(lp)))
            face_leaf.extend([k] * len(lp))
    return (np.array(faces, dtype=np.int64).reshape(-1, 3), np.array(face_leaf, dtype=np.int64),
            np.array(centred, dtype=np.int64))


def surface_meshes(scene, h, leaves):
    """:class:`SurfaceMesh` of every surface with leaves (contact lines inside it kept sharp)."""
    surf_of = h.surface[leaves]
    order = np.argsort(surf_of, kind="stable")
    bounds = np.searchsorted(surf_of[order], np.arange(len(scene.surfaces) + 1))
    return [surface_mesh(int(s), scene.surfaces[s], h, leaves[order[bounds[s]:bounds[s + 1]]],
                         interior_contact_segments(scene, s))
            for s in np.unique(surf_of)]


def gouraud_mesh(scene, h, leaves, values, *, return_surface=False, vertex_add=None):
    """Vertex-interpolated reconstruction without cracks at T-vertices: each vertex the
    area-weighted mean of the leaves around it (on its side of a contact line).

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
    row_of = {int(e): k for k, e in enumerate(leaves)}
    out_v, out_f, out_c, out_s = [], [], [], []
    base = 0
    for sm in surface_meshes(scene, h, leaves):
        vals = values[[row_of[int(e)] for e in sm.leaves]]
        w = h.area[sm.leaves][sm.rows]
        acc = np.zeros((len(sm.points), vals.shape[1]))
        np.add.at(acc, sm.cols, vals[sm.rows] * w[:, None])
        vval = acc / np.maximum(np.bincount(sm.cols, weights=w, minlength=len(sm.points)), 1e-300)[:, None]
        if vertex_add is not None:
            vval = vval + vertex_add(sm.surface, sm.points, sm.toward(h))
        faces, _, centred = fan_triangles(sm)
        cpts = [sm.points[[sm.loops[k][i] for i in sm.corners[k]]].mean(axis=0) for k in centred]
        cval = [vval[[sm.loops[k][i] for i in sm.corners[k]]].mean(axis=0) for k in centred]
        v = np.concatenate([sm.points] + ([np.array(cpts)] if cpts else []))
        c = np.concatenate([vval] + ([np.array(cval)] if cval else []))
        out_v.append(v)
        out_f.append(faces + base)
        out_c.append(c)
        out_s.append(np.full(len(v), sm.surface))
        base += len(v)
    res = np.concatenate(out_v), np.concatenate(out_f), np.concatenate(out_c)
    return res + (np.concatenate(out_s),) if return_surface else res


@dataclass(frozen=True)
class Display:
    """A registered display: ``build(solution) -> Reconstruction``."""

    name: str
    description: str
    build: object


def register_display(name, description):
    """Register ``fn(solution) -> Reconstruction`` as display ``name`` (like the meshers'
    :func:`radiosity.meshers.register`): ``reconstruct``, ``solve --display``, ``compare --display``
    and the report's breakdown by display then know it."""
    def deco(fn):
        if name in DISPLAY_REGISTRY:
            raise ValueError(f"display {name!r} is registered already")
        DISPLAY_REGISTRY[name] = Display(name, description, fn)
        return fn
    return deco


def display_names():
    """The registered displays' names, in order of registration."""
    return tuple(DISPLAY_REGISTRY)


def reconstruct(solution, display=None) -> Reconstruction:
    """The triangles and radiosity values of a solution's leaves for ``display`` (a name of
    :func:`display_names`; with the solver's ``exact_direct`` option, exact direct lighting at the
    display's points); None: :data:`DEFAULT_DISPLAY`."""
    display = DEFAULT_DISPLAY if display is None else display
    if display not in DISPLAY_REGISTRY:
        raise ValueError(f"unknown display {display!r} (choose from {', '.join(display_names())})")
    return DISPLAY_REGISTRY[display].build(solution)


def _leaf_display(display):
    def build(solution):
        if getattr(solution.options, "exact_direct", False):
            (v, f, c, per_vertex), st = _exact_direct_mesh(solution, display)
            return Reconstruction(v, f, c, per_vertex, display, st)
        v, f, c, per_vertex = _display_mesh(solution, display)
        return Reconstruction(v, f, c, per_vertex, display)
    return build


def _point_display(display, quadratic):
    def build(solution):
        t0 = time.perf_counter()
        v, f, c, n = point_mesh(solution, quadratic=quadratic)
        return Reconstruction(v, f, c, True, display, points=PointStats(points=n, time_s=time.perf_counter() - t0))
    return build


register_display("constant", "each leaf's radiosity, flat")(_leaf_display("constant"))
register_display("gouraud", "radiosity averaged at the vertices, interpolated linearly (kept apart across "
                 "contact lines)")(_leaf_display("gouraud"))
register_display("point", "radiosity evaluated at the display's vertices (point collocation, exact direct "
                 "light), interpolated linearly")(_point_display("point", False))
register_display("quadratic", "also at the edges' midpoints, interpolated by piecewise-quadratic (P2) "
                 "triangles limited to their nodes' range")(_point_display("quadratic", True))
#: the built-in displays (:func:`display_names` also lists those registered later)
DISPLAYS = display_names()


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
    raise ValueError(f"{display!r} is not a per-leaf display (constant, gouraud)")


def _exact_direct_mesh(solution, display):
    """:func:`reconstruct` with exact direct lighting: ``E + rho (H_exact + H - H_direct)``, the
    hierarchical indirect part ``H - H_direct`` reconstructed as usual and the exact direct
    irradiance (:func:`radiosity.visibility.backprojection.direct_irradiance`) evaluated at the display's vertices
    (``gouraud``) or at each leaf's quadrature points (``constant``).

    Returns the display mesh and :class:`~radiosity.io.runstats.ExactDirectStats`: ``points``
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
    # no negative radiosity: the hierarchical direct part subtracted from a leaf's (its sources'
    # moments gathered with the kernel's gradient) can exceed the exact part added where the leaf
    # is partly in shadow
    res = (res[0], res[1], np.maximum(res[2], 0.0), res[3])
    t = time.perf_counter() - t0
    plain = _display_mesh(solution, display)[2]
    change = float(np.abs(res[2] - plain).sum() / max(float(np.abs(plain).sum()), 1e-300))
    return res, ExactDirectStats(points=int(count[0]), time_s=t, vertex_change=change)


def point_mesh(solution, *, quadratic=False, subdivisions=QUADRATIC_SUBDIVISIONS):
    """The ``point`` and ``quadratic`` displays: radiosity evaluated at the display's own points
    (:mod:`radiosity.solver.points`: exact direct light plus the links of each point's leaf and
    its ancestors), a vertex on a contact line once per side.

    ``quadratic``: the values at the triangles' edge midpoints are evaluated too and each
    triangle is a P2 Lagrange element, rendered as ``subdivisions**2`` sub-triangles; triangles
    sharing an edge share its three nodes (C0 within a surface), copies of a vertex on a contact
    line do not (the step stays a step).

    Returns
    -------
    vertices : (n, 3) float, lifted off their surfaces
    faces : (m, 3) int
    values : (n, 3) float
    points : int
        Points evaluated.
    """
    scene, h = solution.scene, solution.hierarchy
    pv = solution_values(solution)
    off = tol.ray_offset * scene.diagonal
    # every surface's points first, evaluated in one batch (the per-call set-up of the exact
    # direct part and of the links' gather is paid once, not once per surface)
    parts = []
    for sm in surface_meshes(scene, h, h.leaves):
        fl = sm.first_leaf()
        faces, face_leaf, centred = fan_triangles(sm)
        pts, leaf_of, toward = sm.points, sm.leaves[fl], sm.toward(h)
        if len(centred):
            cpts = np.array([sm.points[[sm.loops[k][i] for i in sm.corners[k]]].mean(axis=0) for k in centred])
            pts = np.concatenate([pts, cpts])
            leaf_of = np.concatenate([leaf_of, sm.leaves[centred]])
            toward = np.concatenate([toward, h.centroid[sm.leaves[centred]]])
        parts.append((sm, pts, faces, sm.leaves[face_leaf], leaf_of, toward))
    cut = np.cumsum([len(p[1]) for p in parts])[:-1]
    vd, vl = pv.parts(np.concatenate([p[1] for p in parts]), np.concatenate([p[4] for p in parts]),
                      toward=np.concatenate([p[5] for p in parts]))
    vd, vl = np.split(vd, cut), np.split(vl, cut)
    vals = [pv.radiosity(p[4], d + l) for p, d, l in zip(parts, vd, vl)]
    meshes = [(p[1], p[2], v) for p, v in zip(parts, vals)]
    if quadratic:
        leaf_links = [None if solution.H_links is None else solution.H_links[p[3]] for p in parts]
        meshes = _p2_batch(meshes, [p[3] for p in parts], pv, subdivisions, links=vl, leaf_links=leaf_links)
    out_v, out_f, out_c = [], [], []
    base = 0
    for p, (pts, faces, v) in zip(parts, meshes):
        out_v.append(pts + off * scene.surfaces[p[0].surface].normal)
        out_f.append(faces + base)
        out_c.append(v)
        base += len(pts)
    return np.concatenate(out_v), np.concatenate(out_f), np.concatenate(out_c), pv.points_evaluated


def p2_weights(k):
    """Barycentric sub-grid of a triangle and its P2 shape functions.

    Returns
    -------
    ij : (g, 2) int
        Grid nodes ``(i, j)``, ``i + j <= k``: barycentric ``(1 - i/k - j/k, i/k, j/k)``.
    shape : (g, 6) float
        P2 shape functions at the nodes, for the nodes ``v0, v1, v2, m01, m12, m20``.
    tris : (k * k, 3) int
        Sub-triangles as rows of ``ij``, counter-clockwise like the triangle.
    """
    ij = np.array([(i, j) for j in range(k + 1) for i in range(k + 1 - j)])
    index = {tuple(x): n for n, x in enumerate(ij.tolist())}
    l1, l2 = ij[:, 0] / k, ij[:, 1] / k
    l0 = 1.0 - l1 - l2
    shape = np.stack([l0 * (2 * l0 - 1), l1 * (2 * l1 - 1), l2 * (2 * l2 - 1), 4 * l0 * l1, 4 * l1 * l2,
                      4 * l2 * l0], axis=1)
    tris = []
    for j in range(k):
        for i in range(k - j):
            tris.append((index[i, j], index[i + 1, j], index[i, j + 1]))
            if i + j <= k - 2:
                tris.append((index[i + 1, j], index[i + 1, j + 1], index[i, j + 1]))
    return ij, shape, np.array(tris)


def _p2_triangles(pts, faces, vals, face_leaves, pv, k, links=None, leaf_links=None):
    """Quadratic triangles (P2, nodes at the vertices and edge midpoints) as ``k**2`` linear
    sub-triangles each; sub-vertices on an edge are shared by the triangles on both sides.

    At a midpoint the direct part is evaluated exactly. The links' part is evaluated there too,
    unless its value at the vertices (``links``, ``(n, 3)``) and each triangle's leaf mean
    (``leaf_links``, ``(m, 3)``: the solver's gather over the leaf) are given: then it is the
    edge's mean plus the triangle's bubble, the offset that gives the P2 triangle the leaf's mean
    (the mean of a P2 triangle is that of its midpoints), averaged over the edge's triangles. The
    links' part curves (a ceiling lit only indirectly is brighter in the middle): its linear
    interpolation would be too dark there, and the leaf means say by how much."""
    return _p2_batch([(pts, faces, vals)], [face_leaves], pv, k, links=None if links is None else [links],
                     leaf_links=None if leaf_links is None else [leaf_links])[0]


def _p2_edges(pts, faces):
    """The unique edges of triangles: ``(F, 3)`` edge ids of (v0 v1), (v1 v2), (v2 v0), each
    edge's first occurrence (a flat index into them), and the edges' two end points ``(E,)``."""
    U = len(pts)
    ea = faces[:, [0, 1, 2]].reshape(-1)
    eb = faces[:, [1, 2, 0]].reshape(-1)
    lo, hi = np.minimum(ea, eb), np.maximum(ea, eb)
    _, first, edge = np.unique(lo * (U + 1) + hi, return_index=True, return_inverse=True)
    return edge.reshape(len(faces), 3), first, ea[first], eb[first]


def _p2_batch(meshes, face_leaves, pv, k, links=None, leaf_links=None):
    """:func:`_p2_triangles` of several meshes ``[(pts, faces, vals)]``, their midpoints evaluated
    in one call; ``face_leaves``, ``links`` and ``leaf_links`` are lists with one entry per mesh
    (an entry of ``leaf_links`` may be None: its links' part is evaluated at the midpoints)."""
    if k % 2:
        raise ValueError(f"the quadratic display needs an even subdivision count, not {k}")
    # midpoint values: each edge evaluated once, with the leaf of its first triangle, a hair's
    # breadth towards that triangle's centroid (its side of a contact line)
    edges = [_p2_edges(pts, faces) for pts, faces, _ in meshes]
    mid, mleaf, mtoward = [], [], []
    for (pts, faces, _), fl, (_, first, ea, eb) in zip(meshes, face_leaves, edges):
        fi = first // 3
        mid.append(0.5 * (pts[ea] + pts[eb]))
        mleaf.append(fl[fi])
        mtoward.append(pts[faces[fi]].mean(axis=1))
    n = len(meshes)
    lk = [None] * n if links is None else links
    ll = [None] * n if leaf_links is None else leaf_links
    bubbled = [lk[i] is not None and ll[i] is not None for i in range(n)]
    cut = np.cumsum([len(m) for m in mid])[:-1]
    P, L, T = np.concatenate(mid), np.concatenate(mleaf), np.concatenate(mtoward)
    full = np.repeat(np.array([not b for b in bubbled]), [len(m) for m in mid])
    mval = np.zeros((len(P), 3))
    if full.any():
        mval[full] = pv.values(P[full], L[full], toward=T[full])
    if (~full).any():
        md, _ = pv.parts(P[~full], L[~full], toward=T[~full], links=False)
        mval[~full] = md  # the links' part is added per mesh below
    mval = np.split(mval, cut)
    out = []
    for i, (pts, faces, vals) in enumerate(meshes):
        edge, first, ea, eb = edges[i]
        mv = mval[i]
        if bubbled[i]:
            E = len(first)
            bubble = ll[i] - lk[i][faces].mean(axis=1)  # (F, 3)
            cnt = np.bincount(edge.reshape(-1), minlength=E)
            c = np.stack([np.bincount(edge.reshape(-1), weights=np.repeat(bubble[:, ch], 3), minlength=E)
                          for ch in range(3)], axis=1) / np.maximum(cnt, 1)[:, None]
            ml = 0.5 * (lk[i][ea] + lk[i][eb]) + c
            mv = pv.radiosity(mleaf[i], mv + ml)
        out.append(_p2_assemble(pts, faces, vals, edge, mv, k))
    if EXACT_WHERE_STEEP[0]:
        _exact_where_steep(meshes, face_leaves, out, pv, k)
    return [o[:3] for o in out]


#: a P2 element whose nodes' values spread by more than this fraction of their largest has its
#: sub-grid evaluated (exact direct light and the links at each sub-vertex) instead of
#: interpolated: a quadratic cannot follow a value that is flat along most of a long element and
#: drops within its last centimetres (the floor at a pillar's foot), and draws a dark or bright
#: band along the element where it tries; a list so that a measurement can switch it off
EXACT_WHERE_STEEP = [True]
STEEP_SPREAD = 0.1


def _exact_where_steep(meshes, face_leaves, out, pv, k):
    """Replace, in place, the interpolated sub-grid values of the steep P2 elements of ``out``
    (``[(pos, sub, val, gid)]``, :func:`_p2_assemble`) by point values, evaluated in one call: each
    sub-vertex with the leaf of a steep triangle holding it, a hair's breadth towards that
    triangle's centroid. Corner and midpoint nodes are exact already; an edge's sub-vertices are
    shared, so a neighbour keeps C0 with the element."""
    ij, _, _ = p2_weights(k)
    i, j = ij[:, 0], ij[:, 1]
    h2 = k // 2
    node = ~(((i == 0) & (j == 0)) | ((i == k) & (j == 0)) | ((i == 0) & (j == k))
             | ((i == h2) & (j == 0)) | ((i == h2) & (j == h2)) | ((i == 0) & (j == h2)))
    todo = []
    for (pts, faces, _), fl, (_, _, val, gid) in zip(meshes, face_leaves, out):
        lum = val[gid].mean(axis=2)  # (F, g)
        hi, lo = lum.max(axis=1), lum.min(axis=1)
        floor = 1e-3 * float(np.abs(val).mean()) if len(val) else 0.0
        steep = np.flatnonzero((hi - lo > STEEP_SPREAD * np.abs(hi)) & (hi - lo > floor))
        ids = gid[steep][:, node].reshape(-1)
        owner = np.repeat(steep, int(node.sum()))
        ids, first = np.unique(ids, return_index=True)
        f = owner[first]
        todo.append((ids, fl[f], pts[faces[f]].mean(axis=1)))
    if not sum(len(t[0]) for t in todo):
        return
    P = np.concatenate([o[0][t[0]] for o, t in zip(out, todo)])
    v = pv.values(P, np.concatenate([t[1] for t in todo]), toward=np.concatenate([t[2] for t in todo]))
    for (_, _, val, _), (ids, _, _), part in zip(out, todo, np.split(v, np.cumsum([len(t[0]) for t in todo])[:-1])):
        val[ids] = part


#: whether the quadratic display limits each P2 element to its nodes' range (it rings otherwise:
#: bright creases along steep gradients); a list so that a measurement can switch it off
CLAMP = [True]


class _EdgeNodes(dict):
    """``k -> [(g,) bool per edge]``: the sub-grid nodes on each edge of a triangle (corners excluded)."""

    def __missing__(self, k):
        ij, _, _ = p2_weights(k)
        i, j = ij[:, 0], ij[:, 1]
        corner = ((i == 0) & (j == 0)) | ((i == k) & (j == 0)) | ((i == 0) & (j == k))
        self[k] = [(j == 0) & ~corner, (i + j == k) & ~corner, (i == 0) & ~corner]
        return self[k]


_EDGE_NODES = _EdgeNodes()


def _p2_assemble(pts, faces, vals, edge, mval, k):
    """The P2 triangles' sub-grid from the node values at vertices and edge midpoints."""
    F, U, E = len(faces), len(pts), len(mval)
    ij, shape, tris = p2_weights(k)
    g = len(ij)
    # global ids of the grid nodes: corners are the triangle's vertices, edge nodes are shared
    # by the edge's triangles (counted from its lower vertex id), interior nodes are the face's
    i, j = ij[:, 0], ij[:, 1]
    gid = np.empty((F, g), dtype=np.int64)
    corner = {(0, 0): 0, (k, 0): 1, (0, k): 2}
    interior = (i > 0) & (j > 0) & (i + j < k)
    n_int = int(interior.sum())
    base_e, base_i = U, U + E * (k - 1)
    for n in range(g):
        if (i[n], j[n]) in corner:
            gid[:, n] = faces[:, corner[i[n], j[n]]]
            continue
        if interior[n]:
            gid[:, n] = base_i + np.arange(F) * n_int + int(interior[:n].sum())
            continue
        # the edge and the parameter from its first vertex: j = 0 on v0-v1 (t = i), i + j = k on
        # v1-v2 (t = j), i = 0 on v2-v0 (t = k - j)
        e, t = (0, i[n]) if j[n] == 0 else ((1, j[n]) if i[n] + j[n] == k else (2, k - j[n]))
        fwd = faces[:, e] < faces[:, (e + 1) % 3]
        tt = np.where(fwd, t, k - t)
        gid[:, n] = base_e + edge[:, e] * (k - 1) + tt - 1
    total = base_i + F * n_int
    # node values (P2) and positions (linear) from each face; a shared node gets the same value
    # from both of its faces
    vnode = np.concatenate([vals[faces], mval[edge]], axis=1)  # (F, 6, 3): v0 v1 v2 m01 m12 m20
    out_val = np.empty((total, 3))
    out_pos = np.empty((total, 3))
    grid = np.einsum("gn,fnc->fgc", shape, vnode)  # (F, g, 3)
    if CLAMP[0]:
        # no ringing: a sub-node takes no value outside its element's nodes' range (an edge's
        # sub-nodes outside the range of the edge's three nodes, so that the two triangles on it
        # agree; the interior ones outside the triangle's six)
        lo, hi = vnode.min(axis=1, keepdims=True), vnode.max(axis=1, keepdims=True)
        glo, ghi = np.repeat(lo, g, axis=1), np.repeat(hi, g, axis=1)
        for e, (a, b, m) in enumerate(((0, 1, 3), (1, 2, 4), (2, 0, 5))):
            on = _EDGE_NODES[k][e]
            tri = vnode[:, [a, b, m]]
            glo[:, on] = tri.min(axis=1, keepdims=True)
            ghi[:, on] = tri.max(axis=1, keepdims=True)
        grid = np.clip(grid, glo, ghi)
    out_val[gid.reshape(-1)] = grid.reshape(-1, 3)
    l = np.stack([1.0 - (i + j) / k, i / k, j / k], axis=1)  # (g, 3)
    out_pos[gid.reshape(-1)] = np.einsum("gv,fvc->fgc", l, pts[faces]).reshape(-1, 3)
    out_pos[:U], out_val[:U] = pts, vals
    sub = gid[:, tris].reshape(-1, 3)
    return out_pos, sub, out_val, gid
