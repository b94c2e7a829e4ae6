"""Reconstruction for display: no cracks at T-vertices, exact coverage, values where they belong;
exact direct lighting."""

from collections import Counter

import numpy as np
import pytest

from radiosity.display.reconstruct import constant_mesh, gouraud_mesh, reconstruct
from radiosity.geometry import polygons as geo
from radiosity.meshers import build_mesh
from radiosity.scene.format import builtin_scenes, load_scene
from radiosity.solver.hierarchical import solve
from radiosity.solver.options import SolveOptions


def _solve_and_check(s, m):
    """Solve with and without exact direct lighting on one exact-dm mesh, and check both displays."""
    plain = solve(s, m, SolveOptions(bf_eps=1e-3), progress=False)
    exact = solve(s, m, SolveOptions(bf_eps=1e-3, exact_direct=True), progress=False)
    assert plain.stats.residual < 1e-6
    # the option changes the display only
    assert np.array_equal(plain.B, exact.B) and plain.H_direct is None
    for sol in (plain, exact):
        r = reconstruct(sol, "gouraud")
        assert r.per_vertex and np.all(np.isfinite(r.values)) and r.values.min() >= 0
    x = r.exact_direct
    assert x.points > 0 and 0 < x.vertex_change < 0.2
    # the hierarchical direct part never exceeds the gathered total
    leaves = exact.hierarchy.leaves
    assert np.all(exact.H_direct[leaves] <= exact.H[leaves] * (1 + 1e-9) + 1e-12)
    return exact


def test_triangle_occluder_solves_with_exact_direct(scene, mesh):
    """Solved with and without exact direct lighting: the same radiosities, finite displays (Gouraud
    and constant)."""
    s = scene("triangle-occluder")
    sol = _solve_and_check(s, mesh(s, "exact-dm"))
    assert np.all(np.isfinite(reconstruct(sol, "constant").values))


@pytest.mark.slow
@pytest.mark.parametrize("scene_name", [n for n in builtin_scenes(large=False) if n != "triangle-occluder"])
def test_every_scene_solves_with_exact_direct(scene, mesh, scene_name):
    s = scene(scene_name)
    _solve_and_check(s, mesh(s, "exact-dm"))


@pytest.fixture(scope="module")
def solution():
    s = load_scene("triangle-occluder")
    return solve(s, build_mesh(s), progress=False)


def _tri_areas(v, f):
    return 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)


def test_uneven_subdivision_has_t_vertices(solution):
    """The fixture really is unevenly subdivided (leaves of several levels on one surface)."""
    h = solution.hierarchy
    floor = solution.scene.surface_index("floor")
    lv = h.leaves[h.surface[h.leaves] == floor]
    assert len(np.unique(h.level[lv])) >= 3, np.unique(h.level[lv])


def test_gouraud_mesh_is_crack_free(solution):
    """Per surface, the Gouraud triangles cover the surface's area exactly, and every edge
    not on the surface's boundary is shared by exactly two triangles (no T-junctions)."""
    scene, h = solution.scene, solution.hierarchy
    v, f, c, surf = gouraud_mesh(scene, h, h.leaves, solution.B[h.leaves], return_surface=True)
    for k, s in enumerate(scene.surfaces):
        fk = f[surf[f[:, 0]] == k]
        assert _tri_areas(v, fk).sum() == pytest.approx(s.area, rel=1e-9)
        edges = Counter(tuple(sorted(e)) for t in fk for e in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0])))
        assert max(edges.values()) <= 2
        # edges used once must lie on the surface's boundary contours
        single = np.array([e for e, n in edges.items() if n == 1])
        p2 = geo.to_2d(v, s.frame)
        contours = [geo.to_2d(x, s.frame) for x in [s.outer] + list(s.holes)]
        segs = np.concatenate([np.stack([cc, np.roll(cc, -1, 0)], 1) for cc in contours])
        scale = geo.diameter(p2[np.unique(fk)])
        for a, b in single:
            mid = 0.5 * (p2[a] + p2[b])
            d = segs[:, 1] - segs[:, 0]
            t = np.clip(((mid - segs[:, 0]) * d).sum(1) / (d * d).sum(1), 0, 1)
            dist = np.linalg.norm(segs[:, 0] + t[:, None] * d - mid, axis=1).min()
            assert dist < 1e-9 * scale, f"{s.name}: interior edge used once (a crack)"


def test_gouraud_vertex_values_are_local_averages(solution):
    """Vertex values lie within the range of the leaf values of their surface."""
    scene, h = solution.scene, solution.hierarchy
    B = solution.B[h.leaves]
    v, f, c, surf = gouraud_mesh(scene, h, h.leaves, B, return_surface=True)
    for k in range(len(scene.surfaces)):
        m = h.surface[h.leaves] == k
        assert np.all(c[surf == k] <= B[m].max(0) + 1e-9) and np.all(c[surf == k] >= B[m].min(0) - 1e-9)


def test_constant_mesh_faces_carry_leaf_values(solution):
    """Constant display: the triangles of each leaf carry its radiosity and cover its area."""
    h = solution.hierarchy
    v, f, c = constant_mesh(h, h.leaves, solution.B[h.leaves])
    assert _tri_areas(v, f).sum() == pytest.approx(h.area[h.leaves].sum(), rel=1e-9)
    area_weighted = (c * _tri_areas(v, f)[:, None]).sum(0)
    assert np.allclose(area_weighted, (solution.B[h.leaves] * h.area[h.leaves, None]).sum(0), rtol=1e-9)


def test_display_lifts_back_to_back_polygons_apart(solution):
    """The occluder's two back-to-back triangles end up on their own front sides."""
    r = reconstruct(solution, "constant")
    v, f = r.vertices, r.faces
    h = solution.hierarchy
    top = solution.scene.surface_index("occluder_top")
    y_plane = solution.scene.surfaces[top].outer[0, 1]
    leaves = h.leaves
    # every fan triangle of a top leaf is above the plane, of a bottom leaf below it
    ys = v[f].mean(1)[:, 1]
    surf_of_face = h.surface[np.repeat(leaves, h.nverts[leaves] - 2)]
    assert np.all(ys[surf_of_face == top] > y_plane)
    assert np.all(ys[surf_of_face == solution.scene.surface_index("occluder_bottom")] < y_plane)


def test_the_quadratic_interpolant_reproduces_a_quadratic_field_exactly():
    """P2 triangles whose nodes (vertices and edge midpoints) carry a quadratic field f: every
    sub-vertex of the rendered sub-triangles carries f at its position within 1e-12 of f's scale,
    and a sub-vertex on an edge two triangles share is one vertex (C0, no crack)."""
    from scipy.spatial import Delaunay

    from radiosity.display.reconstruct import QUADRATIC_SUBDIVISIONS, _p2_triangles

    rng = np.random.default_rng(2)
    xy = rng.random((60, 2)) * [3.0, 2.0]
    pts = np.c_[xy, np.zeros(len(xy))]
    faces = Delaunay(xy).simplices

    def f(p):
        x, y = p[:, 0], p[:, 1]
        v = 1.0 + 2 * x - 3 * y + 0.5 * x * x + x * y - 2 * y * y
        return np.stack([v, 2 * v, -v], axis=1)

    class Field:
        def values(self, points, leaves, toward=None):
            return f(np.asarray(points))

    from radiosity.display import reconstruct as R

    R.CLAMP[0] = False  # the plain P2 element (the display limits it to its nodes' range: below)
    try:
        pos, sub, val = _p2_triangles(pts, faces, f(pts), np.zeros(len(faces), int), Field(),
                                      QUADRATIC_SUBDIVISIONS)
    finally:
        R.CLAMP[0] = True
    assert len(sub) == len(faces) * QUADRATIC_SUBDIVISIONS ** 2
    np.testing.assert_allclose(val, f(pos), rtol=0, atol=1e-12 * np.abs(f(pts)).max())
    # limited to its nodes' range, the element cannot ring: within the nodes' extremes, and the
    # same field wherever the field stays within them
    _, _, clamped = _p2_triangles(pts, faces, f(pts), np.zeros(len(faces), int), Field(), QUADRATIC_SUBDIVISIONS)
    nodes = np.concatenate([f(pts), f(0.5 * (pts[faces[:, [0, 1, 2]]] + pts[faces[:, [1, 2, 0]]]).reshape(-1, 3))])
    assert (clamped >= nodes.min(axis=0) - 1e-12).all() and (clamped <= nodes.max(axis=0) + 1e-12).all()
    assert np.mean(np.all(np.abs(clamped - val) < 1e-12, axis=1)) > 0.9
    assert len(np.unique(np.round(pos, 12), axis=0)) == len(pos)
    # the field curves: the edges' midpoints are off their ends' mean (a linear interpolant
    # would miss by this much)
    mid = 0.5 * (pts[faces[:, 0]] + pts[faces[:, 1]])
    assert np.abs(f(mid) - 0.5 * (f(pts[faces[:, 0]]) + f(pts[faces[:, 1]]))).max() > 1e-3


def test_vertices_on_contact_lines_are_those_of_the_all_pairs_test():
    """The display's search for the vertices lying on contact lines (a k-d tree of the vertices,
    a ball per segment) finds exactly the (vertex, segment) pairs of the test of every pair: 3,000
    points, a third of them placed on 200 random segments (and at their ends), the rest at random."""
    from radiosity.display.reconstruct import vertices_on_segments

    rng = np.random.default_rng(7)
    seg = rng.random((200, 2, 2)) * 100
    s = rng.integers(0, 200, 1000)
    t = np.concatenate([rng.random(900), rng.integers(0, 2, 100).astype(float)])
    on_line = seg[s, 0] + t[:, None] * (seg[s, 1] - seg[s, 0])
    pts = np.concatenate([on_line + rng.normal(0, 0.01, on_line.shape), rng.random((2000, 2)) * 100])
    r = 0.05
    got = vertices_on_segments(pts, seg, r)
    d = seg[:, 1] - seg[:, 0]
    ll = (d * d).sum(1)
    tt = ((pts[:, None, :] - seg[None, :, 0]) * d[None]).sum(-1) / ll
    perp = np.abs((pts[:, None, 0] - seg[None, :, 0, 0]) * d[None, :, 1]
                  - (pts[:, None, 1] - seg[None, :, 0, 1]) * d[None, :, 0]) / np.sqrt(ll)
    brute = (perp < r) & (tt > -1e-9) & (tt < 1 + 1e-9)
    assert brute.sum() > 900
    want = {int(i): np.nonzero(brute[i])[0] for i in np.nonzero(brute.any(axis=1))[0]}
    assert got.keys() == want.keys()
    assert all(np.array_equal(got[i], want[i]) for i in want)


def test_a_registered_display_is_reconstructed_and_a_second_of_one_name_refused(solution):
    """The displays are a registry like the meshers': a display registered by a user is what
    ``reconstruct`` builds; each built-in is there; a name cannot be registered twice."""
    from radiosity.display.reconstruct import DISPLAY_REGISTRY, Reconstruction, display_names, register_display

    assert {"constant", "gouraud", "point", "quadratic"} <= set(display_names())

    def halved(sol):
        r = reconstruct(sol, "constant")
        return Reconstruction(r.vertices, r.faces, 0.5 * r.values, r.per_vertex, "halved")

    register_display("halved", "the constant display at half the radiosity")(halved)
    try:
        assert "halved" in display_names()
        a, b = reconstruct(solution, "constant"), reconstruct(solution, "halved")
        assert b.display == "halved" and np.array_equal(b.values, 0.5 * a.values)
        with pytest.raises(ValueError, match="registered already"):
            register_display("halved", "again")(halved)
    finally:
        del DISPLAY_REGISTRY["halved"]
    with pytest.raises(ValueError, match="unknown display 'halved'"):
        reconstruct(solution, "halved")


def test_every_entry_point_has_one_default_display(solution):
    """``reconstruct`` without a display, ``pipeline.run``, ``render_solution``, the comparisons and
    the command line all default to the same display (:data:`radiosity.options.DEFAULT_DISPLAY`),
    and ``reconstruct(solution)`` builds it."""
    import inspect

    from radiosity import pipeline
    from radiosity.cli import build_parser
    from radiosity.comparisons import harness
    from radiosity.display.reconstruct import display_names
    from radiosity.options import DEFAULT_DISPLAY

    assert DEFAULT_DISPLAY in display_names()
    assert inspect.signature(pipeline.run).parameters["display"].default == DEFAULT_DISPLAY
    assert inspect.signature(harness.compare).parameters["display"].default == DEFAULT_DISPLAY
    p = build_parser()
    assert p.parse_args(["solve", "triangle-occluder"]).display == DEFAULT_DISPLAY
    assert p.parse_args(["compare", "triangle-occluder"]).display == DEFAULT_DISPLAY
    assert reconstruct(solution).display == DEFAULT_DISPLAY


def test_a_steep_element_is_evaluated_at_its_sub_vertices_not_interpolated():
    """A long thin triangle over a value that is flat along most of it and drops within its last
    3 % (the floor at a pillar's foot): the quadratic through its six nodes misses the value at
    the sub-vertices by more than 10 % (a dark band along the element); the display evaluates
    the steep element's sub-vertices instead, so every sub-vertex carries the value (to 1e-12),
    and a neighbour sharing an edge with it keeps one value per shared sub-vertex (C0)."""
    from radiosity.display import reconstruct as R
    from radiosity.display.reconstruct import QUADRATIC_SUBDIVISIONS, _p2_triangles

    pts = np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, 0.03, 0], [0.0, 0.03, 0], [-0.5, 0.015, 0]])
    faces = np.array([[0, 1, 2], [0, 2, 3], [4, 0, 3]])

    def f(p):
        x = np.asarray(p)[:, 0]
        v = 0.2 - 0.07 * np.exp(-(1.0 - x) / 0.01)
        return np.stack([v, v, v], axis=1)

    class Field:
        def values(self, points, leaves, toward=None):
            return f(points)

    k = QUADRATIC_SUBDIVISIONS
    R.EXACT_WHERE_STEEP[0] = False
    try:
        pos, _, interpolated = _p2_triangles(pts, faces, f(pts), np.zeros(3, int), Field(), k)
    finally:
        R.EXACT_WHERE_STEEP[0] = True
    miss = np.abs(interpolated - f(pos))[:, 0] / f(pos)[:, 0]
    assert miss.max() > 0.10
    pos, sub, val = _p2_triangles(pts, faces, f(pts), np.zeros(3, int), Field(), k)
    steep = np.unique(sub[: 2 * k * k])  # the two triangles that reach x = 1
    np.testing.assert_allclose(val[steep], f(pos[steep]), rtol=0, atol=1e-12)
    assert len(np.unique(np.round(pos, 12), axis=0)) == len(pos)  # shared sub-vertices are one
    # the flat third triangle keeps its interpolation (its nodes spread by under 10 %)
    flat = np.setdiff1d(np.unique(sub[2 * k * k:]), steep)
    assert np.abs(val[flat] - f(pos[flat])).max() < 1e-3
