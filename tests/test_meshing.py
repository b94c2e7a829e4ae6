"""Meshers: every one solves every scene; the report's sliver problem and its cure; split bookkeeping."""

import math

import numpy as np
import pytest

from radiosity.meshing import build_mesh, element_quality, mesh_quality, mesher_names
from radiosity.scene import builtin_scenes, load_scene
from radiosity.solver import SolveOptions, solve

FAST = {"triangle-occluder", "vega-room"}


@pytest.mark.parametrize("scene_name", [s if s in FAST else pytest.param(s, marks=pytest.mark.slow)
                                        for s in builtin_scenes()])
@pytest.mark.parametrize("mesher", mesher_names())
def test_every_mesher_solves_every_scene(scene_name, mesher):
    """Each mesher's hierarchy solves; its leaves cover every surface exactly, and the floor's mean
    radiosity is within 10 % of the uniform mesher's (same scene, same coarse settings)."""
    scene = load_scene(scene_name)
    opts = SolveOptions(bf_eps=1e-3)
    sol = solve(scene, mesher, options=opts, progress=False)
    st = sol.stats
    for name, s in st["surfaces"].items():
        # polygon algebra snaps to ~2e-9 of the receiver's size
        assert s["area"] == pytest.approx(scene.surfaces[scene.surface_index(name)].area, rel=1e-7)
        assert np.all(np.isfinite(s["radiosity"]))
    assert st["residual"] < 1e-6
    ref = solve(scene, "uniform", options=opts, progress=False).stats["surfaces"]["floor"]["radiosity"]
    assert np.allclose(st["surfaces"]["floor"]["radiosity"], ref, rtol=0.10)


def test_split_meshers_record_each_emitter_step():
    """seed-split-umbra on the Vega room: the piece count after each emitter grows from the convex pieces."""
    scene = load_scene("vega-room")
    st = build_mesh(scene, "seed-split-umbra").stats
    counts = st["elements_after_each_emitter"]
    assert counts[0] == sum(len(s.convex_pieces()) for s in scene.surfaces)
    assert len(counts) == 1 + len(scene.emitters) and counts[0] < counts[1] < counts[2]


def _floor_quality(scene, mesher, **opts):
    """Per floor element: the smallest and largest angle of its best triangulation."""
    h = build_mesh(scene, mesher, **opts).hierarchy
    leaves = h.leaves
    floor = leaves[h.surface[leaves] == scene.surface_index("floor")]
    amin, amax, _ = element_quality(h, floor)
    return h, floor, amin, amax


def test_quality_of_a_thin_strip_is_its_diagonal_angle():
    """The sliver statistics judge a polygon by its best triangulation: a 1 x 10 rectangle
    (four right angles) has the angle atan(1/10) = 5.71 degrees of its diagonal; a triangle
    keeps its own angles (30, 60, 90) and radius ratio 2 r / R = sqrt(3) - 1 = 0.732."""
    from radiosity.hierarchy import Hierarchy

    h = Hierarchy(width=4, capacity=8)
    strip = [[0, 0, 0], [10, 0, 0], [10, 1, 0], [0, 1, 0]]
    tri = [[0, 0, 0], [math.sqrt(3), 0, 0], [0, 1, 0], [0, 1, 0]]  # padded to 4 vertices
    h.add(np.array([strip, tri], dtype=float), np.array([0, 0]))
    amin, amax, rr = element_quality(h, [0, 1])
    assert amin[0] == pytest.approx(math.degrees(math.atan(0.1)), abs=1e-9)
    assert amax[0] == pytest.approx(90.0, abs=1e-9)
    assert amin[1] == pytest.approx(30.0, abs=1e-9) and amax[1] == pytest.approx(90.0, abs=1e-9)
    assert rr[1] == pytest.approx(math.sqrt(3) - 1, abs=1e-9)
    q = mesh_quality(h, [0, 1])
    assert q["slivers"]["min_angle_lt_10"]["count"] == 1
    assert q["slivers"]["min_angle_lt_10"]["area_fraction"] == pytest.approx(10 / (10 + math.sqrt(3) / 2))


def test_seed_split_makes_slivers_on_the_triangle_occluder():
    """The report's sliver problem on its own scene: splitting the floor along the penumbra and
    umbra lines of the triangle occluder leaves long thin strips. Measured (every element
    judged by its best triangulation): 19 elements, 2 under 10 degrees, the strips between the
    penumbra's back and front sides and the floor's edges (68 x 550 mm: 7.07 degrees, 86 x
    503 mm: 9.70), and 4 under 20 (the strip left of the penumbra, 10.22, and a wedge at the
    right front corner, 19.03), all on the floor; asserted: at least 2 under 10 and 4 under 20,
    on the floor only."""
    scene = load_scene("triangle-occluder")
    q = build_mesh(scene, "seed-split").stats["quality"]
    h, floor, amin, _ = _floor_quality(scene, "seed-split")
    print(f"\nseed-split on triangle-occluder: {q['elements']} elements, "
          f"{q['slivers']['min_angle_lt_10']['count']} under 10 deg, {q['slivers']['min_angle_lt_20']['count']} "
          f"under 20, smallest {q['min_angle']:.2f}")
    assert q["slivers"]["min_angle_lt_10"]["count"] >= 2
    assert q["slivers"]["min_angle_lt_20"]["count"] >= 4
    assert int((amin < 20).sum()) == q["slivers"]["min_angle_lt_20"]["count"]  # all on the floor
    assert q["min_angle"] < 10


def test_seed_split_makes_slivers_on_the_vega_room():
    """Measured: 1085 elements, 586 under 10 degrees (8 % of the area), smallest angle under
    0.001 degrees (lines of neighbouring occluders nearly coinciding); asserted: over 40 %."""
    q = build_mesh(load_scene("vega-room"), "seed-split").stats["quality"]
    assert q["slivers"]["min_angle_lt_10"]["count"] > 0.4 * q["elements"]
    assert q["min_angle"] < 1


@pytest.mark.parametrize("scene_name", ["triangle-occluder", "triangle-occluder-rotated"])
def test_quality_triangulation_cures_the_slivers(scene_name):
    """approx-dm-quality (minimum angle 25) on the triangle occluders: no triangle under 24.5
    degrees anywhere, so none has to be counted apart as lying where two input constraints
    meet at a smaller angle (those are counted on the Vega room in
    ``test_shadows.test_approx_dm_quality_vega_room``). Measured: 62 triangles, smallest 25.28
    degrees (rotated: 74, 26.10). Plain approx-dm on the same constraints: 36 triangles, 11
    (rotated 10) under 20 degrees."""
    scene = load_scene(scene_name)
    q = build_mesh(scene, "approx-dm-quality").stats["quality"]
    assert q["min_angle"] > 25.0 - 0.5
    assert q["slivers"]["min_angle_lt_20"]["count"] == 0
    plain = build_mesh(scene, "approx-dm").stats["quality"]
    assert plain["slivers"]["min_angle_lt_20"]["count"] >= 5


def test_rotated_occluder_and_seed_split():
    """The report: "if the occluder is rotated slightly, the resulting mesh is significantly
    better". Measured here, every element judged by its best triangulation:

    ========================  ===========  =============  =============  ========
    floor mesh                elements     under 10 deg   under 20 deg   smallest
    ========================  ===========  =============  =============  ========
    seed-split, axis-aligned  19           2              4              7.07
    seed-split, 7 deg turned  21           6              6              5.77
    umbra only, axis-aligned  14           1              2              9.53
    umbra only, 7 deg turned  14           0              3              14.02
    ========================  ===========  =============  =============  ========

    So with penumbra and umbra lines the turned occluder is NOT better here (more and thinner
    slivers: its sloped lines no longer meet the floor's corners and the penumbra's corners
    exactly); with umbra lines only (the report's last implementation) it is (no piece under
    10 degrees). Asserted: these orderings."""
    a = build_mesh(load_scene("triangle-occluder"), "seed-split").stats["quality"]
    b = build_mesh(load_scene("triangle-occluder-rotated"), "seed-split").stats["quality"]
    assert b["slivers"]["min_angle_lt_10"]["count"] > a["slivers"]["min_angle_lt_10"]["count"] >= 2
    assert b["min_angle"] < a["min_angle"]
    ua = build_mesh(load_scene("triangle-occluder"), "seed-split-umbra").stats["quality"]
    ub = build_mesh(load_scene("triangle-occluder-rotated"), "seed-split-umbra").stats["quality"]
    assert ub["slivers"]["min_angle_lt_10"]["count"] == 0 < ua["slivers"]["min_angle_lt_10"]["count"]
    assert ub["min_angle"] > ua["min_angle"]


def test_tree_keeps_initial_links_between_surfaces():
    """hierarchy=tree starts from the surfaces' pieces; flat starts from every piece (more roots)."""
    scene = load_scene("vega-room")
    tree = build_mesh(scene, "seed-split-umbra", hierarchy="tree").hierarchy
    flat = build_mesh(scene, "seed-split-umbra", hierarchy="flat").hierarchy
    assert len(tree.roots) == sum(len(s.convex_pieces()) for s in scene.surfaces)
    assert len(flat.roots) == len(flat.leaves) == len(tree.leaves)


def test_random_split_order_is_seeded():
    scene = load_scene("vega-room")
    a = build_mesh(scene, "seed-split", split_order="random", seed=3).hierarchy
    b = build_mesh(scene, "seed-split", split_order="random", seed=3).hierarchy
    assert np.array_equal(a.verts[: a.n], b.verts[: b.n])


def test_pregrid_bounds_piece_size():
    """pregrid_size cuts every surface first: no piece is wider than the grid spacing."""
    scene = load_scene("triangle-occluder")
    h = build_mesh(scene, "seed-split", pregrid_size=100.0).hierarchy
    for e in h.leaves:
        p = h.verts[e, : h.nverts[e]]
        s = scene.surfaces[h.surface[e]]
        from radiosity import geometry as geo

        q = geo.to_2d(p, s.frame)
        assert np.ptp(q, axis=0).max() <= 100.0 * np.sqrt(2) + 1e-6
