"""Runs that cannot work are refused before any work, with a named error: renders larger than Mitsuba
can hold, scenes with nothing to light, option combinations that cannot go together, black
references, memory exhausted anywhere; and the dense meshes that used to exhaust it are solved."""

import json
import time

import numpy as np
import pytest

from radiosity.cli import main
from radiosity.geometry import polygons as geo
from radiosity.runtime.resources import MAX_RENDER_SAMPLES, SizeError, check_render
from radiosity.scene.files import SceneError
from radiosity.scene.format import load_scene, parse_scene
from radiosity.scene.lighting import lighting_problem

ROOM = {"camera": {"origin": [2.0, 1.5, -3.5], "target": [2.0, 1.2, 2.0], "up": [0.0, 1.0, 0.0], "fov": 60.0,
                   "resolution": [32, 24]},
        "materials": {"w": {"reflectance": [0.7, 0.7, 0.7]},
                      "lamp": {"reflectance": [0.0, 0.0, 0.0], "radiance": [10.0, 10.0, 10.0]}}}
FLOOR = [[0.0, 0.0, 0.0], [0.0, 0.0, 4.0], [4.0, 0.0, 4.0], [4.0, 0.0, 0.0]]  # faces up
LAMP_DOWN = [[1.5, 2.9, 1.5], [2.5, 2.9, 1.5], [2.5, 2.9, 2.5], [1.5, 2.9, 2.5]]


def _scene(polygons, tmp_path=None, name="room", **camera):
    doc = {**ROOM, "camera": {**ROOM["camera"], **camera},
           "polygon": [{"name": n, "material": m, "vertices": v} for n, m, v in polygons]}
    if tmp_path is None:
        return parse_scene(doc, f"{name}.toml")
    from test_reliability import _toml

    path = tmp_path / f"{name}.toml"
    path.write_text(_toml(doc))
    return path


def _refused(argv, capsys, *words, seconds=20):
    t = time.perf_counter()
    try:
        code = main(argv)
    except SystemExit as e:  # argparse's own refusal of a value
        code = e.code
    err = capsys.readouterr().err
    assert code == 2 and "error:" in err and "Traceback" not in err, err
    for w in words:
        assert w in err, (w, err)
    assert time.perf_counter() - t < seconds  # before any solve or render
    return err


# -- renders larger than Mitsuba holds -------------------------------------------------------------------------

def test_a_render_past_mitsubas_sample_limit_is_refused_with_the_limit(tmp_path, capsys, monkeypatch):
    """Mitsuba renders at most 2^32 - 1 samples in one call (and past it fails inside its own split);
    the film's memory must fit. Both are named, with the figures, before any render."""
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SizeError, match="2\\^32 - 1"):
        check_render(2048, 2048, 2048, "test")
    check_render(2048, 2048, 1000, "test")  # 4.19e9 samples: under the limit
    with pytest.raises(SizeError, match="GiB"):
        check_render(60000, 60000, 1, "test")  # 576 GB of film
    _refused(["reference", "triangle-occluder", "--spp", "8192", "--passes", "2", "--resolution", "2048x2048",
              "--out", "r.exr"], capsys, "17,179,869,184 samples", "2^32 - 1")
    _refused(["reference", "triangle-occluder", "--spp", "2", "--passes", "2", "--resolution", "70000x70000",
              "--out", "r.exr"], capsys, "4,294,967,295")
    _refused(["reference", "triangle-occluder", "--resolution", "99999999999x2", "--out", "r.exr"], capsys,
             "pixels")
    # the display render's samples per pixel, at the scene's resolution (512 x 512)
    _refused(["solve", "triangle-occluder", "--spp", "20000", "--out", "o"], capsys, "display render", "2^32 - 1")
    _refused(["compare", "triangle-occluder", "--pt-spp", "1,20000", "--out", "c"], capsys, "20000 spp")
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_a_scene_file_of_too_many_pixels_is_refused(tmp_path):
    with pytest.raises(SceneError, match="resolution.*over the"):
        _scene([("floor", "w", FLOOR), ("lamp", "lamp", LAMP_DOWN)], resolution=[70000, 70000])
    w = int(np.sqrt(MAX_RENDER_SAMPLES))
    _scene([("floor", "w", FLOOR), ("lamp", "lamp", LAMP_DOWN)], resolution=[w, w])  # at the limit: fine


# -- nothing to light -------------------------------------------------------------------------------------------

def test_scenes_with_nothing_to_light_are_refused_by_check_and_solve(tmp_path, capsys):
    """A scene of only an emitter, and one whose emitter faces away from every surface, are refused
    by ``check``, ``solve``, ``mesh`` and ``compare`` with the reason; the library's solve refuses them
    too."""
    lamp_up = LAMP_DOWN[::-1]
    only = _scene([("lamp", "lamp", LAMP_DOWN)], tmp_path, "only")
    away = _scene([("floor", "w", FLOOR), ("lamp", "lamp", lamp_up)], tmp_path, "away")
    floor_down = _scene([("floor", "w", FLOOR[::-1]), ("lamp", "lamp", LAMP_DOWN)], tmp_path, "down")
    for path, why in ((only, "only surface is an emitter"), (away, "face no other surface"),
                      (floor_down, "face no other surface")):
        for argv in (["check", str(path)], ["solve", str(path), "--out", str(tmp_path / "o")],
                     ["compare", str(path), "--out", str(tmp_path / "c")]):
            _refused(argv, capsys, "nothing to light", why, str(path))
        assert lighting_problem(load_scene(path)) is not None
    assert not (tmp_path / "o").exists() and not (tmp_path / "c").exists()
    from radiosity.meshers import build_mesh
    from radiosity.solver.hierarchical import solve

    s = load_scene(away)
    with pytest.raises(SceneError, match="nothing to light"):
        solve(s, build_mesh(s, "uniform"))
    # lit scenes pass, among them a closed box of emitters lighting each other
    for name in ("cornell-box", "vega-room", "triangle-occluder"):
        assert lighting_problem(load_scene(name)) is None
    lit = _scene([("floor", "w", FLOOR), ("lamp", "lamp", LAMP_DOWN)])
    assert lighting_problem(lit) is None


# -- options that cannot go together ------------------------------------------------------------------------------

@pytest.mark.parametrize("argv, words", [
    (["reference", "triangle-occluder", "--spp", "8", "--passes", "1"], ["--passes", "at least 2"]),
    (["reference", "triangle-occluder", "--spp", "8"], ["--passes (default 16)", "at most --spp"]),
    (["reference", "triangle-occluder", "--spp", "24", "--passes", "16"], ["must divide --spp"]),
    (["reference", "triangle-occluder", "--seed", str(2**40)], ["--seed", "2^32"]),
    (["reference", "triangle-occluder", "--seed", "-1"], ["--seed"]),
    (["solve", "triangle-occluder", "--variant", "scalar_rgb", "--out", "o"], ["scalar", "vectorised"]),
    (["compare", "triangle-occluder", "--variant", "scalar_rgb", "--out", "o"], ["scalar", "vectorised"]),
    (["mesh", "triangle-occluder", "--size", "100000", "--out", "o"], ["--size", "8192"]),
    (["mesh", "triangle-occluder", "--surface", "nosuch", "--out", "o"], ["--surface", "floor"]),
])
def test_option_combinations_are_checked_before_any_work(argv, words, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _refused(argv, capsys, *words)
    assert not any(tmp_path.iterdir())


# -- black references ---------------------------------------------------------------------------------------------

def test_a_black_reference_is_a_named_error_and_writes_nothing(tmp_path, capsys, monkeypatch):
    """A camera that sees nothing lit renders black: refused with the reason, no file (nor its
    resume checkpoint) left."""
    monkeypatch.chdir(tmp_path)
    path = _scene([("floor", "w", FLOOR), ("lamp", "lamp", LAMP_DOWN)], tmp_path, "dark",
                  origin=[2.0, 1.5, -3.5], target=[2.0, 1.5, -10.0])
    _refused(["reference", str(path), "--spp", "8", "--passes", "2", "--out", "r.exr"], capsys, "black",
             seconds=60)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dark.toml"]
    from radiosity.references.render import standard_errors

    z = np.zeros((4, 4, 3))
    e = standard_errors(z, z)
    assert e["lit_fraction"] == 0.0 and np.isnan(e["lit_pixel_median"])


# -- memory ------------------------------------------------------------------------------------------------------

def test_running_out_of_memory_anywhere_is_a_named_error(tmp_path, capsys, monkeypatch):
    """A MemoryError raised deep in a command (numpy's "Unable to allocate ...") is reported as a named
    error with what the machine has, never as a traceback."""
    import radiosity.pipeline as pipeline

    def boom(*a, **k):
        raise MemoryError("Unable to allocate 5.04 GiB for an array with shape (56362274, 4, 3) and data type "
                          "float64")

    monkeypatch.setattr(pipeline, "solve", boom)
    err = _refused(["solve", "triangle-occluder", "--out", str(tmp_path / "o")], capsys, "out of memory in solve",
                   "GiB available", seconds=60)
    assert "Unable to allocate" in err
    assert not (tmp_path / "o").exists()


# -- dense meshes ------------------------------------------------------------------------------------------------

def test_a_convex_polygon_of_many_vertices_is_cut_into_small_pieces():
    """Convex pieces of more than PIECE_VERTICES vertices are cut into caps and an inner polygon of at
    most that many: the pieces tile the polygon (areas sum to it to 1e-12), every piece is convex and
    counter-clockwise, and no vertex is added."""
    for n, most in ((10_000, 32), (33, 32), (100, 4), (7, 32)):
        t = np.linspace(0, 2 * np.pi, n, endpoint=False)
        disc = np.stack([np.cos(t), np.sin(t)], axis=1)
        pieces = geo.limit_convex_vertices(disc, most)
        assert all(len(p) <= most for p in pieces)
        assert sum(geo.signed_area_2d(p) for p in pieces) == pytest.approx(geo.signed_area_2d(disc), rel=1e-12)
        assert all(geo.is_convex_2d(p) and geo.signed_area_2d(p) > 0 for p in pieces)
        verts = {tuple(v) for v in disc}
        assert all(tuple(v) in verts for p in pieces for v in p)
        if n <= most:
            assert len(pieces) == 1
    # collinear vertices give no zero-area cap
    sq = np.array([[0, 0], [1, 0], [2, 0], [3, 0], [3, 3], [0, 3]], float)
    assert all(abs(geo.signed_area_2d(p)) > 0 for p in geo.limit_convex_vertices(sq, 4))


def test_a_floor_of_ten_thousand_vertices_solves(tmp_path, capsys):
    """A convex floor of 10,000 vertices (it made every element 10,000 vertices wide: 31.8 GiB) passes
    check and solves, its elements at most PIECE_VERTICES wide and its area kept."""
    from radiosity.meshers import build_mesh
    from radiosity.scene.model import PIECE_VERTICES

    t = np.linspace(0, 2 * np.pi, 10_000, endpoint=False)
    disc = [[2 + 2 * np.cos(a), 0.0, 2 - 2 * np.sin(a)] for a in t]  # faces up
    path = _scene([("floor", "w", disc), ("lamp", "lamp", LAMP_DOWN)], tmp_path, "disc")
    s = load_scene(path)
    h = build_mesh(s, "uniform").hierarchy
    assert h.verts.shape[1] <= PIECE_VERTICES
    assert h.area[h.leaves[h.surface[h.leaves] == 0]].sum() == pytest.approx(s.surfaces[0].area, rel=1e-9)
    assert main(["solve", str(path), "--mesher", "uniform", "--bf-eps", "1e-3", "--spp", "4",
                 "--out", str(tmp_path / "o")]) == 0
    stats = json.loads((tmp_path / "o" / "stats.json").read_text())
    assert stats["solve"]["surfaces"]["floor"]["radiosity"][0] > 0


def _sphere_room(tmp_path, subdivisions):
    import trimesh

    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=0.5)
    m.apply_translation([2.0, 0.8, 2.0])
    m.export(tmp_path / "ball.ply")
    from test_reliability import _toml

    doc = {**ROOM, "polygon": [{"name": "floor", "material": "w", "vertices": FLOOR},
                               {"name": "lamp", "material": "lamp", "vertices": LAMP_DOWN}],
           "mesh": [{"name": "ball", "material": "w", "file": "ball.ply"}]}
    path = tmp_path / "ball.toml"
    path.write_text(_toml(doc))
    return path


@pytest.mark.parametrize("subdivisions", [3, pytest.param(4, marks=pytest.mark.slow)])
def test_a_finely_tessellated_occluder_does_not_flood_the_discontinuity_mesh(subdivisions, tmp_path):
    """A sphere of 1,280 (5,120 in the slow run) triangles over a floor: its wedges, each a kink of a
    few degrees in the shadow's profile, are culled (none is sampled: their features are flatter than
    SHARP_MIN), so exact-dm meshes the floor as a uniform-like grid instead of 38,000 slivers; the
    solve keeps the energy balance of the uniform mesher's within 2 %."""
    from radiosity.meshers import build_mesh
    from radiosity.pipeline import run
    from radiosity.solver.options import SolveOptions

    s = load_scene(_sphere_room(tmp_path, subdivisions))
    m = build_mesh(s, "exact-dm")
    seg = m.stats.details["segments"]
    cull = m.stats.details["culling"]
    assert seg["raw"] > 100 and cull["unsampled"] >= 0.9 * seg["raw"]
    floor = s.surface_index("floor")
    h = m.hierarchy
    assert (h.surface[h.leaves] == floor).sum() < 200
    opts = SolveOptions(bf_eps=1e-3)
    dm = run(s, m, options=opts, spp=4, progress=False)
    un = run(s, "uniform", options=opts, spp=4, progress=False)
    b_dm = dm.stats.solve.surfaces["floor"].radiosity
    b_un = un.stats.solve.surfaces["floor"].radiosity
    np.testing.assert_allclose(b_dm, b_un, rtol=0.02)
