"""Bad input, faults and out-of-range scenes: a named error (file, object, problem) or the right
answer, never a traceback, a crash or a wrong image. One test per class of failure, several cases
each; the property-based tests are in ``test_properties.py``, the interruptions in ``test_faults.py``."""

import copy
import json
import os
import re
import time
from pathlib import Path

import numpy as np
import pytest

from radiosity.cli import main
from radiosity.io.files import OutputError, atomic_dir, write_exr
from radiosity.scene.files import SceneError
from radiosity.scene.format import load_scene, parse_scene

CAMERA = {"origin": [0.0, 1.0, -3.0], "target": [0.0, 0.5, 0.0], "up": [0.0, 1.0, 0.0], "fov": 50.0,
          "resolution": [32, 24]}


def _doc(**extra):
    """A floor under a lamp, as a scene document (a dict, TOML's)."""
    doc = {"camera": copy.deepcopy(CAMERA),
           "materials": {"w": {"reflectance": [0.5, 0.5, 0.5]},
                         "l": {"reflectance": [0.0, 0.0, 0.0], "radiance": [1.0, 1.0, 1.0]}},
           "polygon": [{"name": "floor", "material": "w", "vertices": [[-1, 0, -1], [-1, 0, 1], [1, 0, 1], [1, 0, -1]]},
                       {"name": "light", "material": "l",
                        "vertices": [[-0.2, 1, -0.2], [0.2, 1, -0.2], [0.2, 1, 0.2], [-0.2, 1, 0.2]]}]}
    doc.update(extra)
    return doc


def _toml(doc):
    """A scene document as TOML text (the subset the scenes use)."""
    def val(v):
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return repr(float(v)) if isinstance(v, float) else str(v)

    lines = ["[camera]"] + [f"{k} = {val(v)}" for k, v in doc["camera"].items()]
    for name, m in doc["materials"].items():
        lines += [f"[materials.{name}]"] + [f"{k} = {val(v)}" for k, v in m.items()]
    for kind in ("polygon", "box", "mesh"):
        for t in doc.get(kind, []):
            lines += [f"[[{kind}]]"] + [f"{k} = {val(v)}" for k, v in t.items()]
    return "\n".join(lines) + "\n"


def _scaled(name, factor, shift=(0.0, 0.0, 0.0)):
    """A built-in scene's document with every coordinate (and the camera) scaled and shifted."""
    import tomllib

    from radiosity.scene.format import SCENE_DIR

    doc = tomllib.loads((SCENE_DIR / f"{name}.toml").read_text())
    f = lambda p: [x * factor + s for x, s in zip(p, shift)]  # noqa: E731
    doc["camera"]["origin"] = f(doc["camera"]["origin"])
    doc["camera"]["target"] = f(doc["camera"]["target"])
    for t in doc.get("polygon", []):
        t["vertices"] = [f(p) for p in t["vertices"]]
        t["holes"] = [[f(p) for p in h] for h in t.get("holes", [])]
    for t in doc.get("box", []):
        t["center"] = f(t["center"])
        t["size"] = [x * factor for x in t["size"]]
    return doc


# -- wrong images from valid scenes ----------------------------------------------------------------------

@pytest.mark.parametrize("factor", [1e-4, 1e4])
def test_any_unit_renders_the_same_image(factor):
    """The clip planes follow the scene's bounds: the triangle occluder in units 1e4 times smaller or
    larger (and so beyond Mitsuba's default far plane of 1e4, or inside its near plane of 1e-2) renders
    the same path-traced image as at scale 1 (same seed: the same paths; mean within 0.5 %, and no
    region lost: the 8x8-pixel block means within 2 %)."""
    from radiosity.runtime import backend
    from radiosity.scene.mitsuba_scene import path_scene, render

    mi = backend.mitsuba()
    imgs = []
    for k in (1.0, factor):
        s = parse_scene(_scaled("triangle-occluder", k), f"scaled-{k:g}.toml")
        imgs.append(render(mi, path_scene(mi, s, 16, resolution=(64, 64)), seed=3))
    a, b = imgs
    assert b.mean() == pytest.approx(a.mean(), rel=5e-3)
    ba = a.reshape(8, 8, 8, 8, 3).mean(axis=(1, 3))
    bb = b.reshape(8, 8, 8, 8, 3).mean(axis=(1, 3))
    assert np.allclose(bb, ba, rtol=0.02, atol=0.02 * a.mean())


@pytest.mark.parametrize("factor, shift, match", [
    (1e30, 0.0, "outside"), (1e-30, 0.0, "outside"), (1e17, 0.0, "outside"),
    (1.0, 1e7, "translate it nearer the origin"),
])
def test_scenes_float32_cannot_hold_are_refused(factor, shift, match):
    with pytest.raises(SceneError, match=match):
        parse_scene(_scaled("triangle-occluder", factor, (shift,) * 3), "far.toml")


def test_a_scene_in_millimetres_far_from_the_camera_solves_like_in_metres():
    """The Vega room's camera is within 10 m; a room 5.5 m across in millimetres seen from 8 m away is
    beyond Mitsuba's default far clip plane (10,000). The solve's image (rendering included) in
    millimetres matches the one in metres (means within 1 %)."""
    from radiosity.pipeline import run
    from radiosity.solver.options import SolveOptions

    out = []
    for k in (1.0, 1000.0):
        doc = _scaled("triangle-occluder", k)
        cam = doc["camera"]
        d = np.subtract(cam["origin"], cam["target"])
        cam["origin"] = list(np.add(cam["target"], d * (8000.0 * k / 1000.0) / np.linalg.norm(d)))
        s = parse_scene(doc, f"mm-{k:g}.toml")
        out.append(run(s, "uniform", options=SolveOptions(bf_eps=1e-3), display="gouraud", spp=1,
                       progress=False).image)
    assert out[1].mean() > 0.5 * out[0].mean() > 0
    assert out[1].mean() == pytest.approx(out[0].mean(), rel=0.01)


# -- names that collide ------------------------------------------------------------------------------------

def test_surface_names_that_sanitise_alike_stay_apart():
    """``panel.1`` and ``panel_1`` (and ``panel 1``, ``panél1``...) get distinct Mitsuba ids: every
    surface is in the reference's scene and in the shadow-ray scene."""
    from radiosity.runtime import backend
    from radiosity.scene.mitsuba_scene import geometry_scene, path_scene, shape_id

    doc = _doc()
    panels = []
    for k, n in enumerate(["panel.1", "panel_1", "panel 1", "panel-1", "panél1", "panel\u00e91"]):
        x = -0.9 + 0.3 * k
        panels.append({"name": n, "material": "w",
                       "vertices": [[x, 0.3, 0.5], [x + 0.2, 0.3, 0.5], [x + 0.2, 0.5, 0.5], [x, 0.5, 0.5]]})
    doc["polygon"] += panels
    s = parse_scene(doc, "names.toml")
    ids = [shape_id(i, x.name) for i, x in enumerate(s.surfaces)]
    assert len(set(ids)) == len(ids)
    mi = backend.mitsuba()
    assert len(path_scene(mi, s, 1).shapes()) == len(s.surfaces)
    assert len(geometry_scene(mi, s).shapes()) == len(s.surfaces)


# -- geometry that double-counts ---------------------------------------------------------------------------

@pytest.mark.parametrize("case", ["coincident", "patch", "partial", "mesh_on_polygon"])
def test_geometry_that_counts_twice_is_refused(case, tmp_path):
    doc = _doc()
    floor = doc["polygon"][0]
    if case == "coincident":
        doc["polygon"].append({**floor, "name": "floor2", "vertices": floor["vertices"][1:] + floor["vertices"][:1]})
    elif case == "patch":
        doc["polygon"].append({"name": "patch", "material": "w",
                               "vertices": [[-0.5, 0, -0.5], [-0.5, 0, 0.5], [0.5, 0, 0.5], [0.5, 0, -0.5]]})
    elif case == "partial":  # overlapping the floor only partly
        doc["polygon"].append({"name": "patch", "material": "w",
                               "vertices": [[0.5, 0, -0.2], [0.5, 0, 0.2], [1.5, 0, 0.2], [1.5, 0, -0.2]]})
    else:
        (tmp_path / "sq.obj").write_text("v -0.5 0 -0.5\nv 0.5 0 -0.5\nv 0.5 0 0.5\nv -0.5 0 0.5\n"
                                         "f 1 4 3\nf 1 3 2\n")
        doc["mesh"] = [{"name": "m", "material": "w", "file": "sq.obj"}]
    with pytest.raises(SceneError, match="overlap in one plane, facing the same way"):
        parse_scene(doc, tmp_path / "s.toml")


def test_surfaces_that_touch_or_face_each_other_are_accepted(tmp_path):
    """A box standing on the floor (its bottom face on the floor, facing down), two floor tiles
    sharing an edge, and a sheet of two faces back to back are not double counting."""
    doc = _doc()
    doc["polygon"][0]["vertices"] = [[-1, 0, -1], [-1, 0, 0], [1, 0, 0], [1, 0, -1]]
    doc["polygon"].append({"name": "tile", "material": "w", "vertices": [[-1, 0, 0], [-1, 0, 1], [1, 0, 1], [1, 0, 0]]})
    doc["box"] = [{"name": "b", "material": "w", "center": [0, 0.1, 0], "size": [0.2, 0.2, 0.2]}]
    tri = [[-1, 0.5, 0.9], [-1, 0.8, 0.9], [-0.5, 0.8, 0.9]]
    doc["polygon"] += [{"name": "front", "material": "w", "vertices": tri},
                       {"name": "back", "material": "w", "vertices": tri[::-1]}]
    s = parse_scene(doc, tmp_path / "s.toml")
    assert len(s.surfaces) == 11


@pytest.mark.parametrize("content", ["", "# nothing\n", "v 0 0 0\nv 1 0 0\n"])
def test_a_mesh_file_without_triangles_is_refused(content, tmp_path):
    (tmp_path / "e.obj").write_text(content)
    doc = _doc(mesh=[{"name": "m", "material": "w", "file": "e.obj"}])
    with pytest.raises(SceneError, match=r"mesh 'm'.*(no triangles|cannot read)"):
        parse_scene(doc, tmp_path / "s.toml")


# -- numbers nobody checks ---------------------------------------------------------------------------------

BAD_OPTIONS = [
    (["solve", "triangle-occluder", "--rays-per-link", "0"], "rays-per-link"),
    (["solve", "triangle-occluder", "--bf-eps", "nan"], "bf-eps"),
    (["solve", "triangle-occluder", "--bf-eps", "0"], "bf-eps"),
    (["solve", "triangle-occluder", "--bf-eps", "-1"], "bf-eps"),
    (["solve", "triangle-occluder", "--f-eps", "0"], "f-eps"),
    (["solve", "triangle-occluder", "--spp", "0"], "spp"),
    (["solve", "triangle-occluder", "--spp", "-3"], "spp"),
    (["solve", "triangle-occluder", "--seed", "-1"], "seed"),
    (["solve", "triangle-occluder", "--seed", "1.5"], "seed"),
    (["solve", "triangle-occluder", "--mesher", "approx-dm-quality", "--mesher-option", "min_angle=60"], "min_angle"),
    (["solve", "triangle-occluder", "--mesher", "approx-dm", "--mesher-option", "merge=abc"], "merge"),
    (["solve", "triangle-occluder", "--mesher", "seed-split", "--mesher-option", "seed=1.5"], "seed"),
    (["solve", "triangle-occluder", "--mesher", "approx-dm", "--mesher-option", "hierarchy=sideways"], "hierarchy"),
    (["solve", "triangle-occluder", "--mesher", "exact-dm", "--mesher-option", "quality=maybe"], "quality"),
    (["solve", "triangle-occluder", "--mesher", "exact-dm", "--mesher-option", "nosuch=1"], "nosuch"),
    (["reference", "triangle-occluder", "--spp", "0"], "spp"),
    (["reference", "triangle-occluder", "--spp", "4", "--passes", "0"], "passes"),
    (["reference", "triangle-occluder", "--spp", "4", "--passes", "8"], "passes"),
    (["reference", "triangle-occluder", "--spp", "6", "--passes", "4"], "passes"),
    (["reference", "triangle-occluder", "--spp", "4", "--until", "-1"], "until"),
    (["export", "triangle-occluder", "--mitsuba-xml", "x.xml", "--spp", "0"], "spp"),
    (["compare", "triangle-occluder", "--meshers", "nosuch"], "nosuch"),
]


@pytest.mark.parametrize("argv, name", BAD_OPTIONS, ids=[" ".join(a[2:]) for a, _ in BAD_OPTIONS])
def test_bad_numbers_are_refused_before_any_work(argv, name, tmp_path, capsys, monkeypatch):
    """Exit status 2 (argparse's or ours), a message naming the option, and nothing written."""
    monkeypatch.chdir(tmp_path)
    t = time.perf_counter()
    try:
        code = main(argv + ["--out", "o"] if argv[0] in ("solve", "compare") else argv)
    except SystemExit as e:  # argparse
        code = e.code
    assert code == 2
    err = capsys.readouterr().err
    assert name in err and "Traceback" not in err
    assert time.perf_counter() - t < 30
    assert not any(tmp_path.iterdir())


def test_the_variants_file_checks_values_by_the_same_schema(tmp_path):
    from radiosity.comparisons.variants import VariantError, load_variants

    for bad, name in (('bf_eps = -1', "bf_eps"), ('rays_per_link = 0', "rays_per_link"),
                      ('bf_eps = nan', "bf_eps"), ('seed = 1.5', "seed")):
        f = tmp_path / "v.toml"
        f.write_text(f'[[variant]]\nname = "u"\nmesher = "uniform"\n[variant.solver]\n{bad}\n')
        with pytest.raises(VariantError, match=name):
            load_variants(f)


# -- outputs -------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("argv", [
    ["solve", "triangle-occluder", "--out", "afile"],
    ["solve", "triangle-occluder", "--out", "afile/sub"],
    ["compare", "triangle-occluder", "--out", "afile"],
    ["mesh", "triangle-occluder", "--out", "afile"],
    ["export", "triangle-occluder", "--mitsuba-xml", "afile/x.xml"],
    ["export", "triangle-occluder", "--mitsuba-xml", "x.png"],
    ["reference", "triangle-occluder", "--spp", "8", "--passes", "2", "--out", "r.png"],
    ["reference", "triangle-occluder", "--spp", "8", "--passes", "2", "--out", "afile/r.exr"],
])
def test_unwritable_outputs_are_refused_before_any_work(argv, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("keep")
    t = time.perf_counter()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "radiosity: error:" in err and "Traceback" not in err
    assert time.perf_counter() - t < 20  # no solve, no render
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]
    assert (tmp_path / "afile").read_text() == "keep"


def test_a_reference_of_a_scene_file_goes_to_out_not_to_the_store(tmp_path, monkeypatch):
    from radiosity.references.render import STORE, default_reference_path

    monkeypatch.chdir(tmp_path)
    (tmp_path / "triangle-occluder.toml").write_text(_toml(_doc()))
    s = load_scene(tmp_path / "triangle-occluder.toml")
    assert default_reference_path(s) == Path("out") / "references" / "triangle-occluder.exr"
    assert default_reference_path(load_scene("triangle-occluder")) == STORE / "triangle-occluder.exr"


def test_a_solve_folder_is_replaced_whole_or_not_at_all(tmp_path):
    """An older run in the folder stays whole when the new one fails midway, and is replaced whole
    when it succeeds; no temporary folder is left beside it."""
    out = tmp_path / "run"
    out.mkdir()
    (out / "stats.json").write_text("old")
    (out / "image.png").write_text("old")
    with pytest.raises(RuntimeError), atomic_dir(out, overwrite=True) as tmp:
        (Path(tmp) / "image.png").write_text("new")
        raise RuntimeError("interrupted")
    assert sorted(p.name for p in out.iterdir()) == ["image.png", "stats.json"]
    assert (out / "image.png").read_text() == "old"
    with pytest.raises(OutputError, match="did not write"):  # not a run of this project's: refused
        with atomic_dir(out):
            pass
    with atomic_dir(out, overwrite=True) as tmp:  # written beside, nothing removed
        (Path(tmp) / "image.png").write_text("new")
    assert sorted(p.name for p in out.iterdir()) == [".radiosity-run.json", "image.png", "stats.json"]
    with atomic_dir(out / "run2") as tmp:
        (Path(tmp) / "image.png").write_text("one")
    with atomic_dir(out / "run2") as tmp:  # an earlier run of its own: replaced whole
        (Path(tmp) / "stats.json").write_text("two")
    assert sorted(p.name for p in (out / "run2").iterdir()) == [".radiosity-run.json", "stats.json"]
    assert (out / "image.png").read_text() == "new"
    assert [p.name for p in tmp_path.iterdir()] == ["run"]
    assert sorted(p.name for p in out.iterdir()) == [".radiosity-run.json", "image.png", "run2", "stats.json"]
    with pytest.raises(OutputError, match="not a folder"):
        with atomic_dir(out / "image.png"):
            pass


# -- files ---------------------------------------------------------------------------------------------------

def _scene_file_cases(tmp_path):
    cases = {}
    p = tmp_path / "latin1.toml"
    p.write_bytes(_toml(_doc()).replace("[camera]", "# caf\xe9\n[camera]").encode("latin-1"))
    cases["not UTF-8"] = (p, "not UTF-8")
    d = tmp_path / "dir.toml"
    d.mkdir()
    cases["a directory"] = (d, "is a directory")
    cases["a device"] = (Path("/dev/zero"), "not a regular file")
    p = tmp_path / "deep.toml"
    p.write_text("a = " + "[" * 100000 + "]" * 100000 + "\n")
    cases["nested deeply"] = (p, "not valid TOML")
    a, b = tmp_path / "loop1.toml", tmp_path / "loop2.toml"
    a.symlink_to(b)
    b.symlink_to(a)
    cases["a symlink loop"] = (a, "cannot open")
    p = tmp_path / "big.toml"
    with open(p, "wb") as f:
        f.truncate(17 << 20)
    cases["too large"] = (p, "over the limit")
    cases["missing"] = (tmp_path / "none.toml", "not found")
    return cases


def test_unreadable_scene_files_give_named_errors(tmp_path, capsys):
    for what, (path, match) in _scene_file_cases(tmp_path).items():
        with pytest.raises(SceneError, match=match) as e:
            load_scene(path)
        assert str(path) in str(e.value), what
        assert main(["check", str(path)]) == 2
        assert "Traceback" not in capsys.readouterr().err


def test_an_obj_with_a_latin1_comment_loads(tmp_path):
    (tmp_path / "sq.obj").write_bytes("# mod\xe8le\nv 0 0.5 0\nv 0.3 0.5 0\nv 0.3 0.8 0\nf 1 2 3\n".encode("latin-1"))
    s = parse_scene(_doc(mesh=[{"name": "m", "material": "w", "file": "sq.obj"}]), tmp_path / "s.toml")
    assert s.surfaces[-1].area == pytest.approx(0.045)


def _store(tmp_path, scene_name="triangle-occluder"):
    """A copy of a committed reference in ``tmp_path`` (EXR and sidecar)."""
    import shutil

    from radiosity.references.render import STORE

    for ext in (".exr", ".json"):
        shutil.copy(STORE / f"{scene_name}{ext}", tmp_path / f"ref{ext}")
    return tmp_path / "ref.exr"


def test_damaged_references_give_named_errors(tmp_path):
    from radiosity.references.render import STORE, ReferenceError, load_reference

    s = load_scene("triangle-occluder")
    path = _store(tmp_path)
    assert load_reference(s, path).image.shape == (512, 512, 3)
    raw = path.read_bytes()
    cases = {
        "truncated": lambda: path.write_bytes(raw[: len(raw) // 2]),
        "bit-flipped": lambda: path.write_bytes(raw[:2000] + bytes(b ^ 0xFF for b in raw[2000:2400]) + raw[2400:]),
        "not an EXR": lambda: path.write_bytes(b"hello"),
        "sidecar not JSON": lambda: path.with_suffix(".json").write_text("{"),
        "sidecar without a hash": lambda: path.with_suffix(".json").write_text("{}"),
        "another scene's EXR": lambda: path.write_bytes((STORE / "triangle-occluder-rotated.exr").read_bytes()),
        "black": lambda: write_exr(path, np.zeros((512, 512, 3)), variance=np.zeros((512, 512, 3)),
                                   header={"scene_hash": s.digest, "spp": 2048}),
    }
    for what, damage in cases.items():
        _store(tmp_path)
        damage()
        with pytest.raises(ReferenceError) as e:
            load_reference(s, path)
        assert "ref." in str(e.value), what


def test_diff_of_damaged_or_black_images_gives_a_named_error(tmp_path, capsys):
    a = tmp_path / "a.exr"
    write_exr(a, np.zeros((8, 8, 3)))
    b = tmp_path / "b.exr"
    write_exr(b, np.ones((8, 8, 3)))
    (tmp_path / "c.exr").write_bytes(b"\x76\x2f\x31\x01garbage")
    for ref, test, match in ((a, b, "black"), (tmp_path / "c.exr", b, "cannot read"), (tmp_path, b, "not a regular"),
                             (tmp_path / "none.exr", b, "no such image")):
        assert main(["diff", str(ref), str(test)]) == 2
        err = capsys.readouterr().err
        assert match in err and "Traceback" not in err


# -- paths ---------------------------------------------------------------------------------------------------

def test_mesh_files_stay_under_the_scenes_folder(tmp_path, monkeypatch):
    monkeypatch.delenv("RADIOSITY_ALLOW_OUTSIDE_FILES", raising=False)
    inner = tmp_path / "scene"
    inner.mkdir()
    (tmp_path / "sq.obj").write_text("v 0 0.5 0\nv 0.3 0.5 0\nv 0.3 0.8 0\nf 1 2 3\n")
    (inner / "link.obj").symlink_to(tmp_path / "sq.obj")
    for name in ("../sq.obj", str(tmp_path / "sq.obj"), "link.obj"):
        doc = _doc(mesh=[{"name": "m", "material": "w", "file": name}])
        with pytest.raises(SceneError, match="outside the scene's folder"):
            parse_scene(doc, inner / "s.toml")
        assert parse_scene(doc, inner / "s.toml", allow_outside=True).surfaces[-1].name == "m.0"
    for name, match in (("a.gltf", "is not read"), ("a.mtl", "is not read"), ("a", "is not read")):
        with pytest.raises(SceneError, match=match):
            parse_scene(_doc(mesh=[{"name": "m", "material": "w", "file": name}]), inner / "s.toml")


def test_names_are_escaped_in_the_report_and_the_export(tmp_path):
    from radiosity.comparisons.report import _md_text
    from radiosity.scene.mitsuba_scene import export_xml

    assert "<" not in _md_text("<img src=x onerror=alert(1)>") and "\\|" in _md_text("a|b")
    doc = _doc()
    doc["polygon"][0]["name"] = "floor --> <script>"
    s = parse_scene(doc, tmp_path / "x -- y -->.toml")
    p = export_xml(s, tmp_path / "x.xml")
    import xml.etree.ElementTree as ET

    ET.parse(p)  # well-formed: the comment holds no "--"
    assert "<script>" not in p.read_text().split("-->", 1)[1]


# -- sizes ---------------------------------------------------------------------------------------------------

def test_polygons_of_many_vertices_are_checked_and_decomposed_in_bounded_time():
    """A 10,000-vertex convex polygon is validated, and a 20,000-vertex non-convex one (a comb)
    validated and cut into convex pieces covering its area, each within 20 s (measured: about 1 s
    and 3 s; at 2,000 teeth vertices they once took 38 s and an out-of-memory kill, and about 40
    minutes); one of 50,001 vertices is refused with the limit."""
    t = np.linspace(0, 2 * np.pi, 10000, endpoint=False)
    circle = np.stack([np.cos(t), np.zeros_like(t), -np.sin(t)], axis=1)
    doc = _doc()
    doc["polygon"][0]["vertices"] = circle.tolist()
    t0 = time.perf_counter()
    s = parse_scene(doc, "circle.toml")
    assert time.perf_counter() - t0 < 20
    teeth = 5000
    xs = np.linspace(-1, 1, 2 * teeth + 1)
    top = []
    for k in range(teeth):
        top += [[xs[2 * k], 0, 0.9], [xs[2 * k + 1], 0, 0.9], [xs[2 * k + 1], 0, 0.0], [xs[2 * k + 2], 0, 0.0]]
    comb = [[-1, 0, -1], [1, 0, -1]] + top[::-1]
    doc["polygon"][0]["vertices"] = comb
    t0 = time.perf_counter()
    try:
        s = parse_scene(doc, "comb.toml")
    except SceneError:
        doc["polygon"][0]["vertices"] = comb[::-1]
        s = parse_scene(doc, "comb.toml")
    pieces = s.surfaces[0].convex_pieces()
    assert time.perf_counter() - t0 < 20
    from radiosity.geometry import polygons as geo

    area = sum(float(np.linalg.norm(geo.area_vector(p))) for p in pieces)
    assert area == pytest.approx(s.surfaces[0].area, rel=1e-9)
    assert len(s.surfaces[0].outer) >= 20000
    assert all(geo.is_convex_2d(geo.to_2d(p, s.surfaces[0].frame)) for p in pieces)
    t = np.linspace(0, 2 * np.pi, 50001, endpoint=False)
    doc["polygon"][0]["vertices"] = np.stack([np.cos(t), np.zeros_like(t), -np.sin(t)], axis=1).tolist()
    with pytest.raises(SceneError, match="50,001 vertices, over the limit of 50,000"):
        parse_scene(doc, "huge.toml")


def test_a_scene_too_large_for_memory_is_refused_up_front(monkeypatch):
    """The initial links are counted (in blocks of bounded memory) and their memory estimated before
    they are evaluated: with 1 GiB available, 3,600 facing pieces (3.2e6 facing pairs, about 12 GiB)
    are refused without clustering; clustered, with 16 MiB available, the clusters' first
    refinement is, at the step whose pairs would not fit."""
    from radiosity.meshers import build_mesh
    from radiosity.runtime import resources
    from radiosity.solver import hierarchical as solver

    doc = _doc()
    tiles = []
    n = 60
    for i in range(n):
        for k in range(n):
            x, z = -1 + 2 * i / n, -1 + 2 * k / n
            tiles.append({"name": f"t{i}_{k}", "material": "w",
                          "vertices": [[x, 0, z], [x, 0, z + 2 / n], [x + 2 / n, 0, z + 2 / n], [x + 2 / n, 0, z]]})
    doc["polygon"] = tiles[: n * n // 2] + [doc["polygon"][1]]
    for t in tiles[n * n // 2:]:  # the other half as a ceiling facing down
        t["vertices"] = [[p[0], 2.0, p[2]] for p in t["vertices"][::-1]]
    doc["polygon"] += tiles[n * n // 2:]
    s = parse_scene(doc, "tiles.toml")
    monkeypatch.setattr(resources, "available_memory", lambda: 1 << 30)
    with pytest.raises(resources.SizeError, match=r"initial links, which need about .* GiB; 1.0 GiB is available"):
        solver.solve(s, build_mesh(s, "uniform"), solver.SolveOptions(clustering="off"), progress=False)
    # clustered (the default at this size), the clusters' first refinement is refused at its first
    # step, before the element pairs are evaluated
    monkeypatch.setattr(resources, "available_memory", lambda: 1 << 24)
    with pytest.raises(resources.SizeError,
                       match=r"the refinement \(round 0, clusters\) holds 0 links and has .* more pairs "
                             r".*; 16.0 MiB is available"):
        solver.solve(s, build_mesh(s, "uniform"), solver.SolveOptions(), progress=False)


def test_a_refinement_that_outgrows_memory_is_refused_at_its_step(monkeypatch):
    """The initial links fit, but the refinement's candidates do not: with 1 MiB available, the
    Cornell box's 99 initial links (99 KiB at 1 KiB each) pass the up-front check; the refinement
    (56,000 links at default settings) is refused at the first step that needs more than 0.8 MiB
    (resources.refinement_need), with the step, the links held and the figure named. Clustered, with
    16 KiB, the clusters' refinement is checked the same way."""
    from radiosity.meshers import build_mesh
    from radiosity.runtime import resources
    from radiosity.solver import hierarchical as solver
    from radiosity.solver.links import EVAL_BLOCK

    s = load_scene("cornell-box")
    mesh = build_mesh(s, "uniform")
    monkeypatch.setattr(resources, "available_memory", lambda: 1 << 20)
    with pytest.raises(resources.SizeError) as e:
        solver.solve(s, mesh, solver.SolveOptions(clustering="off"), progress=False)
    m = e.value.args[0]
    assert "scene 'cornell-box'" in m and "the refinement (round 0, initial, depth " in m and "1.0 GiB" not in m
    found = re.search(r"holds ([\d,]+) links and has ([\d,]+) more pairs", m)
    held, more = (int(x.replace(",", "")) for x in found.groups())
    assert resources.refinement_need(held, more, EVAL_BLOCK) > 0.8 * (1 << 20) and held < 56000
    assert "; 1.0 MiB is available" in m
    monkeypatch.setattr(resources, "available_memory", lambda: 1 << 14)
    with pytest.raises(resources.SizeError, match=r"the refinement \(round 0, clusters\) holds 0 links"):
        solver.solve(s, mesh, solver.SolveOptions(clustering="on"), progress=False)


def test_main_reports_a_full_disk_as_a_named_error(tmp_path, capsys, monkeypatch):
    import errno

    from radiosity import pipeline

    def full(*a, **k):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(tmp_path / "o" / "image.exr"))

    monkeypatch.setattr(pipeline, "_write_files", full)
    assert main(["solve", "triangle-occluder", "--bf-eps", "1e-3", "--spp", "1", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "No space left on device" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists() and list(tmp_path.iterdir()) == []
