"""The report's splitting meshers: the sliver problem, split bookkeeping, seeded random order, the pre-grid."""


import numpy as np

from radiosity.meshers import build_mesh
from radiosity.meshers.quality import element_quality
from radiosity.scene.format import load_scene


def test_seed_split_umbra_counts_vega_room(scene):
    """``elements_after_each_emitter`` of seed-split-umbra on vega-room: one count before any
    emitter (the scene's convex pieces) and one after each of its 2 emitters, increasing
    (measured: [36, 93, 325]; the report's Vega room: 25, 184, 434)."""
    s = scene("vega-room")
    counts = build_mesh(s, "seed-split-umbra").stats.details["elements_after_each_emitter"]
    print(f"\nseed-split-umbra on vega-room, elements after each emitter: {counts}")
    assert len(s.emitters) == 2
    assert len(counts) == 3
    assert counts[0] == sum(len(surf.convex_pieces()) for surf in s.surfaces)
    assert all(b > a for a, b in zip(counts, counts[1:])), counts


def test_split_meshers_record_each_emitter_step():
    """seed-split-umbra on the Vega room: the piece count after each emitter grows from the convex pieces."""
    scene = load_scene("vega-room")
    st = build_mesh(scene, "seed-split-umbra").stats
    counts = st.details["elements_after_each_emitter"]
    assert counts[0] == sum(len(s.convex_pieces()) for s in scene.surfaces)
    assert len(counts) == 1 + len(scene.emitters) and counts[0] < counts[1] < counts[2]


def _floor_quality(scene, mesher, **opts):
    """Per floor element: the smallest and largest angle of its best triangulation."""
    h = build_mesh(scene, mesher, **opts).hierarchy
    leaves = h.leaves
    floor = leaves[h.surface[leaves] == scene.surface_index("floor")]
    amin, amax, _ = element_quality(h, floor)
    return h, floor, amin, amax


def test_seed_split_makes_slivers_on_the_triangle_occluder():
    """The report's sliver problem on its own scene: splitting the floor along the penumbra and
    umbra lines of the triangle occluder leaves long thin strips. Measured (every element
    judged by its best triangulation): 19 elements, 2 under 10 degrees, the strips between the
    penumbra's back and front sides and the floor's edges (68 x 550 mm: 7.07 degrees, 86 x
    503 mm: 9.70), and 4 under 20 (the strip left of the penumbra, 10.22, and a wedge at the
    right front corner, 19.03), all on the floor; asserted: at least 2 under 10 and 4 under 20,
    on the floor only."""
    scene = load_scene("triangle-occluder")
    q = build_mesh(scene, "seed-split").stats.quality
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
    q = build_mesh(load_scene("vega-room"), "seed-split").stats.quality
    assert q["slivers"]["min_angle_lt_10"]["count"] > 0.4 * q["elements"]
    assert q["min_angle"] < 1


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
    a = build_mesh(load_scene("triangle-occluder"), "seed-split").stats.quality
    b = build_mesh(load_scene("triangle-occluder-rotated"), "seed-split").stats.quality
    assert b["slivers"]["min_angle_lt_10"]["count"] > a["slivers"]["min_angle_lt_10"]["count"] >= 2
    assert b["min_angle"] < a["min_angle"]
    ua = build_mesh(load_scene("triangle-occluder"), "seed-split-umbra").stats.quality
    ub = build_mesh(load_scene("triangle-occluder-rotated"), "seed-split-umbra").stats.quality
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
        from radiosity.geometry import polygons as geo

        q = geo.to_2d(p, s.frame)
        assert np.ptp(q, axis=0).max() <= 100.0 * np.sqrt(2) + 1e-6
