"""Reconstruction for display: no cracks at T-vertices, exact coverage, values where they belong."""

import math
from collections import Counter

import numpy as np
import pytest

from radiosity import geometry as geo
from radiosity.display import constant_mesh, display_mesh, gouraud_mesh, surface_labels
from radiosity.scene import load_scene
from radiosity.solver import solve


@pytest.fixture(scope="module")
def solution():
    return solve(load_scene("triangle-occluder"), progress=False)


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
    v, f, c, per_vertex = display_mesh(solution, "constant")
    h = solution.hierarchy
    top = solution.scene.surface_index("occluder_top")
    y_plane = solution.scene.surfaces[top].outer[0, 1]
    leaves = h.leaves
    # every fan triangle of a top leaf is above the plane, of a bottom leaf below it
    ys = v[f].mean(1)[:, 1]
    surf_of_face = h.surface[np.repeat(leaves, h.nverts[leaves] - 2)]
    assert np.all(ys[surf_of_face == top] > y_plane)
    assert np.all(ys[surf_of_face == solution.scene.surface_index("occluder_bottom")] < y_plane)


def test_surface_labels_see_the_cornell_box():
    """The label image puts the floor at the bottom, the light at the top centre, and marks edge pixels -1."""
    scene = load_scene("cornell-box")
    lab = surface_labels(scene)
    h, w = lab.shape
    assert lab[int(0.96 * h), w // 2] == scene.surface_index("floor")
    ys, xs = np.nonzero(lab == scene.surface_index("light"))
    assert ys.mean() < 0.2 * h and abs(xs.mean() - w / 2) < 0.05 * w
    assert (lab == -1).mean() < 0.25
    # red wall on the image's left (Cornell camera looks along +z, so +x is on the left)
    assert lab[h // 2, w // 10] == scene.surface_index("red_wall")


def test_solution_render_is_pixel_aligned(solution):
    """Rendering the solution lights exactly the pixels the reference sees (same camera and film)."""
    from radiosity.display import render_solution
    from references.render import load_reference

    img = render_solution(solution, "gouraud")
    ref = load_reference(solution.scene).image
    lit_ref = ref.sum(-1) > 1e-3
    lit_img = img.sum(-1) > 1e-3
    assert (lit_ref != lit_img).mean() < 0.005
    assert math.isclose(img[lit_img].mean() / ref[lit_img].mean(), 1.0, rel_tol=0.1)
