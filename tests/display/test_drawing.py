"""Mesh figures (radiosity.display.drawing, ``radiosity mesh``): the drawn shadows are the hand-derived
ones, the SVG and PNG are well formed and show what they should."""

import xml.etree.ElementTree as ET

import imageio.v3 as iio
import numpy as np
import pytest

from radiosity.cli import main
from radiosity.display import drawing
from radiosity.geometry import polygons as geo
from radiosity.meshers import build_mesh
from radiosity.scene.format import load_scene

#: Tolerance on drawn shadow vertices, mm (scene units).
VERTEX_TOL = 1e-3
SIZE = 400
SVG = "{http://www.w3.org/2000/svg}"

# The triangle (208, 209), (208, 359), (358, 209) at y = 274.15, lit by the square lamp
# x in [213, 343], z in [227, 332] at y = 548.3, halfway up (y = 548.3 / 2): seen from a lamp
# point L, an occluder point P falls on the floor at 2 P - L, so the penumbra is the convex hull
# of the occluder's images from the four lamp corners and the umbra their intersection.
PENUMBRA = [(73, 86), (503, 86), (503, 191), (203, 491), (73, 491), (73, 191)]
UMBRA = [(203, 191), (268, 191), (203, 256)]


@pytest.fixture(scope="module")
def scene():
    return load_scene("triangle-occluder")


@pytest.fixture(scope="module")
def floor_drawing(scene):
    res = build_mesh(scene, "approx-dm")
    return drawing.surface_drawing(scene, res, scene.surface_index("floor"))


def _xz(scene, contour):
    p = geo.to_3d(contour, scene.surfaces[scene.surface_index("floor")].frame)
    assert np.abs(p[:, 1]).max() < VERTEX_TOL  # on the floor
    return p[:, [0, 2]]


def _same_points(got, want):
    """Every drawn vertex is a wanted one and every wanted vertex is drawn, within VERTEX_TOL."""
    want = np.asarray(want, dtype=float)
    d = np.linalg.norm(got[:, None, :] - want[None, :, :], axis=-1)
    assert d.min(axis=1).max() < VERTEX_TOL, (got, want)
    assert d.min(axis=0).max() < VERTEX_TOL, (got, want)


def test_floor_penumbra_and_umbra_are_hand_derived(scene, floor_drawing):
    d = floor_drawing
    assert len(d["penumbra"]) == 1 and len(d["umbra"]) == 1
    pen = _xz(scene, d["penumbra"][0])
    # the corners of the hexagon (and the collinear point (73, 191)); no others
    _same_points(pen, PENUMBRA)
    corners = geo.remove_collinear_2d(pen)
    _same_points(np.asarray(corners), PENUMBRA[:5])
    _same_points(_xz(scene, d["umbra"][0]), UMBRA)
    assert drawing.STYLE["penumbra"]["color"][2] > 200 and drawing.STYLE["umbra"]["color"][0] > 200


def test_floor_drawing_has_the_mesh_and_outline(scene, floor_drawing):
    d = floor_drawing
    res = build_mesh(scene, "approx-dm")
    h = res.hierarchy
    floor = scene.surface_index("floor")
    n = int((h.surface[h.leaves] == floor).sum())
    assert d["n_elements"] == len(d["elements"]) == n > 1
    # the elements tile the floor
    area = sum(abs(geo.signed_area_2d(e)) for e in d["elements"])
    assert area == pytest.approx(scene.surfaces[floor].area, rel=1e-9)
    assert d["holes"] == []
    np.testing.assert_allclose(d["outline"][0], scene.surfaces[floor].outer_2d())
    assert "floor" in d["title"][0] and "approx-dm" in d["title"][0] and f"{n} elements" in d["title"][1]
    assert 0 < d["min_angle"] < 60
    assert drawing.worth_drawing(d)


def test_svg_parses_with_one_polygon_per_element(floor_drawing):
    root = ET.fromstring(drawing.to_svg(floor_drawing, SIZE))
    groups = {g.get("id"): g for g in root.iter(f"{SVG}g")}
    elems = [e for e in groups["elements"] if e.tag in (f"{SVG}polygon", f"{SVG}polyline")]
    assert len(elems) == floor_drawing["n_elements"]
    assert len(list(groups["penumbra"])) == 1 and len(list(groups["umbra"])) == 1
    lay = drawing.layout(floor_drawing, SIZE)
    assert int(root.get("width")) == lay["width"] and int(root.get("height")) == lay["height"]
    # y up: the umbra (z from 191 to 256) is drawn below the penumbra's top edge (z = 491)
    def pts(g):
        return np.array([[float(v) for v in p.split(",")] for p in g[0].get("points").split()])
    assert pts(groups["umbra"])[:, 1].min() > pts(groups["penumbra"])[:, 1].min()


def test_png_size_and_colours(floor_drawing, tmp_path):
    path = drawing.to_png(floor_drawing, tmp_path / "floor.png", SIZE)
    img = iio.imread(path)
    lay = drawing.layout(floor_drawing, SIZE)
    assert img.shape == (lay["height"], lay["width"], 3)
    # the floor (552.8 x 559.2 mm) is a little taller than wide: its plot is SIZE tall
    assert lay["plot"][1] == SIZE and lay["plot"][0] == pytest.approx(SIZE * 0.9886, abs=2)
    assert img.shape[0] == SIZE + lay["title_height"]
    r, g, b = (img[..., k].astype(int) for k in range(3))
    blue = (b > 180) & (r < 100) & (g < 140)
    red = (r > 180) & (g < 100) & (b < 100)
    assert blue.sum() > 100 and red.sum() > 20
    # y up: the red umbra (z <= 256) lies below the top of the blue penumbra (z = 491)
    assert np.nonzero(red)[0].min() > np.nonzero(blue)[0].min()


def test_cli_mesh_one_surface(tmp_path, capsys):
    rc = main(["mesh", "triangle-occluder", "--mesher", "seed-split", "--surface", "floor",
               "--out", str(tmp_path)])
    assert rc == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [".radiosity-run.json", "floor.png", "floor.svg"]
    out = capsys.readouterr().out
    assert "floor.png" in out and "elements" in out
    ET.parse(tmp_path / "floor.svg")
    assert iio.imread(tmp_path / "floor.png").ndim == 3


def test_cli_mesh_all_surfaces_and_index(tmp_path):
    assert main(["mesh", "triangle-occluder", "--mesher", "approx-dm", "--out", str(tmp_path),
                 "--size", "200"]) == 0
    names = {p.name for p in tmp_path.iterdir()}
    assert {"floor.png", "floor.svg", "index.html"} <= names
    assert not any(n.startswith(".") for n in names - {".radiosity-run.json"})  # no temporary files left
    page = (tmp_path / "index.html").read_text()
    assert 'src="floor.png"' in page and "http" not in page.replace('xmlns="http', "")
    for png in (n for n in names if n.endswith(".png")):
        assert f'src="{png}"' in page
    # the occluder's faces are one element each and in no penumbra: not drawn
    assert "occluder_top.png" not in names


def test_cli_mesh_unknown_surface(tmp_path, capsys):
    assert main(["mesh", "triangle-occluder", "--mesher", "seed-split", "--surface", "no_such_wall",
                 "--out", str(tmp_path)]) == 2
    msg = capsys.readouterr().err
    assert "radiosity: error:" in msg and "no_such_wall" in msg and "floor" in msg and "back_wall" in msg
    assert not tmp_path.exists() or not any(tmp_path.iterdir())


def test_the_lines_exact_dm_culls_are_drawn_and_counted():
    """exact-dm's culled lines (``cull``) come back with the mesh, one per culled segment piece,
    and the drawing shows them in their own layer, counted in its title; with ``cull=0`` none."""
    from radiosity.display.drawing import surface_drawing
    from radiosity.meshers import build_mesh
    from radiosity.scene.format import load_scene

    s = load_scene("vega-room")
    res = build_mesh(s, "exact-dm", cull=0.01)
    n = res.stats.details["culling"]["D1"]["culled"] + res.stats.details["culling"]["D2"]["culled"]
    assert n > 0 and res.culled
    drawn = [surface_drawing(s, res, r) for r in res.culled]
    assert sum(len(d["culled"]) for d in drawn) > 0
    assert all(("culled (orange)" in d["title"][1]) == bool(d["culled"]) for d in drawn)
    none = build_mesh(s, "exact-dm", cull=0.0)
    assert not none.culled
