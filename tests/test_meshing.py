"""Meshers: every one solves every scene; the report's sliver problem and its cure; split bookkeeping."""

import numpy as np
import pytest

from radiosity.meshing import build_mesh, mesher_names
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


def test_seed_split_makes_slivers_and_quality_triangulation_does_not():
    """The report's sliver problem: splitting along shadow lines leaves pieces with angles under 10
    degrees (Vega room: measured about 190 of 1245); the quality triangulation of the same shadow
    structure has none under its 25 degree bound on the triangle occluder."""
    vega = build_mesh(load_scene("vega-room"), "seed-split").stats["quality"]
    assert vega["slivers"]["min_angle_lt_10"]["count"] > 50
    tri = build_mesh(load_scene("triangle-occluder"), "approx-dm-quality").stats["quality"]
    assert tri["min_angle"] > 25.0 - 0.5
    assert tri["slivers"]["min_angle_lt_20"]["count"] == 0
    plain = build_mesh(load_scene("triangle-occluder"), "approx-dm").stats["quality"]
    assert plain["slivers"]["min_angle_lt_20"]["count"] > 0  # plain Delaunay of the same constraints


def test_rotated_occluder_and_seed_split():
    """Measured, against the report's remark: with full-line splits of the rectangular floor the
    axis-aligned triangle gives no sliver (its shadow lines are axis-aligned or at 45 degrees),
    the 7-degree rotated one gives two pieces under 10 degrees."""
    a = build_mesh(load_scene("triangle-occluder"), "seed-split").stats["quality"]
    b = build_mesh(load_scene("triangle-occluder-rotated"), "seed-split").stats["quality"]
    assert a["slivers"]["min_angle_lt_10"]["count"] == 0
    assert b["slivers"]["min_angle_lt_10"]["count"] >= 1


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
