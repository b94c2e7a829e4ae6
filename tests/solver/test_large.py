"""The passes over all surfaces that large scenes need sub-quadratic (contact lines through a k-d
tree, the coplanar-overlap check by a sweep) give the answers of the all-pairs ones."""

import sys
from pathlib import Path

import numpy as np
import pytest

from radiosity.geometry import polygons as geo
from radiosity.geometry.contacts import contact_lines
from radiosity.scene.files import SceneError
from radiosity.scene.format import parse_scene

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from scaling import room_with_boxes  # noqa: E402


def _point_segment(x, p, q):
    t = min(max(float((x - p) @ (q - p)) / max(float((q - p) @ (q - p)), 1e-300), 0.0), 1.0)
    return float(np.linalg.norm(x - (p + t * (q - p))))


def _brute_contacts(scene, k, eps):
    s = scene.surfaces[k]
    out = []
    for j, t in enumerate(scene.surfaces):
        if j == k or abs(abs(float(t.normal @ s.normal)) - 1) < 1e-9:
            continue
        for c in [t.outer] + list(t.holes):
            for a, b in zip(c, np.roll(c, -1, axis=0)):
                if abs((a - s.outer[0]) @ s.normal) < eps and abs((b - s.outer[0]) @ s.normal) < eps:
                    mid = geo.to_2d(0.5 * (a + b)[None], s.frame)[0]
                    c2 = s.outer_2d()
                    on_edge = any(_point_segment(mid, p, q) < eps for p, q in zip(c2, np.roll(c2, -1, axis=0)))
                    if on_edge or geo.points_in_contour(mid[None], c2)[0]:
                        out.append((a, b))
    return np.array(out).reshape(-1, 2, 3)


def test_contact_lines_of_boxes_on_a_floor_are_their_bottom_edges():
    """64 five-faced boxes standing on a floor: the floor's contact lines inside it are the 4 bottom
    edges of each box (256; the walls' feet lie on its rim), and every surface's lines equal the
    all-pairs search's, in the same order."""
    from radiosity.geometry.tolerances import tol

    scene = parse_scene(room_with_boxes(64), "room.toml")
    lines = contact_lines(scene)
    floor = scene.surface_index("floor")
    mid = 0.5 * (lines[floor][:, 0] + lines[floor][:, 1])
    inside = np.all((mid[:, [0, 2]] > 1.0) & (mid[:, [0, 2]] < 9999.0), axis=1)  # off the walls' feet
    assert int(inside.sum()) == 4 * 64
    np.testing.assert_allclose(lines[floor][..., 1], 0.0, atol=1e-9)
    eps = tol.contact * scene.diagonal
    for k in range(len(scene.surfaces)):
        np.testing.assert_array_equal(lines[k], _brute_contacts(scene, k, eps))


def test_critical_segments_from_the_shafts_equal_those_from_every_occluder():
    """The exact mesher's critical segments, with each emitter's occluders on each receiver taken
    from their shaft by the hierarchy's query, are those of the test of every occluder, in the
    same order, bit for bit (16 boxes in a room with a ceiling light, 87 polygons); the query
    leaves most surfaces out of most shafts."""
    from radiosity.geometry.shafts import shaft_surfaces
    from radiosity.visibility.discontinuities import critical_segments

    scene = parse_scene(room_with_boxes(16), "room.toml")
    st_cull, st_all = {}, {}
    culled = critical_segments(scene, stats=st_cull)
    every = critical_segments(scene, stats=st_all, cull=False)
    assert len(culled.a) > 500 and st_cull == st_all
    for f in ("receiver", "a", "b", "degree", "kind", "emitter"):
        np.testing.assert_array_equal(getattr(culled, f), getattr(every, f))
    np.testing.assert_array_equal(np.isnan(culled.apex), np.isnan(every.apex))
    (e,) = scene.emitters
    sizes = [len(shaft_surfaces(scene, r, e)) for r in range(len(scene.surfaces)) if r != e]
    assert np.median(sizes) < 0.5 * len(scene.surfaces)


@pytest.mark.parametrize("flip", [False, True])
def test_an_overlap_is_found_whichever_of_the_two_starts_first(flip):
    """Two coplanar same-facing squares overlapping by a quarter, among many apart: refused, whether
    the one listed first starts left or right of the other (the sweep pairs them either way)."""
    doc = room_with_boxes(4)
    a = [[1000.0, 1500, 1], [2000, 1500, 1], [2000, 2500, 1], [1000, 2500, 1]]
    b = [[1500.0, 2000, 1], [2500, 2000, 1], [2500, 3000 - 100, 1], [1500, 3000 - 100, 1]]
    first, second = (b, a) if flip else (a, b)
    doc["polygon"] += [{"name": "p", "material": "white", "vertices": first},
                       {"name": "q", "material": "white", "vertices": second}]
    with pytest.raises(SceneError, match="overlap in one plane"):
        parse_scene(doc, "room.toml")


@pytest.mark.slow
def test_a_closed_box_of_a_thousand_polygons_gives_the_closed_form():
    """A closed unit cube whose faces are each 13 x 13 small squares (1,014 polygons, all facing
    inward, uniform reflectance 0.5 and emission): B = E / (1 - rho) on every leaf within 0.5 %,
    at default settings, through the same path as any scene of that size: clustered, with most of
    its links cluster links (measured: 0.9978 .. 1.0008 with 100,886 cluster links beside 115,264
    element links; the solve without clustering makes 861,414)."""
    import math

    from radiosity.meshers import build_mesh
    from radiosity.solver.hierarchical import solve

    n = 13
    t = np.linspace(-0.5, 0.5, n + 1)
    faces = []
    for axis in range(3):
        for side in (-0.5, 0.5):
            for a in range(n):
                for b in range(n):
                    q = np.array([[t[a], t[b]], [t[a + 1], t[b]], [t[a + 1], t[b + 1]], [t[a], t[b + 1]]])
                    v = np.insert(q, axis, side, axis=1)
                    # inward: the normal points to the centre
                    if (np.cross(v[1] - v[0], v[2] - v[0]) @ -v.mean(axis=0)) < 0:
                        v = v[::-1]
                    faces.append({"name": f"f{axis}{side > 0:d}.{a}.{b}", "material": "m", "vertices": v.tolist()})
    assert len(faces) == 6 * n * n
    doc = {"camera": {"origin": [0.0, 0.0, -0.45], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0], "fov": 90.0,
                      "resolution": [32, 32]},
           "materials": {"m": {"reflectance": [0.5] * 3, "radiance": [1.0] * 3}}, "polygon": faces}
    box = parse_scene(doc, "box-1014.toml")
    sol = solve(box, build_mesh(box), progress=False)
    b = sol.B[sol.hierarchy.leaves] / (math.pi / (1 - 0.5))
    assert sol.stats.clusters > 0 and sol.stats.cluster_links > sol.stats.links / 2
    assert np.abs(b - 1).max() < 5e-3


def test_the_office_is_a_scene_of_real_size():
    """The built-in office has at least 10,000 polygons, every one a root of its own cluster tree's
    members exactly once (a tree over 10,380 roots, at most 4 at the bottom)."""
    from radiosity.meshers import build_mesh
    from radiosity.scene.format import LARGE_SCENES, load_scene
    from radiosity.solver.clusters import build_tree

    assert "office" in LARGE_SCENES
    s = load_scene("office")
    assert len(s.surfaces) >= 10_000
    h = build_mesh(s).hierarchy
    t = build_tree(h, h.roots)
    assert np.array_equal(np.sort(t.members), h.roots)
    assert ((t.end - t.start)[t.left < 0] <= 4).all()
